"""``auto``: choose the fill method per gap by self-validation, and estimate the fill's error.

For each gap of length ``L`` of marker ``m``:

1. Up to ``K`` (default 5) *validation gaps* of the same length are placed in ``m``'s
   own valid data, as near the real gap as possible, not overlapping each other, each
   with as many valid samples on both sides as the real gap has (``matched_margin``:
   3 to 8), and only on samples that were measured (``measured``: residual above 0
   when the data come through ``fill``), not interpolated by another tool. Gaps under
   ``SIMILAR_BELOW_S`` (0.25 s) take, instead of the nearest, the candidates within
   ``SIMILAR_SPAN_S`` (2 s) whose neighbours move most as the real gap's do.
2. Each validation gap is reproduced honestly: ``m`` is hidden there, and so is every
   other marker that is missing during the real gap (frame by frame, the same
   pattern), so multi-marker methods cannot use donors the real gap lacks. A leading
   or trailing real gap is validated on a leading or trailing validation gap (the data
   is cut at its start or end).
3. *Siblings* (for gaps of ``SIBLINGS_S``, 0.5 s, or more, and whenever the marker's
   own validation gaps are fewer than three or shorter than ``L``): up to three other
   markers, the nearest to ``m`` at the gap's ends and visible over the gap, are hidden
   over the real gap's own frames. These cases have exactly the real gap's window,
   training frames and missing markers, which same-marker gaps elsewhere in a short
   trial do not. For gaps of 0.5 s or more each candidate's sibling cases have the
   marker itself filled by that candidate's fill of the real gap, as the real fill has
   the sibling (its nearest neighbour) as a donor. A measured marker is only validated
   on measured siblings: points that are exactly rigid with two or more others
   (segment axes, joint centres stored as points) are skipped.
4. Every candidate method fills every validation case (*racing*: after two cases only
   the four best so far, and the incumbent unless it is hopeless on a short gap, go
   on; on a gap to be blended, none over ``BLEND_RACE``, 2.5, times the leader's mean
   error); the errors against the hidden
   truth are known. Averages of the best three candidates, two at a time, are also
   scored (from the same validation fills, so nothing unvalidated is ever chosen).
5. For gaps of ``PLAUSIBLE_S`` (0.5 s) or more, every validated candidate also fills
   the real gap, and the fill is checked against the marker's distances to those of
   its (up to five) most rigid donors whose distance to it varies by at most 1 % near
   the gap: the RMS by which it moves those distances beyond their
   spread seen near the gap is a lower bound on its error (a distance cannot change by
   more than the point moves), so each validation error of that candidate is raised to
   at least this bound for the choice. A fill perfect on the validation cases but
   wrong on the real gap is caught here. The estimate stays the validation's.
6. Selection guards against noise: the first candidate in order of preference
   (``CANDIDATES``: lpca, pca, rigid, pattern, lpred, xpred, gcv, hermite, spline,
   linear; each over the gap lengths in ``LENGTHS``: below 0.25 s without pca, rigid
   and pattern, below 0.1 s without lpred, from 0.5 s without xpred and lpred, which
   are validated on cases as wide as they learn from) is kept unless
   another has a mean
   validation RMSE lower by more than ``tolerance`` (10 %) and is better on at least
   ``wins`` (60 %) of the cases; with weak evidence (fewer than three cases of the
   real length) it must be better by 30 % and on every one. A long gap (``LONG_S``,
   0.5 s, or more) on weak evidence, or, without siblings, on unrepresentative
   evidence (a validation gap has less than ``REPRESENTATIVE``, 80 %, of the real
   gap's training frames), keeps the first candidate outright, if that is the first
   in order of preference (lpca: the marker has a rigid cluster). Without one, a
   sibling case that gave some candidate its own truth back (``ECHO_REL``) is left
   out of the choice and the estimate.
   The chosen candidate fills the real gap; its estimated RMSE is the median of its
   validation RMSEs (times ``CALIBRATION``, 1.0).
7. An interior gap from ``BLEND_FROM_S`` (0.1 s) to under ``BLEND_BELOW_S`` (0.5 s),
   validated on three or more cases of its length, is filled instead by a *blend* of
   the validated candidates, each weighted by (the best mean validation RMSE / its
   own) ** 4, those under 5 % of the weight left out (``blend_weights``): where the
   candidates' validation errors differ by little more than their noise, choosing one
   carries that noise into the fill. ``used`` names the parts, heaviest first
   (``"blend:xpred+lpca+gcv"``; see ``used_parts``), ``estimate_how`` their weights;
   the estimate is the median of the blend's own validation errors, each case's blend
   weighted by the other cases' errors.

When there is no room for a same-length validation gap, shorter ones are tried, and
their errors are scaled up to the real length by how each kind of method's error
typically grows (single-marker ~ L^2, multi-marker ~ L^0.25); the estimate says so.
Own validation gaps under half the real length are dropped when siblings exist. With
no room at all, and no sibling, the gap is left unfilled, with the reason. Leading
and trailing gaps only ever get multi-marker candidates.

With many gaps (200 or more) the work is split between processes, one per core by
default (``jobs``; one process when called inside a pool worker). Every fill runs with
one BLAS thread, so the numbers do not depend on ``jobs``.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field

import numpy as np

from ._blas import one_blas_thread, workers
from ._validate import check_int
from .gaps import Gap, GapSet, missing3
from .interp._single import SINGLE_METHODS, FillerResult, linpred_bounds, side_run
from .multi import MULTI_METHODS
from .multi._common import INTERIOR_ONLY
from .multi._donors import computed_points, nearest_candidates

__all__ = ["CANDIDATES", "CALIBRATION", "blend_weights", "fill_auto", "matched_margin",
           "sibling_markers", "used_parts", "validation_starts"]

#: candidate methods, in order of preference on ties
CANDIDATES = ("lpca", "pca", "rigid", "pattern", "lpred", "xpred", "gcv", "hermite",
              "spline", "linear")
#: multiplies the validation RMSE (picking the best of several candidates on the same
#: validation gaps could make it optimistic; measured, it is not: 1.0)
CALIBRATION = 1.0
_MARGIN = 3
#: a validation gap gets as many valid samples on each side as the real gap has, up to
#: MATCH_MARGIN (``linpred`` reads 8; see ``matched_margin``): with only _MARGIN, the
#: nearest validation gaps gave ``linpred`` 3 neighbours where the real gap gave it 8,
#: and its estimates ran high (median estimate / actual 1.34 at 0.05 s where it was
#: chosen). Measured at 0.05 / 0.1 / 0.25 s, against _MARGIN only: seven gait trials
#: over five seeds, fills x 1.03 / 1.01 / 0.97 (geometric mean of per-gap ratios),
#: estimates within x2 -1 / 0 / +1 points; ten other trials over four seeds, fills
#: x 0.95 / 0.92 / 1.01, estimates +6 / +5 / +2 points
MATCH_MARGIN = 8
WEAK_BELOW = 3
WEAK_TOL = 0.3
#: gaps of at least this many seconds are "long": on weak or unrepresentative
#: validation evidence they keep the first candidate (lpca)
LONG_S = 0.5
#: a long gap's validation is representative when every validation gap has at least
#: this share of the real gap's training frames (the marker visible in the fill's window)
REPRESENTATIVE = 0.8
#: gaps of at least this many seconds are also validated on sibling markers (and any
#: gap whose own validation is weak)
SIBLINGS_S = 0.5
#: the gap lengths (seconds, [from, until); None: no bound) for which a candidate is
#: tried, unless the candidates are given. Below 0.25 s ``lpca`` does what ``pca`` and
#: ``rigid`` do and ``pattern`` is rarely chosen: leaving them out costs nothing at
#: 0.05-0.1 s on the seven gait trials (median 0.65 / 1.25 mm without, 0.65 / 1.35 with
#: all). From 0.5 s ``linpred`` was never chosen (fills identical with and without it
#: at 0.5, 1 and 2 s) and its validation windows (8 gap lengths on each side) cost the
#: most there; ``lpred`` was measured below 0.5 s only. Below 0.1 s ``lpred`` gained
#: 3 % per gap on the seven gait trials (8 % on ten others) and cost the most on the
#: 100 x 20,000 benchmark (49.0 -> 29.8 s without it). ``xpred`` (``linpred`` with the
#: nearest markers' samples in the gap as inputs; without donors it is ``linpred``)
#: took ``linpred``'s place and lengths in the ninth session: see ``docs/history.md``.
LENGTHS = {"pca": (0.25, None), "rigid": (0.25, None), "pattern": (0.25, None),
           "lpred": (0.1, LONG_S), "linpred": (None, LONG_S), "xpred": (None, LONG_S)}
#: candidates validated over the wider span they learn from (``_wide_case``): on the
#: marker's own trajectory alone, or (``lpred``, ``xpred``) with its nearest possible
#: donors
WIDE = ("linpred", "lpred", "xpred")
_WIDE_DONORS = ("lpred", "xpred")
#: racing: after RACE_AFTER validation cases only the RACE_KEEP candidates with the lowest
#: mean error so far (and the incumbent, the first in order of preference) go on
RACE_AFTER = 2
RACE_KEEP = 4
#: The incumbent goes on even outside the RACE_KEEP best, except below LONG_S when its
#: mean error is RACE_DROP times the leader's and it is worse on every case so far.
#: Measured on the seven gait trials (seeds 0, 1) at 0.05 / 0.1 / 0.25 s against
#: keeping it: per-gap error x 0.990 / 1.004 / 0.997 (noise); 7 % less time on the
#: benchmark's gaps
RACE_DROP = 2.0
_ESTIMATORS = {
    "rms": lambda e: float(np.sqrt(np.mean(e**2))),
    "mean": lambda e: float(np.mean(e)),
    "median": lambda e: float(np.median(e)),
    "geomean": lambda e: float(np.exp(np.mean(np.log(np.maximum(e, 1e-12))))),
}
#: how the chosen method's validation RMSEs become the estimate
ESTIMATOR = "median"


def _funcs() -> dict:
    out = {k: v[0] for k, v in SINGLE_METHODS.items()}
    out.update({k: v[0] for k, v in MULTI_METHODS.items()})
    return out


def validation_starts(valid: np.ndarray, start: int, stop: int, k: int, *,
                      length: int | None = None, margin: int = _MARGIN,
                      like: np.ndarray | None = None, span: int = 0) -> np.ndarray:
    """Starts of up to ``k`` validation gaps near the gap ``[start, stop)`` of one marker.

    ``valid`` is the marker's visibility. A validation gap of ``length`` frames (default:
    the gap's) needs ``margin`` valid samples on each side; the chosen ones do not
    overlap each other (or the real gap) and are the nearest to the real gap.

    With ``like`` (the marker's positions, frames x 3, its ``margin`` samples on each
    side of the real gap valid) the candidates within ``span`` frames of the real gap
    (or, if fewer than ``k`` are, the ``max(20 k, 50)`` nearest) are taken in order of
    how much their neighbours look like the real gap's: the ``margin`` samples on each
    side, relative to the mean of the two next to the gap (``linpred``'s inputs),
    nearest in the sum of squares first.

    Examples
    --------
    >>> import numpy as np
    >>> v = np.ones(60, bool); v[30:35] = False
    >>> validation_starts(v, 30, 35, 3).tolist()
    [22, 38, 17]
    >>> y = np.zeros((60, 3)); y[:, 0] = np.abs(np.arange(60) - 40.0)  # a turn at 40
    >>> validation_starts(v, 30, 35, 3, like=y, span=30).tolist()  # not 38: at the turn
    [22, 17, 12]
    """
    n = valid.size
    length = int(stop - start if length is None else length)
    if length + 2 * margin > n:
        return np.zeros(0, np.int64)
    args = (valid, start, stop, k, length, margin, like, span)
    # first only near the gap (the whole trajectory is long; the picks are near): exact
    # when every candidate the choice looked at is nearer than what the search covered
    reach = max(2 * span, _STARTS_REACH) + length + 2 * margin
    lo, hi = max(0, start - reach), min(n, stop + reach)
    if lo > 0 or hi < n:
        picked = _starts_within(*args, lo, hi)
        if picked is not None:
            return picked
    return _starts_within(*args, 0, n)


#: frames on each side of a gap that ``validation_starts`` searches first
_STARTS_REACH = 600


def _starts_within(valid, start, stop, k, length, margin, like, span, lo, hi):
    """``validation_starts`` over the candidates inside frames ``[lo, hi)``, or None if
    the result could differ from a search of the whole trajectory."""
    n = valid.size
    width = length + 2 * margin
    everything = lo == 0 and hi == n  # the whole search itself
    # candidates at most this far from the gap are all inside [lo, hi)
    complete = min(start - lo - width if lo > 0 else np.inf,
                   hi - stop - width if hi < n else np.inf)
    c = np.concatenate([[0], np.cumsum(valid[lo:hi].astype(np.int64))])
    ok = np.flatnonzero((c[width:] - c[:-width]) == width) + margin + lo
    if ok.size == 0:
        return ok if everything else None
    dist = np.where(ok < start, start - (ok + length), ok - stop)
    order = np.argsort(dist, kind="stable")
    if (like is not None and start >= margin and stop + margin <= n
            and valid[start - margin:start].all() and valid[stop:stop + margin].all()):
        if span > complete:
            return None
        inside = order[dist[order] <= span]
        if inside.size >= k:
            pool = inside
        else:
            pool = order[: max(20 * k, 50)]
            if (pool.size < max(20 * k, 50) and not everything) or dist[pool[-1]] > complete:
                return None
        sides = np.concatenate([np.arange(-margin, 0), np.arange(length, length + margin)])

        near = np.ascontiguousarray(like[lo:hi])  # (np.take copies a strided array whole)

        def neighbours(at: np.ndarray) -> np.ndarray:
            at = at - lo
            ref = 0.5 * (near[at - 1] + near[at + length])
            return (np.take(near, at[:, None] + sides, axis=0) - ref[:, None]).reshape(at.size, -1)

        d2 = ((neighbours(ok[pool]) - neighbours(np.array([start]))) ** 2).sum(axis=1)
        order = pool[np.argsort(d2, kind="stable")]
        whole = True  # the pool is the whole search's
    else:
        cap = max(50 * k, 200)
        order = order[:cap]
        whole = order.size == cap or everything
    picked: list[int] = []
    for idx in order:
        s = int(ok[idx])
        if all(abs(s - p) >= length for p in picked):
            picked.append(s)
            if len(picked) == k:
                break
    if not whole:
        # the whole search could have more candidates after these: the same picks only
        # if k were found among candidates it would have ranked first
        if len(picked) < k or dist[idx] > complete:
            return None
    elif like is None and dist[order[-1] if len(picked) < k else idx] > complete:
        return None
    return np.array(picked, np.int64)


def matched_margin(valid: np.ndarray, start: int, stop: int) -> int:
    """Valid samples a validation gap needs on each side: as many as the real gap
    ``[start, stop)`` has on its poorer side, from ``_MARGIN`` (3) up to ``MATCH_MARGIN``
    (8), so that a method reading k samples on each side is not judged on validation
    gaps that give it fewer than the real gap will (edge gaps: ``_MARGIN``).

    Examples
    --------
    >>> import numpy as np
    >>> v = np.ones(100, bool); v[50:55] = False
    >>> matched_margin(v, 50, 55), matched_margin(v, 0, 10)
    (8, 3)
    >>> v[45] = False  # four valid samples before the gap
    >>> matched_margin(v, 50, 55)
    4
    """
    if start == 0 or stop == valid.size:
        return _MARGIN
    before, after = side_run(valid, start, stop, MATCH_MARGIN)
    return int(min(max(min(before.size, after.size), _MARGIN), max(MATCH_MARGIN, _MARGIN)))


#: gaps shorter than SIMILAR_BELOW_S seconds are validated where the marker moves as it
#: does next to the real gap (``validation_starts``' ``like``): among the candidates
#: within SIMILAR_SPAN_S seconds, those whose neighbours (as ``linpred`` reads them) are
#: nearest to the real gap's. Measured against the nearest candidates (seventh
#: session; geometric mean of the per-gap RMSE ratio, estimates within x2): seven gait
#: trials, seeds 0 and 1, at 0.05 / 0.1 / 0.25 s x 0.982 / 0.980 / 1.003, 76.7 -> 79.3,
#: 79.5 -> 84.3, 87.6 -> 89.5 % (seed 0 alone: 75.2 -> 81.0 %, 77.6 -> 84.8 %); ten
#: other trials, seeds 1 and 2, x 0.985 / 0.966 / 1.020, 74.5 -> 76.5, 77.5 -> 76.5,
#: 85.0 -> 80.5 %; at 0.5 / 1 / 2 s (seven trials) x 1.001 / 1.004 / 1.000. So below
#: 0.25 s only, where the single-marker methods, whose error is the local motion's,
#: are in play
SIMILAR_BELOW_S = 0.25
SIMILAR_SPAN_S = 2.0
#: a sibling's truth (its samples over the real gap) must be this share measured, not
#: interpolated by another tool: all of it would throw away the best evidence of long
#: gaps for a few interpolated samples (Walking_Hybrid_1_1 at 2 s: x 1.24 per gap)
SIBLING_MEASURED = 0.9


def sibling_markers(points: np.ndarray, valid: np.ndarray, m: int, start: int, stop: int,
                    k: int, *, margin: int = _MARGIN, truth: np.ndarray | None = None
                    ) -> np.ndarray:
    """Up to ``k`` other markers nearest to marker ``m`` that are visible over its gap.

    A sibling is valid over ``[start - margin, stop + margin)`` (cut to the trial) and,
    if ``truth`` is given, measured on ``SIBLING_MEASURED`` (90 %) of it, and is
    ranked by its mean distance to ``m`` at the gap's observed boundary frames. Hiding a
    sibling over the same frames gives a validation case with exactly the real gap's
    surroundings: the same window, the same training frames, the same other markers.

    Examples
    --------
    >>> import numpy as np
    >>> p = np.zeros((20, 4, 3)); p[:, :, 0] = [0.0, 1.0, 5.0, 2.0]
    >>> p[5:10, 0] = np.nan; p[8, 3] = np.nan
    >>> v = ~np.isnan(p).any(axis=2)
    >>> sibling_markers(p, v, 0, 5, 10, 2).tolist()
    [1, 2]
    """
    n = valid.shape[0]
    lo, hi = max(start - margin, 0), min(stop + margin, n)
    ok = valid[lo:hi].all(axis=0)
    if truth is not None:  # mostly measured there: a few interpolated samples still leave
        ok &= (valid[lo:hi] & truth[lo:hi]).mean(axis=0) >= SIBLING_MEASURED  # a truth
    ok[m] = False
    idx = np.flatnonzero(ok)
    ends = [f for f in (start - 1, stop) if 0 <= f < n and valid[f, m]]
    if idx.size == 0 or not ends or k <= 0:
        return np.zeros(0, np.int64)
    d = np.mean([np.linalg.norm(points[f, idx] - points[f, m], axis=1) for f in ends], axis=0)
    idx = idx[np.argsort(d, kind="stable")[:max(3 * k, 10)]]
    # a measured marker is validated on measured markers: points computed from others
    # (segment axes, joint centres stored as points) are exactly rigid with two or more
    # other points, and their near-perfect fills say nothing of a measured marker's
    a, b = max(start - 2 * (stop - start) - margin, 0), min(stop + 2 * (stop - start) + margin, n)
    computed = computed_points(points[a:b], valid[a:b], np.concatenate([[m], idx]))
    idx = idx[computed[1:] == computed[0]]
    return idx[:k].astype(np.int64)


def _validation_window(points, miss_real, m, s, e, sv, kind, rate):
    """A copy of the data around validation gap ``[sv, sv + L)`` with the real gap's pattern."""
    from .multi._donors import window_bounds

    n = points.shape[0]
    length = e - s
    a, b = window_bounds(n, sv, sv + length, rate)
    # the fillers' own window must fit: make the slice generous
    half = max(b - (sv + length), sv - a)
    a, b = max(0, sv - half), min(n, sv + length + half)
    if kind == "leading":
        a = sv
    elif kind == "trailing":
        b = sv + length
    w = points[a:b].copy()
    g0 = sv - a
    w[g0:g0 + length][miss_real] = np.nan
    w[g0:g0 + length, m] = np.nan
    return w, g0


def _sibling_window(points, m, k, s, e, kind, rate):
    """Sibling ``k``'s validation case for marker ``m``'s gap ``[s, e)``: a copy of the
    data around the gap with ``k`` hidden over the gap's frames and, with
    ``SIB_MASK``, wherever ``m`` is missing in the window too, so that the sibling
    learns from the frames the marker's own fill has (the marker's other gaps are
    its gaps as well).

    Examples
    --------
    >>> import numpy as np
    >>> p = np.arange(60.0).reshape(20, 1, 3).repeat(3, axis=1)
    >>> p[8:12, 0] = np.nan; p[2:4, 0] = np.nan
    >>> w, g0 = _sibling_window(p, 0, 1, 8, 12, "interior", 100.0)
    >>> np.flatnonzero(np.isnan(w[:, 1, 0])).tolist() == [2, 3, 8, 9, 10, 11]
    True
    """
    w, g0 = _validation_window(points, np.zeros((e - s, points.shape[1]), bool), k, s, e,
                               s, kind, rate)
    if SIB_MASK:
        w[missing3(w[:, m]), k] = np.nan
    return w, g0


def _wide_case(points, miss_real, m, sv, length, rate, donors=False, fill=None):
    """Marker ``m`` around validation gap ``[sv, sv + length)``, that gap hidden, as wide
    as ``linpred`` and ``xpred`` learn from (``linpred_bounds``, which holds ``lpred``'s
    narrower window: one copy serves both); with ``donors``, also with the markers it
    could take as donors (``nearest_candidates``, leaving out those missing during the
    real gap, ``miss_real``). ``fill`` (a sibling's case of
    an estimate: the marker and its fill of the real gap, over the same frames) puts
    the marker back as the real fill has it, so that it can be the sibling's donor.
    Returns the copy (``m`` first) and the gap in it: a copy of every marker this wide
    per case would cost more than the fills."""
    a, b = linpred_bounds(points.shape[0], sv, sv + length, rate)
    g0 = sv - a
    keep = np.array([m])
    if donors:
        keep = nearest_candidates(points[a:b], m, g0, g0 + length,
                                  exclude=miss_real.any(axis=0))
        if fill is not None and fill[0] not in keep:  # missing over the gap, so left out
            keep = np.append(keep, fill[0])
    y = np.take(points[a:b], keep, axis=1)  # a copy (take: faster than fancy indexing)
    y[g0:g0 + length, 0] = np.nan
    if donors and fill is not None:
        y[g0:g0 + length, int(np.flatnonzero(keep == fill[0])[0])] = fill[1]
    return y, GapSet(np.array([0]), np.array([g0]), np.array([g0 + length]), b - a)


def _tried(name: str, length: int, rate: float) -> bool:
    """Whether the candidate ``name`` is tried on a gap of ``length`` frames (``LENGTHS``)."""
    lo, hi = LENGTHS.get(name, (None, None))
    return (lo is None or length >= lo * rate) and (hi is None or length < hi * rate)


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


def _training_share(valid_m: np.ndarray, start: int, stop: int, starts: np.ndarray,
                    vlen: int, rate: float) -> float:
    """How much of the marker a multi-marker fill could learn from around the least
    favoured validation gap, as a share of what it has around the real gap ``[start,
    stop)``: visible frames of the marker in each gap's window (``window_bounds``)."""
    from .multi._donors import window_bounds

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


#: long gaps (PLAUSIBLE_S seconds or more) check every validated candidate's fill of
#: the real gap against the marker's distances to those of its (up to five) most rigid
#: donors that are truly rigid with it: distances varying by at most PLAUSIBLE_REL (1 %)
#: near the gap. ``PLAUSIBLE_FACTOR`` scales the bound (1: the triangle inequality's).
#: Measured (geometric mean of the per-gap RMSE, with / without the check): seven gait
#: trials 0.5 s 0.997, 2 s 0.924 (4 % of gaps better, none worse); ten other trials
#: 0.5 s 1.006, 2 s 1.011. Looser forms won more on the seven trials (every rigid
#: donor, any spread: 2 s median 10.24 -> 9.05 mm) but lost on the ten (0.5 s x1.13,
#: 2 s x1.04): a partner that is not rigid makes the near-gap spread a poor guide to
#: the distances inside the gap. From 0.1 or 0.25 s it cost 0.3 mm at those lengths.
PLAUSIBLE = True
PLAUSIBLE_S = 0.5
PLAUSIBLE_FACTOR = 1.0
PLAUSIBLE_REL = 0.01
#: from PLAUSIBLE_S, a candidate's sibling cases get the marker filled by that
#: candidate's own fill of the real gap (else the sibling, the marker's nearest
#: neighbour, is validated without the marker, which the real fill has as a donor:
#: estimates were ~20 % high). Measured: seven gait trials 0.5 / 2 s median 3.33 ->
#: 3.25, 10.05 -> 9.58 mm, estimates within x2 at 2 s 72 -> 75 %; ten other trials
#: within x2 at 1 / 2 s 73 -> 80 %, 62 -> 78 %, 2 s median 16.35 -> 12.21 mm
SIB_WITH_FILL = True
#: a sibling's case also hides the sibling wherever the marker is missing in the window
#: (``_sibling_window``): the real fill learns from the frames where the marker is
#: seen, and a sibling that is seen where the marker is not had more to learn from.
#: Measured (eighth session; the seven gait trials, seeds 0 / 1; 30 per trial and
#: length): estimates within x2 at 2 s 68 -> 72 %, 70 -> 72 % (Walking_Hybrid_1_1
#: 20 -> 37 %, 27 -> 37 %), at 1 s 89 -> 90 %, 85 -> 84 %; medians at 0.5 / 1 / 2 s
#: 3.07 / 3.55 / 7.35 -> 3.07 / 3.55 / 7.47 mm and 3.19 / 3.48 / 8.10 -> 3.19 / 3.44 /
#: 8.09 mm; 0.05-0.25 s unchanged to 0.02 mm and 1 point. The ten other trials
#: (5 per trial and length, seed 1) are unchanged: their markers have no other gaps
#: near the evaluation's.
SIB_MASK = True
#: a long gap of a marker seen in fewer frames outside it than the gap is long has thin
#: evidence: the real fill learns from a few frames, and its siblings, hidden over the
#: same frames, are easier than the marker (Walking_Hybrid_1_1's heel: siblings 26-27
#: mm, the heel 87). There the estimate is raised, never lowered, to the geometric
#: mean of itself and the RMS distance from the fill to the nearest other multi-marker
#: candidate's fill of the gap (``_fill_spread``): where the methods disagree, the
#: truth is at least that uncertain. Measured (ninth session, estimates within x2 at
#: 0.5 / 1 / 2 s): seven gait trials 94 / 90 / 72 -> 94 / 90 / 79 % (seed 0; 30 per
#: trial and length) and 95 / 84 / 72 -> 95 / 86 / 82 % (seed 1); ten other trials
#: 84 / 80 / 82 -> 80 / 80 / 80 % (seed 1; 5 per trial) and 92 / 76 / 64 -> 90 / 76 /
#: 71 % (seed 2). The distance itself as the estimate: 2 s 79 / 79 % and 73 / 73 %;
#: the geometric mean raising or lowering: 83 / 85 % but 69 / 62 %; raising on every
#: long gap: 79 / 79 % but 73 / 67 %. Fills are unchanged.
UNCERTAIN_SPREAD = True
#: a sibling case whose window has the marker as a candidate's real fill made it
#: (SIB_WITH_FILL, EST_WITH_FILL) can get the sibling's own truth back: ``pattern``
#: copies the shape of its donor into the marker, and when that donor is the sibling,
#: ``pattern`` refills the sibling from the marker exactly (Walking_Hybrid_1_1's foot
#: markers: RMSE 0.0 over 480 frames, beside 26 and 27 mm on the other siblings). Such
#: an echo (an error at most ECHO_REL of the truth's RMS deviation from its mean) is
#: not evidence of the fill's error: it is left out of the estimate (unless every case
#: is one). It stays in the choice: there, refilling the case without the marker
#: instead made Walking_Hybrid_1_1's 2 s fills 1.2-4 x worse. Measured (tenth
#: session, estimates within x2 at 0.5 / 1 / 2 s): ten other trials (5 per trial and
#: length) 80 / 80 / 80 -> 80 / 87 / 87 % (seed 1), 90 / 76 / 71 -> 92 / 76 / 78 %
#: (seed 2); the seven gait trials unchanged (94 / 90 / 79 %, 95 / 86 / 82 %: their
#: echoed gaps are off on the other siblings too). Fills are unchanged.
ECHO_REL = 1e-9
#: gaps of EST_SIBLINGS_S seconds or more validated on the marker's own cases only (no
#: siblings in the choice) also take their estimate from up to EST_SIBLINGS siblings,
#: filled with the chosen method alone: a sibling hidden over the real gap's frames
#: shares its motion (the moment of the gait cycle), which drives a fill's error where
#: the error grows with the gap (on BTS and Qualisys already from 1 to 5 frames). Measured on the
#: seven gait trials: estimates within x2 at 0.1 s 68 -> 74 %, 0.25 s 83 -> 85 %;
#: with siblings in the choice too, 0.1 s got worse (1.25 -> 1.37 mm).
#: With EST_WITH_FILL the sibling's window has the marker as the real fill made it
#: (as SIB_WITH_FILL): 0.1 s 74 -> 79 %, 0.25 s 85 -> 86 % (ten other trials: 70 -> 74,
#: 86 -> 90 %). From 0.05 s in place of 0.1 (seventh session; an early test, before
#: EST_WITH_FILL and the matched margins, had found no change there): at 0.05 s, seven
#: gait trials, seeds 0 / 1: 71.4 -> 75.2 %, 69.5 -> 78.1 %; ten other trials (10 per
#: trial and length), seeds 1 / 2: 69 -> 69 %, 69 -> 80 %; five siblings in place of
#: three 74.8 / 76.7 %. Fills unchanged (the estimate only)
EST_SIBLINGS = 3
EST_WITH_FILL = True
EST_SIBLINGS_S = 0.05
#: interior gaps from BLEND_FROM_S to under BLEND_BELOW_S seconds, on the usual
#: evidence (three or more cases of the real length), are filled not by the single
#: best candidate but by a blend of the validated ones, each weighted by (best mean
#: validation RMSE / its own) ** BLEND_POWER, those under BLEND_MIN of the total left
#: out: where the candidates' validation errors differ by little more than their noise,
#: picking one takes that noise into the fill; weighing them by their evidence does
#: not, and a candidate that is clearly best still gets nearly all the weight.
#: Measured against the choice (geometric mean of the per-gap RMSE ratios at 0.1 /
#: 0.25 s): seven gait trials, seeds 0-2, x 0.953 / 0.953, 0.962 / 0.969, 0.950 / 0.919;
#: ten other trials, seeds 1-3, x 0.951 / 0.938, 0.951 / 0.989, 0.966 / 0.994. At 0.05 s
#: the fills gained nothing on average (x 0.996 / 0.953 on the seven, 0.964 / 1.005 on
#: the ten) and estimates within x2 lost 2-5 points; at 1-2 s it lost x 1.15-1.45 on the
#: ten (the long-gap rules: the prior, the plausibility bound). Powers 3 and 6 and a
#: blend that includes the pairs did no better (docs/history.md)
BLEND = True
#: how ``used`` names a blend: the prefix and its parts, heaviest first
#: (``"blend:xpred+lpred+gcv"``; ``"xpred+lpred"`` is the plain average of the two)
BLEND_PREFIX = "blend:"
BLEND_FROM_S = 0.1
BLEND_BELOW_S = 0.5
BLEND_POWER = 4.0
BLEND_MIN = 0.05
#: racing on a gap that will be blended: a candidate whose mean error after RACE_AFTER
#: cases is more than BLEND_RACE times the leader's does not go on (its weight would be
#: under (1 / 2.5) ** 4, 2.6 %, of the leader's, below BLEND_MIN, unless the other cases
#: turned it round). Measured against racing as for a choice, per gap at 0.1 / 0.25 s:
#: seven gait trials x 1.000 / 1.005, 1.001 / 1.002 (seeds 0, 1), ten other trials
#: x 0.998 / 0.991, 0.996 / 1.014 (seeds 1, 2), estimates within x2 within 1 point;
#: 10-13 % less time on those gaps of the benchmark
BLEND_RACE = 2.5
#: the blend's validation errors, for its estimate: each case's blend weighted by the
#: other cases' errors (out of sample), not by all of them
BLEND_LOO = True
#: a multi-marker method's error is taken to grow as L ** MULTI_GROWTH with the gap's
#: length L when shorter validation gaps stand in for it (lpca's median on the seven
#: gait trials grows as L ** 0.06-0.36 from 0.25 to 1 s; with 0.5, estimates at 1 s
#: were too high, within x2 80 %; 0.25: 82 %, the choices unchanged)
MULTI_GROWTH = 0.25


def _real_fill(func, points, one, rate, labels):
    r = func(points, one, rate=rate, labels=labels)
    v = np.asarray(r.values)
    if r.reasons[0] is None and np.isfinite(v).all():
        return v, None
    return None, r.reasons[0] or "not finite"


def _real_fills(parts, cache, funcs, points, one, rate, labels, fails):
    """The real gap filled by each method in ``parts`` (kept in ``cache``); None if any
    of them cannot fill it (its reason appended to ``fails``)."""
    for p_ in parts:
        if p_ not in cache:
            cache[p_], why = _real_fill(funcs[p_], points, one, rate, labels)
            if why is not None:
                fails.append(f"{p_}: {why}")
    vals = [cache[p_] for p_ in parts]
    return None if any(v is None for v in vals) else vals


def _fill_spread(fill, parts, others, cache, funcs, points, one, rate, labels) -> float:
    """RMS distance from ``fill`` to the nearest fill of the real gap by one of the
    ``others`` not in ``parts`` (fills kept in ``cache``) that is not the same fill
    (within SAME_FILL); 0 when there is none.

    Examples
    --------
    >>> import numpy as np
    >>> cache = {"a": np.zeros((4, 3)), "b": np.full((4, 3), 2.0), "c": None,
    ...          "d": np.ones((4, 3))}
    >>> round(_fill_spread(np.ones((4, 3)), ["a"], ["a", "b", "c", "d"], cache, {}, None,
    ...                    None, 100.0, None), 6)  # d is the same fill: not another
    1.732051
    """
    dist = []
    same = SAME_FILL * max(1.0, _rmse(fill, fill.mean(axis=0)))
    for c in others:
        if c in parts:
            continue
        vals = _real_fills([c], cache, funcs, points, one, rate, labels, [])
        if vals is not None:
            d = _rmse(vals[0], fill)
            if d > same:  # the same fill by another name (pattern and pca, one donor)
                dist.append(d)
    return min(dist, default=0.0)


#: another method's fill within SAME_FILL (relative) of the choice's is the same fill
#: (``pattern`` and ``pca`` with one donor): it says nothing of the choice's doubt. With
#: no other multi-marker fill left, the thin-evidence raise takes the nearest
#: single-marker fill (SPREAD_SINGLES). Measured (seventeenth session, seeds 0-4 on the
#: seven trials, 1-3 on the ten others, 0.5-2 s): fills unchanged; 7 estimates changed,
#: all 2 s and all towards the actual error (Walking_Hybrid_1_1 L_MT_5 29.7 -> 60.3 mm
#: for 120.7, BTS r met 137-158 -> 178-184 for 204-282); none crossed the x2 line
SAME_FILL = 1e-9
SPREAD_SINGLES = True


def _distance_reference(points, valid_all, m, s, e, rate):
    """The gap's frames of the marker's (up to five) most rigid donors, and the mean and
    spread of the marker's distance to each where both are seen near the gap."""
    from .multi._donors import distance_spread, rigid_donors, window_bounds

    n = points.shape[0]
    a, b = window_bounds(n, s, e, rate)
    w, vis = points[a:b], valid_all[a:b]
    ranked = rigid_donors(w, vis, m, s - a, e - a, 5)
    if ranked.size == 0:
        return None
    both = vis[:, m][:, None] & vis[:, ranked]
    both[s - a:e - a] = False
    mean, sd, _cnt = distance_spread(w, m, ranked, both)
    rigid = sd <= PLAUSIBLE_REL * mean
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
    return float(np.sqrt(PLAUSIBLE_FACTOR**2 * max(excess, 0.0)))


def _echo(err: float, truth: np.ndarray) -> bool:
    """Whether a sibling case's error ``err`` is an echo of its hidden ``truth`` (see
    ``ECHO_REL``): at most ECHO_REL of the truth's own RMS deviation from its mean.

    Examples
    --------
    >>> import numpy as np
    >>> truth = np.stack([np.linspace(0, 100, 50)] * 3, 1)
    >>> _echo(0.0, truth), _echo(1e-3, truth)
    (True, False)
    """
    return bool(ECHO_REL) and err <= ECHO_REL * _rmse(truth, truth.mean(axis=0))


def _rmse(x: np.ndarray, y: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum((x - y) ** 2, axis=1))))


