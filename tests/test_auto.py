"""auto: chooses only among what it validated, fills exactly what is exact, says how it knows."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import noisy_sines_with_gap, validation_reach
from mocapinterp import auto as A
from mocapinterp.auto import _cases, _choice, _estimates, _params, _run, _validation
from mocapinterp.gaps import GapSet, find_gaps
from mocapinterp.interp._single import FillerResult


def cluster(n_frames=400, seed=0):
    """Four markers of a rigid cluster translating and rotating slowly, plus a far one."""
    rng = np.random.default_rng(seed)
    shape = rng.normal(scale=60.0, size=(5, 3))
    t = np.linspace(0, 4, n_frames)
    a = 0.6 * np.sin(1.5 * t)
    c, s, z, o = np.cos(a), np.sin(a), 0 * t, 1 + 0 * t
    rot = np.stack([np.stack([c, -s, z], 1), np.stack([s, c, z], 1), np.stack([z, z, o], 1)], 1)
    trans = np.stack([500 * t, 30 * np.sin(3 * t), 900 + 0 * t], 1)
    return np.einsum("tij,mj->tmi", rot, shape) + trans[:, None]


def test_validation_starts_are_near_valid_and_disjoint():
    v = np.ones(300, bool)
    v[100:120] = False
    v[150:152] = False
    starts = A.validation_starts(v, 100, 120, 4)
    assert starts.size == 4
    for s in starts:
        assert v[s - 3:s + 20 + 3].all()
    assert all(abs(a - b) >= 20 for i, a in enumerate(starts) for b in starts[i + 1:])
    assert np.abs(starts - 100).max() < 120


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), length=st.integers(1, 12), k=st.integers(1, 6),
       margin=st.integers(1, 8), span=st.integers(0, 300), alike=st.booleans())
def test_validation_starts_are_valid_and_disjoint_either_way(seed, length, k, margin,
                                                             span, alike):
    rng = np.random.default_rng(seed)
    n = 400
    v = rng.random(n) > 0.03  # a few random holes
    start = int(rng.integers(margin + 1, n - length - margin - 1))
    v[start - margin:start] = True
    v[start + length:start + length + margin] = True
    v[start:start + length] = False
    y = np.cumsum(rng.normal(size=(n, 3)), axis=0)
    starts = A.validation_starts(v, start, start + length, k, margin=margin,
                                 like=y if alike else None, span=span)
    assert starts.size <= k
    for s in starts:
        assert v[s - margin:s + length + margin].all()  # its margins valid, off the gap
    assert all(abs(a - b) >= length for i, a in enumerate(starts) for b in starts[i + 1:])


@settings(max_examples=120, deadline=None)
@given(seed=st.integers(0, 10_000), length=st.integers(1, 60), k=st.integers(1, 6),
       margin=st.integers(1, 8), span=st.sampled_from([0, 20, 200, 700]),
       alike=st.booleans(), holes=st.sampled_from([0.01, 0.2, 0.6, 0.97]),
       where=st.floats(0.0, 1.0), n=st.sampled_from([150, 600, 4000]))
def test_validation_starts_searched_near_the_gap_equal_the_whole_search(
        seed, length, k, margin, span, alike, holes, where, n):
    # long trajectories (the search near the gap is a shortcut) and short ones (shorter
    # than the similarity span), sparse or dense visibility, gaps near either end: the
    # picks must be exactly the whole search's
    rng = np.random.default_rng(seed)
    v = rng.random(n) > holes
    v[(rng.integers(0, n, 3)[:, None] + np.arange(n // 10)) % n] = False  # long holes too
    start = int(margin + 1 + where * (n - length - 2 * margin - 2))
    v[start - margin:start] = True
    v[start + length:start + length + margin] = True
    v[start:start + length] = False
    y = np.cumsum(rng.normal(size=(n, 3)), axis=0)
    like = y if alike else None
    got = A.validation_starts(v, start, start + length, k, margin=margin, like=like, span=span)
    whole = _cases._starts_within(v, start, start + length, k, length, margin, like, span, 0, n)
    assert whole is not None and got.tolist() == whole.tolist()


def test_validation_starts_none_when_no_room():
    v = np.zeros(50, bool)
    v[:10] = True
    assert A.validation_starts(v, 10, 50, 3).size == 0


def test_line_is_filled_exactly_with_a_zero_estimate():
    t = np.arange(300.0)[:, None]
    p = np.stack([np.hstack([t, 2 * t, 0 * t + k]) for k in range(4)], 1)
    truth = p.copy()
    p[100:110, 0] = np.nan
    p[200:240, 2] = np.nan
    gaps = find_gaps(p)
    res = A.fill_auto(p, gaps, rate=100.0, jobs=1)
    frames, markers, _ = gaps.sample_index()
    np.testing.assert_allclose(res.values, truth[frames, markers], atol=1e-6)
    assert res.reasons == [None, None]
    np.testing.assert_allclose(res.estimate, 0.0, atol=1e-6)
    assert all("validation: 5 hidden" in h for h in res.estimate_how)


def test_validation_gaps_lie_on_measured_samples_only(monkeypatch):
    """Samples an earlier tool interpolated (residual 0) are no truth to validate on."""
    monkeypatch.setattr(_params, "SIMILAR_BELOW_S", 0.0)  # the nearest candidates: reach shows it
    p = noisy_sines_with_gap()
    gaps = find_gaps(p)
    measured = np.ones(p.shape[:2], bool)
    measured[200:400, 0] = False  # around the gap: interpolated by another tool
    near = A.fill_auto(p, gaps, rate=100.0, jobs=1)
    far = A.fill_auto(p, gaps, rate=100.0, jobs=1, measured=measured)
    assert validation_reach(near.estimate_how[0]) < 60
    assert validation_reach(far.estimate_how[0]) > 100  # beyond the interpolated stretch
    assert far.reasons == [None] and np.isfinite(far.estimate[0])


def test_short_gaps_are_validated_where_the_marker_moves_alike():
    """Below SIMILAR_BELOW_S the validation gaps are those whose neighbours move as the
    real gap's do: here the fast half of a trajectory that changes pace at frame 300."""
    t = np.arange(600.0)
    phase = np.where(t < 300, t / 40, 300 / 40 + (t - 300) / 8)  # slow, then 5x faster
    y = np.stack([np.sin(phase), np.cos(phase), 0 * t], axis=1) * 100
    v = np.ones(600, bool)
    v[303:308] = False
    like = A.validation_starts(v, 303, 308, 5, margin=8, like=y, span=200)
    nearest = A.validation_starts(v, 303, 308, 5, margin=8)
    assert (like >= 300).all() and (nearest < 300).any()
    p = np.stack([y + [0.0, 0.0, 50.0 * k] for k in range(4)], axis=1)
    p[303:308, 0] = np.nan
    res = A.fill_auto(p, find_gaps(p), rate=100.0, jobs=1)
    assert res.reasons == [None] and "within" in res.estimate_how[0]


def test_rigid_cluster_is_filled_exactly():
    truth = cluster()
    p = truth.copy()
    p[150:230, 1] = np.nan
    res = A.fill_auto(p, find_gaps(p), rate=100.0)
    np.testing.assert_allclose(res.values, truth[150:230, 1], atol=1e-5)
    assert res.estimate[0] < 1e-4


