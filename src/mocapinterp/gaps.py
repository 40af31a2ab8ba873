"""Gap detection: maximal runs of missing samples, per marker, found in one pass.

A *gap* is a maximal run of missing frames of one marker. Indices are 0-based
sample indices with ``stop`` exclusive, as in Python slices. A gap is
``"leading"`` when it starts at frame 0, ``"trailing"`` when it ends at the last
frame, ``"interior"`` otherwise, and ``"never"`` when it covers the whole trial
(the marker is never visible).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["Gap", "GapSet", "find_gaps", "missing_mask"]


def missing_mask(points: np.ndarray) -> np.ndarray:
    """Missing samples of a ``frames x markers x 3`` array (any coordinate NaN).

    Examples
    --------
    >>> import numpy as np
    >>> p = np.zeros((3, 1, 3)); p[1, 0, 2] = np.nan
    >>> missing_mask(p)[:, 0].tolist()
    [False, True, False]
    """
    points = np.asarray(points)
    if points.ndim != 3 or points.shape[2] != 3:
        raise ValueError(f"points must be frames x markers x 3, got shape {points.shape}")
    return missing3(points)


@dataclass(frozen=True)
class Gap:
    """One gap: ``marker`` index, ``label``, ``start``/``stop`` (0-based, stop exclusive).

    Examples
    --------
    >>> import numpy as np
    >>> mask = np.array([[False], [True], [True], [False]])
    >>> gap = find_gaps(mask).to_list(["M"])[0]
    >>> gap
    Gap(marker=0, label='M', start=1, stop=3, kind='interior')
    >>> gap.length
    2
    """

    marker: int
    label: str
    start: int
    stop: int
    kind: str

    @property
    def length(self) -> int:
        """Number of missing frames."""
        return self.stop - self.start

    def as_dict(self) -> dict:
        """The gap as a plain dict (with ``length``)."""
        d = asdict(self)
        d["length"] = self.length
        return d


@dataclass(frozen=True)
class GapSet:
    """All gaps of a trial as parallel int64 arrays (the vectorised form).

    Attributes
    ----------
    marker, start, stop : ndarray of int64
        Sorted by marker, then start.
    n_frames : int
        Length of the trial the gaps were found in.

    Examples
    --------
    >>> import numpy as np
    >>> p = np.zeros((6, 2, 3)); p[:2, 0] = np.nan; p[3:5, 1] = np.nan
    >>> g = find_gaps(p)
    >>> len(g), g.marker.tolist(), g.length.tolist(), g.kind.tolist()
    (2, [0, 1], [2, 2], ['leading', 'interior'])
    >>> g.sample_index()[0].tolist()  # the frames of the missing samples
    [0, 1, 3, 4]
    """

    marker: np.ndarray
    start: np.ndarray
    stop: np.ndarray
    n_frames: int

    def __len__(self) -> int:
        return int(self.marker.size)

    @property
    def length(self) -> np.ndarray:
        """Length of each gap in frames."""
        return self.stop - self.start

    @property
    def kind(self) -> np.ndarray:
        """``"interior"``, ``"leading"``, ``"trailing"`` or ``"never"`` per gap."""
        lead = self.start == 0
        trail = self.stop == self.n_frames
        kind = np.full(len(self), "interior", dtype=object)
        kind[lead] = "leading"
        kind[trail] = "trailing"
        kind[lead & trail] = "never"
        return kind

    def select(self, keep: np.ndarray) -> GapSet:
        """The gaps where the boolean or index array ``keep`` selects."""
        return GapSet(self.marker[keep], self.start[keep], self.stop[keep], self.n_frames)

    def to_list(self, labels: list[str] | None = None) -> list[Gap]:
        """The gaps as :class:`Gap` objects."""
        kinds = self.kind
        out = []
        for i in range(len(self)):
            m = int(self.marker[i])
            label = labels[m] if labels is not None else str(m)
            out.append(Gap(m, label, int(self.start[i]), int(self.stop[i]), str(kinds[i])))
        return out

    def sample_index(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Frame, marker and gap number of every missing sample inside the gaps.

        Returns
        -------
        frames, markers, gap : ndarray of int64
            Concatenated in gap order; ``gap[k]`` is the gap sample ``k`` belongs to.
        """
        lengths = self.length
        total = int(lengths.sum())
        gap = np.repeat(np.arange(len(self)), lengths)
        offsets = np.arange(total) - np.repeat(np.cumsum(lengths) - lengths, lengths)
        frames = self.start[gap] + offsets
        return frames, self.marker[gap], gap


def missing3(v: np.ndarray) -> np.ndarray:
    """Whether any coordinate is NaN, over the last axis of ``(..., 3)`` arrays (as
    :func:`missing_mask`, for any leading shape and without its checks: the fillers'
    windows).

    ``x + y + z`` is NaN when any coordinate is (and for a sample holding both +inf and
    -inf, which is no measurement either). The sum as a product with ones runs as one
    pass: 6-12 times faster than ``numpy.isnan(v).any(axis=-1)``, whose reduction over an
    axis of 3 is slow.

    Examples
    --------
    >>> import numpy as np
    >>> missing3(np.array([[0.0, np.nan, 1.0], [1.0, 2.0, 3.0]])).tolist()
    [True, False]
    """
    return np.isnan(v @ np.ones(3))


def find_gaps(points_or_mask: np.ndarray) -> GapSet:
    """Find every gap of every marker.

    Parameters
    ----------
    points_or_mask : ndarray
        Either ``frames x markers x 3`` points (NaN = missing) or a boolean
        ``frames x markers`` mask (True = missing).

    Returns
    -------
    GapSet
        All gaps, sorted by marker then start.

    Examples
    --------
    >>> import numpy as np
    >>> mask = np.array([[1, 0], [0, 0], [1, 0], [1, 1]], dtype=bool)
    >>> g = find_gaps(mask)
    >>> g.marker.tolist(), g.start.tolist(), g.stop.tolist(), g.kind.tolist()
    ([0, 0, 1], [0, 2, 3], [1, 4, 4], ['leading', 'trailing', 'trailing'])
    """
    arr = np.asarray(points_or_mask)
    if arr.ndim == 3:
        mask = missing_mask(arr)
    elif arr.ndim == 2:
        mask = arr.astype(bool, copy=False)
    else:
        raise ValueError(f"expected points (frames x markers x 3) or a mask, got shape {arr.shape}")
    n_frames, n_markers = mask.shape
    # Each marker's row, padded with a valid frame at both ends, laid end to end:
    # runs start where the flat difference is +1 and stop where it is -1, and the
    # padding keeps rows apart, so starts and stops simply alternate.
    width = n_frames + 2
    padded = np.zeros((n_markers, width), dtype=np.int8)
    padded[:, 1:-1] = mask.T
    edges = np.flatnonzero(np.diff(padded.ravel()))
    starts, stops = edges[0::2], edges[1::2]
    marker = starts // width
    offset = marker * width
    return GapSet(marker.astype(np.int64), (starts - offset).astype(np.int64),
                  (stops - offset).astype(np.int64), n_frames)
