"""The in-memory trial: what a C3D file holds, in plain numpy arrays.

A :class:`Trial` is deliberately simple: ``points`` is a ``frames x markers x 3``
float64 array in the file's units with NaN where a sample is missing, and every
other field is a plain array, list or number. Functions that change a trial
return a new one (see :meth:`Trial.replace`); nothing mutates its input.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Trial", "C3DFormat", "COMPUTED_GROUPS", "mm_per_unit"]

#: ``POINT`` parameters that list computed points (model outputs stored as points):
#: their labels name angles, forces, moments, powers, scalars, reactions and modelled
#: markers (joint centres, segment axes), not measured markers
COMPUTED_GROUPS = ("ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS", "REACTIONS",
                   "MODELED_MARKERS")


#: millimetres per unit, for the ``POINT:UNITS`` a trial may carry
_MM_PER_UNIT = {"mm": 1.0, "cm": 10.0, "m": 1000.0}


def mm_per_unit(units: str) -> float:
    """Millimetres per unit of a trial's ``units`` (``POINT:UNITS``): 1000 for ``"m"``,
    10 for ``"cm"``, 1 for ``"mm"`` and for anything else (the C3D default is mm).

    Examples
    --------
    >>> mm_per_unit("m"), mm_per_unit(" MM "), mm_per_unit("")
    (1000.0, 1.0, 1.0)
    """
    return _MM_PER_UNIT.get(str(units).strip().lower(), 1.0)


@dataclass(frozen=True)
class C3DFormat:
    """How a C3D file stores its numbers.

    Attributes
    ----------
    processor : str
        ``"intel"`` (little-endian IEEE), ``"dec"`` (VAX floats, PDP-11 word
        order) or ``"mips"`` (big-endian IEEE; SGI/MIPS).
    storage : str
        ``"int"`` (16-bit integers times ``POINT:SCALE``) or ``"float"``
        (32-bit floats).
    scale : float
        ``abs(POINT:SCALE)``: the size of one integer step, and the unit of the
        residual byte.

    Examples
    --------
    >>> import mocapinterp
    >>> mocapinterp.read(mocapinterp.sample_path()).format
    C3DFormat(processor='intel', storage='int', scale=0.0833333358168602)
    >>> C3DFormat()  # a trial built in memory
    C3DFormat(processor='intel', storage='float', scale=1.0)
    """

    processor: str = "intel"
    storage: str = "float"
    scale: float = 1.0


@dataclass(frozen=True, eq=False)
class Trial:
    """A motion-capture trial.

    Attributes
    ----------
    points : ndarray, shape (frames, markers, 3), float64
        Marker coordinates in ``units``; NaN where the sample is missing.
    residuals : ndarray, shape (frames, markers), float64
        The C3D residual of each sample: ``-1`` missing, ``0`` interpolated
        (filled by a tool), ``> 0`` measured (in ``units``).
    labels : list of str
        One label per marker (``POINT:LABELS`` cut to ``POINT:USED``).
    rate : float
        Point (video) rate in Hz.
    first_frame : int
        The file's own number of the first frame (header word 4, 1-based).
    analog : ndarray, shape (channels, samples), float64
        Analog data in physical units (``OFFSET``, ``SCALE`` and ``GEN_SCALE``
        applied).
    analog_labels : list of str
    analog_rate : float
        Analog rate in Hz (0 when there are no analog channels).
    units : str
        ``POINT:UNITS`` (usually ``"mm"``).
    parameters : ParameterTree
        Every group and parameter of the file (see :mod:`mocapinterp.c3d`).
    format : C3DFormat
        Processor and storage type of the source file; :func:`mocapinterp.write`
        keeps it unless told otherwise.
    filled : ndarray, shape (frames, markers), bool
        True where a tool of ours wrote the sample (it is stored with residual
        0 on write).
    camera_masks : ndarray, shape (frames, markers), uint8
        The camera-contribution byte of each sample's fourth word.
    source : str or None
        Path the trial was read from, if any.
    warnings : list of str
        What the reader had to assume about a damaged but readable file.

    Examples
    --------
    >>> import numpy as np
    >>> p = np.zeros((4, 2, 3)); p[1, 0] = np.nan
    >>> t = Trial(p, np.where(np.isnan(p[..., 0]), -1.0, 1.0), ["A", "B"], rate=100.0)
    >>> t
    Trial(4 frames x 2 markers at 100 Hz, 0 analog channels at 0 Hz, units='mm')
    >>> t.missing[:, 0].tolist(), t.times.tolist(), t.marker_index("B")
    ([False, True, False, False], [0.0, 0.01, 0.02, 0.03], 1)
    >>> t.replace(rate=50.0).rate, t.rate
    (50.0, 100.0)
    """

    points: np.ndarray
    residuals: np.ndarray
    labels: list[str]
    rate: float
    first_frame: int = 1
    analog: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    analog_labels: list[str] = field(default_factory=list)
    analog_rate: float = 0.0
    units: str = "mm"
    parameters: Any = None
    format: C3DFormat = field(default_factory=C3DFormat)
    filled: np.ndarray | None = None
    camera_masks: np.ndarray | None = None
    source: str | None = None
    warnings: list[str] = field(default_factory=list)
    # Raw stored words, kept so that unchanged samples are written back
    # bit for bit.  Private: derived data, never needed by users.
    _raw_fourth: np.ndarray | None = field(default=None, repr=False)
    _raw_analog: np.ndarray | None = field(default=None, repr=False)
    _header: Any = field(default=None, repr=False)

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, dtype=np.float64)
        if pts.ndim != 3 or pts.shape[2] != 3:
            raise ValueError(f"points must be frames x markers x 3, got shape {pts.shape}")
        object.__setattr__(self, "points", pts)
        nf, nm = pts.shape[:2]
        res = np.asarray(self.residuals, dtype=np.float64)
        if res.shape != (nf, nm):
            raise ValueError(f"residuals must be {(nf, nm)}, got {res.shape}")
        object.__setattr__(self, "residuals", res)
        if len(self.labels) != nm:
            raise ValueError(f"{nm} markers but {len(self.labels)} labels")
        object.__setattr__(self, "labels", [str(s) for s in self.labels])
        if self.filled is None:
            object.__setattr__(self, "filled", np.zeros((nf, nm), dtype=bool))
        if self.camera_masks is None:
            object.__setattr__(self, "camera_masks", np.zeros((nf, nm), dtype=np.uint8))
        ana = np.asarray(self.analog, dtype=np.float64)
        if ana.ndim != 2:
            raise ValueError(f"analog must be channels x samples, got shape {ana.shape}")
        object.__setattr__(self, "analog", ana)
        if len(self.analog_labels) != ana.shape[0]:
            raise ValueError(f"{ana.shape[0]} analog channels but {len(self.analog_labels)} labels")

    # ------------------------------------------------------------------ shape
    @property
    def n_frames(self) -> int:
        """Number of point frames."""
        return int(self.points.shape[0])

    @property
    def n_markers(self) -> int:
        """Number of markers."""
        return int(self.points.shape[1])

    @property
    def n_analog(self) -> int:
        """Number of analog channels."""
        return int(self.analog.shape[0])

    @property
    def missing(self) -> np.ndarray:
        """Boolean ``frames x markers`` mask of missing samples."""
        from .gaps import missing_mask

        return missing_mask(self.points)

    @property
    def times(self) -> np.ndarray:
        """Time of each frame in seconds, 0 at the first frame."""
        return np.arange(self.n_frames) / self.rate

    @property
    def computed(self) -> np.ndarray:
        """Boolean mask, one per point: True for a computed point, not a measured marker.

        A point is computed when its label is listed by one of the ``POINT``
        parameters in :data:`COMPUTED_GROUPS` (``POINT:ANGLES``, ``POINT:MODELED_MARKERS``
        ...), as Vicon Nexus and pyCGM2 write them. Fills never use computed points as
        donors and never fill them (they are recomputed from the filled markers).

        Examples
        --------
        >>> import numpy as np
        >>> from mocapinterp import Parameter, ParameterTree
        >>> tree = ParameterTree()
        >>> tree.set("POINT", Parameter.from_strings("ANGLES", ["LKneeAngles"]))
        >>> t = Trial(np.zeros((2, 2, 3)), np.ones((2, 2)), ["LKNE", "LKneeAngles"], 100.0,
        ...           parameters=tree)
        >>> t.computed.tolist()
        [False, True]
        """
        names: set[str] = set()
        get = getattr(self.parameters, "get", None)
        for group in COMPUTED_GROUPS if get is not None else ():
            param = get("POINT", group)
            if param is not None and param.type == -1:  # a list of labels
                names.update(v.strip() for v in param.strings)
        return np.array([lab.strip() in names for lab in self.labels], dtype=bool)

    def marker_index(self, label: str) -> int:
        """Index of the marker called ``label``.

        Raises
        ------
        KeyError
            With the list of valid labels, when ``label`` is not in the trial.
        """
        try:
            return self.labels.index(label)
        except ValueError:
            raise KeyError(
                f"no marker {label!r}; markers are: {', '.join(self.labels) or '(none)'}"
            ) from None

    def replace(self, **changes: Any) -> Trial:
        """Return a copy of the trial with some fields replaced.

        Raw stored words are dropped when the arrays they describe change shape,
        so that a writer never pairs them with data they do not describe.
        """
        if "points" in changes and np.shape(changes["points"])[:2] != self.points.shape[:2]:
            changes.setdefault("_raw_fourth", None)
        if "analog" in changes and np.shape(changes["analog"]) != self.analog.shape:
            changes.setdefault("_raw_analog", None)
        return dataclasses.replace(self, **changes)

    def __repr__(self) -> str:
        return (
            f"Trial({self.n_frames} frames x {self.n_markers} markers at {self.rate:g} Hz, "
            f"{self.n_analog} analog channels at {self.analog_rate:g} Hz, units={self.units!r})"
        )
