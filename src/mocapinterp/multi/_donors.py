"""Which other markers a multi-marker fill learns from: the window around a gap, the
candidate markers near it, donors by coverage (``choose_donors``), by nearness
(``nearest_donors``) or by how rigid they stay with the marker (``rigid_donors``), and
points computed from others (``computed_points``), which are no evidence.
"""

from __future__ import annotations

import numpy as np

from ..gaps import missing3
from ._kabsch import norm3


def window_bounds(n_frames: int, start: int, stop: int, rate: float,
                  factor: float = 4.0, minimum_s: float = 0.5) -> tuple[int, int]:
    """The frames ``[a, b)`` around a gap that a multi-marker fill learns from.

    Half-width ``max(factor * gap length, minimum_s * rate)`` frames on each side.
    """
    length = stop - start
    half = int(max(factor * length, minimum_s * rate, 10))
    return max(0, start - half), min(n_frames, stop + half)


def _gap_candidates(vis: np.ndarray, m: int, gs: int, ge: int) -> tuple[np.ndarray, np.ndarray]:
    """The markers that could be donors for marker ``m``'s gap ``[gs, ge)`` (visible over
    it and its boundary samples; ``m`` itself not), and ``m``'s frames outside the gap."""
    lo, hi = max(gs - 1, 0), min(ge + 1, vis.shape[0])
    cand = vis[lo:hi].all(axis=0)
    cand[m] = False
    train = vis[:, m].copy()
    train[gs:ge] = False
    return cand, train


