"""``lpred`` and ``xpred``: ``linpred``'s learned linear predictor in the moving frame of
the marker's most rigid donors, and with the nearest markers' samples inside the gap as
further inputs. Interior gaps only.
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
    shrink_prior,
    side_run,
    whole_windows,
)
from ._common import (
    _interior_only,
    _no_cluster,
    _per_gap,
)
from ._donors import (
    rigid_donors,
)
from ._kabsch import kabsch, norm3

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
#: with more than XPRED_THIN_ABOVE whole windows to learn from, every second one is
#: taken: neighbouring windows overlap in all but one frame, and the learning's time
#: grows with their number. Measured in auto (twenty-second session, 0.05 / 0.1 s):
#: BKINtechnologies (1000 Hz, ~4,000 windows) 35 % less time, fills x 0.992 / 0.970;
#: seven gait trials (seeds 0-4) x 1.0015, fourteen others (seeds 1-4) x 0.9986. At
#: 200 (which halves 100 Hz windows too): 1-4 frames x 1.015 / 1.022
XPRED_THIN_ABOVE = 400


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
            if pos.size > XPRED_THIN_ABOVE:
                pos = pos[::2]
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
            wts = learn_weights(x[:-3], y, x[-3:], own=2 * k, ridge=XPRED_RIDGE,
                                prior=shrink_prior(k, length, rate))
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
    :func:`~mocapinterp.interp._single.fill_linpred` (from more than 400 such
    stretches, every second one: ``XPRED_THIN_ABOVE``). The donors' inputs carry a ridge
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