@pytest.mark.parametrize(("gap", "cands"), [
    (5, ("linear", "hermite")),  # 0.05 s: one choice
    (20, ("linear", "hermite", "spline")),  # 0.2 s: a blend of what validated
])
def test_never_picks_a_method_it_did_not_validate(monkeypatch, gap, cands):
    """A candidate that fails every validation but would happily fill must never be used."""
    calls: list[tuple[str, bool]] = []
    funcs = _run._funcs()
    real = {}

    def wrap(name, func):
        def inner(points, gaps, **kw):
            validation = points is not real["points"]
            calls.append((name, validation))
            if name == "linear" and validation:  # refuses every validation gap
                n = int(gaps.length.sum())
                return FillerResult(np.full((n, 3), np.nan), ["refused"] * len(gaps))
            return func(points, gaps, **kw)
        return inner

    monkeypatch.setattr(_run, "_funcs", lambda: {k: wrap(k, f) for k, f in funcs.items()})
    t = np.arange(200.0)[:, None]
    p = np.stack([np.hstack([t, 0 * t, 0 * t + k]) for k in range(4)], 1)
    p[80:80 + gap, 0] = np.nan
    real["points"] = p
    res = A.fill_auto(p, find_gaps(p), rate=100.0, candidates=cands, jobs=1)
    validated = {n for n, v in calls if v and n != "linear"}
    for u in res.used:
        assert set(A.used_parts(u)) <= validated
    real_calls = {n for n, v in calls if not v}
    assert real_calls <= validated


def test_edge_gaps_use_only_multi_marker_methods():
    truth = cluster()
    p = truth.copy()
    p[:40, 2] = np.nan
    p[370:, 3] = np.nan
    res = A.fill_auto(p, find_gaps(p), rate=100.0)
    for u in res.used:
        assert set(u.split("+")) <= {"pca", "rigid", "pattern"}
    np.testing.assert_allclose(res.values[:40], truth[:40, 2], atol=1e-4)


def test_a_short_edge_gap_tries_every_method_that_extrapolates():
    # a 6-frame trailing gap where two of the cluster's markers drop out too: lpca and
    # rigid have no cluster of three, and the length bounds that leave pca and pattern
    # out of short interior gaps (lpca does what they do there) must not leave the gap
    # unfilled
    truth = cluster()
    p = truth.copy()
    p[394:, [0, 1, 3]] = np.nan
    g = find_gaps(p)
    res = A.fill_auto(p, g.select(g.marker == 3), rate=100.0)
    assert res.reasons == [None]
    assert set(res.used[0].split("+")) <= {"pca", "pattern"}
    np.testing.assert_allclose(res.values, truth[394:, 3], atol=1e-4)


def test_single_marker_only_candidates_leave_edge_gaps():
    p = cluster()
    p[:40, 2] = np.nan
    res = A.fill_auto(p, find_gaps(p), rate=100.0, candidates=("hermite",))
    assert "no candidate that uses other markers" in res.reasons[0]
    assert np.isnan(res.values).all() and res.used == [None]


def test_no_room_to_validate_is_said():
    p = cluster(n_frames=60)
    p[:, 0] = np.nan
    p[20:22, 0] = 1.0  # two lonely samples, then the gap, nothing after to validate on
    p[22:58, 0] = np.nan
    gaps = GapSet(np.array([0]), np.array([22]), np.array([58]), 60)
    res = A.fill_auto(p, gaps, rate=100.0, siblings=0)
    assert res.reasons[0].startswith("auto: no valid stretch")


def test_siblings_validate_a_gap_the_marker_has_no_room_for():
    # as above, but now the nearest other markers are hidden over the gap's frames instead
    full = cluster(n_frames=60)
    p = full.copy()
    p[:, 0] = np.nan
    p[15:22, 0] = full[15:22, 0]  # too few samples for a 36-frame validation gap
    gaps = GapSet(np.array([0]), np.array([22]), np.array([58]), 60)
    res = A.fill_auto(p, gaps, rate=100.0)
    assert res.reasons[0] is None
    assert "nearest markers hidden over the same frames" in res.estimate_how[0]
    assert "gaps of this marker" not in res.estimate_how[0]
    np.testing.assert_allclose(res.values, full[22:58, 0], atol=1e-6)
    assert res.estimate[0] < 1e-6


def test_two_processes_give_the_same_result():
    truth = cluster(n_frames=300)
    p = truth.copy()
    rng = np.random.default_rng(3)
    for m in range(5):
        for s in rng.choice(np.arange(20, 260, 30), 3, replace=False):
            p[s:s + rng.integers(1, 12), m] = np.nan
    gaps = find_gaps(p)
    calls = {1: [], 2: []}
    one = A.fill_auto(p, gaps, rate=100.0, jobs=1, progress=lambda *a: calls[1].append(a))
    two = A.fill_auto(p, gaps, rate=100.0, jobs=2, progress=lambda *a: calls[2].append(a))
    np.testing.assert_array_equal(one.values, two.values)
    np.testing.assert_array_equal(one.estimate_range, two.estimate_range)
    assert one.estimate_range.shape == (len(gaps), 2)
    assert one.used == two.used and one.reasons == two.reasons
    # progress: (done, total) in this process, never backwards, ending with all done
    n = len(gaps)
    assert calls[1] == [(i + 1, n) for i in range(n)]
    done = [d for d, t in calls[2]]
    assert {t for _, t in calls[2]} == {n} and done == sorted(done) and done[-1] == n


def _fill_in_a_pool_worker(p):
    # a worker of the caller's own pool: auto must not start a pool of its own
    def refuse(*a, **k):
        raise AssertionError("a pool inside a pool worker")

    _run.ProcessPoolExecutor = refuse
    gaps = find_gaps(p)
    return len(gaps), A.fill_auto(p, gaps, rate=100.0, candidates=("linear",)).reasons


def test_auto_stays_in_a_pool_worker_of_the_caller():
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    p = cluster(n_frames=2000)
    for k in range(210):  # over the 200 gaps from which auto shares its work
        p[20 + 9 * k:23 + 9 * k, k % 4] = np.nan
    with ProcessPoolExecutor(1, mp_context=mp.get_context("fork")) as pool:
        n, reasons = pool.submit(_fill_in_a_pool_worker, p).result()
    assert n >= 200 and reasons == [None] * n


def jittery(shared: bool, n_frames=400, seed=0):
    """The rigid cluster, each marker shaken each frame by 1 mm: the same shake for all
    (``shared``, as markers computed from one noisy segment pose) or each its own."""
    rng = np.random.default_rng(seed)
    p = cluster(n_frames, seed)
    shake = rng.normal(size=(n_frames, 1 if shared else p.shape[1], 3))
    return p + shake


@pytest.mark.parametrize("case, low, high", [
    ("shared", 0.99, 1.0),
    ("own", -0.3, 0.3),
    ("marker unseen at the ends", None, None),
    ("no other marker", None, None),
])
def test_shared_jitter(case, low, high):
    p = jittery(case == "shared")
    valid = ~np.isnan(p).any(axis=2)
    if case == "marker unseen at the ends":
        valid[199:203, 1] = False
    if case == "no other marker":
        p, valid = p[:, 1:2], valid[:, 1:2]
    m = 0 if case == "no other marker" else 1
    c = _cases.shared_jitter(p, valid, m, 200, 202, 100.0)
    if low is None:
        assert np.isnan(c)
    else:
        assert low <= c <= high


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), n_markers=st.integers(1, 6),
       start=st.integers(0, 60), length=st.integers(1, 5), holes=st.floats(0.0, 0.5))
def test_shared_jitter_is_a_correlation_or_nan(seed, n_markers, start, length, holes):
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(80, n_markers, 3)).cumsum(axis=0)
    p[rng.random((80, n_markers)) < holes] = np.nan
    valid = ~np.isnan(p).any(axis=2)
    c = _cases.shared_jitter(p, valid, 0, start, min(start + length, 80), 100.0)
    assert np.isnan(c) or -1.0 - 1e-12 <= c <= 1.0 + 1e-12


@pytest.mark.parametrize("shared, length, setting, tried", [
    (True, 3, {}, True),                                  # the cluster shakes with it
    (False, 3, {}, False),                                # its shake is its own
    (False, 5, {}, True),                                 # 0.05 s: always tried
    (False, 3, {"LPCA_SHARED_MIN": None}, True),          # the rule turned off
    (False, 3, {"explicit": True}, True),                 # the caller's candidates
])
def test_lpca_is_tried_on_the_shortest_gaps_where_the_cluster_shares_the_jitter(
        monkeypatch, shared, length, setting, tried):
    p = jittery(shared)
    p[200:200 + length, 1] = np.nan
    for k, v in setting.items():
        if k != "explicit":
            monkeypatch.setattr(_params, k, v)
    seen = []
    real = _run._validate

    def spy(st, gap, cset, cs):
        seen.append(list(cset))
        return real(st, gap, cset, cs)

    monkeypatch.setattr(_run, "_validate", spy)
    cands = ("lpca", "xpred", "gcv", "linear") if setting.get("explicit") else None
    res = A.fill_auto(p, find_gaps(p), rate=100.0, jobs=1, candidates=cands)
    assert ("lpca" in seen[0]) == tried
    assert "xpred" in seen[0]
    assert set(A.used_parts(res.used[0])) <= set(seen[0])