def choose_donors(vis: np.ndarray, m: int, gs: int, ge: int, *, min_cover: float = 0.9
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Donors for marker ``m``'s gap ``[gs, ge)`` in a window's visibility ``vis``.

    A donor is visible over the gap and its boundary samples and in at least
    ``min_cover`` of the frames where ``m`` is visible. Returns the donor indices and
    the training frames (``m`` and every donor visible).
    """
    n = vis.shape[0]
    cand, train = _gap_candidates(vis, m, gs, ge)
    if not train.any() or not cand.any():
        return np.zeros(0, np.int64), np.zeros(n, bool)
    cover = vis[train][:, cand].mean(axis=0)
    donors = np.flatnonzero(cand)[cover >= min_cover]
    rows = train & vis[:, donors].all(axis=1)
    return donors, rows


def nearest_donors(w: np.ndarray, vis: np.ndarray, m: int, gs: int, ge: int, *,
                   keep: float = 0.6, min_rows: int = 10, max_donors: int | None = None,
                   dist: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Donors for a low-rank fill: the nearest markers first, as long as enough frames stay.

    Candidates are visible over the gap and its boundary samples. They are taken in
    order of their median distance to marker ``m``; one is skipped when it would leave
    fewer than ``keep`` of ``m``'s visible frames (and at least ``min_rows``) with every
    chosen donor visible. Returns the donors and those training frames. ``dist``, when
    given, holds every marker's distance to ``m`` (:func:`marker_distances`).
    """
    n = vis.shape[0]
    cand, train = _gap_candidates(vis, m, gs, ge)
    idx = np.flatnonzero(cand)
    if not train.any() or idx.size == 0:
        return np.zeros(0, np.int64), np.zeros(n, bool)
    both = train[:, None] & vis[:, idx]
    d = _distances_to(w, m, idx, dist)
    cnt = both.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        dist = np.where(both, d, 0.0).sum(axis=0) / cnt  # mean distance where both visible
    dist[~np.isfinite(dist)] = np.inf
    order = idx[np.argsort(dist, kind="stable")]
    need = max(keep * train.sum(), min(min_rows, train.sum()))
    # the nearest that keep enough frames together are taken at once (one cumulative
    # AND); from the first that would not, one at a time
    cap = order.size if max_donors is None else min(max_donors, order.size)
    together = np.logical_and.accumulate(vis[:, order[:cap]] & train[:, None], axis=1)
    short = np.flatnonzero(together.sum(axis=0) < need)
    first = int(short[0]) if short.size else cap
    chosen = order[:first].tolist()
    rows = together[:, first - 1].copy() if first else train.copy()
    if first == cap:
        return np.array(chosen, np.int64), rows
    for j in order[first + 1:]:  # order[first] is skipped
        new = rows & vis[:, j]
        if new.sum() >= need:
            rows = new
            chosen.append(j)
            if max_donors is not None and len(chosen) >= max_donors:
                break
    return np.array(chosen, np.int64), rows


#: donors are looked for among this many markers, the nearest to the gap's ends
MAX_CANDIDATES = 24


def nearest_candidates(w: np.ndarray, m: int, gs: int, ge: int,
                       exclude: np.ndarray | None = None) -> np.ndarray:
    """Marker ``m`` and the ``MAX_CANDIDATES`` markers nearest to it at the gap's ends
    among those visible throughout the gap ``[gs, ge)`` and its boundary samples (all of
    them when there are few), as indices into ``w``'s markers, ``m`` first; markers
    where ``exclude`` is True are left out."""
    n = w.shape[0]
    lo, hi = max(gs - 1, 0), min(ge + 1, n)
    near = ~missing3(w[lo:hi])
    cand = near.all(axis=0)
    cand[m] = False
    if exclude is not None:
        cand &= ~exclude
    idx = np.flatnonzero(cand)
    if idx.size > MAX_CANDIDATES:
        ends = [f for f in (gs - 1, ge) if 0 <= f < n and near[f - lo, m]]
        if ends:
            # the mean over the one or two ends, as np.mean computes it (sum / count),
            # without np.mean's list-to-array overhead (half this function's time)
            d = norm3(w[ends[0], idx] - w[ends[0], m])
            if len(ends) == 2:
                d = (d + norm3(w[ends[1], idx] - w[ends[1], m])) / 2.0
            idx = idx[np.argsort(d, kind="stable")[:MAX_CANDIDATES]]
        else:  # the marker is not seen next to the gap: no nearest, keep them all
            idx = np.flatnonzero(np.arange(w.shape[1]) != m)
    return np.concatenate([[m], idx])


def _nearest_subset(w, m, gs, ge):
    """The window of :func:`nearest_candidates`, their visibility, and ``m``'s index
    there. Visibility is first looked at over the gap and its boundary samples only, so
    a window of many markers is scanned once for the few that can be donors."""
    sub = np.take(w, nearest_candidates(w, m, gs, ge), axis=1)  # (faster than w[:, idx])
    return sub, ~missing3(sub), 0


def marker_distances(w: np.ndarray, m: int) -> np.ndarray:
    """Every marker's distance to marker ``m`` in each frame of a window (frames x
    markers; NaN where either is missing): computed once, for the donor choices of one
    fill (:func:`rigid_donors`, :func:`nearest_donors`).

    Examples
    --------
    >>> import numpy as np
    >>> w = np.zeros((2, 3, 3)); w[:, 1, 0] = 3.0; w[:, 2, 1] = 4.0
    >>> marker_distances(w, 0).tolist()
    [[0.0, 3.0, 4.0], [0.0, 3.0, 4.0]]
    """
    return norm3(w - w[:, m][:, None])


def _distances_to(w: np.ndarray, m: int, idx: np.ndarray, dist: np.ndarray | None
                  ) -> np.ndarray:
    """Markers ``idx``' distances to marker ``m`` per frame: from ``dist``
    (:func:`marker_distances`) when it is given, else computed for them alone."""
    return norm3(w[:, idx] - w[:, m][:, None]) if dist is None else dist[:, idx]


def distance_spread(w: np.ndarray, m: int, idx: np.ndarray, both: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and standard deviation of marker ``m``'s distance to each marker in ``idx``.

    Over the frames where ``both`` (frames x ``idx.size``) is True; also returns how many
    frames that is per marker (mean and deviation are 0 where there are none).

    Examples
    --------
    >>> import numpy as np
    >>> w = np.zeros((3, 2, 3)); w[:, 1, 0] = [1.0, 2.0, 3.0]
    >>> mean, sd, cnt = distance_spread(w, 0, np.array([1]), np.ones((3, 1), bool))
    >>> float(mean[0]), round(float(sd[0]), 4), int(cnt[0])
    (2.0, 0.8165, 3)
    """
    return _spread(_distances_to(w, m, idx, None), both)


def _spread(dist: np.ndarray, both: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean, standard deviation and count over axis 0 (the frames) of the distances
    ``dist`` where ``both`` is True (0, 0, 0 where it never is)."""
    dist = np.where(both, dist, 0.0)
    cnt = both.sum(axis=0)
    k = np.maximum(cnt, 1)
    mean = dist.sum(axis=0) / k
    sd = np.sqrt(np.maximum((dist**2).sum(axis=0) / k - mean**2, 0.0))
    return mean, sd, cnt


#: a point whose distances to other points vary by less than this share of the distance
#: (standard deviation over the frames both are visible) is rigid with them
COMPUTED_REL = 1e-4
#: frames x points x points elements computed at once by ``computed_points``
_COMPUTED_BLOCK = 2_000_000


def computed_points(w: np.ndarray, vis: np.ndarray, which: np.ndarray, partners: int = 2
                    ) -> np.ndarray:
    """Per point in ``which``: is it exactly rigid with ``partners`` or more other points?

    Such points are computed from others (segment axes, joint centres and virtual copies
    of markers stored as points): measured markers are never rigid to ``COMPUTED_REL``
    (1e-4) of their distances. With ``partners=1`` a marker with a virtual copy is
    flagged too (the pair cannot tell which of the two was measured).

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> w = rng.normal(size=(50, 4, 3)) * 10
    >>> w[:, 1] = w[:, 0] + 1.0; w[:, 2] = w[:, 0] - 2.0  # 0, 1, 2 move as one body
    >>> computed_points(w, np.ones((50, 4), bool), np.arange(4)).tolist()
    [True, True, True, False]
    """
    which = np.asarray(which, np.int64)
    n, n_m = vis.shape
    out = np.zeros(which.size, bool)
    step = max(1, _COMPUTED_BLOCK // max(n * n_m, 1))  # points per block: bounded memory
    for lo in range(0, which.size, step):
        q = which[lo:lo + step]
        both = vis[:, q, None] & vis[:, None, :]  # frames x q x all points
        both[:, np.arange(q.size), q] = False
        diff = w[:, q, None] - w[:, None, :]
        mean, sd, cnt = _spread(np.sqrt(np.einsum("fqpk,fqpk->fqp", diff, diff)), both)
        rigid = (cnt >= 3) & (sd < COMPUTED_REL * np.maximum(mean, 1e-12))
        out[lo:lo + step] = rigid.sum(axis=1) >= partners
    return out


#: a point that is a fixed affine combination of its AFFINE_NEAR nearest other points,
#: to AFFINE_REL of its own motion (the RMS residual of the least-squares combination over
#: the spread of its coordinates), is computed from them or they from it: midpoints and
#: other virtual markers, and the markers of a noise-free rigid-body solution. Measured
#: over the corpus: such points 7.5e-7 at most (Walk1's VMID = (LSHO + RSHO) / 2, VRHA,
#: VRHI ...; 13 of phasespace_sample's markers), measured markers 1.0e-4 at least
AFFINE_REL = 1e-5
AFFINE_NEAR = 8
#: frames ``affine_points`` looks at, at most (every k-th of a longer trial)
_AFFINE_FRAMES = 2000


def affine_points(w: np.ndarray, vis: np.ndarray) -> np.ndarray:
    """Per point: is it a fixed affine combination of its nearest others (``AFFINE_REL``)?

    Such a point and the points it combines determine each other exactly (a midpoint
    and either end: the other end is twice the midpoint less it), so while one of them
    is hidden the others still carry its true position. Each point is fitted, over the
    frames where it and its ``AFFINE_NEAR`` nearest others are all seen (at least 20),
    by one set of weights for all three axes. A point that does not move cannot tell.
    Long trials are looked at on every k-th frame (at most ``_AFFINE_FRAMES`` of them):
    an exact combination is exact on any frames.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> w = np.cumsum(rng.normal(size=(100, 4, 3)), axis=0) * 10
    >>> w = np.concatenate([w, (w[:, :1] + w[:, 1:2]) / 2], axis=1)  # a midpoint of 0, 1
    >>> affine_points(w, np.ones((100, 5), bool)).tolist()
    [True, True, False, False, True]
    """
    step = max(1, vis.shape[0] // _AFFINE_FRAMES)
    w, vis = w[::step], vis[::step]
    n = vis.shape[1]
    out = np.zeros(n, bool)
    for i in range(n):  # a loop over points, each one vectorised least-squares fit
        others = np.delete(np.arange(n), i)
        mean, _sd, cnt = distance_spread(w, i, others, vis[:, i][:, None] & vis[:, others])
        order = np.argsort(np.where(cnt > 0, mean, np.inf), kind="stable")[:AFFINE_NEAR]
        near = others[order[cnt[order] > 0]]  # the nearest, by mean distance where both seen
        rows = vis[:, i] & vis[:, near].all(axis=1)
        if near.size == 0 or rows.sum() < 20:
            continue
        y = w[rows, i]
        scale = float(np.std(y, axis=0).mean())
        if scale <= 0:
            continue
        x = w[rows][:, near].transpose(0, 2, 1).reshape(-1, near.size)
        coef, *_ = np.linalg.lstsq(x, y.reshape(-1), rcond=None)
        out[i] = np.sqrt(np.mean((y.reshape(-1) - x @ coef) ** 2)) < AFFINE_REL * scale
    return out


#: a rigid cluster's donors must be seen with the marker (outside the gap) in this many
#: frames, where their distances to it are measured. They are looked for first among
#: the markers seen in half of the marker's frames; where fewer than three are (a
#: marker seen briefly, beside donors missing where it is seen: Walking_Hybrid_1_1's
#: feet, 2.8 s long, around 2 s gaps), among all that are seen with it this often. A
#: rigid fill needs the cluster's shape at the gap's boundary samples only, where every
#: donor is seen by definition. Measured (twelfth session, ``auto``): seven gait trials
#: at 2 s, 9 of 180 gaps changed (all Walking_Hybrid_1_1's, 1.6-5.7 x better), estimates
#: within x2 79 -> 81 % (seed 0), 82 -> 86 % (seed 1), 76 -> 78 % (seed 2), 0.05-1 s
#: unchanged but for 1-2 gaps at 1 s; ten other trials unchanged (no gap affected)
RIGID_MIN_SEEN = 3


def rigid_donors(w: np.ndarray, vis: np.ndarray, m: int, gs: int, ge: int,
                 n_donors: int = 4, dist: np.ndarray | None = None) -> np.ndarray:
    """The (up to ``n_donors``) donors whose distances to marker ``m`` vary least.

    Candidates are visible throughout the gap ``[gs, ge)`` and its boundary samples and in
    half of ``m``'s visible frames; the spread (standard deviation) of each one's distance
    to ``m`` is measured where both are visible (in at least RIGID_MIN_SEEN frames). When
    fewer than three candidates are seen in half of ``m``'s frames, every candidate seen
    with ``m`` in RIGID_MIN_SEEN frames is ranked instead (see there). Fewer than three:
    an empty array. ``dist`` (frames x markers), when given, holds every marker's
    distance to ``m`` (:func:`marker_distances`), shared with :func:`nearest_donors`.
    """
    cand, train = _gap_candidates(vis, m, gs, ge)  # (choose_donors with min_cover 0)
    donors = np.flatnonzero(cand) if train.any() else np.zeros(0, np.int64)
    both = vis[:, m][:, None] & vis[:, donors]
    both[gs:ge] = False
    d = _distances_to(w, m, donors, dist)
    _mean, spread, cnt = _spread(d, both)
    spread[cnt < RIGID_MIN_SEEN] = np.inf
    # (cnt counts the marker's frames outside the gap where the donor is seen too)
    half = np.isfinite(spread) & (cnt >= 0.5 * (vis[:, m].sum() - vis[gs:ge, m].sum()))
    if half.sum() >= 3:
        spread = np.where(half, spread, np.inf)
    order = np.argsort(spread, kind="stable")[:n_donors]
    best = donors[order][np.isfinite(spread[order])]
    return best if best.size >= 3 else np.zeros(0, np.int64)
