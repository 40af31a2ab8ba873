"""Single-marker gap fillers: each gap is filled from the same marker's samples only.

Methods (all registered with :mod:`mocapinterp.fill`):

``linear``
    Straight line between the last sample before and the first sample after the gap.
``spline``
    Not-a-knot cubic spline through a local window of valid samples on each side: its
    knot slopes (:func:`~mocapinterp.interp._tangents.not_a_knot_slopes`) and the one
    cubic-segment evaluator, every gap at once.
``pchip``
    Shape-preserving piecewise cubic (Fritsch-Carlson) through the same local window:
    its knot slopes (:func:`~mocapinterp.interp._tangents.pchip_slopes`) and the one
    cubic-segment evaluator, every gap at once.
``akima``
    Akima's cubic (modified, "makima") through the same local window, the same way
    (:func:`~mocapinterp.interp._tangents.makima_slopes`).
``gcv``
    Cubic smoothing spline whose smoothing parameter is chosen by generalised
    cross-validation (in the spirit of Woltring's GCVSPL), fitted to a wider window.
``hermite``
    Time-aware cubic Hermite between the two boundary samples, whose tangents are the
    neighbours' velocities (a local quadratic fit over up to three samples per side)
    scaled to the gap's duration.
``linpred``
    A linear predictor of the hidden samples from up to eight samples on each side,
    learned by least squares from every stretch of the same marker's own trajectory
    (within ``max(2 s, 8 gap lengths)`` of the gap) that shows such a window whole,
    the stretches whose neighbours move as the gap's do weighing more.

None of them extrapolates: leading and trailing gaps are left unfilled with a reason.
Every method reproduces a straight constant-speed line exactly.
"""

from __future__ import annotations

import functools

import numpy as np

from ..fill import FillerResult
from ..gaps import GapSet, missing3
from ._tangents import makima_slopes, not_a_knot_slopes, pchip_slopes

__all__ = [
    "SINGLE_METHODS",
    "cubic_prior",
    "fill_akima",
    "fill_gcv",
    "fill_hermite",
    "fill_linear",
    "fill_linpred",
    "fill_pchip",
    "fill_spline",
    "gcv_smooth",
    "hermite_segments",
    "linpred_half",
    "shrink_prior",
]

try:  # the one cubic-segment evaluator, when the interp engineer's module is there
    from ._evaluator import hermite as _shared_hermite  # type: ignore[attr-defined]
except ImportError:  # pragma: no cover - depends on the other module's progress
    _shared_hermite = None


def hermite_segments(p0: np.ndarray, p1: np.ndarray, m0: np.ndarray, m1: np.ndarray,
                     u: np.ndarray) -> np.ndarray:
    """Evaluate cubic Hermite segments at ``u`` in [0, 1] (vectorised, broadcasting).

    ``p0``/``p1`` are the end values and ``m0``/``m1`` the end tangents in units per
    unit of ``u``.

    Examples
    --------
    >>> import numpy as np
    >>> hermite_segments(np.array(0.0), np.array(1.0), np.array(1.0), np.array(1.0),
    ...                  np.array([0.0, 0.5, 1.0])).tolist()
    [0.0, 0.5, 1.0]
    """
    if _shared_hermite is not None:
        try:
            return _shared_hermite(p0, p1, m0, m1, u)
        except TypeError:  # pragma: no cover - signature mismatch: use ours
            pass
    u = np.asarray(u, dtype=float)
    u2 = u * u
    u3 = u2 * u
    h00 = 2 * u3 - 3 * u2 + 1
    h10 = u3 - 2 * u2 + u
    h01 = -2 * u3 + 3 * u2
    h11 = u3 - u2
    return h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1


# --------------------------------------------------------------------------------------
# helpers shared by the single-marker methods


