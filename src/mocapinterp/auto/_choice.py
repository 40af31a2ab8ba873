"""Steps 5-7 of ``auto``: the plausibility bound of long fills (5), the choice among the
validated candidates, an incumbent that a challenger must clearly beat (6), and the
blends of short gaps (7: ``blend_weights``; ``used_parts`` reads what was used)."""

from __future__ import annotations

import numpy as np

from ..multi._donors import distance_spread, rigid_donors, window_bounds
from . import _params as P
from ._common import _Cases, _Gap, _real_fills, _rmse, _Setting, _Validation


def _plausibility(st: _Setting, gap: _Gap, names: list[str], score: np.ndarray,
                  val: _Validation) -> np.ndarray:
    """Step 5: each validated choice's lower bound on its error from its fill of the real
    gap against the marker's distances to its most rigid donors (0 where unknown)."""
    bound = np.zeros(len(names))
    ref = _distance_reference(st.points, st.valid, gap.marker, gap.start, gap.stop, st.rate)
    for c_i, nm in enumerate(names):
        if not np.isfinite(score[c_i]) or ref is None:
            continue
        vals = _real_fills(nm.split("+"), val.real, st.funcs, st.points, gap.one, st.rate,
                           st.labels, val.fails)
        if vals is not None:
            bound[c_i] = _distance_bound(ref, np.mean(vals, axis=0))
    return bound


def _distance_reference(points, valid_all, m, s, e, rate):
    """The gap's frames of the marker's (up to five) most rigid donors, and the mean and
    spread of the marker's distance to each where both are seen near the gap."""
    n = points.shape[0]
    a, b = window_bounds(n, s, e, rate)
    w, vis = points[a:b], valid_all[a:b]
    ranked = rigid_donors(w, vis, m, s - a, e - a, 5)
    if ranked.size == 0:
        return None
    both = vis[:, m][:, None] & vis[:, ranked]
    both[s - a:e - a] = False
    mean, sd, _cnt = distance_spread(w, m, ranked, both)
    rigid = sd <= P.PLAUSIBLE_REL * mean
    if not rigid.any():
        return None
    return w[s - a:e - a][:, ranked[rigid]], mean[rigid], sd[rigid]


def _distance_bound(ref, fill: np.ndarray) -> float:
    """A lower bound on a fill's RMSE from how far it moves the marker's distances to its
    rigid donors beyond their observed spread: a distance cannot change by more than the
    point moves, so the RMS change beyond the spread is at most the fill's RMSE (times
    ``PLAUSIBLE_FACTOR``, 1)."""
    donors, mean, sd = ref
    d = np.linalg.norm(fill[:, None, :] - donors, axis=2)
    excess = float(np.mean((d - mean) ** 2) - np.mean(sd**2))
    return float(np.sqrt(P.PLAUSIBLE_FACTOR**2 * max(excess, 0.0)))


def _select(score: np.ndarray, per_gap: list[np.ndarray], tolerance: float, wins: float) -> int:
    """Index of the chosen candidate: the first finite one in order of preference (the
    incumbent) unless another is better by more than ``tolerance`` on average *and*
    better on at least ``wins`` of the validation gaps (the best-scoring such one)."""
    finite = np.flatnonzero(np.isfinite(score))
    if finite.size == 0:
        return int(np.argmin(score))
    inc = int(finite[0])
    best, best_score = inc, score[inc]
    for c in finite[1:]:
        c = int(c)
        if (score[c] < score[inc] * (1 - tolerance) and score[c] < best_score
                and np.mean(per_gap[c] < per_gap[inc]) >= wins):
            best, best_score = c, score[c]
    return best


def _weak(gap: _Gap, cs: _Cases) -> bool:
    """Weak evidence: fewer than WEAK_BELOW cases of the real gap's length (the marker's
    own same-length gaps and the siblings)."""
    return (cs.n_own if cs.vlen == gap.length else 0) + len(cs.sib) < P.WEAK_BELOW


def _training_share(valid_m: np.ndarray, start: int, stop: int, starts: np.ndarray,
                    vlen: int, rate: float) -> float:
    """How much of the marker a multi-marker fill could learn from around the least
    favoured validation gap, as a share of what it has around the real gap ``[start,
    stop)``: visible frames of the marker in each gap's window (``window_bounds``)."""
    n = valid_m.size
    a, b = window_bounds(n, start, stop, rate)
    real = int(valid_m[a:b].sum())
    least = real
    for sv in starts:
        sv = int(sv)
        a, b = window_bounds(n, sv, sv + vlen, rate)
        v = valid_m[a:b].copy()
        v[sv - a:sv - a + vlen] = False
        least = min(least, int(v.sum()))
    return least / max(real, 1)