@pytest.mark.parametrize(("scale", "shift"), [
    (1e-3, 0.0),                        # the same trial stored in metres (BKIN, test1)
    (1.0, np.array([5e3, -3e3, 1e4])),  # the lab's origin 10 m away
])
def test_choices_do_not_depend_on_the_units_or_the_origin(scale, shift):
    """Nothing in ``auto`` is an absolute length: the same motion in other units or
    about another origin gets the same methods, the same fills and the same estimates
    (in its own units), to rounding: ``xpred``'s nearly singular normal equations make
    that 10^-6 mm here. Measured on real trials too (twenty-third session: Qualisys,
    Eb015pi and the benchmark's, 231 gaps, every method the same)."""
    rng = np.random.default_rng(5)
    p = cluster(n_frames=400, seed=2) + rng.normal(scale=0.4, size=(400, 5, 3))
    for m, s, n in [(0, 100, 3), (1, 200, 12), (2, 260, 30), (4, 150, 6), (3, 330, 1)]:
        p[s:s + n, m] = np.nan
    gaps = find_gaps(p)
    a = A.fill_auto(p, gaps, rate=100.0, jobs=1)
    b = A.fill_auto(p * scale + shift, gaps, rate=100.0, jobs=1)
    assert b.used == a.used and b.reasons == a.reasons
    np.testing.assert_allclose((b.values - shift) / scale, a.values, rtol=0, atol=1e-5)
    np.testing.assert_allclose(b.estimate / scale, a.estimate, rtol=1e-6)
    np.testing.assert_allclose(b.estimate_range / scale, a.estimate_range, rtol=1e-6)


_LN2 = float(np.log(2.0))


@pytest.mark.parametrize(("estimate", "errors", "expected"), [
    # one case: the prior's spread alone, 0.5 in log scale, sqrt(1 + 1) for n = 1
    (1.0, [1.0], np.exp(np.array([-1, 1]) * 1.2815516 * 0.5 * np.sqrt(2.0))),
    # three cases a factor 2 apart each way: their variance (ln 2)^2 for 2 degrees of
    # freedom pooled with the prior's 0.25 for 4
    (2.0, [1.0, 2.0, 4.0], 2.0 * np.exp(np.array([-1, 1]) * 1.2815516 * np.sqrt(
        (2 * _LN2**2 + 4 * 0.25) / 6) * np.sqrt(4 / 3))),
    # identical cases: narrower than the prior, never zero width
    (3.0, [3.0] * 8, 3.0 * np.exp(np.array([-1, 1]) * 1.2815516 * np.sqrt(1 / 11)
                                 * np.sqrt(9 / 8))),
    (0.0, [0.0, 0.0, 1e-3], (0.0, 1e-3)),  # exact validation fills: (0, the largest)
    (float("nan"), [1.0, 2.0], (np.nan, np.nan)),
    (1.0, [], (np.nan, np.nan)),  # no cases: no range
])
def test_estimate_range(estimate, errors, expected):
    got = _estimates.estimate_range(estimate, np.array(errors, float))
    np.testing.assert_allclose(got, expected, rtol=1e-6)


def test_estimate_range_adds_what_the_cases_cannot_show():
    e = np.array([1.0, 2.0, 4.0])
    s2 = (2 * _LN2**2 + 4 * 0.25) / 6 * (4 / 3)
    got = _estimates.estimate_range(2.0, e, extra_sd=0.7)
    np.testing.assert_allclose(got, 2.0 * np.exp(np.array([-1, 1]) * 1.2815516
                                                 * np.sqrt(s2 + 0.49)), rtol=1e-6)


def test_own_cases_alone_give_a_wider_range(monkeypatch):
    """A 3-frame gap at 100 Hz is under SIBLINGS_S: its evidence is the marker's own
    cases at other moments, and its range carries RANGE_OWN_ONLY_SD; a 0.1 s gap has
    siblings over its own frames and does not."""
    rng = np.random.default_rng(4)
    p = cluster(n_frames=400, seed=3) + rng.normal(scale=0.3, size=(400, 5, 3))
    p[200:203, 0] = np.nan
    p[120:130, 1] = np.nan
    gaps = find_gaps(p)
    wide = A.fill_auto(p, gaps, rate=100.0, jobs=1)
    monkeypatch.setattr(_params, "RANGE_OWN_ONLY_SD", 0.0)
    plain = A.fill_auto(p, gaps, rate=100.0, jobs=1)
    np.testing.assert_array_equal(wide.estimate, plain.estimate)
    width = wide.estimate_range[:, 1] / wide.estimate_range[:, 0]
    width0 = plain.estimate_range[:, 1] / plain.estimate_range[:, 0]
    short = int(np.flatnonzero(gaps.length == 3)[0])
    longer = int(np.flatnonzero(gaps.length == 10)[0])
    assert "nearest markers" not in wide.estimate_how[short]
    assert "nearest markers" in wide.estimate_how[longer]
    assert width[short] > width0[short] and width[longer] == width0[longer]


@settings(max_examples=80, deadline=None)
@given(errors=st.lists(st.floats(1e-3, 1e3), min_size=1, max_size=12),
       scale=st.floats(1e-3, 1e3), level=st.floats(0.5, 0.95))
def test_estimate_range_brackets_the_estimate_and_scales_with_it(errors, scale, level):
    e = np.array(errors)
    est = float(np.median(e))
    lo, hi = _estimates.estimate_range(est, e, level=level)
    assert 0 < lo < est < hi
    assert lo * hi == pytest.approx(est**2, rel=1e-9)  # symmetric in log scale
    lo2, hi2 = _estimates.estimate_range(est * scale, e * scale, level=level)
    assert (lo2, hi2) == (pytest.approx(lo * scale, rel=1e-9), pytest.approx(hi * scale,
                                                                             rel=1e-9))
    lo3, hi3 = _estimates.estimate_range(est, e, level=min(0.99, level + 0.04))
    assert lo3 < lo and hi3 > hi  # a higher level, a wider range


def test_every_estimate_comes_with_its_range():
    rng = np.random.default_rng(3)
    p = cluster(n_frames=400, seed=1) + rng.normal(scale=0.3, size=(400, 5, 3))
    for m, s, n in [(0, 100, 3), (1, 200, 12), (2, 260, 30), (4, 0, 10)]:
        p[s:s + n, m] = np.nan
    p[:, 3] = np.nan  # never seen: unfilled, no estimate, no range
    gaps = find_gaps(p)
    r = A.fill_auto(p, gaps, rate=100.0, jobs=1)
    assert r.estimate_range.shape == (len(gaps), 2)
    has = np.isfinite(r.estimate)
    assert has.sum() >= 3
    lo, hi = r.estimate_range[has].T
    assert (lo < r.estimate[has]).all() and (r.estimate[has] < hi).all()
    assert np.isnan(r.estimate_range[~has]).all()


def test_unknown_candidate_is_refused():
    p = cluster(n_frames=50)
    with pytest.raises(ValueError, match="unknown candidate 'nope'"):
        A.fill_auto(p, find_gaps(p), candidates=("nope",))


