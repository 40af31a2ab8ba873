"""Steps 1-3 of ``auto``: which candidates a gap gets, and its validation cases: the
marker's own gaps hidden nearby (``validation_starts``, ``matched_margin``), the real
gap's pattern of missing markers copied onto them, and siblings hidden over the real
gap's own frames (``sibling_markers``)."""

from __future__ import annotations

import numpy as np

from ..gaps import GapSet, missing3
from ..interp._single import linpred_bounds, side_run
from ..multi import MULTI_METHODS
from ..multi._common import INTERIOR_ONLY
from ..multi._donors import computed_points, nearest_candidates, window_bounds
from ..multi._kabsch import norm3
from . import _params as P
from ._common import _Cases, _Gap, _Setting


def validation_starts(valid: np.ndarray, start: int, stop: int, k: int, *,
                      length: int | None = None, margin: int = P._MARGIN,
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
    reach = max(2 * span, P._STARTS_REACH) + length + 2 * margin
    lo, hi = max(0, start - reach), min(n, stop + reach)
    if lo > 0 or hi < n:
        picked = _starts_within(*args, lo, hi)
        if picked is not None:
            return picked
    return _starts_within(*args, 0, n)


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
        return P._MARGIN
    before, after = side_run(valid, start, stop, P.MATCH_MARGIN)
    return int(min(max(min(before.size, after.size), P._MARGIN), max(P.MATCH_MARGIN, P._MARGIN)))


def sibling_markers(points: np.ndarray, valid: np.ndarray, m: int, start: int, stop: int,
                    k: int, *, margin: int = P._MARGIN, truth: np.ndarray | None = None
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
        ok &= (valid[lo:hi] & truth[lo:hi]).mean(axis=0) >= P.SIBLING_MEASURED  # a truth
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
    w, v = points[a:b], valid[a:b]
    # the marker and the nearest k first: usually they are all measured (or all
    # computed), and the farther ones need no look (the same picks as flagging all)
    computed = computed_points(w, v, np.concatenate([[m], idx[:k]]))
    if not (computed[1:] == computed[0]).all() and idx.size > k:
        computed = np.concatenate([computed, computed_points(w, v, idx[k:])])
    idx = idx[:computed.size - 1][computed[1:] == computed[0]]
    return idx[:k].astype(np.int64)


def _validation_window(points, miss_real, m, s, e, sv, kind, rate):
    """A copy of the data around validation gap ``[sv, sv + L)`` with the real gap's pattern."""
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
    if P.SIB_MASK:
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
    lo, hi = P.LENGTHS.get(name, (None, None))
    return (lo is None or length >= lo * rate) and (hi is None or length < hi * rate)


def shared_jitter(points: np.ndarray, valid: np.ndarray, m: int, s: int, e: int,
                  rate: float, n_near: int = 3) -> float:
    """How much of marker ``m``'s frame-to-frame motion near the gap ``[s, e)`` its
    nearest markers share: the largest correlation, over the ``n_near`` markers nearest
    to it at the gap's first end, of its second differences with theirs (the three axes
    pooled, frames where all are seen) over the window of the multi-marker fills
    (``window_bounds``); NaN where it cannot be measured (fewer than 10 frames, no
    marker seen at the gap's ends).

    Examples
    --------
    Two markers that jitter together, and a third whose jitter is its own:

    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> shake = rng.normal(size=(200, 3))
    >>> p = np.stack([shake, shake + 50, rng.normal(size=(200, 3)) + 100], 1)
    >>> valid = np.ones((200, 3), bool)
    >>> round(shared_jitter(p, valid, 0, 100, 102, 100.0), 3)
    1.0
    >>> bool(shared_jitter(p, valid, 2, 100, 102, 100.0) < 0.2)
    True
    """
    n = points.shape[0]
    ends = [f for f in (s - 1, e) if 0 <= f < n and valid[f, m]]
    if not ends:
        return float("nan")
    seen = valid[ends].all(axis=0)
    seen[m] = False
    idx = np.flatnonzero(seen)
    if idx.size == 0:
        return float("nan")
    idx = idx[np.argsort(norm3(points[ends[0], idx] - points[ends[0], m]),
                         kind="stable")[:n_near]]
    a, b = window_bounds(n, s, e, rate)
    w = points[a:b][:, np.concatenate([[m], idx])]
    d2 = w[2:] - 2.0 * w[1:-1] + w[:-2]  # frames x (1 + n_near) x 3
    ok = ~missing3(d2)
    best = float("nan")
    for j in range(1, idx.size + 1):  # (three markers at most)
        both = ok[:, 0] & ok[:, j]
        if both.sum() < 10:
            continue
        x = d2[both, 0].ravel()
        y = d2[both, j].ravel()
        x = x - x.mean()
        y = y - y.mean()
        den = float(np.sqrt((x @ x) * (y @ y)))
        if den > 0 and not best >= float(x @ y) / den:
            best = float(x @ y) / den
    return best


def _candidate_set(st: _Setting, gap: _Gap) -> list[str]:
    """The candidates tried on ``gap``: ``LENGTHS`` decides for an interior gap (unless
    the caller chose them); a leading or trailing gap, extrapolated on request, tries
    every candidate that extrapolates (LENGTHS was measured on interior gaps: where
    lpca has no cluster of three, pca and pattern may still fill a short one)."""
    multi = set(MULTI_METHODS)
    out = [c for c in st.cands
           if (gap.kind == "interior" or (c in multi and c not in INTERIOR_ONLY))
           and (st.explicit or gap.kind != "interior" or _tried(c, gap.length, st.rate))]
    if (P.LPCA_SHARED_MIN is not None and not st.explicit and gap.kind == "interior"
            and "lpca" in out and gap.length < round(P.LPCA_SHARED_BELOW_S * st.rate)
            and shared_jitter(st.points, st.valid, gap.marker, gap.start, gap.stop,
                              st.rate) < P.LPCA_SHARED_MIN):
        out.remove("lpca")  # (NaN: not measurable, lpca stays)
    return out


def _validation_cases(st: _Setting, gap: _Gap) -> _Cases | str:
    """The gap's validation cases (steps 1-3 of the package's docstring), or why there are none."""
    points, m, s, e, length = st.points, gap.marker, gap.start, gap.stop, gap.length
    own_ok = st.truth_ok[:, m]
    miss_real = ~st.valid[s:e]
    vlen = length
    margin = matched_margin(st.valid[:, m], s, e)
    like = (points[:, m] if gap.kind == "interior" and length < round(P.SIMILAR_BELOW_S * st.rate)
            else None)
    starts = validation_starts(own_ok, s, e, st.n_validation, margin=margin, like=like,
                               span=int(P.SIMILAR_SPAN_S * st.rate))
    if starts.size < st.n_validation and margin > P._MARGIN:  # no room: the usual 3
        starts = validation_starts(own_ok, s, e, st.n_validation)
    while starts.size == 0 and vlen > 1:
        vlen = max(1, vlen // 2)
        starts = validation_starts(own_ok, s, e, st.n_validation, length=vlen)
    if starts.size == 0:
        starts = validation_starts(own_ok, s, e, st.n_validation, length=1, margin=1)
    # siblings: the nearest other markers, hidden over the real gap's own frames (from
    # SIBLINGS_S, 0.05 s, and where the marker's own validation gaps are few or short)
    own_weak = vlen < length or starts.size < P.WEAK_BELOW
    sib = (sibling_markers(points, st.valid, m, s, e, st.siblings, truth=st.truth_ok)
           if st.siblings and (own_weak or length >= round(P.SIBLINGS_S * st.rate)) else [])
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
