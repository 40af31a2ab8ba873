"""Multi-marker gap fillers: the other markers tell where the hidden one went.

All five methods work per gap on a time window around it and use, as *donors*, the
other markers that are visible throughout the gap (and its two boundary samples) and
over most of the window. They are therefore correct when other markers have gaps too:
a marker missing during the gap is simply not a donor. Each reconstruction is
*pinned* to the gap's ends: the difference between the observed boundary samples and
the reconstruction there is interpolated linearly across the gap (one-sided gaps keep
the difference at the one observed end constant), so the fill joins the data without
a jump (``lpca``'s long gaps instead let the two end differences fade across the gap as
an AR(1) process, :func:`_bridge_pin`).

``rigid``
    Donors chosen automatically by how constant their distances to the gap's marker
    stay (at least three); for each gap frame a Kabsch/SVD fit maps the donors at each
    boundary frame onto the donors at that frame and carries the marker along; the two
    estimates are blended linearly across the gap.
``pattern``
    The donor whose offset to the gap's marker varies least gives its shape across the
    gap; the offset is interpolated between the two ends.
``pca``
    Low-rank reconstruction across markers (in the spirit of Gløersen & Federolf 2016):
    coordinates relative to the donors' centroid per frame, standardised, weighted
    towards markers near the gap's marker, reduced to their principal components over
    the window, and the gap's marker regressed (ridge) on the component scores.
``lpca``
    ``pca`` in the moving frame (Kabsch per frame) of the marker's 3-5 most rigid
    donors; averaged over cluster sizes and donor counts for long gaps, and a rigid fill
    from the cluster when there is too little to learn from.
``lpred``
    ``linpred`` (the linear predictor learned from the marker's own trajectory) on the
    marker's coordinates in the moving frame of its 4 most rigid donors, carried back:
    the cluster gives the motion the gap's own neighbours cannot, the learned predictor
    the slow local drift. Not pinned: ``linpred`` joins the ends itself.
``xpred``
    ``linpred`` with the 3 nearest visible markers' samples inside the gap as further
    inputs: the weights, learned from the window, carry over whatever motion the
    neighbours share (a segment's, the whole body's) and leave their own noise out.
    Without usable donors it is ``linpred``. Not pinned either.
"""

from __future__ import annotations

import numpy as np

from ..gaps import GapSet, missing3
from ..interp._single import (
    LINPRED_MIN_SIDE,
    LINPRED_SIDE,
    FillerResult,
    fill_linpred,
    learn_weights,
    linpred_bounds,
    median0,
    side_run,
    similarity_weights,
    whole_windows,
)

__all__ = ["COMPUTED_REL", "INTERIOR_ONLY", "MULTI_METHODS", "computed_points",
           "distance_spread", "fill_lpca", "fill_lpred", "fill_pca", "fill_pattern",
           "fill_rigid", "fill_xpred", "kabsch", "lpred_bounds", "rigid_donors"]


# --------------------------------------------------------------------------------------
# shared pieces