def side_run(valid: np.ndarray, start: int, stop: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Frames of the contiguous valid runs just before ``start`` and just after ``stop``.

    At most ``width`` frames on each side; a run ends at the next missing sample.

    Examples
    --------
    >>> import numpy as np
    >>> v = np.array([1, 0, 1, 1, 0, 0, 1, 1, 1], bool)
    >>> [r.tolist() for r in side_run(v, 4, 6, 5)]
    [[2, 3], [6, 7, 8]]
    """
    n = valid.size
    lo = max(0, start - width)
    before = valid[lo:start]
    bad = np.flatnonzero(~before)
    first = lo + (bad[-1] + 1 if bad.size else 0)
    hi = min(n, stop + width)
    after = valid[stop:hi]
    bad = np.flatnonzero(~after)
    last = stop + (bad[0] if bad.size else after.size)
    return np.arange(first, start), np.arange(stop, last)


def _edge_reason(gaps: GapSet, i: int) -> str | None:
    if gaps.start[i] == 0 and gaps.stop[i] == gaps.n_frames:
        return "the marker is never visible"
    if gaps.start[i] == 0:
        return "leading gap: a single-marker method does not extrapolate"
    if gaps.stop[i] == gaps.n_frames:
        return "trailing gap: a single-marker method does not extrapolate"
    return None


def _side_reason(before: int, after: int, need: int) -> str | None:
    """Why a gap with ``before`` and ``after`` valid samples next to it cannot be filled
    by a method that needs ``need`` on each side (None: it can)."""
    if before < need:
        return f"needs {need} valid samples before the gap, has {before}"
    if after < need:
        return f"needs {need} valid samples after the gap, has {after}"
    return None


def _run_per_gap(points: np.ndarray, gaps: GapSet, width: int, need: int, fit) -> FillerResult:
    """Call ``fit(t_known, y_known, t_gap, column) -> values`` on each gap's local window
    (``fit`` may return a string instead: why it cannot fill the gap)."""
    points = np.asarray(points, dtype=float)
    lengths = gaps.length
    out = np.full((int(lengths.sum()), 3), np.nan)
    reasons: list[str | None] = []
    offsets = np.concatenate([[0], np.cumsum(lengths)])
    width = max(int(width), 1)
    for i in range(len(gaps)):
        reason = _edge_reason(gaps, i)
        if reason is None:
            m, s, e = int(gaps.marker[i]), int(gaps.start[i]), int(gaps.stop[i])
            lo, hi = max(0, s - width), min(points.shape[0], e + width)
            valid = np.zeros(points.shape[0], bool)  # only the frames side_run looks at
            valid[lo:hi] = ~missing3(points[lo:hi, m])
            before, after = side_run(valid, s, e, width)
            reason = _side_reason(before.size, after.size, need)
            if reason is None:
                t = np.concatenate([before, after])
                vals = fit(t, points[t, m], np.arange(s, e), points[:, m])
                if isinstance(vals, str):
                    reason = vals
                else:
                    out[offsets[i]:offsets[i + 1]] = vals
        reasons.append(reason)
    return FillerResult(out, reasons)


def _side_runs(points: np.ndarray, gaps: GapSet, width: int, need: int
               ) -> tuple[np.ndarray, np.ndarray, list[str | None], np.ndarray]:
    """Every gap's contiguous valid samples just before and just after it (at most
    ``width``, as ``side_run`` finds them), its reason when it cannot be filled by a
    method that needs ``need`` on each side (``_edge_reason``, ``_side_reason``), and
    which gaps can: all gaps at once."""
    n = points.shape[0]
    m, s, e = gaps.marker, gaps.start, gaps.stop
    step = np.arange(1, max(int(width), 1) + 1)

    def run(frames: np.ndarray) -> np.ndarray:  # contiguous valid samples, nearest first
        inside = (frames >= 0) & (frames < n)
        seen = np.zeros(frames.shape, bool)
        seen[inside] = ~missing3(points[frames[inside], np.broadcast_to(
            m[:, None], frames.shape)[inside]])
        return np.cumprod(seen, axis=1).sum(axis=1)

    nb, na = run(s[:, None] - step), run(e[:, None] + step - 1)
    reasons = [_edge_reason(gaps, i) for i in range(len(gaps))]
    good = np.zeros(len(gaps), bool)
    for i, r in enumerate(reasons):
        if r is None:
            reasons[i] = _side_reason(int(nb[i]), int(na[i]), need)
            good[i] = reasons[i] is None
    return nb, na, reasons, good


def _run_local(points: np.ndarray, gaps: GapSet, width: int, slopes) -> FillerResult:
    """Fill every gap with the segment across it of a local piecewise cubic through the
    contiguous valid runs (up to ``width`` samples, at least 2) on each side, whose knot
    slopes ``slopes(t, y)`` chooses (:mod:`._tangents`), and the one cubic-segment
    evaluator draws. The same windows and reasons as ``_run_per_gap``, all at once: the
    gaps are grouped by the lengths of their two runs, each group one batch of windows."""
    points = np.asarray(points, dtype=float)
    lengths = gaps.length
    out = np.full((int(lengths.sum()), 3), np.nan)
    if len(gaps) == 0:
        return FillerResult(out, [])
    nb, na, reasons, good = _side_runs(points, gaps, width, 2)
    at, _, of = gaps.sample_index()  # every gap sample's frame and gap
    m, s, e = gaps.marker, gaps.start, gaps.stop
    shapes = nb * (width + 1) + na
    place = np.zeros(len(gaps), np.int64)  # a gap's place in its group
    for key in np.unique(shapes[good]):
        in_grp = good & (shapes == key)
        grp = np.flatnonzero(in_grp)
        b, a = int(nb[grp[0]]), int(na[grp[0]])
        frames = np.concatenate([s[grp, None] - np.arange(b, 0, -1),
                                 e[grp, None] + np.arange(a)], axis=1)  # windows x knots
        y = points[frames, m[grp, None]]
        d = slopes(frames.astype(float), y)
        span = (e[grp] - s[grp] + 1).astype(float)  # from the last sample before
        place[grp] = np.arange(grp.size)
        rows = np.flatnonzero(in_grp[of])
        w = place[of[rows]]
        tangent0, tangent1 = d[:, b - 1] * span[:, None], d[:, b] * span[:, None]
        out[rows] = hermite_segments(y[w, b - 1], y[w, b], tangent0[w], tangent1[w],
                                     ((at[rows] - (s[of[rows]] - 1)) / span[w])[:, None])
    return FillerResult(out, reasons)


def median0(a: np.ndarray) -> np.ndarray:
    """``numpy.median(a, axis=0)`` by one partition (without its overhead: it is on the
    fillers' hot paths). ``a`` must not be empty."""
    n = a.shape[0]
    part = np.partition(a, [n // 2 - 1, n // 2] if n > 1 else [0], axis=0)
    return part[n // 2] if n % 2 else 0.5 * (part[n // 2 - 1] + part[n // 2])


def similarity_weights(d2: np.ndarray, width: float) -> np.ndarray:
    """Kernel weights ``exp(-d2 / (width * median d2))`` of examples at squared distances
    ``d2`` from the case at hand (all 1 when the median is 0): the locally weighted
    learning of ``linpred`` and ``lpca``. A 2-D ``d2`` holds one case per row, each with
    its own median.

    Examples
    --------
    >>> import numpy as np
    >>> similarity_weights(np.array([0.0, 1.0, 2.0]), 1.0).round(3).tolist()
    [1.0, 0.368, 0.135]
    >>> similarity_weights(np.array([[0.0, 1.0, 2.0], [0.0, 0.0, 5.0]]), 1.0).round(3).tolist()
    [[1.0, 0.368, 0.135], [1.0, 1.0, 1.0]]
    """
    if d2.ndim == 1:
        h2 = width * float(median0(d2))
        return np.exp(-d2 / h2) if h2 > 0 else np.ones_like(d2)
    h2 = width * median0(d2.T)[:, None]
    return np.where(h2 > 0, np.exp(-d2 / np.where(h2 > 0, h2, 1.0)), 1.0)


def _check(points: np.ndarray, gaps: GapSet) -> np.ndarray:
    points = np.asarray(points, dtype=float)
    if points.ndim != 3 or points.shape[2] != 3:
        raise ValueError(f"points must be frames x markers x 3, got shape {points.shape}")
    if not isinstance(gaps, GapSet):
        raise ValueError("gaps must be a GapSet (see mocapinterp.find_gaps)")
    return points


# --------------------------------------------------------------------------------------
# the methods


def fill_linear(points: np.ndarray, gaps: GapSet, *, rate: float = 1.0,
                labels: list[str] | None = None) -> FillerResult:
    """Fill each interior gap with the straight line between its two boundary samples.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapinterp.gaps import find_gaps
    >>> p = np.arange(15.0).reshape(5, 1, 3); p[1:3] = np.nan
    >>> fill_linear(p, find_gaps(p)).values[:, 0].tolist()
    [3.0, 6.0]
    """
    points = _check(points, gaps)
    frames, markers, g = gaps.sample_index()
    s, e = gaps.start[g], gaps.stop[g]
    ok = (s > 0) & (e < gaps.n_frames)
    out = np.full((frames.size, 3), np.nan)
    p0 = points[np.where(ok, s - 1, 0), markers]
    p1 = points[np.where(ok, e, 0), markers]
    u = ((frames - s + 1) / (e - s + 1))[:, None]
    vals = p0 + (p1 - p0) * u
    good = ok & ~np.isnan(vals).any(axis=1)
    out[good] = vals[good]
    reasons = [_edge_reason(gaps, i) for i in range(len(gaps))]
    return FillerResult(out, reasons)


def fill_hermite(points: np.ndarray, gaps: GapSet, *, rate: float = 1.0,
                 labels: list[str] | None = None) -> FillerResult:
    """Time-aware cubic Hermite: tangents are the boundary velocities times the gap's duration.

    Velocities come from a second-order one-sided difference over up to three valid
    samples on each side, so a constant-speed line is reproduced exactly.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapinterp.gaps import find_gaps
    >>> t = np.arange(8.0); p = np.stack([t, t**2, 0*t], 1)[:, None]; p[3:5] = np.nan
    >>> np.round(fill_hermite(p, find_gaps(p)).values[:, 1], 6).tolist()
    [9.0, 16.0]
    """
    points = _check(points, gaps)
    lengths = gaps.length
    out = np.full((int(lengths.sum()), 3), np.nan)
    if len(gaps) == 0:
        return FillerResult(out, [])
    nb, na, reasons, good = _side_runs(points, gaps, 3, 1)
    g = np.flatnonzero(good)
    if g.size:
        n = points.shape[0]
        m, s, e = gaps.marker[g], gaps.start[g], gaps.stop[g]

        def sample(f):  # the marker's samples at frames f (clipped: unused where invalid)
            return points[np.clip(f, 0, n - 1), m]

        p0, p1 = sample(s - 1), sample(e)
        dur = (e - (s - 1)).astype(float)[:, None]
        # one valid sample on a side (a neighbouring gap) gives no velocity there: the
        # chord across the gap stands in for it; with two, their difference; with three,
        # the second-order one-sided difference, every gap at once
        chord = (p1 - p0) / dur
        v0 = np.where((nb[g] >= 3)[:, None], (3 * p0 - 4 * sample(s - 2) + sample(s - 3)) / 2.0,
                      np.where((nb[g] == 2)[:, None], p0 - sample(s - 2), chord))
        v1 = np.where((na[g] >= 3)[:, None], (-3 * p1 + 4 * sample(e + 1) - sample(e + 2)) / 2.0,
                      np.where((na[g] == 2)[:, None], sample(e + 1) - p1, chord))
        at, _, of = gaps.sample_index()  # every gap sample's frame and gap
        rows = np.flatnonzero(good[of])
        place = np.zeros(len(gaps), np.int64)
        place[g] = np.arange(g.size)
        w = place[of[rows]]
        out[rows] = hermite_segments(p0[w], p1[w], (v0 * dur)[w], (v1 * dur)[w],
                                     ((at[rows] - (s[w] - 1)) / dur[w, 0])[:, None])
    return FillerResult(out, reasons)


def _scipy_spline(t, y, tg, col):
    """scipy's cubic spline through ``t``, ``y`` at ``tg``: natural with fewer than four
    knots, else not-a-knot (``gcv``'s fallback on small windows)."""
    from scipy import interpolate

    if t.size < 4:
        return interpolate.CubicSpline(t, y, axis=0, bc_type="natural")(tg)
    return interpolate.CubicSpline(t, y, axis=0)(tg)


def fill_spline(points: np.ndarray, gaps: GapSet, *, rate: float = 1.0,
                labels: list[str] | None = None, window: int = 6) -> FillerResult:
    """Not-a-knot cubic spline through up to ``window`` valid samples on each side of a gap.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapinterp.gaps import find_gaps
    >>> t = np.arange(10.0); p = np.stack([t, t**3, 0*t], 1)[:, None]; p[4:6] = np.nan
    >>> np.round(fill_spline(p, find_gaps(p)).values[:, 1], 6).tolist()
    [64.0, 125.0]
    """
    points = _check(points, gaps)
    return _run_local(points, gaps, window, not_a_knot_slopes)


def fill_pchip(points: np.ndarray, gaps: GapSet, *, rate: float = 1.0,
               labels: list[str] | None = None, window: int = 6) -> FillerResult:
    """Shape-preserving piecewise cubic (PCHIP) through a local window of valid samples.

    PCHIP is local: its segment across the gap depends on the two valid samples on each
    side only, so the fill is that of PCHIP through the whole trajectory's valid samples.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapinterp.gaps import find_gaps
    >>> p = np.arange(24.0).reshape(8, 1, 3); p[3:5] = np.nan
    >>> np.round(fill_pchip(p, find_gaps(p)).values[:, 0], 9).tolist()
    [9.0, 12.0]
    """
    points = _check(points, gaps)
    return _run_local(points, gaps, window, pchip_slopes)


def fill_akima(points: np.ndarray, gaps: GapSet, *, rate: float = 1.0,
               labels: list[str] | None = None, window: int = 6) -> FillerResult:
    """Modified Akima cubic ("makima") through a local window of valid samples.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapinterp.gaps import find_gaps
    >>> p = np.arange(24.0).reshape(8, 1, 3); p[3:5] = np.nan
    >>> np.round(fill_akima(p, find_gaps(p)).values[:, 0], 9).tolist()
    [9.0, 12.0]
    """
    points = _check(points, gaps)
    return _run_local(points, gaps, window, makima_slopes)


_GCV_LAMBDAS = np.logspace(-3, 6, 19)


def _penalty_banded(n: int, lam: float) -> np.ndarray:
    """Upper banded form (3 x n) of ``lam * D2' D2`` (second differences), for solveh_banded."""
    ab = np.zeros((3, n))
    diag = np.full(n, 6.0)
    diag[[0, -1]] = 1.0
    if n > 2:
        diag[[1, -2]] = 5.0
    off1 = np.full(n - 1, -4.0)
    off1[[0, -1]] = -2.0
    ab[2] = diag
    ab[1, 1:] = off1
    ab[0, 2:] = 1.0
    return ab * lam


@functools.lru_cache(maxsize=256)
def _gcv_basis(tc_bytes: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """What :func:`gcv_smooth` needs of the observed frames' pattern alone (compact frame
    numbers ``tc`` from 0, as bytes of int64): the unobserved frames ``un``, the map
    ``elim`` from the observed samples to them (``z_u = -elim z_t``), and the
    eigendecomposition ``kap, vec`` of the penalty with the unobserved frames eliminated.
    Cached, read-only: gaps of one length with full windows on both sides (a gap and its
    validation gaps in ``auto``) share one pattern."""
    tc = np.frombuffer(tc_bytes, np.int64)
    nc = int(tc[-1]) + 1
    # the hat matrix on the observed samples is (I + lam K)^-1, K the penalty with the
    # unobserved frames eliminated (a Schur complement); one eigendecomposition of K
    # gives the fit and its trace for every lambda
    d = np.diff(np.eye(nc), 2, axis=0)
    pen = d.T @ d
    un = np.setdiff1d(np.arange(nc), tc)
    k = pen[np.ix_(tc, tc)]
    elim = np.zeros((0, tc.size))
    if un.size:
        elim = np.linalg.solve(pen[np.ix_(un, un)], pen[np.ix_(un, tc)])
        k = k - pen[np.ix_(tc, un)] @ elim
    kap, vec = np.linalg.eigh((k + k.T) / 2)
    kap = np.maximum(kap, 0.0)
    for a in (un, elim, kap, vec):
        a.setflags(write=False)
    return un, elim, kap, vec


def gcv_smooth(t: np.ndarray, y: np.ndarray, tg: np.ndarray, *, banded: bool = False
               ) -> np.ndarray:
    """Discrete cubic smoothing spline through samples ``y`` at integer frames ``t``, at ``tg``.

    Minimises ``sum (y - z)^2 + lam * sum (second difference of z)^2`` over every frame
    from ``t.min()`` to ``t.max()`` (the Whittaker-Henderson smoother: inside a gap its
    solution is a cubic, as for a cubic smoothing spline). ``lam`` is chosen per
    coordinate by generalised cross-validation on the observed samples (with long gaps
    shortened to 20 frames for the choice), then the full problem is solved as a banded
    system; when nothing was shortened the fill comes straight from the choice's own
    eigendecomposition instead (``banded=True`` always takes the banded solve).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.r_[0:10, 14:24]; y = np.stack([t, 2.0 * t, 0 * t], 1)
    >>> np.round(gcv_smooth(t, y, np.arange(10, 14))[:, 1], 6).tolist()
    [20.0, 22.0, 24.0, 26.0]
    """
    from scipy.linalg import solveh_banded

    t = np.asarray(t, np.int64)
    t0 = int(t.min())
    # lambda by GCV on a compact version (gaps longer than 20 frames shortened)
    steps = np.diff(t)
    tc = np.concatenate([[0], np.cumsum(np.minimum(steps, 21))])
    un, elim, kap, vec = _gcv_basis(tc.tobytes())
    f = 1.0 / (1.0 + _GCV_LAMBDAS[:, None] * kap[None, :])  # G x m shrink factors
    c = vec.T @ y  # m x 3
    rss = (((1.0 - f) ** 2) @ (c**2))  # G x 3
    m = tc.size
    tr = f.sum(axis=1)
    g = m * rss / np.maximum(m - tr, 1e-9)[:, None] ** 2
    best = np.argmin(g, axis=0)
    # where the wanted frames are among the unobserved ones (un is sorted)
    at = np.minimum(np.searchsorted(un, tg - t0), max(un.size - 1, 0))
    if (not banded and un.size and steps.max(initial=0) <= 21
            and (un[at] == tg - t0).all()):
        # nothing was shortened: the compact problem is the full one. Its fit on the
        # observed frames is vec f vec' y, and the unobserved frames follow from it
        # (they minimise the penalty alone: z_u = -P_uu^-1 P_ut z_t)
        fit_t = vec @ (f[best].T * c)
        return -elim[at] @ fit_t
    # the full problem, one banded solve per coordinate
    n = int(t.max()) - t0 + 1
    wf = np.zeros(n)
    wf[t - t0] = 1.0
    out = np.empty((tg.size, y.shape[1]))
    for c in range(y.shape[1]):
        ab = _penalty_banded(n, float(_GCV_LAMBDAS[best[c]]))
        ab[2] += wf
        rhs = np.zeros(n)
        rhs[t - t0] = y[:, c]
        out[:, c] = solveh_banded(ab, rhs)[tg - t0]
    return out


def fill_gcv(points: np.ndarray, gaps: GapSet, *, rate: float = 1.0,
             labels: list[str] | None = None, window: int = 12) -> FillerResult:
    """Cubic smoothing spline with the smoothing chosen by generalised cross-validation.

    In the spirit of Woltring's GCVSPL: up to ``window`` valid samples on each side are
    smoothed by :func:`gcv_smooth` (a discrete cubic smoothing spline on the frame grid,
    its smoothing chosen per coordinate by GCV), which also bridges the gap. It suits
    noisy data where an interpolating spline would follow the noise at the gap's edges.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapinterp.gaps import find_gaps
    >>> p = np.arange(90.0).reshape(30, 1, 3); p[10:14] = np.nan
    >>> np.round(fill_gcv(p, find_gaps(p)).values[:, 0], 6).tolist()
    [30.0, 33.0, 36.0, 39.0]
    """
    points = _check(points, gaps)

    def fit(t, y, tg, col):
        if t.size < 5:
            return _scipy_spline(t, y, tg, col)
        return gcv_smooth(t, y, tg)

    return _run_per_gap(points, gaps, window, 2, fit)


#: samples on each side of the gap that ``linpred`` predicts from (fewer where the
#: marker's valid run next to the gap is shorter; at least LINPRED_MIN_SIDE)
LINPRED_SIDE = 8
LINPRED_MIN_SIDE = 2
#: ``linpred`` learns from the marker within max(LINPRED_HALF_S seconds, LINPRED_HALF_GAPS
#: gap lengths) on each side of the gap
LINPRED_HALF_S = 2.0
LINPRED_HALF_GAPS = 8
#: ``linpred`` weighs each example by ``exp(-d^2 / (LINPRED_SIMILARITY * median d^2))``,
#: ``d`` the distance between its inputs' differences and the gap's own (0: equal
#: weights). Measured alone against equal weights (geometric mean of the per-gap RMSE
#: ratio at 0.05 / 0.1 / 0.25 s): seven gait trials, seeds 0 and 1, x 0.990 / 0.972 /
#: 0.912 (with 4: 0.987 / 0.975 / 0.923; 8: 0.988 / 0.980 / 0.939; weights per axis, 4:
#: 0.994 / 0.986 / 0.960); ten other trials x 0.902 / 0.979 / 0.958
LINPRED_SIMILARITY = 2.0


#: ``linpred`` and ``xpred`` shrink their learned weights towards those of the cubic
#: through the gap's two samples on each side (:func:`cubic_prior`), as far as
#: leave-one-out cross-validation on their own examples asks: the strength, relative
#: to the mean eigenvalue of the marker's own inputs' block, is the one of SHRINK_GRID
#: with the smallest (similarity-weighted) leave-one-out error. 0 keeps the
#: least-squares weights, which smooth or noise-free data choose; noisy data choose
#: more. Measured alone (geometric mean of the per-gap RMSE ratio at 0.05 / 0.1 s):
#: ``linpred`` x 0.993 / 0.991 on the seven gait trials (seed 0), x 0.972 / 0.978 on
#: ten others (seed 1); ``xpred`` x 0.984 / 0.994 and x 0.966 / 0.991 (see
#: ``docs/history.md``). An empty tuple turns it off.
SHRINK_GRID = (0.0, 1e-4, 1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3)
#: ... for gaps shorter than SHRINK_BELOW_S seconds only: in ``auto`` the shrinkage
#: changed nothing from 0.1 s (per gap x 0.998 / 1.002 at 0.1 / 0.25 s) and cost 30 %
#: of the 100 x 20,000 benchmark's time there
SHRINK_BELOW_S = 0.1


def shrink_prior(k: int, length: int, rate: float) -> np.ndarray | None:
    """The prior ``linpred`` and ``xpred`` shrink towards for a ``length``-frame gap
    with ``k`` neighbours a side (:func:`cubic_prior`), or None where they do not."""
    return _cubic_prior_cached(k, length) if length < SHRINK_BELOW_S * rate else None


@functools.lru_cache(maxsize=256)
def _cubic_prior_cached(k: int, length: int) -> np.ndarray:
    """:func:`cubic_prior`, read-only and kept per ``(k, length)``: the same few shapes
    recur for every gap and validation case (building it was 7 % of ``xpred``'s time
    on 1-4-frame gaps)."""
    w = cubic_prior(k, length)
    w.setflags(write=False)
    return w


def cubic_prior(k: int, length: int) -> np.ndarray:
    """Weights (``2k x length``) of the cubic through the samples at -2, -1, ``length``
    and ``length + 1`` (the gap's two on each side), evaluated at the gap's frames 0 ..
    ``length - 1``, in ``linpred``'s input order (the ``k`` samples before the gap, then
    the ``k`` after it): what ``linpred``'s weights shrink towards. ``k`` >= 2.

    Examples
    --------
    >>> import numpy as np
    >>> w = cubic_prior(3, 2)            # inputs at -3, -2, -1, 2, 3, 4
    >>> t = np.array([-3., -2, -1, 2, 3, 4])
    >>> bool(np.allclose((t ** 3) @ w, [0.0, 1.0]))   # a cubic is reproduced
    True
    """
    pos = np.concatenate([np.arange(-k, 0), np.arange(length, length + k)]).astype(float)
    use = np.array([k - 2, k - 1, k, k + 1])
    at = np.arange(length, dtype=float)
    w = np.zeros((2 * k, length))
    for a in use:  # Lagrange basis over the four samples (4 terms, not per sample)
        others = use[use != a]
        w[a] = np.prod((at[:, None] - pos[others]) / (pos[a] - pos[others]), axis=1)
    return w


def _shrunk(x: np.ndarray, xw: np.ndarray, y: np.ndarray, g: np.ndarray, diag: np.ndarray,
            omega: np.ndarray, own: int, prior: np.ndarray) -> np.ndarray:
    """The weights ``argmin sum_i omega_i |y_i - x_i w|^2 + lam |w_own - prior|^2`` (with
    ``diag`` on the diagonal as well), ``lam`` the strength of SHRINK_GRID (times the
    mean eigenvalue of the own block) with the smallest weighted leave-one-out error.

    One inverse and one eigendecomposition of the own block serve every strength:
    with ``M = g + diag`` and ``N`` the own block of ``M^-1`` (``N = V Σ V^T``), the
    system for strength ``lam`` is ``M^-1 - F diag(φ) F^T`` (Woodbury), ``F`` the own
    columns of ``M^-1`` times ``V`` and ``φ = lam / (1 + lam σ)``; the leave-one-out
    residuals come from the hat matrix's diagonal, ``omega_i x_i A^-1 x_i^T``."""
    n_in, n_out = g.shape[0], y.shape[1]
    yp = y - x[:, :own] @ prior
    m = g.copy()
    m[np.diag_indices(n_in)] += diag
    minv = np.linalg.inv(m)
    sig, v = np.linalg.eigh(minv[:own, :own])
    f = minv[:, :own] @ v  # n_in x own
    r = xw.T @ yp  # n_in x n_out
    b0 = minv @ r
    fr = f.T @ r  # own x n_out
    xm = x @ minv
    xf = xm[:, :own] @ v  # x @ f, examples x own
    h0 = omega * np.einsum("ij,ij->i", xm, x)
    lam = np.asarray(SHRINK_GRID, float)[:, None] * (np.trace(g[:own, :own]) / own)
    phi = lam / (1.0 + lam * np.maximum(sig, 0.0)[None])  # strengths x own
    h = h0[:, None] - (xf * xf * omega[:, None]) @ phi.T  # examples x strengths
    # residuals for every strength (examples x strengths x targets); each example's
    # leave-one-out residual is its residual / (1 - h), the same for all its targets
    res = (yp - x @ b0)[:, None, :] + (xf @ (phi[:, :, None] * fr[None]).transpose(1, 0, 2)
                                       .reshape(own, -1)).reshape(x.shape[0], lam.size, n_out)
    sq = np.einsum("ijk,ijk->ij", res, res) / np.maximum(1.0 - h, 1e-9) ** 2
    best = int(np.argmin(omega @ sq))
    w = b0 - f @ (phi[best][:, None] * fr)
    w[:own] += prior
    return w


def learn_weights(x: np.ndarray, y: np.ndarray, q: np.ndarray, *, own: int | None = None,
                  ridge: float = 0.0, prior: np.ndarray | None = None) -> np.ndarray:
    """Least-squares weights mapping the examples' inputs ``x`` to their targets ``y``, each
    example weighted by its likeness to the case at hand (the learning of ``linpred`` and
    ``xpred``).

    ``q`` holds the case's inputs (one row per axis). Likeness is measured on the first
    ``own`` inputs (the marker's own neighbours; all when None): the differences of an
    example's inputs against those of the nearest of ``q``'s rows, turned into weights by
    :func:`similarity_weights` with ``LINPRED_SIMILARITY`` (0: equal weights). The
    normal equations carry a ridge of 1e-12 of the mean eigenvalue, only to keep a
    rank-deficient design (a straight line) solvable, and ``ridge`` times the mean
    eigenvalue of the other inputs' block on those inputs (``xpred``'s donors: they
    are used as far as they explain what the marker's own neighbours do not). With a
    ``prior`` (``own x targets``: :func:`cubic_prior`) the own inputs' weights are also
    shrunk towards it, as far as leave-one-out cross-validation asks (SHRINK_GRID).

    Examples
    --------
    >>> import numpy as np
    >>> x = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]); y = x @ [[2.0], [3.0]]
    >>> np.round(learn_weights(x, y, x[:1]), 6).ravel().tolist()
    [2.0, 3.0]
    """
    own = x.shape[1] if own is None else own
    if LINPRED_SIMILARITY:
        # examples whose neighbours move as the gap's do (the differences of the
        # inputs, against the nearest of the gap's three axes) weigh more
        dq = np.diff(q[:, :own], axis=1)
        dx = np.diff(x[:, :own], axis=1)
        d2 = (np.einsum("ij,ij->i", dx, dx)[:, None] - 2.0 * dx @ dq.T
              + np.einsum("ij,ij->i", dq, dq)[None])
        # the nearest of the few axes, column by column (numpy's min over an axis of 3
        # is slow)
        d2 = np.maximum(functools.reduce(np.minimum, d2.T), 0.0)
        omega = similarity_weights(d2, LINPRED_SIMILARITY)
    else:
        omega = np.ones(x.shape[0])
    xw = x * omega[:, None]
    g = xw.T @ x
    n = g.shape[0]
    extra = ridge * np.trace(g[own:, own:]) / (n - own) if ridge and own < n else 0.0
    tiny = 1e-12 * np.trace(g) / n + 1e-300
    if prior is not None and any(SHRINK_GRID):
        diag = np.full(n, tiny)
        diag[own:] += extra
        return _shrunk(x, xw, y, g, diag, omega, own, prior)
    g[np.diag_indices(n)] += tiny
    if extra:
        g[own:, own:][np.diag_indices(n - own)] += extra
    return np.linalg.solve(g, xw.T @ y)


def whole_windows(counts: np.ndarray, span: int) -> np.ndarray:
    """Starts of the stretches of ``span`` frames where a condition holds throughout,
    from ``counts = [0, cumsum(condition)]`` (the examples ``linpred`` and ``xpred``
    learn from).

    Examples
    --------
    >>> import numpy as np
    >>> ok = np.array([1, 1, 1, 0, 1, 1, 1, 1], bool)
    >>> whole_windows(np.concatenate([[0], np.cumsum(ok)]), 3).tolist()
    [0, 4, 5]
    """
    if counts.size - 1 < span:
        return np.zeros(0, np.int64)
    return np.flatnonzero(counts[span:] - counts[:-span] == span)


def linpred_half(length: int, rate: float) -> int:
    """Frames on each side of a ``length``-frame gap that ``linpred`` learns from."""
    return int(max(LINPRED_HALF_S * rate, LINPRED_HALF_GAPS * length))


def linpred_bounds(n_frames: int, start: int, stop: int, rate: float) -> tuple[int, int]:
    """The frames ``[a, b)`` around a gap that ``linpred`` (and ``xpred``) learn from."""
    half = linpred_half(stop - start, rate)
    return max(0, start - half), min(n_frames, stop + half)


def fill_linpred(points: np.ndarray, gaps: GapSet, *, rate: float = 1.0,
                 labels: list[str] | None = None) -> FillerResult:
    """Fill each gap with a linear predictor learned from the marker's own trajectory.

    For a gap of ``L`` frames with ``k`` (up to 8; fewer where the marker shows fewer
    than ``8k`` examples) valid samples on each side, every
    stretch of ``2k + L`` frames in which the marker is fully visible nearby (within
    :func:`linpred_half` frames of the gap) is an example: its outer ``k + k`` samples
    are the inputs, its middle ``L`` the targets, each axis a separate example, all
    taken relative to the mean of the two samples next to the middle. Least squares
    gives the weights, applied to the gap's own neighbours; each example counts with
    ``exp(-d^2 / (LINPRED_SIMILARITY * median d^2))``, ``d`` the distance between the
    differences of its inputs and those of the gap's neighbours (the nearest of the
    gap's three axes), so that the motion most like the gap's own teaches most. The
    weights are the best linear interpolator for this marker's motion and noise as
    seen near the gap: a Wiener-style interpolator whose covariance is the data's
    own, not a model's.

    A straight constant-speed line is reproduced exactly (every example is then the
    same line, which the least-squares weights map onto its middle).

    Examples
    --------
    >>> import numpy as np
    >>> from mocapinterp.gaps import find_gaps
    >>> t = np.arange(400.0)
    >>> p = np.stack([np.sin(t / 9), np.cos(t / 7), t / 50], 1)[:, None].copy()
    >>> truth = p[200:204, 0].copy(); p[200:204] = np.nan
    >>> r = fill_linpred(p, find_gaps(p), rate=100)
    >>> bool(np.abs(r.values - truth).max() < 1e-3)
    True
    """
    points = _check(points, gaps)
    n = points.shape[0]

    def fit(t, y, tg, col):
        s, e = int(tg[0]), int(tg[-1]) + 1
        length = e - s
        k = min(int((t < s).sum()), int((t >= e).sum()))
        a, b = linpred_bounds(n, s, e, rate)
        z = col[a:b]
        seen = np.concatenate([[0], np.cumsum(~missing3(z))])
        # fewer neighbours where the marker shows too few whole windows of 2k + L frames
        # (at least 4 examples per weight)
        while True:
            span = 2 * k + length
            pos = whole_windows(seen, span)
            if 3 * pos.size >= 4 * 2 * k or k == LINPRED_MIN_SIDE:
                break
            k -= 1
        if 3 * pos.size < 4 * 2 * k:
            return ("linpred: too little of the marker's own trajectory near the gap to "
                    f"learn from ({pos.size} whole windows of {span} frames)")
        # (np.take: 3-4 x faster than fancy indexing for this index array)
        rows = np.swapaxes(np.take(z, pos[:, None] + np.arange(span), axis=0), 1, 2
                           ).reshape(-1, span)
        ref = 0.5 * (rows[:, k - 1] + rows[:, k + length])[:, None]
        x = np.concatenate([rows[:, :k], rows[:, k + length:]], axis=1) - ref
        nb = np.concatenate([col[s - k:s], col[e:e + k]])  # 2k x 3
        r0 = 0.5 * (nb[k - 1] + nb[k])
        y = rows[:, k:k + length] - ref
        w = learn_weights(x, y, (nb - r0).T, prior=shrink_prior(k, length, rate))
        return ((nb - r0).T @ w).T + r0

    return _run_per_gap(points, gaps, LINPRED_SIDE, LINPRED_MIN_SIDE, fit)


SINGLE_METHODS = {
    "linear": (fill_linear, "straight line between the gap's boundary samples"),
    "spline": (fill_spline, "cubic spline through a local window of valid samples"),
    "pchip": (fill_pchip, "shape-preserving piecewise cubic (PCHIP), local window"),
    "akima": (fill_akima, "modified Akima cubic, local window"),
    "gcv": (fill_gcv, "GCV smoothing spline (Woltring GCVSPL style), local window"),
    "hermite": (fill_hermite, "time-aware cubic Hermite with boundary velocities"),
    "linpred": (fill_linpred, "linear predictor learned from the marker's own trajectory"),
}


def _register() -> None:
    try:
        from ..fill import register_filler  # type: ignore[attr-defined]
    except ImportError:  # pragma: no cover - fill.py not written yet
        return
    for name, (func, desc) in SINGLE_METHODS.items():
        try:
            register_filler(name, func, multi_marker=False, description=desc)
        except ValueError:  # already registered (module re-imported)
            pass


_register()