def test_falls_back_to_the_next_validated_candidate_when_the_choice_cannot_fill():
    """One valid sample between two gaps: spline validates (margins elsewhere) but cannot
    fill the real gap; auto then uses the next validated candidate instead of giving up."""
    t = np.arange(300.0)[:, None]
    p = np.stack([np.hstack([t, 3 * t, 0 * t + k]) for k in range(3)], 1)
    truth = p.copy()
    p[100:105, 0] = np.nan
    p[106:110, 0] = np.nan
    gaps = find_gaps(p)
    res = A.fill_auto(p, gaps, rate=100.0, candidates=("spline", "linear"), jobs=1)
    assert res.reasons == [None, None]
    assert res.used[1] == "linear"
    frames, markers, _ = gaps.sample_index()
    np.testing.assert_allclose(res.values, truth[frames, markers], atol=1e-9)


def test_a_long_fill_that_breaks_the_rigid_distances_is_not_chosen(monkeypatch):
    """A candidate perfect on every validation case but 40 mm off on the real gap: the
    real fill's distances to the marker's rigid donors give it away (long gaps only)."""
    truth = cluster()
    p = truth.copy()
    p[150:230, 1] = np.nan  # 0.8 s
    funcs = _run._funcs()

    def off_on_the_real_gap(points, gaps, **kw):
        r = funcs["lpca"](points, gaps, **kw)
        if points is p:
            return FillerResult(np.asarray(r.values) + [40.0, 0.0, 0.0], r.reasons)
        return r

    monkeypatch.setattr(_run, "_funcs", lambda: {**funcs, "lpca": off_on_the_real_gap})
    res = A.fill_auto(p, find_gaps(p), rate=100.0, candidates=("lpca", "pca"), jobs=1)
    assert "lpca" not in res.used[0]
    err = np.sqrt(np.mean(np.sum((res.values - truth[150:230, 1]) ** 2, axis=1)))
    assert err < 10.0
    monkeypatch.setattr(_params, "PLAUSIBLE", False)  # without the check it takes the bait
    res = A.fill_auto(p, find_gaps(p), rate=100.0, candidates=("lpca", "pca"), jobs=1)
    assert res.used == ["lpca"]
    np.testing.assert_allclose(res.values - truth[150:230, 1], [[40.0, 0, 0]] * 80, atol=1e-5)


@pytest.mark.parametrize(("shift", "low", "high"), [
    (0.0, 0.0, 1e-6),     # the truth keeps every distance: no bound
    (10.0, 1.0, 10.0),    # 10 mm off: a bound above zero and never above the error
    (100.0, 20.0, 100.0),
])
def test_distance_bound_is_a_lower_bound(shift, low, high):
    truth = cluster()
    p = truth.copy()
    p[150:230, 1] = np.nan
    ref = _choice._distance_reference(p, ~np.isnan(p).any(axis=2), 1, 150, 230, 100.0)
    b = _choice._distance_bound(ref, truth[150:230, 1] + [shift, 0.0, 0.0])
    assert low <= b <= high


@pytest.mark.parametrize("length", [5, 20])  # 0.05 and 0.2 s at 100 Hz
def test_short_gaps_are_chosen_on_siblings_too(monkeypatch, length):
    """From ``SIBLINGS_S`` (0.05 s) a gap's candidates are validated on its siblings as
    well: the fillers run on the siblings' cases, and the estimate names them."""
    truth = cluster()
    rng = np.random.default_rng(4)
    p = truth + rng.normal(scale=0.5, size=truth.shape)
    p[150:150 + length, 1] = np.nan
    funcs = _run._funcs()
    seen = set()

    def spy(points, gaps, **kw):
        seen.add(int(gaps.marker[0]))
        return funcs["gcv"](points, gaps, **kw)

    monkeypatch.setattr(_run, "_funcs", lambda: {**funcs, "gcv": spy})
    res = A.fill_auto(p, find_gaps(p), rate=100.0, jobs=1)
    assert seen - {1}  # a sibling's case, filled by a candidate
    assert "3 nearest markers hidden over the same frames" in res.estimate_how[0]
    assert "(estimate only)" not in res.estimate_how[0]
    assert np.isfinite(res.estimate[0]) and res.estimate[0] > 0


def test_no_siblings_below_siblings_s():
    truth = cluster()
    rng = np.random.default_rng(4)
    p = truth + rng.normal(scale=0.5, size=truth.shape)
    p[150:154, 1] = np.nan  # 0.04 s at 100 Hz: below SIBLINGS_S and EST_SIBLINGS_S
    res = A.fill_auto(p, find_gaps(p), rate=100.0, jobs=1)
    assert "nearest markers" not in res.estimate_how[0]


@pytest.mark.parametrize(("length", "only_estimate"), [(4, False), (5, True), (20, True)])
def test_siblings_s_keeps_short_choices_on_the_marker_s_own_cases(monkeypatch, length,
                                                                  only_estimate):
    """With ``SIBLINGS_S`` 0.5 (before the twenty-first session) a short gap is chosen on
    the marker's own cases; from ``EST_SIBLINGS_S`` (0.05 s) the siblings inform the
    estimate only, and the fill is the same without them."""
    monkeypatch.setattr(_params, "SIBLINGS_S", 0.5)
    truth = cluster()
    rng = np.random.default_rng(4)
    p = truth + rng.normal(scale=0.5, size=truth.shape)
    p[150:150 + length, 1] = np.nan
    with_sib = A.fill_auto(p, find_gaps(p), rate=100.0, jobs=1)
    monkeypatch.setattr(_params, "EST_SIBLINGS", 0)
    without = A.fill_auto(p, find_gaps(p), rate=100.0, jobs=1)
    assert with_sib.used == without.used
    np.testing.assert_array_equal(with_sib.values, without.values)
    assert ("(estimate only)" in with_sib.estimate_how[0]) == only_estimate
    assert "nearest markers" not in without.estimate_how[0]


def test_a_blend_hears_its_siblings_with_the_marker_filled(monkeypatch):
    """``BLEND_EST_FILLED``: a blend's estimate takes its siblings with the marker as
    the blend filled it; the fill itself is the same either way."""
    truth = cluster()
    rng = np.random.default_rng(4)
    p = truth + rng.normal(scale=0.5, size=truth.shape)
    p[150:170, 1] = np.nan  # 0.2 s: blended
    calls = []
    real = _estimates._sibling_estimates

    def spy(st, gap, cs, choice, fill, weights=None):
        calls.append(weights is not None)
        return real(st, gap, cs, choice, fill, weights)

    monkeypatch.setattr(_estimates, "_sibling_estimates", spy)
    filled = A.fill_auto(p, find_gaps(p), rate=100.0, jobs=1)
    assert filled.used[0].startswith(A.BLEND_PREFIX)
    assert "3 in the estimate with the marker as filled" in filled.estimate_how[0]
    assert calls == [True]  # the blend's own weights fill the siblings
    monkeypatch.setattr(_params, "BLEND_EST_FILLED", False)
    hidden = A.fill_auto(p, find_gaps(p), rate=100.0, jobs=1)
    assert hidden.used == filled.used
    np.testing.assert_array_equal(hidden.values, filled.values)
    assert "with the marker as filled" not in hidden.estimate_how[0]
    assert calls == [True]  # no estimate-only siblings: the choice's own cases


def test_sibling_cases_of_a_long_gap_see_the_marker_filled(monkeypatch):
    """A sibling's validation case gets the gap's marker filled by the candidate's own
    fill of the real gap (the real fill has the sibling as a donor)."""
    truth = cluster()
    p = truth.copy()
    p[150:230, 1] = np.nan  # 0.8 s: siblings
    funcs = _run._funcs()
    seen = []

    def spy(points, gaps, **kw):
        if points is not p and int(gaps.marker[0]) != 1:  # a sibling's case
            g0, g1 = int(gaps.start[0]), int(gaps.stop[0])
            seen.append(bool(np.isfinite(points[g0:g1, 1]).all()))
        return funcs["rigid"](points, gaps, **kw)

    monkeypatch.setattr(_run, "_funcs", lambda: {**funcs, "rigid": spy})
    A.fill_auto(p, find_gaps(p), rate=100.0, candidates=("rigid",), jobs=1)
    assert seen and all(seen)