def kabsch(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Best rotations mapping point set ``a`` onto each point set in ``b`` (least squares).

    Parameters
    ----------
    a : (n, 3) reference points. b : (..., n, 3) target point sets.

    Returns
    -------
    rot : (..., 3, 3), ca : (3,), cb : (..., 3)
        ``b ≈ (a - ca) @ rot.T + cb``.

    Notes
    -----
    The rotation is the unit quaternion that is the eigenvector of the largest
    eigenvalue of Horn's 4 x 4 matrix of the cross-covariance: that eigenvalue is the
    largest root of the matrix's characteristic quartic, found by Newton's method from
    an upper bound (as in Theobald's QCP), and the eigenvector is a column of the
    adjugate of the matrix minus that root. All frames are done at once, in a few
    dozen array operations. It is always a proper rotation (a reflected set gets the
    best rotation, not the mirror), also for three points. Frames where the largest
    eigenvalue is not well separated (collinear points: the rotation is not unique)
    take the SVD with the determinant correction.

    Examples
    --------
    >>> import numpy as np
    >>> a = np.eye(3); r = np.array([[0., -1, 0], [1, 0, 0], [0, 0, 1]])
    >>> rot, ca, cb = kabsch(a, a @ r.T)
    >>> bool(np.allclose(rot, r))
    True
    """
    ca = a.mean(axis=0)
    cb = b.mean(axis=-2)
    a0, b0 = a - ca, b - cb[..., None, :]
    h = np.matmul(a0.T, b0)  # (..., 3, 3) cross-covariance: batched, not einsum
    shape = h.shape[:-2]
    s9 = h.reshape(-1, 9).T  # its 9 entries (row-major) x frames
    rot, ok = _quaternion_rotations(s9, float((a0 * a0).sum())
                                    + np.einsum("...ij,...ij->...", b0, b0).reshape(-1))
    if not ok.all():
        u, _s, vt = np.linalg.svd(h.reshape(-1, 3, 3)[~ok])
        d = np.sign(_det3(np.matmul(u, vt)))
        d = np.where(d == 0, 1.0, d)
        vt[..., 2, :] *= d[..., None]
        rot[~ok] = np.swapaxes(np.matmul(u, vt), -1, -2)
    return rot.reshape(*shape, 3, 3), ca, cb


def norm3(v: np.ndarray) -> np.ndarray:
    """Euclidean lengths of 3-vectors along the last axis (as ``numpy.linalg.norm(v,
    axis=-1)``, in half the time for the small arrays of one gap's window).

    Examples
    --------
    >>> norm3(np.array([[3.0, 4.0, 0.0], [1.0, 2.0, 2.0]])).tolist()
    [5.0, 3.0]
    """
    return np.sqrt(np.einsum("...k,...k->...", v, v))


def _quaternion_tables() -> dict[str, np.ndarray]:
    """Index and sign tables for :func:`_quaternion_rotations`, so that each step is one
    gather-and-multiply over all frames (4 x 4 matrices flattened row-major to 16 rows,
    3 x 3 ones to 9)."""
    xx, xy, xz, yx, yy, yz, zx, zy, zz = range(9)
    horn = np.zeros((16, 9))  # Horn's matrix from the cross-covariance S (a linear map)
    for (r, c), terms in {(0, 0): [(1, xx), (1, yy), (1, zz)],
                          (1, 1): [(1, xx), (-1, yy), (-1, zz)],
                          (2, 2): [(-1, xx), (1, yy), (-1, zz)],
                          (3, 3): [(-1, xx), (-1, yy), (1, zz)],
                          (0, 1): [(1, yz), (-1, zy)], (0, 2): [(1, zx), (-1, xz)],
                          (0, 3): [(1, xy), (-1, yx)], (1, 2): [(1, xy), (1, yx)],
                          (1, 3): [(1, zx), (1, xz)], (2, 3): [(1, yz), (1, zy)]}.items():
        for sign, k in terms:
            horn[4 * r + c, k] += sign
            if r != c:
                horn[4 * c + r, k] += sign
    pairs = [(p, q) for p in range(4) for q in range(p + 1, 4)]
    at = {p: i for i, p in enumerate(pairs)}
    # the 2 x 2 minors of rows (0, 1) (minors 0-5) and rows (2, 3) (6-11), columns p < q
    minor = np.array([(4 * r0 + p, 4 * (r0 + 1) + q, 4 * r0 + q, 4 * (r0 + 1) + p)
                      for r0 in (0, 2) for p, q in pairs]).T
    # det = sum over column pairs of sign x minor(rows 0, 1) x complementary minor(rows 2, 3)
    det_lo = np.arange(6)
    det_hi = 6 + np.array([at[tuple(sorted({0, 1, 2, 3} - {p, q}))] for p, q in pairs])
    det_sign = np.array([1.0, -1, 1, 1, -1, 1])[:, None]
    # cofactor (i, j): the 3 x 3 minor without row i and column j, expanded along the row
    # that is not in the pair of rows whose 2 x 2 minors are used
    cof_row, cof_minor, cof_sign = (np.zeros((3, 16), np.int64), np.zeros((3, 16), np.int64),
                                    np.zeros((3, 16)))
    for i in range(4):
        single, offset = {0: (1, 6), 1: (0, 6), 2: (3, 0), 3: (2, 0)}[i]
        for j in range(4):
            c0, c1, c2 = [c for c in range(4) if c != j]
            for s, (c, rest) in enumerate([(c0, (c1, c2)), (c1, (c0, c2)), (c2, (c0, c1))]):
                cof_row[s, 4 * i + j] = 4 * single + c
                cof_minor[s, 4 * i + j] = offset + at[rest]
                cof_sign[s, 4 * i + j] = (-1) ** (i + j + s)
    # the rotation matrix (9) from the 10 products of the quaternion's (w, x, y, z)
    qi, qj = np.triu_indices(4)
    prod = {(int(i), int(j)): k for k, (i, j) in enumerate(zip(qi, qj, strict=True))}
    w, x, y, z = range(4)
    quat = np.zeros((9, 10))
    for e, terms in enumerate([
            [(1, w, w), (1, x, x), (-1, y, y), (-1, z, z)], [(2, x, y), (-2, w, z)],
            [(2, x, z), (2, w, y)], [(2, x, y), (2, w, z)],
            [(1, w, w), (-1, x, x), (1, y, y), (-1, z, z)], [(2, y, z), (-2, w, x)],
            [(2, x, z), (-2, w, y)], [(2, y, z), (2, w, x)],
            [(1, w, w), (-1, x, x), (-1, y, y), (1, z, z)]]):
        for sign, i, j in terms:
            quat[e, prod[(i, j)]] += sign
    return dict(horn=horn, minor=minor, det_lo=det_lo, det_hi=det_hi, det_sign=det_sign,
                cof_row=cof_row, cof_minor=cof_minor, cof_sign=cof_sign[..., None],
                qi=qi, qj=qj, quat=quat)


_QT = _quaternion_tables()
_DIAG4 = np.array([0, 5, 10, 15])
#: the largest eigenvalue must stand this far (relative) from the next for the
#: quaternion from the adjugate to be accurate; closer (collinear points) -> SVD
_QUAT_GAP = 1e-4


def _quaternion_rotations(s9: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotations (frames x 3 x 3) from cross-covariances ``s9`` (9 x frames), and which
    frames are reliable. ``g`` is the sum of both point sets' squared distances to their
    centroids, per frame: half of it bounds the largest eigenvalue from above."""
    t = _QT
    k = t["horn"] @ s9  # Horn's symmetric 4 x 4 matrix, 16 x frames

    def minors(m):
        i = t["minor"]
        return m[i[0]] * m[i[1]] - m[i[2]] * m[i[3]]

    mk = minors(k)
    # its characteristic polynomial: l^4 + c2 l^2 + c1 l + c0 (the trace is 0)
    c0 = (t["det_sign"] * mk[t["det_lo"]] * mk[t["det_hi"]]).sum(axis=0)
    c1 = -8.0 * (s9[0] * (s9[4] * s9[8] - s9[5] * s9[7]) - s9[1] * (s9[3] * s9[8] - s9[5] * s9[6])
                 + s9[2] * (s9[3] * s9[7] - s9[4] * s9[6]))
    c2 = -2.0 * (s9 * s9).sum(axis=0)
    lam = 0.5 * g  # >= the largest root: Newton's method comes down onto it
    for _ in range(50):
        l2 = lam * lam
        slope = (4.0 * l2 + 2.0 * c2) * lam + c1
        step = ((l2 + c2) * l2 + c1 * lam + c0) / np.where(slope == 0.0, 1.0, slope)
        lam = lam - step
        if not np.abs(step).max(initial=0.0) > 1e-15 * lam.max(initial=0.0):
            break
    k[_DIAG4] -= lam
    cof = (t["cof_sign"] * k[t["cof_row"]] * minors(k)[t["cof_minor"]]).sum(axis=0)
    diag = np.abs(cof[_DIAG4])
    best = diag.argmax(axis=0)
    frames = np.arange(cof.shape[1])
    q = cof[4 * best + np.arange(4)[:, None], frames]  # that column of the adjugate
    norm = np.sqrt((q * q).sum(axis=0))
    ok = np.isfinite(norm) & (diag[best, frames] > _QUAT_GAP * np.maximum(lam, 0.0) ** 3)
    q = q / np.where(ok, norm, 1.0)
    rot = (t["quat"] @ (q[t["qi"]] * q[t["qj"]])).T.reshape(-1, 3, 3)
    return rot, ok


def _det3(x: np.ndarray) -> np.ndarray:
    """Determinants of (..., 3, 3) matrices by the rule of Sarrus (several times faster
    than ``numpy.linalg.det``'s LU for many small matrices)."""
    return (x[..., 0, 0] * (x[..., 1, 1] * x[..., 2, 2] - x[..., 1, 2] * x[..., 2, 1])
            - x[..., 0, 1] * (x[..., 1, 0] * x[..., 2, 2] - x[..., 1, 2] * x[..., 2, 0])
            + x[..., 0, 2] * (x[..., 1, 0] * x[..., 2, 1] - x[..., 1, 1] * x[..., 2, 0]))


def window_bounds(n_frames: int, start: int, stop: int, rate: float,
                  factor: float = 4.0, minimum_s: float = 0.5) -> tuple[int, int]:
    """The frames ``[a, b)`` around a gap that a multi-marker fill learns from.

    Half-width ``max(factor * gap length, minimum_s * rate)`` frames on each side.
    """
    length = stop - start
    half = int(max(factor * length, minimum_s * rate, 10))
    return max(0, start - half), min(n_frames, stop + half)


def choose_donors(vis: np.ndarray, m: int, gs: int, ge: int, *, min_cover: float = 0.9
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Donors for marker ``m``'s gap ``[gs, ge)`` in a window's visibility ``vis``.

    A donor is visible over the gap and its boundary samples and in at least
    ``min_cover`` of the frames where ``m`` is visible. Returns the donor indices and
    the training frames (``m`` and every donor visible).
    """
    n = vis.shape[0]
    lo, hi = max(gs - 1, 0), min(ge + 1, n)
    cand = vis[lo:hi].all(axis=0)
    cand[m] = False
    train = vis[:, m].copy()
    train[gs:ge] = False
    if not train.any() or not cand.any():
        return np.zeros(0, np.int64), np.zeros(n, bool)
    cover = vis[train][:, cand].mean(axis=0)
    donors = np.flatnonzero(cand)[cover >= min_cover]
    rows = train & vis[:, donors].all(axis=1)
    return donors, rows


def nearest_donors(w: np.ndarray, vis: np.ndarray, m: int, gs: int, ge: int, *,
                   keep: float = 0.6, min_rows: int = 10, max_donors: int | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Donors for a low-rank fill: the nearest markers first, as long as enough frames stay.

    Candidates are visible over the gap and its boundary samples. They are taken in
    order of their median distance to marker ``m``; one is skipped when it would leave
    fewer than ``keep`` of ``m``'s visible frames (and at least ``min_rows``) with every
    chosen donor visible. Returns the donors and those training frames.
    """
    n = vis.shape[0]
    lo, hi = max(gs - 1, 0), min(ge + 1, n)
    cand = vis[lo:hi].all(axis=0)
    cand[m] = False
    train = vis[:, m].copy()
    train[gs:ge] = False
    idx = np.flatnonzero(cand)
    if not train.any() or idx.size == 0:
        return np.zeros(0, np.int64), np.zeros(n, bool)
    both = train[:, None] & vis[:, idx]
    d = norm3(w[:, idx] - w[:, m][:, None])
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


def _pin(pred: np.ndarray, w: np.ndarray, m: int, gs: int, ge: int) -> np.ndarray | None:
    """Pin a reconstruction of the gap ``pred[gs:ge]`` to the observed ends; None if impossible.

    ``pred`` holds the reconstruction for every frame of the window (NaN allowed away
    from the gap and its boundary frames).
    """
    n = w.shape[0]
    has0 = gs > 0 and np.isfinite(w[gs - 1, m]).all() and np.isfinite(pred[gs - 1]).all()
    has1 = ge < n and np.isfinite(w[ge, m]).all() and np.isfinite(pred[ge]).all()
    g = pred[gs:ge]
    if has0 and has1:
        r0 = w[gs - 1, m] - pred[gs - 1]
        r1 = w[ge, m] - pred[ge]
        u = (np.arange(gs, ge) - (gs - 1)) / float(ge - gs + 1)
        return g + r0 + (r1 - r0) * u[:, None]
    if has0:
        return g + (w[gs - 1, m] - pred[gs - 1])
    if has1:
        return g + (w[ge, m] - pred[ge])
    return None


def _bridge_pin(pred: np.ndarray, w: np.ndarray, m: int, gs: int, ge: int,
                lag: int) -> np.ndarray | None:
    """Pin like :func:`_pin`, but bridge the end differences as an AR(1) process.

    The difference between the marker and its reconstruction (the residual) is seen on
    the window's frames outside the gap; its autocorrelation at ``lag`` frames gives a
    per-frame coefficient ``phi``. Across the gap the residual takes the conditional
    mean of an AR(1) process about its mean, tied to the two observed ends: near the
    ends it is the end difference, in the middle of a gap much longer than the
    residual's memory it decays to the mean difference. With ``phi`` near 1 this is
    :func:`_pin`'s straight line; with one observed end, fewer than five residual pairs,
    a constant residual, or one that does not decorrelate, it falls back to
    :func:`_pin`.
    """
    n = w.shape[0]
    if not (0 < gs and ge < n):
        return _pin(pred, w, m, gs, ge)
    ok = np.isfinite(w[:, m]).all(axis=1) & np.isfinite(pred).all(axis=1)
    if not (ok[gs - 1] and ok[ge]):
        return _pin(pred, w, m, gs, ge)
    ok[gs:ge] = False
    res = np.where(ok[:, None], w[:, m] - pred, 0.0)
    pairs = ok[:-lag] & ok[lag:]
    if pairs.sum() < 5:
        return _pin(pred, w, m, gs, ge)
    mu = res[ok].mean(axis=0)
    x, y = (res[:-lag] - mu)[pairs], (res[lag:] - mu)[pairs]
    sxx, syy = float((x * x).sum()), float((y * y).sum())
    tiny = 1e-20 * max(float((res[ok] ** 2).sum()), 1e-300)
    if sxx <= tiny or syy <= tiny:
        return _pin(pred, w, m, gs, ge)  # a constant residual: a plain offset
    rho = float((x * y).sum() / np.sqrt(sxx * syy))
    if not rho < 1.0:
        return _pin(pred, w, m, gs, ge)
    phi = max(rho, 0.0) ** (1.0 / lag)  # no memory at all: the mean difference
    a, b = gs - 1, ge
    length = b - a
    den = 1.0 - phi ** (2 * length)
    if den < 1e-9:
        return _pin(pred, w, m, gs, ge)
    t = np.arange(gs, ge)
    c0 = (phi ** (t - a) - phi ** (2 * b - t - a)) / den
    c1 = (phi ** (b - t) - phi ** (b + t - 2 * a)) / den
    r0, r1 = w[a, m] - pred[a] - mu, w[b, m] - pred[b] - mu
    return pred[gs:ge] + mu + c0[:, None] * r0 + c1[:, None] * r1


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
            d = np.mean([norm3(w[f, idx] - w[f, m]) for f in ends], axis=0)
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


def _per_gap(points: np.ndarray, gaps: GapSet, rate: float, one,
             bounds=window_bounds, subset: bool = True) -> FillerResult:
    """Call ``one(w, vis, m, gs, ge, rate) -> (values, reason)`` on each gap's window
    ``bounds``: with ``subset``, on the marker and its nearest possible donors
    (:func:`_nearest_subset`) and their visibility; without, on every marker, ``vis``
    None (for a method that looks at only a few)."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 3 or points.shape[2] != 3:
        raise ValueError(f"points must be frames x markers x 3, got shape {points.shape}")
    n_frames = points.shape[0]
    lengths = gaps.length
    offsets = np.concatenate([[0], np.cumsum(lengths)])
    out = np.full((int(lengths.sum()), 3), np.nan)
    reasons: list[str | None] = []
    for i in range(len(gaps)):
        m, s, e = int(gaps.marker[i]), int(gaps.start[i]), int(gaps.stop[i])
        if s == 0 and e == n_frames:
            reasons.append("the marker is never visible")
            continue
        a, b = bounds(n_frames, s, e, rate)
        w, vis, m_local = (_nearest_subset(points[a:b], m, s - a, e - a) if subset
                           else (points[a:b], None, m))
        vals, reason = one(w, vis, m_local, s - a, e - a, rate)
        if vals is not None:
            out[offsets[i]:offsets[i + 1]] = vals
        reasons.append(reason)
    return FillerResult(out, reasons)


# --------------------------------------------------------------------------------------
# rigid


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
    return _spread(norm3(w[:, idx] - w[:, m][:, None]), both)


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
                 n_donors: int = 4) -> np.ndarray:
    """The (up to ``n_donors``) donors whose distances to marker ``m`` vary least.

    Candidates are visible throughout the gap ``[gs, ge)`` and its boundary samples and in
    half of ``m``'s visible frames; the spread (standard deviation) of each one's distance
    to ``m`` is measured where both are visible (in at least RIGID_MIN_SEEN frames). When
    fewer than three candidates are seen in half of ``m``'s frames, every candidate seen
    with ``m`` in RIGID_MIN_SEEN frames is ranked instead (see there). Fewer than three:
    an empty array.
    """
    donors, _rows = choose_donors(vis, m, gs, ge, min_cover=0.0)
    both = vis[:, m][:, None] & vis[:, donors]
    both[gs:ge] = False
    _mean, spread, cnt = distance_spread(w, m, donors, both)
    spread[cnt < RIGID_MIN_SEEN] = np.inf
    # (cnt counts the marker's frames outside the gap where the donor is seen too)
    half = np.isfinite(spread) & (cnt >= 0.5 * (vis[:, m].sum() - vis[gs:ge, m].sum()))
    if half.sum() >= 3:
        spread = np.where(half, spread, np.inf)
    order = np.argsort(spread, kind="stable")[:n_donors]
    best = donors[order][np.isfinite(spread[order])]
    return best if best.size >= 3 else np.zeros(0, np.int64)


#: multi-marker methods that fill interior gaps only (they learn from the marker's
#: samples on both sides of the gap)
INTERIOR_ONLY = ("lpred", "xpred")


def _interior_only(method: str, gs: int, ge: int, n: int) -> tuple[None, str] | None:
    """Why ``method`` (one of INTERIOR_ONLY) leaves the gap ``[gs, ge)`` of a window of
    ``n`` frames: a leading or trailing gap; None for an interior one."""
    if gs > 0 and ge < n:
        return None
    return None, f"{'leading' if gs == 0 else 'trailing'} gap: {method} fills interior gaps only"


def _no_cluster(method: str) -> tuple[None, str]:
    """Why ``method`` (rigid, lpca, lpred) cannot fill: fewer than 3 rigid donors."""
    return None, (f"{method} needs 3 donor markers visible throughout the gap and with "
                  "the marker elsewhere")


def _rigid_one(w, vis, m, gs, ge, rate, n_donors: int = 4):
    best = rigid_donors(w, vis, m, gs, ge, n_donors)
    if best.size < 3:
        return _no_cluster("rigid")
    n = w.shape[0]
    tg = np.arange(gs, ge)
    refs = [r for r in (gs - 1, ge) if 0 <= r < n and vis[r, m] and vis[r, best].all()]
    if not refs:
        return None, "rigid needs the marker and its donors visible next to the gap"
    ests = []
    for r in refs:
        rot, ca, cb = kabsch(w[r, best], w[tg][:, best])
        ests.append(np.einsum("tij,j->ti", rot, w[r, m] - ca) + cb)
    if len(ests) == 1:
        return ests[0], None
    u = ((tg - (gs - 1)) / float(ge - gs + 1))[:, None]
    return ests[0] * (1 - u) + ests[1] * u, None


def fill_rigid(points: np.ndarray, gaps: GapSet, *, rate: float = 100.0,
               labels: list[str] | None = None) -> FillerResult:
    """Rigid-body fill from the (up to four) donors whose distances to the marker vary least.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapinterp.gaps import find_gaps
    >>> t = np.linspace(0, 1, 50)[:, None]
    >>> base = np.array([[0., 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    >>> c, s = np.cos(t), np.sin(t); z = 0 * t
    >>> rot = np.stack([np.hstack([c, -s, z]), np.hstack([s, c, z]),
    ...                 np.hstack([z, z, 1 + z])], 1)
    >>> p = np.einsum("tij,mj->tmi", rot, base) + 3 * t[:, None]
    >>> truth = p[20:30, 0].copy(); p[20:30, 0] = np.nan
    >>> bool(np.allclose(fill_rigid(p, find_gaps(p), rate=50).values, truth))
    True
    """
    return _per_gap(points, gaps, rate, _rigid_one)


# --------------------------------------------------------------------------------------
# pattern


def _pattern_one(w, vis, m, gs, ge, rate):
    donors, rows = choose_donors(vis, m, gs, ge, min_cover=0.5)
    if donors.size == 0:
        return None, "pattern needs a donor marker visible throughout the gap"
    both = vis[:, m][:, None] & vis[:, donors]
    both[gs:ge] = False
    off = w[:, m][:, None] - w[:, donors]
    cnt = both.sum(axis=0)
    k = np.maximum(cnt, 1)[:, None]
    off = np.where(both[..., None], off, 0.0)
    mean = off.sum(axis=0) / k
    var = ((off**2).sum(axis=0) / k - mean**2).sum(axis=1)
    var[cnt < 2] = np.inf
    d = donors[int(np.argmin(var))]
    return _pin(w[:, d], w, m, gs, ge), None


def fill_pattern(points: np.ndarray, gaps: GapSet, *, rate: float = 100.0,
                 labels: list[str] | None = None) -> FillerResult:
    """Copy the shape of the donor whose offset to the marker varies least, pinned to the ends.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapinterp.gaps import find_gaps
    >>> t = np.linspace(0, 2, 40)
    >>> d = np.stack([np.sin(t), np.cos(t), t], 1)
    >>> p = np.stack([d + [1.0, 2.0, 0.0], d], 1)
    >>> truth = p[10:20, 0].copy(); p[10:20, 0] = np.nan
    >>> bool(np.allclose(fill_pattern(p, find_gaps(p), rate=20).values, truth))
    True
    """
    return _per_gap(points, gaps, rate, _pattern_one)


# --------------------------------------------------------------------------------------
# pca


def pca_reconstruct(w, vis, m, gs, ge, *, var_keep: float = 0.99999, ridge: float = 1e-8,
                    power: float = 2.0, keep: float = 0.6, per_comp: int = 3,
                    max_donors: int | None = 10, donors=None, rows=None,
                    local: float = 0.0, chunk: int = 10):
    """Low-rank reconstruction of marker ``m`` over a window (unpinned), or (None, reason).

    ``donors`` and ``rows`` (training frames), when given, are used instead of
    :func:`nearest_donors`' choice. With ``local`` > 0 the gap and its boundary frames
    are predicted ``chunk`` frames at a time (when there are at least two chunks), each
    chunk by a regression whose training frames weigh ``exp(-d^2 / (local * median
    d^2))``, ``d`` the distance of their donor scores from the chunk's mean: the frames
    where the donors stood as they do in that part of the gap teach it most.
    """
    if donors is None:
        donors, rows = nearest_donors(w, vis, m, gs, ge, keep=keep, max_donors=max_donors)
    n_train = int(rows.sum())
    if donors.size == 0:
        return None, "pca needs a donor marker visible throughout the gap"
    if n_train < 5:
        return None, ("pca needs 5 frames where the marker and its donors are visible, "
                      f"has {n_train}")
    n = w.shape[0]
    need = np.zeros(n, bool)
    need[max(gs - 1, 0):min(ge + 1, n)] = True
    use = rows | (need & vis[:, donors].all(axis=1))
    x = w[use][:, donors]  # k x D x 3
    cen = x.mean(axis=1)
    xr = x - cen[:, None]
    yr = w[use, m] - cen
    tr = rows[use]
    # weights favouring donors near the marker (median distance over training frames)
    step = max(1, n_train // 64)  # the median distance from at most ~64 training frames
    to_m = xr[tr][::step] - yr[tr][::step][:, None]  # donor minus marker, per frame
    dist = median0(np.sqrt(np.einsum("tdi,tdi->td", to_m, to_m)))
    scale = max(float(median0(dist)), 1e-9)
    wt = (scale / np.maximum(dist, 1e-3 * scale)) ** power
    flat = xr.reshape(xr.shape[0], -1)
    flat_tr = flat[tr]
    mu = flat_tr.mean(axis=0)
    sd = flat_tr.std(axis=0)
    sd = np.where(sd > 1e-9 * max(float(sd.max()), 1e-12), sd, np.inf)
    z = (flat - mu) / sd * np.repeat(wt, 3)[None, :]
    # the principal axes from the eigendecomposition of the (3 D x 3 D) scatter matrix,
    # largest first (an SVD of the training frames gives the same; eigh is faster for
    # these shapes, also with two processes: 120-190 against 200-350 us)
    zt = z[tr]
    ev, vec = np.linalg.eigh(zt.T @ zt)
    s2 = np.maximum(ev[::-1], 0.0)[:min(zt.shape)]  # squared singular values
    vt = vec[:, ::-1].T
    energy = np.cumsum(s2) / max(float(s2.sum()), 1e-300)
    k = int(np.searchsorted(energy, var_keep) + 1)
    k = max(1, min(k, s2.size, max(1, n_train // per_comp)))
    scores = z @ vt[:k].T  # all used frames
    sc_tr = scores[tr]
    a = np.hstack([np.ones((sc_tr.shape[0], 1)), sc_tr])
    reg = ridge * np.eye(k + 1) * max(float(np.mean(sc_tr**2)), 1e-12)
    reg[0, 0] = 0.0
    coef = np.linalg.solve(a.T @ a + reg * sc_tr.shape[0], a.T @ yr[tr])
    full = np.hstack([np.ones((scores.shape[0], 1)), scores])
    pred_use = full @ coef + cen
    q = np.flatnonzero(need[use])  # the gap and its boundary frames
    if local and q.size >= 2 * chunk:
        for c0 in range(0, q.size, chunk):
            qi = q[c0:c0 + chunk]
            d2 = ((sc_tr - scores[qi].mean(axis=0)) ** 2).sum(axis=1)
            sw = similarity_weights(d2, local)
            aw = a * sw[:, None]
            c_local = np.linalg.solve(aw.T @ a + reg * sw.sum(), aw.T @ yr[tr])
            pred_use[qi] = full[qi] @ c_local + cen[qi]
    pred = np.full((n, 3), np.nan)
    pred[use] = pred_use
    return pred, None


def _pca_one(w, vis, m, gs, ge, rate):
    pred, reason = pca_reconstruct(w, vis, m, gs, ge)
    if pred is None:
        return None, reason
    if not np.isfinite(pred[gs:ge]).all():
        return None, "pca: donors not visible throughout the gap"
    out = _pin(pred, w, m, gs, ge)
    if out is None:
        return None, "pca needs the marker visible next to the gap"
    return out, None


def fill_pca(points: np.ndarray, gaps: GapSet, *, rate: float = 100.0,
             labels: list[str] | None = None) -> FillerResult:
    """Low-rank (PCA) reconstruction from the other markers in a window, pinned to the ends.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapinterp.gaps import find_gaps
    >>> rng = np.random.default_rng(1)
    >>> t = np.linspace(0, 4, 200)
    >>> basis = np.stack([np.sin(t), np.cos(2 * t), t], 1)          # 3 latent signals
    >>> p = (basis @ rng.normal(size=(3, 30))).reshape(200, 10, 3)  # rank-3 motion
    >>> truth = p[80:120, 0].copy(); p[80:120, 0] = np.nan
    >>> err = np.abs(fill_pca(p, find_gaps(p), rate=50).values - truth).max()
    >>> bool(err < 1e-6)
    True
    """
    return _per_gap(points, gaps, rate, _pca_one)


# --------------------------------------------------------------------------------------
# lpca: pca in the local frame of the marker's most rigid donors


#: with fewer training frames than this many seconds' worth (the marker and its pca
#: donors all seen), lpca does not regress: the marker keeps its mean position in the
#: cluster's frame (a rigid fill from the cluster), as a regression on ~30 coordinates
#: from a fraction of a second of motion extrapolates wildly over a long gap
LPCA_MIN_TRAIN_S = 0.25
#: for gaps of LPCA_NESTED_S or more, lpca pins with :func:`_bridge_pin`, the residual's
#: memory measured at this lag (seconds); shorter gaps keep the straight-line pin
#: (measured on the seven gait trials: the AR(1) bridge cuts the median at 0.5-2 s by
#: 3-6 %, and adds 5-30 % below 0.5 s, where the end differences persist across the gap)
LPCA_LAG_S = 0.05


def _lpca_cluster(w, vis, m, gs, ge, cluster, rate, donor_counts=(10,)):
    """lpca with one cluster, once per number of pca donors in ``donor_counts``: a list
    of (pinned reconstruction of the gap or None, reason or None). The cluster's frame
    is fitted once; the smaller donor sets are the first donors of the largest (the
    nearest-first choice stops early), with their own training frames."""
    n = w.shape[0]
    cv = vis[:, cluster].all(axis=1)
    ref = next((r for r in (gs - 1, ge) if 0 <= r < n and cv[r]), None)
    if ref is None:
        return [(None, "lpca needs its donors visible next to the gap")] * len(donor_counts)
    # pca's donors and training frames where the cluster is seen (distances, and so the
    # choice, are the same in the cluster's frame)
    lvis = vis & cv[:, None]
    donors, _rows = nearest_donors(w, lvis, m, gs, ge, keep=0.6,
                                   max_donors=max(donor_counts))
    keep = np.concatenate([[m], donors])
    # the cluster's rigid motion from the reference frame to every frame it is seen in
    t = np.flatnonzero(cv)
    r_, ca, c_ = kabsch(w[ref, cluster], w[t][:, cluster])
    # the marker and the donors in the cluster's frame; then pca there, and back
    loc = np.full((n, keep.size, 3), np.nan)
    loc[t] = np.matmul(w[t][:, keep] - c_[:, None], r_) + ca  # x @ R: rotated back
    sub_vis = lvis[:, keep]
    loc[~sub_vis] = np.nan
    own = lvis[:, m].copy()
    own[gs:ge] = False
    long_gap = ge - gs >= LPCA_NESTED_S * rate
    lag = max(1, int(round(LPCA_LAG_S * rate))) if long_gap else 0
    out = []
    for count in donor_counts:
        k = min(count, donors.size)
        rows = own & sub_vis[:, 1:k + 1].all(axis=1)
        if k == 0 or rows.sum() < LPCA_MIN_TRAIN_S * rate:
            if not own.any():
                out.append((None, "lpca needs the marker seen with its donors outside the gap"))
                continue
            pred = np.broadcast_to(loc[own, 0].mean(axis=0), (n, 3))
        else:
            pred, reason = pca_reconstruct(loc[:, :k + 1], sub_vis[:, :k + 1], 0, gs, ge,
                                           donors=np.arange(1, k + 1), rows=rows,
                                           local=LPCA_LOCAL if long_gap else 0.0,
                                           chunk=max(1, int(LPCA_CHUNK_S * rate)))
            if pred is None:
                out.append((None, reason.replace("pca", "lpca", 1)))
                continue
        if not np.isfinite(pred[gs:ge]).all():
            out.append((None, "lpca: donors not visible throughout the gap"))
            continue
        back = np.full((n, 3), np.nan)
        back[t] = np.einsum("tij,tj->ti", r_, pred[t] - ca) + c_
        if lag:  # a long gap: the end differences fade inside
            fill = _bridge_pin(back, w, m, gs, ge, lag)
        else:
            fill = _pin(back, w, m, gs, ge)
        out.append((fill, None) if fill is not None else
                   (None, "lpca needs the marker visible next to the gap"))
    return out


#: for gaps of LPCA_NESTED_S (0.5 s) or more, lpca's regression is local
#: (``pca_reconstruct``'s ``local``) in chunks of LPCA_CHUNK_S seconds. Measured alone,
#: against one regression (geometric mean of the per-gap RMSE ratio at 0.5 / 1 / 2 s):
#: seven gait trials x 0.973 / 0.989 / 0.993 (width 1: 0.960 / 0.987 / 0.993; 0.5:
#: 0.961 / 1.000 / 1.005; 8: 0.992 / 0.996 / 0.998); ten other trials x 0.958 / 0.992
#: / 0.994 (width 1: 0.933 / 0.995 / 0.997). In auto (from 0.25 s then): seven trials
#: x 1.004 / 0.981 / 0.994 / 0.997 at 0.25 / 0.5 / 1 / 2 s, ten other trials x 0.986 /
#: 0.977 / 0.996 / 0.998; estimates within x2 at 0.25 s 87 -> 85 % and 84 -> 82 %,
#: hence from 0.5 s only
LPCA_LOCAL = 2.0
LPCA_CHUNK_S = 0.1
#: for gaps of at least LPCA_NESTED_S seconds, lpca averages the reconstructions with
#: the 3, 4, ... LPCA_MAX most rigid donors as the frame; shorter gaps use the 4 most rigid
LPCA_MAX = 5
LPCA_NESTED_S = 0.5
#: ... and over these numbers of pca donors (shorter gaps: 10). Measured on the seven
#: gait trials, against the nested clusters with 10 donors: median 3.20 -> 2.92 (0.5 s),
#: 4.10 -> 3.70 (1 s), 9.61 -> 8.63 mm (2 s), geometric mean of the per-gap RMSE x 0.92 /
#: 0.91 / 0.93, two thirds of the gaps better; on ten other trials x 0.88 / 0.94 / 0.95
LPCA_DONORS = (6, 10, 15)
#: ... for gaps of this many seconds or more (they triple lpca's cost; from 0.5 s, `auto`
#: on the 100 x 20,000 benchmark went over a minute)
LPCA_DONORS_S = 1.0


def _lpca_one(w, vis, m, gs, ge, rate):
    ranked = rigid_donors(w, vis, m, gs, ge, LPCA_MAX)
    if ranked.size < 3:
        return _no_cluster("lpca")
    fills, reason = [], None
    if ge - gs >= LPCA_NESTED_S * rate:
        sizes = range(3, ranked.size + 1)
        counts = LPCA_DONORS if ge - gs >= LPCA_DONORS_S * rate else (10,)
    else:
        sizes, counts = [min(4, ranked.size)], (10,)
    for k in sizes:
        for fill, why in _lpca_cluster(w, vis, m, gs, ge, ranked[:k], rate, counts):
            if fill is None:
                reason = reason or why
            else:
                fills.append(fill)
    if not fills:
        return None, reason
    return np.mean(fills, axis=0), None


def fill_lpca(points: np.ndarray, gaps: GapSet, *, rate: float = 100.0,
              labels: list[str] | None = None) -> FillerResult:
    """PCA reconstruction in the local frame of the marker's most rigid donors, pinned.

    The donors whose distances to the marker vary least (as in ``rigid``) define a
    moving frame (Kabsch fit per frame); every marker is expressed in it and ``pca``
    reconstructs the marker there. A rigid cluster makes the marker's local position
    nearly constant, so little training data is needed (``rigid``'s strength); what the
    cluster does not explain, the other markers' local motion does (``pca``'s). The
    result is the mean of the reconstructions with the 3, 4, ... ``LPCA_MAX`` (5) most
    rigid donors as the frame, for gaps of ``LPCA_NESTED_S`` (0.5 s) or more, each with
    6, 10 and 15 pca donors (``LPCA_DONORS``) from ``LPCA_DONORS_S`` (1 s), else 10;
    shorter gaps use the 4 most rigid and 10 donors. Measured on seven gait trials, the
    nested clusters have 5-10 % less error at 1-2 s than one cluster (none at 0.25 s),
    and the donor counts another 7-9 %.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapinterp.gaps import find_gaps
    >>> t = np.linspace(0, 2, 100)[:, None]
    >>> base = np.array([[0., 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]])
    >>> c, s = np.cos(t), np.sin(t); z = 0 * t
    >>> rot = np.stack([np.hstack([c, -s, z]), np.hstack([s, c, z]),
    ...                 np.hstack([z, z, 1 + z])], 1)
    >>> p = np.einsum("tij,mj->tmi", rot, base) + 3 * t[:, None]
    >>> truth = p[40:60, 4].copy(); p[40:60, 4] = np.nan
    >>> bool(np.allclose(fill_lpca(p, find_gaps(p), rate=50).values, truth))
    True
    """
    return _per_gap(points, gaps, rate, _lpca_one)


# --------------------------------------------------------------------------------------
# lpred


#: lpred learns from max(LPRED_HALF_S seconds, 8 gap lengths) on each side of the gap.
#: Measured in auto against 2 s (linpred's): per-gap error x 1.01 / 1.00 / 1.00 at
#: 0.05 / 0.1 / 0.25 s on the seven gait trials, x 1.01 / 0.95 / 1.02 on ten others;
#: the 100 x 20,000 benchmark 59.7 -> 49.0 s. (Within max(4 gaps, 0.5 s), as the other
#: multi-marker methods: x 1.08 / 1.07 / 1.36 on the seven.)
LPRED_HALF_S = 1.0


def lpred_bounds(n_frames: int, start: int, stop: int, rate: float) -> tuple[int, int]:
    """The frames ``[a, b)`` around a gap that ``lpred`` learns from."""
    half = int(max(LPRED_HALF_S * rate, 8 * (stop - start)))
    return max(0, start - half), min(n_frames, stop + half)


def _lpred_one(w, vis, m, gs, ge, rate, n_donors: int = 4):
    edge = _interior_only("lpred", gs, ge, w.shape[0])
    if edge:
        return edge
    best = rigid_donors(w, vis, m, gs, ge, n_donors)
    if best.size < 3:
        return _no_cluster("lpred")
    n = w.shape[0]
    seen = vis[:, best].all(axis=1)
    ref = next((r for r in (gs - 1, ge) if 0 <= r < n and seen[r] and vis[r, m]), None)
    if ref is None:
        return None, "lpred needs the marker and its donors visible next to the gap"
    t = np.flatnonzero(seen)
    rot, ca, cb = kabsch(w[ref, best], w[t][:, best])
    loc = np.full((n, 1, 3), np.nan)
    loc[t, 0] = np.einsum("tji,tj->ti", rot, w[t, m] - cb) + ca
    loc[~vis[:, m]] = np.nan
    res = fill_linpred(loc, GapSet(np.array([0]), np.array([gs]), np.array([ge]), n),
                       rate=rate)
    if res.reasons[0] is not None:
        return None, res.reasons[0].replace("linpred", "lpred", 1)
    at = np.searchsorted(t, np.arange(gs, ge))  # the donors are seen over the whole gap
    return np.einsum("tij,tj->ti", rot[at], np.asarray(res.values) - ca) + cb[at], None


def fill_lpred(points: np.ndarray, gaps: GapSet, *, rate: float = 100.0,
               labels: list[str] | None = None) -> FillerResult:
    """``linpred`` in the moving frame of the marker's most rigid donors.

    The 4 donors whose distances to the marker vary least (as ``rigid`` picks them)
    give a Kabsch frame per frame over :func:`lpred_bounds` (max(1 s, 8 gap lengths) on
    each side); the marker's coordinates in that frame are filled by
    :func:`~mocapinterp.interp._single.fill_linpred`, learned from the marker's own
    local trajectory there, and carried back with the donors' motion inside the gap.
    The cluster explains the segment's motion, which the gap's own neighbours cannot,
    and the learned predictor the slow drift of the marker on it (soft tissue), which
    a rigid fill cannot. Exact for a rigid cluster. Interior gaps only.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapinterp.gaps import find_gaps
    >>> t = np.linspace(0, 4, 400)[:, None]
    >>> base = np.array([[0., 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]])
    >>> c, s = np.cos(3 * t), np.sin(3 * t); z = 0 * t
    >>> rot = np.stack([np.hstack([c, -s, z]), np.hstack([s, c, z]),
    ...                 np.hstack([z, z, 1 + z])], 1)
    >>> p = np.einsum("tij,mj->tmi", rot, base) + 3 * t[:, None]
    >>> truth = p[200:215, 4].copy(); p[200:215, 4] = np.nan
    >>> bool(np.allclose(fill_lpred(p, find_gaps(p), rate=100).values, truth))
    True
    """
    return _per_gap(points, gaps, rate, _lpred_one, bounds=lpred_bounds)


# --------------------------------------------------------------------------------------
# xpred

#: ``xpred``'s donors: the XPRED_DONORS markers nearest to the gap's marker at its ends
#: among those visible over the gap and the marker's neighbours it reads
XPRED_DONORS = 3
#: the donors' samples it reads: the gap's frames and XPRED_PAD on each side
XPRED_PAD = 1
#: ridge on the donors' inputs, relative to their mean eigenvalue. Measured alone
#: against ``linpred`` (geometric mean of the per-gap RMSE ratio at 0.05 / 0.1 / 0.25 s,
#: seven gait trials, 30 per trial and length, seed 0): 0.001 x 1.04 / 0.93 (3 donors
#: over the whole window), 0.1 x 0.99 / 0.92 / 0.75, 0.3 x 0.99 / 0.94 / 0.75, 1 and 3
#: x 0.99 / 0.96-0.98
XPRED_RIDGE = 0.1
#: examples (each axis of each whole window) needed per weight; the ridge keeps the
#: donors' weights in check where there are few (with 4, as ``linpred`` needs: x 0.75
#: against ``linpred`` at 0.25 s, where 2 gives x 0.73)
XPRED_EXAMPLES = 2


def _xpred_one(w, vis, m, gs, ge, rate):
    n, length = w.shape[0], ge - gs
    edge = _interior_only("xpred", gs, ge, n)
    if edge:
        return edge
    before, after = side_run(~missing3(w[:, m]), gs, ge, LINPRED_SIDE)
    k = min(before.size, after.size)
    if k >= LINPRED_MIN_SIDE:
        span = 2 * k + length
        cand = (~missing3(w[gs - k:ge + k])).all(axis=0)
        cand[m] = False
        idx = np.flatnonzero(cand)
        if idx.size > 1:  # nearest first: the farthest are dropped first
            d = norm3(w[gs - 1, idx] - w[gs - 1, m]) + norm3(w[ge, idx] - w[ge, m])
            idx = idx[np.argsort(d, kind="stable")[:XPRED_DONORS]]
        pad = XPRED_PAD
        # as many donors as the window shows whole examples for (XPRED_EXAMPLES per
        # weight, three axes an example each)
        seen = ~missing3(w[:, np.concatenate([[m], idx])])
        for n_d in range(idx.size, 0, -1):
            cols = np.concatenate([[m], idx[:n_d]])
            pos = whole_windows(np.concatenate([[0], np.cumsum(seen[:, :n_d + 1].all(axis=1))]),
                                span)
            if 3 * pos.size >= XPRED_EXAMPLES * (2 * k + n_d * (length + 2 * pad)):
                break
        else:
            cols = None
        if cols is not None:
            # the examples and, last, the gap itself (whose marker samples inside are
            # not read): the marker's k + k outer samples, the donors' inner ones, each
            # relative to the mean of its two samples next to the middle; rows are
            # (window, axis)
            sub = w[:, cols]
            fr = np.concatenate([pos, [gs - k]])[:, None] + np.arange(span)
            # (np.take: 3-4 x faster than fancy indexing for these index arrays)
            zm = np.take(sub[:, 0], fr, axis=0)  # P x span x 3
            # P x (L + 2 pad) x D x 3
            zd = np.take(sub[:, 1:], fr[:, k - pad:k + length + pad], axis=0)
            zm = zm - 0.5 * (zm[:, k - 1] + zm[:, k + length])[:, None]
            zd = zd - 0.5 * (zd[:, pad - 1] + zd[:, pad + length])[:, None]
            rows = zm.shape[0] * 3
            x = np.concatenate([
                np.concatenate([zm[:, :k], zm[:, k + length:]], axis=1).transpose(0, 2, 1)
                .reshape(rows, 2 * k),
                zd.transpose(0, 3, 2, 1).reshape(rows, -1)], axis=1)
            y = zm[:-1, k:k + length].transpose(0, 2, 1).reshape(rows - 3, length)
            r0 = 0.5 * (w[gs - 1, m] + w[ge, m])
            wts = learn_weights(x[:-3], y, x[-3:], own=2 * k, ridge=XPRED_RIDGE)
            return (x[-3:] @ wts).T + r0, None
    # no donor set to learn from: the marker's own linear predictor
    res = fill_linpred(w[:, m:m + 1], GapSet(np.array([0]), np.array([gs]), np.array([ge]), n),
                       rate=rate)
    if res.reasons[0] is not None:
        return None, res.reasons[0].replace("linpred", "xpred", 1)
    return np.asarray(res.values), None


def fill_xpred(points: np.ndarray, gaps: GapSet, *, rate: float = 100.0,
               labels: list[str] | None = None) -> FillerResult:
    """``linpred`` that also reads the nearest markers inside the gap.

    For a gap of ``L`` frames with ``k`` (up to 8) valid samples on each side, the 3
    markers nearest to the gap's marker at its ends, among those visible over the gap
    and those ``k + k`` neighbours, are *donors*. Every stretch of ``2k + L`` frames
    within ``linpred``'s window (:func:`~mocapinterp.interp._single.linpred_bounds`)
    where the marker and its donors are all seen is an example: its inputs are the
    marker's ``k + k`` outer samples and the donors' samples over the middle ``L``
    frames and one on each side, its targets the marker's middle ``L``; each axis is an
    example, each trajectory is taken relative to the mean of its two samples next to
    the middle, and each example is weighted by its likeness to the gap, as in
    :func:`~mocapinterp.interp._single.fill_linpred`. The donors' inputs carry a ridge
    (``XPRED_RIDGE``), so they count as far as they explain what the marker's own
    neighbours do not: the motion the neighbours share with the marker (its segment's,
    the whole body's), not their own noise. With fewer examples than 2 per weight
    (``XPRED_EXAMPLES``) it takes fewer donors, and with none it is ``linpred``.
    Interior gaps only. A method for short gaps: from 0.5 s its fills can be far off
    (see ``docs/methods.md``), and ``auto`` does not try it there.

    A straight constant-speed line (of the marker and its donors) is reproduced
    exactly, as by ``linpred``.

    Examples
    --------
    Four markers share a random walk (a body's jolts) and each adds a slow motion of its
    own; the walk inside a gap is what the marker's own neighbours cannot tell:

    >>> import numpy as np
    >>> from mocapinterp.gaps import find_gaps
    >>> from mocapinterp.interp._single import fill_linpred
    >>> rng = np.random.default_rng(0)
    >>> t = np.arange(800.0)[:, None]
    >>> walk = np.cumsum(rng.normal(0, 2.0, (800, 3)), axis=0)
    >>> p = np.stack([np.hstack([50 * np.sin(t / (40 + 9 * j)), 40 * np.cos(t / 60), 2 * t])
    ...               + walk + 100 * j for j in range(4)], 1)
    >>> truth = p[400:406, 0].copy(); p[400:406, 0] = np.nan
    >>> gaps = find_gaps(p)
    >>> err_x = np.abs(fill_xpred(p, gaps, rate=100).values - truth).max()
    >>> err_l = np.abs(fill_linpred(p, gaps, rate=100).values - truth).max()
    >>> bool(err_x < 0.25 * err_l)
    True
    """
    return _per_gap(points, gaps, rate, _xpred_one, bounds=linpred_bounds, subset=False)


MULTI_METHODS = {
    "rigid": (fill_rigid, "rigid-body fill from the donors with the most constant distances"),
    "pattern": (fill_pattern, "shape of the most similar donor marker, pinned to the ends"),
    "pca": (fill_pca, "low-rank (PCA) reconstruction from nearby markers, pinned to the ends"),
    "lpca": (fill_lpca, "pca in the moving frame of the marker's most rigid donors, pinned"),
    "lpred": (fill_lpred, "linpred in the moving frame of the marker's most rigid donors"),
    "xpred": (fill_xpred, "linpred that also reads the nearest markers inside the gap"),
}