def _choose(st: _Setting, gap: _Gap, cs: _Cases, score: np.ndarray,
            per_gap: list[np.ndarray]) -> tuple[int, bool]:
    """Step 6: the chosen choice's index, and whether it is the prior (the first
    candidate kept outright: a long gap on weak or unrepresentative evidence)."""
    weak = _weak(gap, cs)
    # the prior is the first candidate in order of preference (lpca, the strongest
    # long-gap method where the marker has a rigid cluster); one that comes first only
    # because those before it could not fill has no such record (BKINtechnologies' two
    # hands: pca, with the other hand as its one donor, was kept at 1 s, 260 mm off
    # where linear is 1.6 mm)
    first = np.flatnonzero(np.isfinite(score))
    if (gap.length >= round(P.LONG_S * st.rate) and first.size and first[0] == 0
            and (weak or (len(cs.sib) == 0 and _training_share(
                st.valid[:, gap.marker], gap.start, gap.stop, cs.starts, cs.vlen, st.rate)
                < P.REPRESENTATIVE))):
        # the validation gaps are shorter, fewer than WEAK_BELOW, or have less of the
        # marker around them to learn from than the real gap: keep the prior; measured,
        # the validation's challengers lose to it more often than not there
        return _select(score, per_gap, np.inf, 1.0), True
    if weak:
        # a challenger must beat the incumbent on every validation gap and by WEAK_TOL
        return _select(score, per_gap, P.WEAK_TOL, 1.0), False
    short = gap.kind == "interior" and gap.length < round(P.INCUMBENT_FROM_S * st.rate)
    return _select(score, per_gap, 0.0 if short else st.tolerance, st.wins), False


def used_parts(used: str) -> list[str]:
    """The methods behind a ``used`` name: one method, the average of two (``"a+b"``) or a
    blend (``"blend:a+b+c"``).

    Examples
    --------
    >>> used_parts("lpca"), used_parts("gcv+xpred"), used_parts("blend:xpred+lpred+gcv")
    (['lpca'], ['gcv', 'xpred'], ['xpred', 'lpred', 'gcv'])
    """
    return used.removeprefix(P.BLEND_PREFIX).split("+")


def blend_weights(score: np.ndarray, power: float = P.BLEND_POWER,
                  least: float = P.BLEND_MIN) -> np.ndarray:
    """Weights of a blend from the candidates' validation scores (inf: not validated):
    ``(best / score) ** power``, normalised, those under ``least`` dropped (and the rest
    normalised again). Candidates with a score of 0 share the weight when the best is 0.

    Examples
    --------
    >>> import numpy as np
    >>> np.round(blend_weights(np.array([1.0, 1.1, 3.0, np.inf])), 3).tolist()
    [0.594, 0.406, 0.0, 0.0]
    >>> blend_weights(np.array([0.0, 0.0, 2.0])).tolist()
    [0.5, 0.5, 0.0]
    """
    score = np.asarray(score, dtype=float)
    ok = np.isfinite(score)
    w = np.zeros(score.shape)
    if not ok.any():
        return w
    best = float(score[ok].min())
    if best <= 0.0:
        w[ok & (score <= 0.0)] = 1.0
    else:
        w[ok] = (best / score[ok]) ** power
        w /= w.sum()
        w[w < least] = 0.0
    return w / w.sum()


def _blended(length: int, rate: float) -> bool:
    """Whether a gap of ``length`` frames is in the blends' range (``BLEND``)."""
    return P.BLEND and round(P.BLEND_FROM_S * rate) <= length < round(P.BLEND_BELOW_S * rate)


def _mix(weights, fills: list[np.ndarray]) -> np.ndarray:
    """The blend of ``fills`` with ``weights``."""
    return sum(wt * f for wt, f in zip(weights, fills, strict=True))


def _blend(st: _Setting, gap: _Gap, cs: _Cases, val: _Validation, score: np.ndarray):
    """A short gap's blend of its validated candidates (``BLEND``): (names, weights, the
    fills of the real gap), or None where it does not apply (one candidate, or none
    that fills the real gap: the usual choice is then made)."""
    sc = np.array(score[:len(val.cset)], dtype=float)
    fills = {}
    while True:  # each round leaves out at least one candidate, or returns
        w = blend_weights(sc)
        members = [int(c) for c in np.argsort(-w, kind="stable") if w[c] > 0]
        if len(members) < 2:
            return None
        for c in members:
            if c not in fills:
                got = _real_fills([val.cset[c]], val.real, st.funcs, st.points, gap.one,
                                  st.rate, st.labels, val.fails)
                fills[c] = None if got is None else got[0]
        failed = [c for c in members if fills[c] is None]
        if not failed:
            return ([val.cset[c] for c in members], w[members],
                    [fills[c] for c in members])
        sc[failed] = np.inf  # without those that cannot fill the real gap


def _blend_case_errors(val: _Validation, cs: _Cases, length: int, parts: list[str],
                       weights: np.ndarray) -> np.ndarray:
    """The blend's error on every validation case (scaled to the real length as the
    pairs' are, where the cases are shorter)."""
    idx = [val.cset.index(p_) for p_ in parts]
    n = len(cs.cases)
    if P.BLEND_LOO and n > 2:
        # each case's blend weighted by the other cases' errors (out of sample), over the
        # blend's parts (those the fill keeps)
        errs = val.errs[:, idx]
        e = np.empty(n)
        for j in range(n):
            wj = blend_weights(np.delete(errs, j, axis=0).mean(axis=0), least=0.0)
            e[j] = _rmse(_mix(wj, [val.fills[j][c] for c in idx]), val.truths[j])
    else:
        e = np.array([_rmse(_mix(weights, [val.fills[j][c] for c in idx]), val.truths[j])
                      for j in range(n)])
    if cs.vlen < length:
        e[:cs.n_own] = e[:cs.n_own] * max(val.grow[c] for c in idx)
    return e