@pytest.mark.parametrize("mask", [True, False])
def test_sibling_cases_hide_the_sibling_where_the_marker_is_missing(monkeypatch, mask):
    """With ``SIB_MASK``, a sibling's case has the marker's other gaps too: the sibling
    learns from the frames the marker's own fill learns from."""
    truth = cluster()
    p = truth.copy()
    p[150:230, 1] = np.nan  # 0.8 s: siblings
    p[100:120, 1] = np.nan  # another gap of the marker, inside the fills' windows
    funcs = _run._funcs()
    seen = []

    def spy(points, gaps, **kw):
        k = int(gaps.marker[0])
        if points is not p and k != 1:  # a sibling's case
            g0, g1 = int(gaps.start[0]), int(gaps.stop[0])
            other = np.isnan(points[:, 1, 0])
            other[g0:g1] = False
            assert other.any()
            seen.append(bool(np.isnan(points[other, k, 0]).all()))
        return funcs["rigid"](points, gaps, **kw)

    monkeypatch.setattr(_params, "SIB_MASK", mask)
    monkeypatch.setattr(_run, "_funcs", lambda: {**funcs, "rigid": spy})
    A.fill_auto(p, find_gaps(p), rate=100.0, candidates=("rigid",), jobs=1)
    assert seen and all(s_ is mask for s_ in seen)


@pytest.mark.parametrize(
    ("holes", "gap", "expected"),
    [
        ([], (50, 55), 8),             # plenty of room: as many as linpred reads
        ([(45, 46)], (50, 55), 4),     # four valid samples before the gap
        ([(48, 49)], (50, 55), 3),     # one before: never fewer than 3
        ([], (0, 10), 3),              # a leading gap
    ],
)
def test_validation_gaps_get_the_real_gaps_neighbours(holes, gap, expected):
    v = np.ones(200, bool)
    v[gap[0]:gap[1]] = False
    for a, b in holes:
        v[a:b] = False
    assert A.matched_margin(v, *gap) == expected


def test_linpred_is_validated_on_the_marker_alone_and_not_for_long_gaps(monkeypatch):
    # (and lpred, with its possible donors, as wide as it learns from)
    t = np.arange(1000.0)[:, None]  # room for 1 s windows around the cases
    p = np.concatenate([np.hstack([np.sin(t / 9 + k), np.cos(t / 7), t / 50])[:, None]
                        for k in range(4)], axis=1) * 100
    truth = p.copy()
    p[300:306, 0] = np.nan   # 0.06 s at 100 Hz: linpred is a candidate, lpred is not
    p[100:160, 1] = np.nan   # 0.6 s: neither is
    p[400:415, 2] = np.nan   # 0.15 s: both are
    funcs = _run._funcs()
    calls, lpred_frames = [], []

    def spy(points, gaps, **kw):
        calls.append((int(gaps.stop[0] - gaps.start[0]), points.shape[1]))
        return funcs["linpred"](points, gaps, **kw)

    def spy_lpred(points, gaps, **kw):
        lpred_frames.append((int(gaps.stop[0] - gaps.start[0]), points.shape[0]))
        return funcs["lpred"](points, gaps, **kw)

    monkeypatch.setattr(_run, "_funcs", lambda: {**funcs, "linpred": spy, "lpred": spy_lpred})
    # linpred in xpred's place among the candidates (as until the ninth session)
    monkeypatch.setattr(_params, "CANDIDATES", tuple("linpred" if c == "xpred" else c
                                               for c in _params.CANDIDATES))
    res = A.fill_auto(p, find_gaps(p), rate=100.0, jobs=1)
    assert {n for n, _ in calls} == {6, 15}
    # validation cases are one-marker copies; the real gap sees the whole trial
    assert sum(w == 1 for _, w in calls) >= 10 and sum(w == 4 for _, w in calls) <= 2
    # lpred's cases are as wide as it learns from (1 s on each side at 100 Hz)
    assert {n for n, _ in lpred_frames} == {15} and min(f for _, f in lpred_frames) >= 215
    np.testing.assert_allclose(res.values[:6], truth[300:306, 0], atol=1e-3)


def test_xpred_is_validated_with_its_donors_as_wide_as_it_learns_and_not_for_long_gaps(
        monkeypatch):
    t = np.arange(1000.0)[:, None]
    p = np.concatenate([np.hstack([np.sin(t / 9 + k), np.cos(t / 7), t / 50])[:, None]
                        for k in range(4)], axis=1) * 100
    truth = p.copy()
    p[500:506, 0] = np.nan   # 0.06 s at 100 Hz: xpred is a candidate
    p[100:160, 1] = np.nan   # 0.6 s: it is not
    p[700:715, 2] = np.nan   # 0.15 s: it is
    assert "xpred" in _params.CANDIDATES and "linpred" not in _params.CANDIDATES
    funcs = _run._funcs()
    calls = []

    def spy(points, gaps, **kw):
        calls.append((int(gaps.stop[0] - gaps.start[0]), points.shape))
        return funcs["xpred"](points, gaps, **kw)

    monkeypatch.setattr(_run, "_funcs", lambda: {**funcs, "xpred": spy})
    res = A.fill_auto(p, find_gaps(p), rate=100.0, jobs=1)
    assert {n for n, _ in calls} == {6, 15}
    # the cases have the marker's possible donors (here the four markers; a sibling's
    # case of the choice lacks the gap's marker, missing there) and are as wide as
    # xpred learns from: 2 s on each side at 100 Hz, within the trial. Five own cases
    # a gap, and the real fills, have all four
    assert all(shape[1] >= 3 for _, shape in calls)
    assert sum(shape[1] == 4 for _, shape in calls) >= 10
    assert sum(shape[1] == 3 for _, shape in calls) >= 2  # the siblings' cases
    assert min(shape[0] for _, shape in calls) >= 2 * 200 - 100
    np.testing.assert_allclose(res.values[:6], truth[500:506, 0], atol=1e-3)


@pytest.mark.parametrize("drop, linear_cases", [(2.0, _params.RACE_AFTER), (0.0, 5)])
def test_a_hopeless_incumbent_leaves_the_race_on_a_short_gap(monkeypatch, drop, linear_cases):
    # on a sine, the straight line (the incumbent here) is far worse than the spline on
    # every validation gap: outside the RACE_KEEP best (here 1), it is not tried after
    # the first RACE_AFTER cases with RACE_DROP, and on every case without (``calls``
    # has a method's name once per gap it filled: its cases come several to a call)
    calls: list[str] = []
    funcs = _run._funcs()

    def wrap(name, func):
        def inner(points, gaps, **kw):
            calls.extend([name] * len(gaps))
            return func(points, gaps, **kw)
        return inner

    monkeypatch.setattr(_run, "_funcs", lambda: {k: wrap(k, f) for k, f in funcs.items()})
    monkeypatch.setattr(_params, "RACE_DROP", drop)
    monkeypatch.setattr(_params, "RACE_KEEP", 1)
    t = np.arange(400.0)[:, None] / 100
    p = np.hstack([np.sin(3 * t), np.cos(2 * t), t])[:, None, :].copy()
    p[200:206] = np.nan
    res = A.fill_auto(p, find_gaps(p), rate=100.0, candidates=("linear", "spline"), jobs=1)
    assert res.used == ["spline"]
    assert calls.count("linear") == linear_cases


def test_a_gap_longer_than_what_is_seen_of_the_marker_says_so():
    truth = cluster(400)
    p = truth.copy()
    p[100:350, 1] = np.nan  # 250 frames hidden, 150 seen
    res = A.fill_auto(p, find_gaps(p), rate=100.0)
    assert "seen in only 150 frames outside this 250-frame gap" in res.estimate_how[0]
    p = truth.copy()
    p[100:150, 1] = np.nan
    assert "seen in only" not in A.fill_auto(p, find_gaps(p), rate=100.0).estimate_how[0]


