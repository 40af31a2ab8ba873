"""The paper's interpolators (Smółka & Skublewska-Paszkowska 2014) and its gap filler.

Each method turns the four points around a segment, ``P[i-1], P[i], P[i+1],
P[i+2]``, into the cubic from ``P[i]`` (u = 0) to ``P[i+1]`` (u = 1), evaluated
by the one evaluator of :mod:`._evaluator`:

``cr``
    Catmull-Rom, the paper's CM1/2: the Hermite matrix with tangents
    ``T[i] = (P[i+1] - P[i-1]) / 2`` computed at each knot.
``bp``
    Blended parabolas: the linear blend ``(1 - u) q(u) + u r(u)`` of the parabola
    ``q`` through ``P[i-1], P[i], P[i+1]`` (at u = -1, 0, 1) and the parabola
    ``r`` through ``P[i], P[i+1], P[i+2]`` (at u = 0, 1, 2). Its matrix
    :data:`BP_M` is built from the two parabolas; it equals :data:`CR_M` to
    rounding, as the paper says, but needs no tangents.
``cmp``
    The modified Catmull-Rom of the paper's equations (3) and (4) as printed:
    at knot ``P[i]`` the left-hand tangent (end of the segment arriving at
    ``P[i]``) is ``|P[i] - P[i-1]| / |P[i+1] - P[i-1]| * (P[i+1] - P[i-1])`` and
    the right-hand tangent (start of the segment leaving ``P[i]``) is
    ``|P[i+1] - P[i]| / |P[i+1] - P[i-1]| * (P[i+1] - P[i-1])``; distances are
    3-D Euclidean. Each segment's two tangents are thus scaled by that
    segment's own chord length. When ``|P[i+1] - P[i-1]| = 0`` the vector
    ``P[i+1] - P[i-1]`` is 0 as well; we define both tangents of ``P[i]`` as the
    zero vector there (which is also what ``cr`` gives at such a point). That is a
    convention, not a limit: the CMP tangent keeps its chord's length as the
    denominator goes to 0, so near such a knot ``cmp`` is discontinuous in the data.
``cmp-published``
    The reading that reproduces the paper's published CMP numbers (see
    ``docs/paper.md``): the same formulas with the two scale factors exchanged,
    so that the tangent leaving ``P[i]`` is scaled by the chord *before* it,
    ``|P[i] - P[i-1]|``, and the tangent arriving at ``P[i+1]`` by the chord
    *after* it, ``|P[i+2] - P[i+1]|``; where a denominator is 0 the tangent is
    undefined (0/0) and so is every sample of the segments that use it (NaN).

Boundaries: a segment at the start of a run of samples has no ``P[i-1]`` and
one at its end no ``P[i+2]``; the missing neighbour is replaced by the end point
itself (``P[-1] = P[0]``, ``P[n] = P[n-1]``, "clamped"), which reproduces the
published tables (see ``docs/paper.md``). With it, ``cr`` has tangent
``(P[1] - P[0]) / 2`` at the first knot.

Gap filling follows the paper: the gap ``start..stop-1`` is spanned by one
segment from ``P[start-1]`` to ``P[stop]``, fed by ``P[start-2]`` and
``P[stop+1]``; the filled samples sit on the original frame grid at
``u = (f - start + 1) / (length + 1)``. Because the neighbours are one frame
away while the segment spans ``length + 1`` frames, ``cr``/``bp`` do not
reproduce a straight line across a gap: on ``P(f) = a + v f`` they give
``line(u) - (length / 2) v u (u - 1)(2u - 1)`` (exact only for one-frame gaps
and at the gap's middle); ``cmp`` (as printed) does reproduce it.
"""

from __future__ import annotations

import numpy as np

from ..fill import FillerResult
from ..gaps import GapSet
from ._evaluator import HERMITE_M, evaluate, hermite

__all__ = [
    "BP_M",
    "CR_M",
    "PAPER_METHODS",
    "bp_matrix",
    "cmp_tangents",
    "fill_paper",
    "paper_segments",
    "zero_denominators",
]

#: Methods of the paper, with a one-line description.
PAPER_METHODS: dict[str, str] = {
    "cr": "Catmull-Rom (the paper's CM1/2): Hermite with tangents (P[i+1]-P[i-1])/2",
    "bp": "blended parabolas: linear blend of two overlapping parabolas (equals cr)",
    "cmp": "modified Catmull-Rom, equations (3)-(4) as printed (chord-scaled tangents)",
    "cmp-published": "modified Catmull-Rom as the paper's tables were computed (scales swapped)",
}

