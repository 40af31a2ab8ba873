"""``pca`` (low-rank reconstruction across nearby markers, pinned) and ``lpca`` (``pca``
in the moving frame of the marker's most rigid donors).
"""

from __future__ import annotations

import numpy as np

from ..gaps import GapSet
from ..interp._single import (
    FillerResult,
    median0,
    similarity_weights,
)
from ._common import (
    _bridge_pin,
    _no_cluster,
    _per_gap,
    _pin,
)
from ._donors import (
    marker_distances,
    nearest_donors,
    rigid_donors,
)
from ._kabsch import kabsch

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
        # every chunk's weighted regression at once (chunks x training frames weights,
        # one batched solve)
        starts = np.arange(0, q.size, chunk)
        which = np.arange(q.size) // chunk
        centre = (np.add.reduceat(scores[q], starts, axis=0)
                  / np.diff(np.append(starts, q.size))[:, None])  # chunks x k
        d2 = ((sc_tr[None] - centre[:, None]) ** 2).sum(axis=2)  # chunks x frames
        sw = similarity_weights(d2, local)
        awt = np.swapaxes(a[None] * sw[:, :, None], 1, 2)  # chunks x (k + 1) x frames
        lhs = awt @ a + reg[None] * sw.sum(axis=1)[:, None, None]
        c_local = np.linalg.solve(lhs, awt @ yr[tr])  # chunks x (k + 1) x 3
        pred_use[q] = np.einsum("qi,qij->qj", full[q], c_local[which]) + cen[q]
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


def _lpca_cluster(w, vis, m, gs, ge, cluster, rate, donor_counts=(10,), dist=None):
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
                                   max_donors=max(donor_counts), dist=dist)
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
    dist = marker_distances(w, m)  # for both donor choices, and every cluster size
    ranked = rigid_donors(w, vis, m, gs, ge, LPCA_MAX, dist=dist)
    if ranked.size < 3:
        return _no_cluster("lpca")
    fills, reason = [], None
    if ge - gs >= LPCA_NESTED_S * rate:
        sizes = range(3, ranked.size + 1)
        counts = LPCA_DONORS if ge - gs >= LPCA_DONORS_S * rate else (10,)
    else:
        sizes, counts = [min(4, ranked.size)], (10,)
    for k in sizes:
        for fill, why in _lpca_cluster(w, vis, m, gs, ge, ranked[:k], rate, counts, dist):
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