@pytest.mark.parametrize("spread", [100.0, 1.0, None])
def test_thin_evidence_raises_the_estimate_towards_the_methods_disagreement(monkeypatch,
                                                                            spread):
    # the marker is seen in 150 frames outside a 250-frame gap: the estimate is raised,
    # never lowered, to the geometric mean of itself and the distance from the fill to
    # the nearest other method's fill (here stubbed: 100 mm, 1 mm, or the option off);
    # the fill itself does not change
    truth = cluster(400)
    t = np.linspace(0, 4, 400)[:, None]
    for j in range(truth.shape[1]):  # not rigid: the markers are siblings, not computed
        truth[:, j] += np.hstack([3 * np.sin((2 + j) * t + j), 2 * np.cos((1.3 + 0.7 * j) * t),
                                  2 * np.sin((0.9 + j) * t)])
    p = truth.copy()
    p[100:350, 1] = np.nan
    monkeypatch.setattr(_params, "UNCERTAIN_SPREAD", False)
    off = A.fill_auto(p, find_gaps(p), rate=100.0, jobs=1)
    calls = []

    def stub(fill, parts, others, *args):
        calls.append((parts, others))
        return spread

    monkeypatch.setattr(_estimates, "_fill_spread", stub)
    monkeypatch.setattr(_params, "UNCERTAIN_SPREAD", spread is not None)
    res = A.fill_auto(p, find_gaps(p), rate=100.0, jobs=1)
    np.testing.assert_array_equal(res.values, off.values)
    est = off.estimate[0]
    assert 1.0 < est < 100.0  # (4.2 mm from the siblings; the fill is 5.1 mm off)
    if spread is None:
        assert calls == [] and res.estimate[0] == est
    elif spread > est:
        assert res.estimate[0] == pytest.approx(np.sqrt(est * spread))
        assert f"raised from {est:.3g} towards 100" in res.estimate_how[0]
    else:
        assert res.estimate[0] == est and "raised" not in res.estimate_how[0]
    # the other fills it is measured against are the multi-marker candidates
    assert all(set(o) <= set(_run.MULTI_METHODS) and set(p_) <= set(_params.CANDIDATES)
               for p_, o in calls)


@pytest.mark.parametrize("echo_rel", [1e-9, 0.0])
def test_a_sibling_case_that_echoes_its_own_truth_is_left_out_of_the_estimate(monkeypatch,
                                                                             echo_rel):
    # markers 0 and 1 share a walk (1 = 0 + offset + a little noise), the others walk
    # alone: pattern fills 1's long gap from 0, and 0's sibling case, whose window has 1
    # filled so, gets 0 back exactly from 1 (an echo, RMSE 0); the estimate leaves it out
    # and says so (with the option off, the echo is among the estimate's cases)
    rng = np.random.default_rng(3)
    n = 400
    walks = np.cumsum(rng.normal(size=(n, 5, 3)), axis=0) + 60.0 * np.arange(5)[:, None]
    walks[:, 1] = walks[:, 0] + [8.0, 0.0, 0.0] + 0.05 * rng.normal(size=(n, 3))
    p = walks.copy()
    p[150:230, 1] = np.nan  # 0.8 s at 100 Hz: siblings, with the marker filled
    monkeypatch.setattr(_params, "ECHO_REL", echo_rel)
    log = []
    monkeypatch.setitem(_params._ESTIMATORS, "median",
                        lambda e: log.append(np.array(e)) or float(np.median(e)))
    res = A.fill_auto(p, find_gaps(p), rate=100.0, candidates=("pattern",), jobs=1)
    assert res.used == ["pattern"]
    np.testing.assert_allclose(res.values, walks[150:230, 0] + [8.0, 0.0, 0.0], atol=0.5)
    e_val = log[-1]
    if echo_rel:
        assert "1 sibling case left out" in res.estimate_how[0]
        assert (e_val > 0.01).all()
    else:
        assert "left out" not in res.estimate_how[0]
        assert (e_val < 1e-9).sum() == 1


def test_an_estimate_is_never_an_echo_alone():
    # two markers, 1 = 0 + a slow wobble; 0 has a 2 s gap and is seen 1 s on each side,
    # so its only case is its sibling 1, hidden over the same frames with 0 filled:
    # pca (1 as its one donor) then gives 1 its own truth back (RMSE ~1e-14). That is no
    # evidence of pca's error (46 mm): the estimate comes from the methods that did not
    # echo on that case (pessimistic here, never ~0), and says so
    t = np.arange(400.0)
    a = np.stack([300 * np.sin(t / 23), 200 * np.cos(t / 31), 50 * np.sin(t / 11)], 1)
    b = a + np.stack([40 * np.sin(t / 17), 30 * np.cos(t / 13), 20 + 0 * t], 1)
    p = np.stack([a, b], 1)
    p[100:300, 0] = np.nan
    res = A.fill_auto(p, find_gaps(p), rate=100.0, jobs=1)
    err = np.sqrt(np.mean(np.sum((res.values - a[100:300]) ** 2, axis=1)))
    assert res.used == ["pca"] and 40 < err < 50
    assert res.estimate[0] > err
    assert "every case gave the choice its sibling's own truth back" in res.estimate_how[0]


def two_hands(n_frames: int) -> np.ndarray:
    """Two markers that move independently (a robot's two hands): one slow and smooth,
    the other far off and faster, so neither's shape says where the other went."""
    t = np.arange(n_frames)[:, None] / 100.0
    slow = np.hstack([100 * np.sin(0.5 * t), 50 * np.cos(0.3 * t), 0 * t])
    fast = np.hstack([300 + 80 * np.sin(2.1 * t + 1), 200 * np.cos(1.7 * t),
                      50 * np.sin(3.0 * t)])
    return np.stack([slow, fast], axis=1)


@pytest.mark.parametrize(("n_frames", "evidence"), [
    (600, "own cases and the sibling"),   # enough evidence: the usual rule
    (350, "one own case and the sibling"),  # weak evidence: a prior would be kept
])
def test_a_lone_donor_that_moves_on_its_own_is_not_kept_for_a_long_gap(n_frames, evidence):
    """Where the marker has no rigid cluster (no ``lpca``), ``pca`` with one donor that
    moves on its own is no prior to keep, and its sibling case, which refills the donor
    from the marker's fill of it, is an echo, not evidence: the marker's own validation
    gaps choose a single-marker method (BKINtechnologies' hands at 1 s)."""
    truth = two_hands(n_frames)
    p = truth.copy()
    p[150:250, 0] = np.nan  # 1 s
    res = A.fill_auto(p, find_gaps(p), rate=100.0, jobs=1)
    err = np.sqrt(np.mean(np.sum((res.values - truth[150:250, 0]) ** 2, axis=1)))
    pca = _run._funcs()["pca"](p, find_gaps(p), rate=100.0)
    err_pca = np.sqrt(np.mean(np.sum((pca.values - truth[150:250, 0]) ** 2, axis=1)))
    assert "pca" not in res.used[0] and "pattern" not in res.used[0], (evidence, res.used)
    assert err < 0.1 * err_pca, (evidence, err, err_pca)
    # the estimate, from the same cases, is the fill's, not the fast hand's; and says so
    assert 0.5 * err <= res.estimate[0] <= 2 * err, (evidence, err, res.estimate)
    assert "1 sibling case left out" in res.estimate_how[0]


@pytest.mark.parametrize(("score", "expected"), [
    ([1.0, 1.1, 3.0, np.inf], [0.594, 0.406, 0.0, 0.0]),  # (1/1.1)^4 = 0.68; 3: < 5 %
    ([2.0, 2.0], [0.5, 0.5]),
    ([1.0, np.inf], [1.0, 0.0]),
    ([0.0, 0.0, 2.0], [0.5, 0.5, 0.0]),  # exact candidates share the weight
    ([1.0, 1.5], [0.835, 0.165]),
    ([np.inf, np.inf], [0.0, 0.0]),
])
def test_blend_weights(score, expected):
    np.testing.assert_allclose(A.blend_weights(np.array(score)), expected, atol=5e-4)