# Tangents of Catmull-Rom as a linear map of [P[i-1], P[i], P[i+1], P[i+2]] to the
# Hermite geometry [P[i], P[i+1], T[i], T[i+1]].
_CR_TO_HERMITE = np.array(
    [
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [-0.5, 0.0, 0.5, 0.0],
        [0.0, -0.5, 0.0, 0.5],
    ]
)

#: Catmull-Rom in matrix form on ``[P[i-1], P[i], P[i+1], P[i+2]]``: Hermite M times the
#: tangent map.
CR_M = HERMITE_M @ _CR_TO_HERMITE
CR_M.setflags(write=False)


def bp_matrix() -> np.ndarray:
    """The blended-parabola matrix, built from its two parabolas.

    ``q(u) = P[i] + u (P[i+1] - P[i-1]) / 2 + u² (P[i-1] - 2 P[i] + P[i+1]) / 2``
    passes through ``P[i-1], P[i], P[i+1]`` at ``u = -1, 0, 1``;
    ``r(u) = P[i] + u (P[i+1] - P[i]) + u (u - 1) (P[i] - 2 P[i+1] + P[i+2]) / 2``
    through ``P[i], P[i+1], P[i+2]`` at ``u = 0, 1, 2``. The segment is
    ``C(u) = (1 - u) q(u) + u r(u)``. The rows of each parabola's coefficient
    matrix are the powers ``u², u, 1`` and its columns the four points; the blend
    multiplies by ``(1 - u)`` and ``u`` and collects powers ``u³ … 1``.

    Examples
    --------
    >>> bool(np.allclose(bp_matrix(), CR_M, rtol=0, atol=1e-15))
    True
    """
    # Parabola q through P[i-1], P[i], P[i+1] (u = -1, 0, 1): rows u², u, 1.
    q = np.array(
        [
            [0.5, -1.0, 0.5, 0.0],
            [-0.5, 0.0, 0.5, 0.0],
            [0.0, 1.0, 0.0, 0.0],
        ]
    )
    # Parabola r through P[i], P[i+1], P[i+2] (u = 0, 1, 2): r = P[i] + u d1 + u(u-1)/2 d2.
    d1 = np.array([0.0, -1.0, 1.0, 0.0])
    d2 = np.array([0.0, 1.0, -2.0, 1.0])
    r = np.array([0.5 * d2, d1 - 0.5 * d2, [0.0, 1.0, 0.0, 0.0]])
    # (1 - u) q(u): u * q shifts powers up by one; collect into rows u³, u², u, 1.
    m = np.zeros((4, 4))
    m[1:] += q  # 1 * q
    m[:3] -= q  # -u * q
    m[:3] += r  # u * r
    return m


#: Blended parabolas in matrix form on ``[P[i-1], P[i], P[i+1], P[i+2]]``.
BP_M = bp_matrix()
BP_M.setflags(write=False)


def _norm(v: np.ndarray) -> np.ndarray:
    """Euclidean length over the last axis (3), kept as a length-1 axis for broadcasting;
    ``hypot`` neither overflows above 1e154 nor underflows below 1e-154 as squares do."""
    return np.hypot(np.hypot(v[..., 0], v[..., 1]), v[..., 2])[..., None]