_SHARED: dict = {}
#: set in a pool worker process (``_blas.init_worker``: batch, evaluate): ``fill_auto``
#: then stays in it by default
IN_WORKER = False


def _serial_one_thread(points, gaps, kw, progress=None) -> FillerResult:
    """``_fill_auto_serial`` with one BLAS thread (``_blas.one_blas_thread``), in a worker
    or in this process alike: one thread is no slower here (484 of the benchmark's gaps
    took 14.8 / 15.5 s with one against 15.8 / 16.2 s with two), and ``jobs=1`` and
    ``jobs=2`` give the same numbers."""
    with one_blas_thread():
        return _fill_auto_serial(points, gaps, progress=progress, **kw)


def _chunk(args):
    lo, hi = args
    d = _SHARED
    return _serial_one_thread(d["points"], d["gaps"].select(np.arange(lo, hi)), d["kw"])


def fill_auto(points: np.ndarray, gaps: GapSet, *, rate: float = 100.0,
              labels: list[str] | None = None, candidates: tuple[str, ...] | None = None,
              n_validation: int = 5, tolerance: float = 0.1, wins: float = 0.6,
              siblings: int = 3, jobs: int | None = None,
              measured: np.ndarray | None = None,
              progress: Callable[[int, int], None] | None = None) -> FillerResult:
    """Fill each gap with the candidate that did best on same-length gaps hidden nearby.

    Returns a :class:`~mocapinterp.fill.FillerResult` whose ``used`` names the method
    chosen per gap (``"a+b"`` for the average of two), ``estimate`` its estimated RMSE
    and ``estimate_how`` how that was measured.

    ``measured`` (frames x markers, optional) marks the samples that were measured, not
    interpolated by another tool (residual above 0 in a C3D file): validation gaps and
    sibling cases are hidden only where the truth was measured, since refilling an
    earlier interpolation is easier than filling a real gap. Default: every valid sample.

    ``progress``, if given, is called as ``progress(done, total)`` (gaps) as the work goes
    on, in this process: after each gap, or each share of them done by a worker.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapinterp.gaps import find_gaps
    >>> t = np.linspace(0, 4, 200)[:, None]
    >>> p = np.stack([np.hstack([t, 0 * t, 0 * t]) + [i, 0, 0] for i in range(4)], 1)
    >>> p[100:110, 0] = np.nan
    >>> r = fill_auto(p, find_gaps(p), rate=50)
    >>> bool(np.allclose(r.values[:, 0], t[100:110, 0]))
    True
    >>> set(used_parts(r.used[0])) <= set(CANDIDATES)  # one method, or a blend of several
    True
    """
    kw = dict(rate=rate, labels=labels, candidates=candidates, n_validation=n_validation,
              tolerance=tolerance, wins=wins, siblings=siblings, measured=measured)
    jobs = check_int("jobs", jobs, minimum=0, allow_none=True)
    if jobs is None:  # more processes pay off only for many gaps, and not inside a pool
        # worker, ours or the caller's (multiprocessing), whose core is already taken
        nested = IN_WORKER or mp.parent_process() is not None
        jobs = 0 if len(gaps) >= 200 and not nested else 1
    jobs = workers(jobs)
    if jobs <= 1 or len(gaps) < 2 or "fork" not in mp.get_all_start_methods():
        return _serial_one_thread(points, gaps, kw, progress)
    # split gaps into chunks of about equal work (sum of lengths + a constant per gap)
    # (measured: a gap costs about the same up to ~0.5 s; many small chunks keep both
    # processes busy to the end)
    work = np.cumsum(gaps.length + 50)
    n_chunks = 16 * jobs
    edges = np.searchsorted(work, np.linspace(0, work[-1], n_chunks + 1)[1:-1])
    bounds = np.unique(np.concatenate([[0], edges, [len(gaps)]]))
    _SHARED.update(points=np.asarray(points, dtype=float), gaps=gaps, kw=kw)
    try:
        # a worker that dies raises BrokenProcessPool here instead of hanging the pool;
        # the gaps are then done in this process
        with ProcessPoolExecutor(jobs, mp_context=mp.get_context("fork")) as pool:
            parts, done = [], 0
            for part in pool.map(_chunk, list(zip(bounds[:-1], bounds[1:], strict=True))):
                parts.append(part)  # in order: what is done by now, or less
                done += len(part.reasons)
                if progress is not None:
                    progress(done, len(gaps))
    except BrokenProcessPool:
        parts = [_chunk((a, b)) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
    finally:
        _SHARED.clear()
    return FillerResult(
        np.concatenate([p.values for p in parts]) if parts else np.zeros((0, 3)),
        [r for p in parts for r in p.reasons],
        estimate=np.concatenate([p.estimate for p in parts]),
        estimate_how=[r for p in parts for r in p.estimate_how],
        used=[r for p in parts for r in p.used])


@dataclass(frozen=True)
class _Setting:
    """What every gap of one ``fill_auto`` call shares."""

    points: np.ndarray
    valid: np.ndarray  # frames x markers: seen
    truth_ok: np.ndarray  # where a hidden truth may lie: seen and measured
    funcs: dict
    cands: tuple[str, ...]
    explicit: bool  # the caller chose the candidates: LENGTHS does not apply
    rate: float
    labels: list[str] | None
    n_validation: int
    tolerance: float
    wins: float
    siblings: int


@dataclass(frozen=True)
class _Gap(Gap):
    """One real gap (:class:`~mocapinterp.gaps.Gap`), with ``one``: it as a GapSet, as
    the fillers take it."""

    one: GapSet


@dataclass(frozen=True)
class _Cases:
    """A gap's validation cases, each (marker, start, window, gap start in the window):
    the first ``n_own`` are the marker's own ``vlen``-frame gaps at ``starts``, the
    rest its siblings ``sib``, hidden over the real gap's own frames."""

    miss_real: np.ndarray  # the gap's frames x markers: which are missing there too
    starts: np.ndarray
    vlen: int
    sib: np.ndarray
    cases: list
    n_own: int


@dataclass
class _Validation:
    """Every candidate's validation: ``errs`` and ``echo`` are cases x candidates,
    ``fills`` and ``truths`` per case; ``real`` caches the real gap's fills by method
    (made when first needed) and ``fails`` collects why some could not be made."""

    cset: list[str]
    errs: np.ndarray
    echo: np.ndarray
    fills: list
    truths: list
    grow: np.ndarray
    real: dict = field(default_factory=dict)
    fails: list = field(default_factory=list)


#: one gap's outcome: (fill or None, reason or None, estimate, how it was estimated,
#: the method used)
_Outcome = tuple


def _unfilled(reason: str) -> _Outcome:
    return None, reason, np.nan, None, None


def _candidate_set(st: _Setting, gap: _Gap) -> list[str]:
    """The candidates tried on ``gap``: ``LENGTHS`` decides for an interior gap (unless
    the caller chose them); a leading or trailing gap, extrapolated on request, tries
    every candidate that extrapolates (LENGTHS was measured on interior gaps: where
    lpca has no cluster of three, pca and pattern may still fill a short one)."""
    multi = set(MULTI_METHODS)
    return [c for c in st.cands
            if (gap.kind == "interior" or (c in multi and c not in INTERIOR_ONLY))
            and (st.explicit or gap.kind != "interior" or _tried(c, gap.length, st.rate))]


def _validation_cases(st: _Setting, gap: _Gap) -> _Cases | str:
    """The gap's validation cases (see the module's steps 1-3), or why there are none."""
    points, m, s, e, length = st.points, gap.marker, gap.start, gap.stop, gap.length
    own_ok = st.truth_ok[:, m]
    miss_real = ~st.valid[s:e]
    vlen = length
    margin = matched_margin(st.valid[:, m], s, e)
    like = (points[:, m] if gap.kind == "interior" and length < round(SIMILAR_BELOW_S * st.rate)
            else None)
    starts = validation_starts(own_ok, s, e, st.n_validation, margin=margin, like=like,
                               span=int(SIMILAR_SPAN_S * st.rate))
    if starts.size < st.n_validation and margin > _MARGIN:  # no room: the usual 3
        starts = validation_starts(own_ok, s, e, st.n_validation)
    while starts.size == 0 and vlen > 1:
        vlen = max(1, vlen // 2)
        starts = validation_starts(own_ok, s, e, st.n_validation, length=vlen)
    if starts.size == 0:
        starts = validation_starts(own_ok, s, e, st.n_validation, length=1, margin=1)
    # siblings: the nearest other markers, hidden over the real gap's own frames (for
    # long gaps, and where the marker's own validation gaps are few or short)
    own_weak = vlen < length or starts.size < WEAK_BELOW
    sib = (sibling_markers(points, st.valid, m, s, e, st.siblings, truth=st.truth_ok)
           if st.siblings and (own_weak or length >= round(SIBLINGS_S * st.rate)) else [])
    if len(sib) and 2 * vlen < length:
        # own validation gaps under half the real length say little once siblings give
        # same-length evidence
        starts = starts[:0]
        vlen = length
    if starts.size == 0 and len(sib) == 0:
        return "auto: no valid stretch of this marker to validate a fill on"
    # the real gap's pattern of missing markers, over the middle of a shorter case
    off = (length - vlen) // 2
    pattern = miss_real[off:off + vlen]
    cases = []
    for sv in starts:
        w, g0 = _validation_window(points, pattern, m, s, s + vlen, int(sv), gap.kind,
                                   st.rate)
        cases.append((m, int(sv), w, g0))
    n_own = len(cases)
    for k in sib:
        w, g0 = _sibling_window(points, m, int(k), s, e, gap.kind, st.rate)
        cases.append((int(k), s, w, g0))
    return _Cases(miss_real, starts, vlen, np.asarray(sib, np.int64), cases, n_own)


def _race(errs: np.ndarray, grow: np.ndarray, n_own: int, short: bool,
          blend_race: float = 0.0) -> np.ndarray:
    """Racing after the first cases ``errs`` (cases so far x candidates): the RACE_KEEP
    candidates with the lowest mean error go on, and the incumbent (the first in order
    of preference) unless it is hopeless on a ``short`` gap: RACE_DROP times the
    leader's mean error and worse than it on every case. With ``blend_race`` (a gap
    that will be blended), none whose mean error is more than that many times the
    leader's goes on. Returns the mask of those that go on (all, when no candidate has
    filled every case)."""
    part = errs.copy()
    part[:n_own] *= grow[None, :]
    mean = np.where(np.isfinite(part).all(axis=0), part.mean(axis=0), np.inf)
    if not np.isfinite(mean).any():
        return np.ones(errs.shape[1], bool)
    rank = np.argsort(np.argsort(mean, kind="stable"), kind="stable")
    keep = (rank < RACE_KEEP) & np.isfinite(mean)
    inc = np.flatnonzero(np.isfinite(mean))[0]
    lead = int(np.argmin(mean))
    if not (RACE_DROP and short and mean[inc] > RACE_DROP * mean[lead]
            and (part[:, inc] > part[:, lead]).all()):
        keep[inc] = True
    if blend_race:
        keep &= mean <= blend_race * mean[lead]
    return keep


def _validate(st: _Setting, gap: _Gap, cset: list[str], cs: _Cases) -> _Validation:
    """Every candidate on every validation case, with racing (step 4)."""
    multi = set(MULTI_METHODS)
    length, vlen, n_own = gap.length, cs.vlen, cs.n_own
    # shorter validation gaps than the real one: each candidate's errors are scaled by
    # how its error typically grows with gap length (single-marker ~ L^2, multi-marker ~
    # L^MULTI_GROWTH), so short validations do not favour splines
    grow = np.array([(length / vlen) ** (MULTI_GROWTH if c in multi else 2.0)
                     if vlen < length else 1.0 for c in cset])
    val = _Validation(cset, np.full((len(cs.cases), len(cset)), np.inf),
                      np.zeros((len(cs.cases), len(cset)), bool), [], [], grow)
    with_fill = bool(SIB_WITH_FILL and len(cs.sib)
                     and length >= round(PLAUSIBLE_S * st.rate))
    if with_fill:
        # a sibling's case lacks the marker itself, which the real gap's fill has (the
        # sibling is its nearest neighbour): each candidate's sibling cases get the
        # marker filled by that candidate's own fill of the real gap
        for c in cset:
            _real_fills([c], val.real, st.funcs, st.points, gap.one, st.rate, st.labels,
                        val.fails)
    alive = np.ones(len(cset), bool)
    for j, (mk, sv, w, g0) in enumerate(cs.cases):
        if j == RACE_AFTER and len(cs.cases) > RACE_AFTER:
            # a candidate outside the RACE_KEEP best on the first cases is not tried on
            # the rest (its score becomes inf: it can no longer be chosen)
            alive &= _race(val.errs[:j], grow, n_own, length < round(LONG_S * st.rate),
                           BLEND_RACE if _blended(length, st.rate) else 0.0)
        n_v = vlen if j < n_own else length  # own cases, then siblings
        truth = st.points[sv:sv + n_v, mk]
        val.truths.append(truth)
        case_gap = GapSet(np.array([mk]), np.array([g0]), np.array([g0 + n_v]), w.shape[0])
        row = []
        wide: dict = {}  # this case's wide copies, with and without donors
        for c_i, c in enumerate(cset):
            if not alive[c_i]:
                row.append(None)
                continue
            w_c, gap_c, filled = w, case_gap, False
            if c in WIDE:
                with_donors = c in _WIDE_DONORS
                if with_donors not in wide:
                    wide[with_donors] = _wide_case(
                        st.points, cs.miss_real if j < n_own else np.zeros_like(cs.miss_real),
                        mk, sv, n_v, st.rate, with_donors)
                w_c, gap_c = wide[with_donors]
            elif with_fill and j >= n_own and val.real.get(c) is not None:
                w_c, filled = w.copy(), True
                w_c[g0:g0 + n_v, gap.marker] = val.real[c]
            r = st.funcs[c](w_c, gap_c, rate=st.rate, labels=st.labels)
            v = np.asarray(r.values)
            if r.reasons[0] is None and np.isfinite(v).all():
                val.errs[j, c_i] = _rmse(v, truth)
                val.echo[j, c_i] = filled and _echo(val.errs[j, c_i], truth)
                row.append(v)
            else:
                row.append(None)
        val.fills.append(row)
    val.errs[:n_own] = val.errs[:n_own] * grow[None, :]
    return val


def _scores(val: _Validation, cs: _Cases, length: int):
    """The choices' names, per-case errors and scores (mean validation error): every
    candidate, and averages of the best three two at a time (and always of the two
    leading multi-marker methods), scored on the same validation fills."""
    multi = set(MULTI_METHODS)
    cset, errs = val.cset, val.errs
    score = np.where(np.isfinite(errs).all(axis=0), errs.mean(axis=0), np.inf)
    names = list(cset)
    per_gap = [errs[:, c] for c in range(len(cset))]
    top = [int(c) for c in np.argsort(score)[:3] if np.isfinite(score[c])]
    pairs = [(top[x], top[y]) for x in range(len(top)) for y in range(x + 1, len(top))]
    lead = [c for c in range(len(cset)) if cset[c] in multi and np.isfinite(score[c])][:2]
    if len(lead) == 2 and tuple(lead) not in pairs and tuple(lead[::-1]) not in pairs:
        pairs.append(tuple(lead))
    for a_, b_ in pairs:
        e2 = np.array([_rmse((val.fills[j][a_] + val.fills[j][b_]) / 2, val.truths[j])
                       for j in range(len(cs.cases))])
        if cs.vlen < length:
            e2[:cs.n_own] = e2[:cs.n_own] * max(val.grow[a_], val.grow[b_])
        names.append(f"{cset[a_]}+{cset[b_]}")
        per_gap.append(e2)
        score = np.append(score, e2.mean())
    return names, per_gap, score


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


def _weak(gap: _Gap, cs: _Cases) -> bool:
    """Weak evidence: fewer than WEAK_BELOW cases of the real gap's length (the marker's
    own same-length gaps and the siblings)."""
    return (cs.n_own if cs.vlen == gap.length else 0) + len(cs.sib) < WEAK_BELOW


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
    if (gap.length >= round(LONG_S * st.rate) and first.size and first[0] == 0
            and (weak or (len(cs.sib) == 0 and _training_share(
                st.valid[:, gap.marker], gap.start, gap.stop, cs.starts, cs.vlen, st.rate)
                < REPRESENTATIVE))):
        # the validation gaps are shorter, fewer than WEAK_BELOW, or have less of the
        # marker around them to learn from than the real gap: keep the prior; measured,
        # the validation's challengers lose to it more often than not there
        return _select(score, per_gap, np.inf, 1.0), True
    if weak:
        # a challenger must beat the incumbent on every validation gap and by WEAK_TOL
        return _select(score, per_gap, WEAK_TOL, 1.0), False
    return _select(score, per_gap, st.tolerance, st.wins), False


def _sibling_estimates(st: _Setting, gap: _Gap, cs: _Cases, choice: str,
                       fill: np.ndarray, weights: np.ndarray | None = None
                       ) -> tuple[list[float], int]:
    """Estimate-only sibling cases (``EST_SIBLINGS``): up to that many siblings hidden
    over the real gap's frames, filled by the choice alone (its parts averaged, or
    blended with ``weights``); their errors, and how many were echoes of the sibling's
    own truth (left out)."""
    extra, n_echo = [], 0
    s, e, m, length = gap.start, gap.stop, gap.marker, gap.length
    for k in sibling_markers(st.points, st.valid, m, s, e, EST_SIBLINGS, truth=st.truth_ok):
        k = int(k)
        w, g0 = _sibling_window(st.points, m, k, s, e, gap.kind, st.rate)
        if EST_WITH_FILL:  # the marker as the real fill has it (see SIB_WITH_FILL)
            w[g0:g0 + length, m] = fill
        one_k = GapSet(np.array([k]), np.array([g0]), np.array([g0 + length]), w.shape[0])
        wide: dict = {}  # this sibling's wide copies, with and without donors (shared)
        fk = []
        for p_ in choice.split("+"):
            case = (w, one_k)
            if p_ in WIDE:
                with_donors = p_ in _WIDE_DONORS
                if with_donors not in wide:
                    wide[with_donors] = _wide_case(
                        st.points, np.zeros_like(cs.miss_real), k, s, length, st.rate,
                        with_donors, (m, fill) if EST_WITH_FILL else None)
                case = wide[with_donors]
            fk.append(_real_fill(st.funcs[p_], *case, st.rate, st.labels)[0])
        if all(f_ is not None for f_ in fk):
            err_k = _rmse(np.mean(fk, axis=0) if weights is None else
                          _mix(weights, fk),
                          st.points[s:e, k])
            if EST_WITH_FILL and _echo(err_k, st.points[s:e, k]):
                n_echo += 1
            else:
                extra.append(err_k)
    return extra, n_echo


def _estimate(st: _Setting, gap: _Gap, cs: _Cases, val: _Validation, choice: str,
              e_val: np.ndarray, fill: np.ndarray, prior: bool,
              only: np.ndarray | None = None,
              weights: np.ndarray | None = None) -> tuple[float, str]:
    """Step 6's estimate of the chosen ``fill``'s RMSE from its validation errors
    ``e_val`` (on the cases ``only``, when the choice was made on those), and how it
    was made."""
    m, s, length = gap.marker, gap.start, gap.length
    fed_back = val.echo[:, [val.cset.index(p_) for p_ in choice.split("+")]].any(axis=1)
    n_echo = int(fed_back.sum()) if fed_back.any() and not fed_back.all() else 0
    drop = fed_back if n_echo else np.zeros_like(fed_back)
    all_echo = ""
    if fed_back.all():  # (never with ``only``: its clean cases echo nothing)
        # every case gave the choice its sibling's own truth back (its errors are ~0):
        # no evidence of its error. The cases' best fill that did not echo says how
        # hard they are; with none, there is no estimate (and max_error refuses it)
        other = np.where(~val.echo & np.isfinite(val.errs), val.errs, np.inf).min(axis=1)
        e_val = other[np.isfinite(other)]
        all_echo = ("; every case gave the choice its sibling's own truth back: the "
                    "estimate is the best other method's error on them, and may be far off"
                    if e_val.size else "; every case gave the choice its sibling's own "
                    "truth back: no estimate")
    n_foreign = 0
    if only is not None:
        n_foreign = int((~only & ~drop).sum())
        drop = drop | ~only
    if drop.any():
        e_val = e_val[~drop]
    n_est_sib = 0
    if (EST_SIBLINGS and len(cs.sib) == 0 and st.siblings
            and length >= round(EST_SIBLINGS_S * st.rate)):
        # the choice was made on the marker's own cases; the estimate also hears from
        # siblings hidden over the real gap's frames (filled by the choice only)
        extra, echoes = _sibling_estimates(st, gap, cs, choice, fill, weights)
        n_echo += echoes
        if extra:
            e_val = np.concatenate([e_val, extra])
            n_est_sib = len(extra)
    est = CALIBRATION * _ESTIMATORS[ESTIMATOR](e_val) if e_val.size else float("nan")
    note = "" if cs.vlen == length else (f" (only {cs.vlen}-frame gaps fit; scaled to the "
                                         "gap's length: uncertain)")
    note += all_echo
    if prior:
        note += ("; long gap on weak or unrepresentative validation: the first "
                 "candidate kept" + (", estimate likely pessimistic" if e_val.size else ""))
    if n_echo:
        note += (f"; {n_echo} sibling case{'s' if n_echo > 1 else ''} left out: the "
                 "sibling's own truth came back through the marker's fill")
    if n_foreign:
        note += (f"; {n_foreign} sibling case{'s' if n_foreign > 1 else ''} left out: "
                 "another method refilled the sibling exactly from the marker, its one "
                 "donor (no rigid cluster), so the sibling says little of this marker")
    seen_out = int(st.valid[:, m].sum())
    if seen_out < length:
        # (measured: Walking_Hybrid_1_1's 2 s gaps, the marker seen 36-184 frames of 672
        # outside a 480-frame gap, had estimates mostly 3-8 x too low)
        note += (f"; the marker is seen in only {seen_out} frames outside this "
                 f"{length}-frame gap: what was learnt from them, and the estimate, "
                 "may be far off")
        if UNCERTAIN_SPREAD and length >= round(LONG_S * st.rate):
            spread = _fill_spread(fill, choice.split("+"),
                                  [c for c in val.cset if c in MULTI_METHODS], val.real,
                                  st.funcs, st.points, gap.one, st.rate, st.labels)
            if spread == 0 and SPREAD_SINGLES:
                spread = _fill_spread(fill, choice.split("+"),
                                      [c for c in val.cset if c not in MULTI_METHODS],
                                      val.real, st.funcs, st.points, gap.one, st.rate,
                                      st.labels)
            if spread > est:
                note += (f"; raised from {est:.3g} towards {spread:.3g}, the "
                         "distance to the nearest other method's fill")
                est = float(np.sqrt(est * spread))
    parts_how = []
    if cs.n_own:
        parts_how.append(f"{cs.n_own} hidden {cs.vlen}-frame gaps of this marker within "
                         f"{int(np.max(np.abs(cs.starts - s)))} frames")
    if len(cs.sib):
        parts_how.append(f"{len(cs.sib)} nearest markers hidden over the same frames")
    elif n_est_sib:
        parts_how.append(f"{n_est_sib} nearest markers hidden over the same frames "
                         "(estimate only)")
    if weights is not None:
        note += ("; a blend weighted by validation error: " + ", ".join(
            f"{p_} {wt:.2f}" for p_, wt in zip(choice.split("+"), weights, strict=True)))
    return est, (f"validation: {' and '.join(parts_how)}, {ESTIMATOR} x {CALIBRATION}"
                 f"{note}")


def used_parts(used: str) -> list[str]:
    """The methods behind a ``used`` name: one method, the average of two (``"a+b"``) or a
    blend (``"blend:a+b+c"``).

    Examples
    --------
    >>> used_parts("lpca"), used_parts("gcv+xpred"), used_parts("blend:xpred+lpred+gcv")
    (['lpca'], ['gcv', 'xpred'], ['xpred', 'lpred', 'gcv'])
    """
    return used.removeprefix(BLEND_PREFIX).split("+")


def blend_weights(score: np.ndarray, power: float = BLEND_POWER,
                  least: float = BLEND_MIN) -> np.ndarray:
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
    return BLEND and round(BLEND_FROM_S * rate) <= length < round(BLEND_BELOW_S * rate)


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
    if BLEND_LOO and n > 2:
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


def _fill_one(st: _Setting, gap: _Gap) -> _Outcome:
    """``auto`` on one gap: the module's steps 1-7."""
    if gap.kind == "never":
        return _unfilled("the marker is never visible")
    cset = _candidate_set(st, gap)
    if not cset:
        return _unfilled(f"{gap.kind} gap: no candidate that uses other markers")
    cs = _validation_cases(st, gap)
    if isinstance(cs, str):
        return _unfilled(cs)
    val = _validate(st, gap, cset, cs)
    names, per_gap, score = _scores(val, cs, gap.length)
    raw = per_gap
    if PLAUSIBLE and gap.length >= round(PLAUSIBLE_S * st.rate):
        # a fill that breaks the marker's rigid distances has at least that much error
        bound = _plausibility(st, gap, names, score, val)
        score = np.maximum(score, bound)
        per_gap = [np.maximum(pg, b_) for pg, b_ in zip(per_gap, bound, strict=True)]
    # without the first candidate (lpca: the marker has no rigid cluster of three), a
    # sibling case that gave a candidate its own truth back (``ECHO_REL``: pattern or
    # pca with the sibling as their one donor) is no evidence of how well it fills,
    # and the choice is made on the other cases, where there are any. (With a cluster
    # such echoes stay in the choice: measured there, leaving them out made 31 of the
    # seven gait trials' 180 fills at 2 s change, x 1.032 per gap, estimates within x2
    # 81 -> 77 %.)
    clean = ~val.echo.any(axis=1)
    only = None
    if (gap.kind == "interior" and not _weak(gap, cs) and clean.all()
            and _blended(gap.length, st.rate)):
        got = _blend(st, gap, cs, val, score)
        if got is not None:
            parts, weights, fills = got
            fill = _mix(weights, fills)
            choice = "+".join(parts)
            e_val = _blend_case_errors(val, cs, gap.length, parts, weights)
            est, how = _estimate(st, gap, cs, val, choice, e_val, fill, False,
                                 weights=weights)
            return fill, None, est, how, BLEND_PREFIX + choice
    if not np.isfinite(score[0]) and clean.any() and not clean.all():
        only = clean  # the estimate too is made on these cases
        pg_c = [pg[clean] for pg in per_gap]
        sc_c = np.array([pg.mean() if np.isfinite(sc) else np.inf
                         for pg, sc in zip(pg_c, score, strict=True)])
        best, prior = _choose(st, gap, cs, sc_c, pg_c)
        best = best if np.isfinite(score[best]) else int(np.argmin(score))
    else:
        best, prior = _choose(st, gap, cs, score, per_gap)
    if not np.isfinite(score[best]):
        return _unfilled("auto: no candidate could fill the validation gaps")
    # the real gap can have poorer surroundings than its validation gaps (one valid
    # sample between two gaps): if the choice cannot fill it, take the next validated
    # candidate by validation score
    order = [best] + [int(c) for c in np.argsort(score, kind="stable")
                      if c != best and np.isfinite(score[c])]
    vals = None
    for cand in order:
        vals = _real_fills(names[cand].split("+"), val.real, st.funcs, st.points, gap.one,
                           st.rate, st.labels, val.fails)
        if vals is not None:
            best = cand
            break
    if vals is None:
        return _unfilled("auto: no validated candidate could fill this gap "
                         f"({val.fails[0] if val.fails else 'no reason given'})")
    fill = np.mean(vals, axis=0)
    prior = prior and best == int(np.flatnonzero(np.isfinite(score))[0])
    # the validation errors themselves (the plausibility bound is for choosing)
    est, how = _estimate(st, gap, cs, val, names[best], raw[best], fill, prior, only)
    return fill, None, est, how, names[best]


def _fill_auto_serial(points: np.ndarray, gaps: GapSet, *, rate: float, labels,
                      candidates, n_validation: int, tolerance: float, wins: float,
                      siblings: int = 0, measured: np.ndarray | None = None,
                      progress: Callable[[int, int], None] | None = None) -> FillerResult:
    points = np.asarray(points, dtype=float)
    if points.ndim != 3 or points.shape[2] != 3:
        raise ValueError(f"points must be frames x markers x 3, got shape {points.shape}")
    funcs = _funcs()
    cands = tuple(CANDIDATES if candidates is None else candidates)
    for c in cands:
        if c not in funcs:
            raise ValueError(f"unknown candidate {c!r}; choose from: {', '.join(funcs)}")
    valid = ~missing3(points)
    # where a hidden truth may lie (validation gaps, siblings): measured samples only
    truth_ok = valid if measured is None else valid & np.asarray(measured, bool)
    st = _Setting(points, valid, truth_ok, funcs, cands, candidates is not None, rate,
                  labels, n_validation, tolerance, wins, siblings)
    offsets = np.concatenate([[0], np.cumsum(gaps.length)])
    out = np.full((int(offsets[-1]), 3), np.nan)
    est = np.full(len(gaps), np.nan)
    reasons: list[str | None] = []
    how: list[str | None] = []
    used: list[str | None] = []
    for i, kind in enumerate(gaps.kind):
        m = int(gaps.marker[i])
        gap = _Gap(m, labels[m] if labels else str(m), int(gaps.start[i]), int(gaps.stop[i]),
                   str(kind), gaps.select([i]))
        fill, reason, est[i], h, u = _fill_one(st, gap)
        if fill is not None:
            out[offsets[i]:offsets[i + 1]] = fill
        reasons.append(reason)
        how.append(h)
        used.append(u)
        if progress is not None:
            progress(i + 1, len(gaps))
    return FillerResult(out, reasons, estimate=est, estimate_how=how, used=used)


def _register() -> None:
    try:
        from .fill import register_filler
    except ImportError:  # pragma: no cover
        return
    register_filler("auto", fill_auto, multi_marker=True,
                    description="per gap, the method that did best on same-length gaps "
                                "hidden nearby; with an error estimate")


_register()