def test_a_short_gap_blends_the_candidates_by_their_validation(monkeypatch):
    """From 0.1 s to under 0.5 s the fill is a blend of the validated candidates,
    weighted by (best / own mean validation RMSE) ** 4: the fill is that blend of
    their fills of the real gap, and estimate_how names the weights."""
    rng = np.random.default_rng(5)
    t = np.arange(800.0)[:, None]
    p = np.stack([np.hstack([t, np.sin(t / 25) * 60, 0 * t + k]) for k in range(4)], 1)
    p += rng.normal(scale=0.3, size=p.shape)
    p[400:420, 0] = np.nan  # 0.2 s at 100 Hz
    gaps = find_gaps(p)
    cands = ("spline", "hermite", "linear")
    res = A.fill_auto(p, gaps, rate=100.0, candidates=cands, jobs=1)
    assert res.used[0].startswith("blend:")
    parts = A.used_parts(res.used[0])
    assert len(parts) >= 2 and set(parts) <= set(cands)
    how = res.estimate_how[0]
    listed = how.split("a blend weighted by validation error: ")[1].split("; ")[0]
    weights = dict((name, float(w)) for name, w in (x.split() for x in listed.split(", ")))
    assert list(weights) == parts and abs(sum(weights.values()) - 1) < 0.02
    fills = {c: _run._funcs()[c](p, gaps, rate=100.0).values for c in parts}
    # (the weights are printed to two decimals: renormalised, they are within 0.01)
    blend = sum(weights[c] * fills[c] for c in parts) / sum(weights.values())
    spread = max(np.abs(fills[a] - fills[b]).max() for a in parts for b in parts)
    assert np.abs(res.values - blend).max() <= 0.01 * spread + 1e-9
    # without the blend: one of them, or the average of two
    monkeypatch.setattr(_params, "BLEND", False)
    one = A.fill_auto(p, gaps, rate=100.0, candidates=cands, jobs=1)
    assert "blend" not in one.estimate_how[0] and len(A.used_parts(one.used[0])) <= 2


@settings(max_examples=200, deadline=None)
@given(score=st.lists(st.one_of(st.just(0.0), st.floats(1e-100, 1e6), st.just(float("inf"))),
                      min_size=1, max_size=8),
       scale=st.floats(1e-3, 1e3))
def test_blend_weights_properties(score, scale):
    """Weights are a distribution over the validated candidates (none where none is),
    the best holds the most, and they do not depend on the errors' unit."""
    s = np.array(score)
    w = A.blend_weights(s)
    assert (w >= 0).all() and (w[~np.isfinite(s)] == 0).all()
    if not np.isfinite(s).any():
        assert (w == 0).all()
        return
    assert abs(w.sum() - 1) < 1e-12
    best = np.nanargmin(np.where(np.isfinite(s), s, np.nan))
    assert w[best] == w.max()
    assert (w[(w > 0)] >= _params.BLEND_MIN - 1e-12).all() or w.max() == 1.0
    np.testing.assert_allclose(A.blend_weights(s * scale), w, atol=1e-9)


def test_a_blend_leaves_out_every_part_that_cannot_fill_the_real_gap(monkeypatch):
    """Parts that cannot fill the real gap leave the blend, one round after another, and
    stay out (a part that came in once another left may fail too)."""
    from types import SimpleNamespace

    cannot = {"a", "d"}
    tried = []

    def real_fills(parts, *args, **kwargs):
        tried.append(parts[0])
        return None if parts[0] in cannot else [np.full((2, 3), float(ord(parts[0])))]

    monkeypatch.setattr(_choice, "_real_fills", real_fills)
    val = SimpleNamespace(cset=["a", "b", "c", "d"], real={}, fails=[])
    st_ = SimpleNamespace(funcs={}, points=None, rate=100.0, labels=None)
    # "a" leads; "d" (2.2 x the best error) is under 5 % of the weight until "a" has left
    score = np.array([1.0, 1.6, 1.6, 2.2])
    assert A.blend_weights(score)[3] == 0 and A.blend_weights(score[1:])[2] > 0
    parts, weights, fills = _choice._blend(st_, SimpleNamespace(one=None), None, val, score)
    assert parts == ["b", "c"] and np.allclose(weights, 0.5)
    assert sorted(set(tried)) == ["a", "b", "c", "d"] and tried.count("a") == 1


@pytest.mark.parametrize(("errs", "blend_race", "expected"), [
    # candidates' errors on the first two cases; the first is the incumbent
    ([[1.0, 1.0, 3.0, 2.0], [1.0, 1.0, 3.0, 2.0]], 0.0, [True, True, True, True]),
    ([[1.0, 1.0, 3.0, 2.0], [1.0, 1.0, 3.0, 2.0]], 2.5, [True, True, False, True]),
    ([[3.0, 1.0, 1.2, 2.4], [3.0, 1.0, 1.2, 2.6]], 2.5, [False, True, True, True]),
])
def test_racing_for_a_blend_drops_what_it_would_leave_out(errs, blend_race, expected):
    """On a gap to be blended no candidate whose mean error is over ``blend_race`` times
    the leader's goes on, not even the incumbent; the rest race as for a choice."""
    e = np.array(errs)
    keep = _validation._race(e, np.ones(e.shape[1]), e.shape[0], False, blend_race)
    assert keep.tolist() == expected


def test_sibling_cases_no_candidate_could_fill_are_left_out():
    """Four markers on one straight line: the siblings' cases (two markers hidden) leave
    the candidate racing kept without a cluster; those cases say nothing of which is
    better, so the choice is made on the marker's own cases instead of none."""
    t = np.linspace(0, 4, 200)[:, None]
    p = np.stack([np.hstack([t, 0 * t, 0 * t]) + [i, 0, 0] for i in range(4)], 1)
    p[100:110, 0] = np.nan
    res = A.fill_auto(p, find_gaps(p), rate=50, jobs=1)
    assert res.reasons == [None]
    np.testing.assert_allclose(res.values[:, 0], t[100:110, 0], atol=1e-9)


def test_without_unfilled_siblings_keeps_own_cases_and_filled_siblings():
    inf = np.inf
    errs = np.array([[inf, inf], [1.0, 2.0], [inf, 3.0], [inf, inf]])
    fills = [["a0", "b0"], ["a1", "b1"], ["a2", "b2"], ["a3", "b3"]]
    val = _validation._Validation(["a", "b"], errs, np.zeros((4, 2), bool), fills,
                                  ["t0", "t1", "t2", "t3"], np.ones(2))
    cs = _validation._Cases(np.zeros((2, 3), bool), np.array([10, 20]), 2,
                            np.array([7, 8]), ["c0", "c1", "c2", "c3"], 2)
    v2, cs2 = _validation._without_unfilled_siblings(val, cs)
    assert cs2.cases == ["c0", "c1", "c2"] and cs2.sib.tolist() == [7]
    assert cs2.n_own == 2 and v2.truths == ["t0", "t1", "t2"]
    np.testing.assert_array_equal(v2.errs, errs[:3])
    assert v2.fills == fills[:3]


def test_keep_cases_drops_own_cases_too():
    errs = np.array([[1.0], [np.inf], [2.0], [np.inf], [3.0]])
    val = _validation._Validation(["a"], errs, np.zeros((5, 1), bool), list("abcde"),
                                  list("ABCDE"), np.ones(1))
    cs = _validation._Cases(np.zeros((2, 3), bool), np.array([10, 20, 30]), 2,
                            np.array([7, 8]), ["c0", "c1", "c2", "c3", "c4"], 3)
    v2, cs2 = _validation._keep_cases(val, cs, np.isfinite(errs[:, 0]))
    assert cs2.n_own == 2 and cs2.starts.tolist() == [10, 30] and cs2.sib.tolist() == [8]
    assert cs2.cases == ["c0", "c2", "c4"] and v2.fills == list("ace")
    np.testing.assert_array_equal(v2.errs, [[1.0], [2.0], [3.0]])