def cmp_tangents(pm1: np.ndarray, p0: np.ndarray, p1: np.ndarray, p2: np.ndarray, *,
                 published: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Start and end tangents of modified Catmull-Rom segments ``p0 -> p1``.

    Parameters
    ----------
    pm1, p0, p1, p2 : ndarray, shape (..., 3)
        ``P[i-1], P[i], P[i+1], P[i+2]`` of each segment.
    published : bool
        False: equations (3)-(4) as printed, both tangents scaled by the
        segment's chord ``|P[i+1] - P[i]|``; a zero denominator gives a zero
        tangent. True: the reading of the published tables (start tangent scaled
        by ``|P[i] - P[i-1]|``, end tangent by ``|P[i+2] - P[i+1]|``); a zero
        denominator gives NaN.

    Returns
    -------
    m0, m1 : ndarray, shape (..., 3)
        Tangents at ``p0`` (u = 0) and ``p1`` (u = 1), per unit of ``u``.
    zero : ndarray of bool, shape (..., 2)
        Where the denominator ``|P[i+1] - P[i-1]|`` (start) or
        ``|P[i+2] - P[i]|`` (end) is 0.

    Examples
    --------
    Evenly spaced collinear points give the Catmull-Rom tangents:

    >>> p = np.arange(4.0)[:, None] * np.array([1.0, 2.0, 2.0])
    >>> m0, m1, z = cmp_tangents(p[0], p[1], p[2], p[3])
    >>> m0.tolist(), m1.tolist(), z.tolist()
    ([1.0, 2.0, 2.0], [1.0, 2.0, 2.0], [False, False])
    """
    c0 = p2 * 0 + (p1 - pm1)  # P[i+1] - P[i-1], broadcast to the common shape
    c1 = pm1 * 0 + (p2 - p0)  # P[i+2] - P[i]
    den0 = _norm(c0)
    den1 = _norm(c1)
    chord = _norm(p1 - p0)
    if published:
        s0, s1 = _norm(p0 - pm1), _norm(p2 - p1)
    else:
        s0 = s1 = chord
    z0 = den0 == 0
    z1 = den1 == 0
    with np.errstate(divide="ignore", invalid="ignore"):
        # the direction first (components at most 1), then its length: a chord over a
        # subnormal denominator would overflow to inf (and 0 x inf to NaN)
        m0 = s0 * (c0 / np.where(z0, 1.0, den0))
        m1 = s1 * (c1 / np.where(z1, 1.0, den1))
    bad = np.nan if published else 0.0
    m0 = np.where(z0, bad, m0)
    m1 = np.where(z1, bad, m1)
    zero = np.concatenate([z0, z1], axis=-1)
    return m0, m1, zero


def paper_segments(method: str, pm1: np.ndarray, p0: np.ndarray, p1: np.ndarray,
                   p2: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Evaluate the paper's segments ``P[i] -> P[i+1]`` at ``u``.

    Parameters
    ----------
    method : {"cr", "bp", "cmp", "cmp-published"}
    pm1, p0, p1, p2 : ndarray, shape (..., 3)
        ``P[i-1], P[i], P[i+1], P[i+2]`` of each segment (coordinates on the last axis).
    u : ndarray
        Parameters in [0, 1], broadcasting against the points (e.g. ``(n, 1)``
        against ``(n, 3)``).

    Returns
    -------
    ndarray, shape (..., 3)

    Examples
    --------
    The points of a quadratic sampled evenly are reproduced between the knots:

    >>> t = np.arange(-1.0, 3.0)
    >>> p = np.stack([t, t ** 2, 0 * t], axis=1)
    >>> paper_segments("bp", p[0], p[1], p[2], p[3], np.array([[0.5]])).round(12).tolist()
    [[0.5, 0.25, 0.0]]
    """
    if method == "bp":
        return evaluate(BP_M, (pm1, p0, p1, p2), u)
    if method == "cr":
        return hermite(p0, p1, 0.5 * (p1 - pm1), 0.5 * (p2 - p0), u)
    if method in ("cmp", "cmp-published"):
        m0, m1, _ = cmp_tangents(pm1, p0, p1, p2, published=method == "cmp-published")
        return hermite(p0, p1, m0, m1, u)
    raise ValueError(f"unknown method {method!r}; choose one of: {', '.join(PAPER_METHODS)}")


def zero_denominators(points: np.ndarray) -> np.ndarray:
    """Per marker, how many knots have ``|P[i+1] - P[i-1]| = 0`` (CMP's tangent is 0/0).

    Only present knots whose two neighbours are present count; ``points`` is
    ``frames x markers x 3`` (NaN = missing) or ``frames x 3``.

    Examples
    --------
    >>> p = np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, 0], [1, 0, 0]])
    >>> zero_denominators(p).tolist()
    [2]
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim == 2:
        p = p[:, None, :]
    if p.ndim != 3 or p.shape[2] != 3:
        raise ValueError(f"points must be frames x markers x 3, got shape {p.shape}")
    if p.shape[0] < 3:
        return np.zeros(p.shape[1], dtype=np.int64)
    d = p[2:] - p[:-2]
    zero = np.all(d == 0, axis=2)  # NaN compares unequal: missing neighbours do not count
    zero &= ~np.isnan(p[1:-1]).any(axis=2)
    return zero.sum(axis=0).astype(np.int64)


# ----------------------------------------------------------------------------- filling
def _neighbour_reasons(points: np.ndarray, gaps: GapSet) -> tuple[np.ndarray, list]:
    """Which gaps have two valid samples on each side, and a reason for those that do not."""
    n_frames = points.shape[0]
    m = gaps.marker
    before = np.zeros(len(gaps), dtype=np.int64)
    after = np.zeros(len(gaps), dtype=np.int64)

    def present(f, ok):  # only the few neighbour samples are looked at, not the trial
        ok = ok.copy()
        ok[ok] = ~np.isnan(points[f[ok], m[ok]]).any(axis=1)
        return ok

    for k in (1, 2):  # count valid neighbours outwards, stopping at the first missing one
        f = gaps.start - k
        before += present(f, (f >= 0) & (before == k - 1))
        f = gaps.stop + k - 1
        after += present(f, (f < n_frames) & (after == k - 1))
    good = (before == 2) & (after == 2)
    reasons: list[str | None] = []
    for b, a, s, e in zip(before.tolist(), after.tolist(), gaps.start.tolist(),
                          gaps.stop.tolist(), strict=True):
        if b == 2 and a == 2:
            reasons.append(None)
        elif s == 0:
            reasons.append("leading gap: the paper's methods interpolate only (no sample before)")
        elif e == n_frames:
            reasons.append("trailing gap: the paper's methods interpolate only (no sample after)")
        elif b < 2:
            reasons.append(f"needs 2 valid samples before the gap, has {b}")
        else:
            reasons.append(f"needs 2 valid samples after the gap, has {a}")
    return good, reasons


def fill_paper(points: np.ndarray, gaps: GapSet, *, rate: float = 0.0,
               labels: list[str] | None = None, method: str = "cr") -> FillerResult:
    """Fill gaps the paper's way: one segment across each gap, on the original frame grid.

    Parameters
    ----------
    points : ndarray, shape (frames, markers, 3)
        NaN = missing; not modified.
    gaps : GapSet
        The gaps to fill.
    rate, labels
        Unused (the filler contract of :mod:`mocapinterp.fill`).
    method : {"cr", "bp", "cmp", "cmp-published"}

    Returns
    -------
    FillerResult
        ``values`` (total gap samples x 3, gap order) and one reason per gap
        (None when filled). A gap needs two valid samples right before and two
        right after it: ``P[start-2], P[start-1]`` and ``P[stop], P[stop+1]``;
        otherwise it is left unfilled with a reason such as
        ``"needs 2 valid samples after the gap, has 1"``. Gaps are filled
        independently from the measured samples only: two gaps three frames apart
        (two valid samples between them) are both filled; two gaps two frames
        apart (one sample between) are both left unfilled.

    Examples
    --------
    >>> from mocapinterp.gaps import find_gaps
    >>> t = np.arange(8.0)
    >>> p = np.stack([t, t * t, 0 * t], axis=1)[:, None, :].copy()
    >>> p[3:5] = np.nan
    >>> res = fill_paper(p, find_gaps(p), method="cr")
    >>> res.values[:, 0].round(6).tolist(), res.reasons
    ([2.925926, 4.074074], [None])
    """
    if method not in PAPER_METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of: {', '.join(PAPER_METHODS)}")
    points = np.asarray(points, dtype=np.float64)
    total = int(gaps.length.sum())
    values = np.full((total, 3), np.nan)
    if len(gaps) == 0:
        return FillerResult(values=values, reasons=[])
    good, reasons = _neighbour_reasons(points, gaps)
    frames, _, g = gaps.sample_index()
    sel = good[g]
    if sel.any():
        gi = np.flatnonzero(good)
        mk = gaps.marker[gi]
        s, e = gaps.start[gi], gaps.stop[gi]
        pm1, p0 = points[s - 2, mk], points[s - 1, mk]
        p1, p2 = points[e, mk], points[e + 1, mk]
        # Position of each selected sample's gap among the good gaps.
        where = np.cumsum(good) - 1
        j = where[g[sel]]
        u = (frames[sel] - s[j] + 1) / (e[j] - s[j] + 1)
        values[sel] = paper_segments(method, pm1[j], p0[j], p1[j], p2[j], u[:, None])
        if method == "cmp-published":
            _, _, zero = cmp_tangents(pm1, p0, p1, p2, published=True)
            for k in np.flatnonzero(zero.any(axis=1)):
                reasons[int(gi[k])] = "CMP tangent undefined: |P[i+1] - P[i-1]| = 0 at a gap end"
                values[sel & (g == gi[k])] = np.nan
    return FillerResult(values=values, reasons=reasons)


def _make_filler(name: str):
    def filler(points: np.ndarray, gaps: GapSet, *, rate: float = 0.0,
               labels: list[str] | None = None) -> FillerResult:
        return fill_paper(points, gaps, rate=rate, labels=labels, method=name)

    filler.__name__ = f"fill_{name.replace('-', '_')}"
    filler.__doc__ = f"The paper's gap filler with method {name!r} (see :func:`fill_paper`)."
    return filler


def _register() -> None:
    try:
        from ..fill import register_filler as register
    except ImportError:  # pragma: no cover - fill.py not built, or a circular import
        return
    for name, desc in PAPER_METHODS.items():
        register(name, _make_filler(name), multi_marker=False, description=desc)


_register()