@pytest.mark.parametrize(("length", "kind", "chosen"), [
    # a challenger 5 % better on average and on 3 of 5 cases: chosen on a short interior
    # gap (under INCUMBENT_FROM_S: no margin for the incumbent), not on a longer one or
    # an edge gap, where it must be 10 % better
    (4, "interior", 1), (9, "interior", 1), (10, "interior", 0), (60, "interior", 0),
    (4, "leading", 0),
])
def test_the_incumbents_margin_holds_from_a_tenth_of_a_second(length, kind, chosen):
    inc = np.array([1.0, 1.0, 1.0, 1.0, 1.0])
    chal = np.array([0.9, 0.9, 0.9, 1.025, 1.025])  # mean 0.95
    score = np.array([inc.mean(), chal.mean()])
    st = _run._Setting(np.zeros((200, 2, 3)), np.ones((200, 2), bool), np.ones((200, 2), bool),
                       {}, ("lpca", "xpred"), False, 100.0, None, 5, 0.1, 0.6, 3)
    gap = _run._Gap(0, "M", 100, 100 + length, kind, None)
    cs = _validation._Cases(np.zeros((length, 2), bool), np.array([10, 30, 50, 70, 150]),
                            length, np.array([1]), [None] * 6, 5)
    assert _choice._choose(st, gap, cs, score, [inc, chal]) == (chosen, False)


def _gappy_sines(n_gaps=6):
    """Five noisy sine markers with interior gaps of 3 to 8 frames spread over them."""
    rng = np.random.default_rng(11)
    t = np.arange(800.0)[:, None]
    p = np.stack([np.hstack([t + 40 * k, 60 * np.sin(t / 25 + k), 20 * np.cos(t / 40) + k])
                  for k in range(5)], 1) + rng.normal(scale=0.2, size=(800, 5, 3))
    for i in range(n_gaps):
        s = 100 + 110 * i
        p[s:s + 3 + i, i % 5] = np.nan
    return p


@pytest.mark.parametrize("method", ["cr", "pchip", "lpca"])
def test_estimate_fills_is_autos_estimate_of_the_given_fills(method):
    """estimate_fills validates the given method alone, as auto validates its choice: on
    auto's own cases with that one candidate, the estimate is auto's, and the fills come
    back as given, the same with one process or two."""
    from mocapinterp.fill import fillers

    p = _gappy_sines()
    g = find_gaps(p)
    res = fillers()[method](p, g, rate=100.0)
    one = A.estimate_fills(p, g, method, res.values, rate=100.0, jobs=1)
    two = A.estimate_fills(p, g, method, res.values, rate=100.0, jobs=2)
    assert np.array_equal(one.values, res.values)
    assert np.array_equal(one.estimate, two.estimate)
    assert np.array_equal(one.estimate_range, two.estimate_range)
    assert one.estimate_how == two.estimate_how and one.used == [method] * len(g)
    assert np.isfinite(one.estimate).all() and (one.estimate > 0).all()
    lo, hi = one.estimate_range.T
    assert (lo < one.estimate).all() and (one.estimate < hi).all()
    if method in _run._funcs():  # an auto candidate: auto restricted to it estimates alike
        auto = A.fill_auto(p, g, rate=100.0, candidates=(method,), jobs=1)
        np.testing.assert_allclose(auto.values, res.values, rtol=0, atol=1e-9)
        np.testing.assert_allclose(auto.estimate, one.estimate, rtol=1e-12)


def test_estimate_fills_leaves_what_it_cannot_estimate():
    p = _gappy_sines(2)
    g = find_gaps(p)
    values = np.zeros((int(g.length.sum()), 3))
    values[:3] = np.nan  # the first gap's fill is not finite: no estimate
    e = A.estimate_fills(p, g, "linear", values, rate=100.0)
    assert np.isnan(e.estimate[0]) and e.estimate_how[0] is None
    assert np.isnan(e.estimate_range[0]).all()
    assert np.isfinite(e.estimate[1]) and e.estimate_how[1].startswith("validation:")
    with pytest.raises(ValueError, match=r"values must be \(samples of the gaps, 3\) = \(7, 3\)"):
        A.estimate_fills(p, g, "linear", values[:5], rate=100.0)
    with pytest.raises(ValueError, match="unknown method 'auto'; choose one of: cr, "):
        A.estimate_fills(p, g, "auto", values, rate=100.0)  # it estimates its own


@pytest.mark.parametrize("method", ["cr", "bp", "cmp", "linear", "spline", "pchip", "gcv",
                                    "hermite", None])
def test_column_only_cases_filled_together_are_filled_as_one_by_one(monkeypatch, method):
    """A single-marker method's validation cases are filled in one call, their marker's
    columns side by side (``_column_fills``): the fills, estimates and choices are
    bitwise those of one call per case (``method`` None: auto with every candidate)."""
    from mocapinterp.fill import fillers

    p = _gappy_sines(6)
    g = find_gaps(p)

    def run():
        if method is None:
            return A.fill_auto(p, g, rate=100.0, jobs=1)
        vals = fillers()[method](p, g, rate=100.0).values
        return A.estimate_fills(p, g, method, vals, rate=100.0, jobs=1)

    calls = []
    real = _validation._column_fills
    monkeypatch.setattr(_validation, "_column_fills",
                        lambda *a: calls.append(len(a[3])) or real(*a))
    together = run()
    assert calls and max(calls) >= 2  # (the batched path ran)
    monkeypatch.setattr(_validation, "_column_only", lambda m: False)
    alone = run()
    assert np.array_equal(together.values, alone.values, equal_nan=True)
    assert np.array_equal(together.estimate, alone.estimate, equal_nan=True)
    assert np.array_equal(together.estimate_range, alone.estimate_range, equal_nan=True)
    assert together.estimate_how == alone.estimate_how and together.used == alone.used


def test_column_fills_leave_a_case_that_ends_its_window_to_the_per_case_path():
    from mocapinterp.fill import fillers

    t = np.arange(40.0)[:, None]
    col = np.hstack([t, t**2 / 10, 0 * t])
    cases = [(0, 0, col[:, None].copy(), 10), (0, 0, col[:30, None].copy(), 20),
             (0, 0, col[:25, None].copy(), 22)]  # the last one's gap ends its window
    cs = _validation._Cases(np.zeros((3, 1), bool), np.array([10, 20, 22]), 3, np.zeros(0, int),
                       cases, 3)
    st = type("S", (), {"rate": 100.0})()
    got = _validation._column_fills(st, cs, fillers()["cr"], [0, 1, 2], [3, 3, 3])
    assert sorted(got) == [0, 1]
    for j, g0 in ((0, 10), (1, 20)):
        one = fillers()["cr"](col[:, None], GapSet(np.array([0]), np.array([g0]),
                                                  np.array([g0 + 3]), 40), rate=100.0)
        assert np.array_equal(got[j], one.values)


def test_auto_says_when_no_other_marker_is_visible_during_the_gap():
    """Every marker missing on the first frames (extrapolate): auto's reason says what
    happened, as lpca's does, not only that no candidate could fill the validation gaps;
    where one other marker is seen on part of the gap, it says 'throughout'."""
    import mocapinterp

    rng = np.random.default_rng(0)
    t = np.arange(300.0)[:, None]
    pts = np.stack([np.hstack([t + 10 * j, 50 * np.sin(t / 20 + j), 0 * t + j * 30])
                    for j in range(5)], 1) + rng.normal(scale=0.2, size=(300, 5, 3))
    pts[:4] = np.nan

    def trial(p):
        return mocapinterp.Trial(p, np.where(np.isnan(p[..., 0]), -1.0, 1.0), list("ABCDE"),
                                 rate=100.0)

    out, report = mocapinterp.fill(trial(pts), method="auto", extrapolate=True)
    assert [r.filled for r in report] == [False] * 5
    assert {r.reason for r in report} == {
        "auto: no other marker is visible during the gap, and the methods that use other "
        "markers need one (no candidate could fill the validation gaps)"}
    pts[2:4, 1] = [[11.0, 22.0, 33.0]] * 2  # B seen on 2 of A's 4 frames
    out, (rec,) = mocapinterp.fill(trial(pts), method="auto", extrapolate=True, markers=["A"])
    assert not rec.filled and rec.reason.startswith(
        "auto: no other marker is visible throughout the gap")
