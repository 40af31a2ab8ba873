"""Single-marker fillers: exact on the cases they must reproduce, honest when they refuse."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mocapinterp.gaps import GapSet, find_gaps
from mocapinterp.interp._single import (
    SINGLE_METHODS,
    cubic_prior,
    fill_hermite,
    fill_linear,
    fill_linpred,
    fill_spline,
    hermite_segments,
    learn_weights,
    shrink_prior,
    side_run,
)

METHODS = sorted(SINGLE_METHODS)


def line(n: int, p0=(1.0, -2.0, 3.0), v=(0.5, 0.25, -1.5)) -> np.ndarray:
    t = np.arange(n, dtype=float)[:, None]
    return (np.asarray(p0) + t * np.asarray(v))[:, None, :]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(("start", "stop"), [(10, 11), (10, 14), (8, 30), (20, 21)])
def test_straight_constant_speed_line_is_exact(method, start, stop):
    truth = line(200)  # linpred learns from the marker's own trajectory: give it some
    p = truth.copy()
    p[start:stop] = np.nan
    res = SINGLE_METHODS[method][0](p, find_gaps(p), rate=100.0, labels=["A"])
    assert res.reasons == [None]
    np.testing.assert_allclose(res.values, truth[start:stop, 0], atol=1e-7)


@pytest.mark.parametrize("method", METHODS)
def test_input_is_not_modified_and_several_gaps_keep_order(method):
    truth = np.concatenate([line(160), line(160, p0=(5, 5, 5), v=(-1, 0, 2))], axis=1)
    p = truth.copy()
    p[10:13, 0] = np.nan
    p[40:45, 0] = np.nan
    p[20:22, 1] = np.nan
    before = p.copy()
    gaps = find_gaps(p)
    res = SINGLE_METHODS[method][0](p, gaps, rate=50.0, labels=["A", "B"])
    np.testing.assert_array_equal(np.isnan(p), np.isnan(before))
    frames, markers, _ = gaps.sample_index()
    np.testing.assert_allclose(res.values, truth[frames, markers], atol=1e-7)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(("start", "stop", "word"), [(0, 5, "leading"), (55, 60, "trailing")])
def test_no_extrapolation(method, start, stop, word):
    p = line(60)
    p[start:stop] = np.nan
    res = SINGLE_METHODS[method][0](p, find_gaps(p), rate=100.0, labels=["A"])
    assert word in res.reasons[0]
    assert np.isnan(res.values).all()


def test_hermite_reproduces_a_quadratic():
    t = np.arange(30.0)
    p = np.stack([t, 0.5 * t**2, -t**2 + 3], axis=1)[:, None]
    truth = p.copy()
    p[12:19] = np.nan
    res = fill_hermite(p, find_gaps(p))
    np.testing.assert_allclose(res.values, truth[12:19, 0], atol=1e-9)


def test_spline_reproduces_a_cubic():
    t = np.arange(30.0)
    p = np.stack([t**3, t**2, t], axis=1)[:, None]
    truth = p.copy()
    p[12:16] = np.nan
    np.testing.assert_allclose(fill_spline(p, find_gaps(p)).values, truth[12:16, 0], rtol=1e-9)


@pytest.mark.parametrize(
    ("k", "expected"),
    [(1, [[1.5, 3.0, 4.5]]), (2, [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0]])],
)
def test_linear_table(k, expected):
    p = np.zeros((2 + k, 1, 3))
    p[-1, 0] = [3.0, 6.0, 9.0]
    p[1:1 + k] = np.nan
    np.testing.assert_allclose(fill_linear(p, find_gaps(p)).values, expected)


def test_spline_needs_two_samples_on_each_side():
    p = line(20)
    p[2:5] = np.nan
    p[0] = np.nan  # only one valid sample before the gap at 2..5
    gaps = GapSet(np.array([0]), np.array([2]), np.array([5]), 20)
    res = fill_spline(p, gaps)
    assert res.reasons[0] == "needs 2 valid samples before the gap, has 1"


def test_side_run_stops_at_other_gaps():
    v = np.array([1, 1, 0, 1, 1, 1, 0, 0, 1, 1, 0, 1], bool)
    before, after = side_run(v, 6, 8, 10)
    assert before.tolist() == [3, 4, 5] and after.tolist() == [8, 9]


def test_hermite_segments_endpoints():
    u = np.array([0.0, 1.0])[:, None]
    out = hermite_segments(np.array([1.0, 2.0]), np.array([3.0, 5.0]),
                           np.array([9.0, 9.0]), np.array([-9.0, 0.0]), u)
    np.testing.assert_allclose(out, [[1.0, 2.0], [3.0, 5.0]])


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="frames x markers x 3"):
        fill_linear(np.zeros((5, 3)), find_gaps(np.zeros((5, 1), bool)))


@settings(max_examples=25, deadline=None)
@given(st.sampled_from(METHODS), st.integers(3, 40), st.integers(1, 25),
       st.lists(st.floats(-50, 50), min_size=6, max_size=6))
def test_any_line_any_gap(method, start, length, coefs):
    truth = line(240, p0=coefs[:3], v=np.asarray(coefs[3:]) / 10)
    p = truth.copy()
    p[start:start + length] = np.nan
    res = SINGLE_METHODS[method][0](p, find_gaps(p), rate=60.0, labels=["A"])
    np.testing.assert_allclose(res.values, truth[start:start + length, 0], atol=1e-6)


def test_linpred_recovers_a_sum_of_sinusoids():
    # a sampled sum of sinusoids obeys a linear recurrence: the learned predictor is
    # exact (to the 1e-12 ridge: < 1e-3 on this 100-unit signal), where a cubic through
    # the neighbours is off by more than 1
    t = np.arange(500.0)
    y = np.stack([np.sin(t / 11) + 0.3 * np.cos(t / 4), np.cos(t / 13), np.sin(t / 6)], 1)
    p = 100 * y[:, None].copy()
    truth = p[240:252, 0].copy()
    p[240:252] = np.nan
    res = fill_linpred(p, find_gaps(p), rate=100.0)
    assert res.reasons == [None]
    np.testing.assert_allclose(res.values, truth, atol=1e-3)
    cubic = fill_spline(p, find_gaps(p)).values
    assert np.abs(cubic - truth).max() > 1.0


@pytest.mark.parametrize(
    ("k", "length", "expected"),
    [
        # the cubic through -2, -1, 1, 2 at 0 (inputs -2, -1 | 1, 2)
        (2, 1, [[-1 / 6], [2 / 3], [2 / 3], [-1 / 6]]),
        # the same with a third sample on each side, which it does not read
        (3, 1, [[0], [-1 / 6], [2 / 3], [2 / 3], [-1 / 6], [0]]),
        # through -2, -1, 2, 3 at 0 and 1 (symmetric about 0.5)
        (2, 2, [[-0.3, -0.2], [1.0, 0.5], [0.5, 1.0], [-0.2, -0.3]]),
    ],
)
def test_cubic_prior_table(k, length, expected):
    np.testing.assert_allclose(cubic_prior(k, length), expected, atol=1e-12)


@given(st.integers(2, 8), st.integers(1, 30),
       st.lists(st.floats(-5, 5), min_size=4, max_size=4))
@settings(max_examples=60, deadline=None)
def test_cubic_prior_reproduces_every_cubic(k, length, coef):
    t_in = np.concatenate([np.arange(-k, 0), np.arange(length, length + k)]).astype(float)
    t_out = np.arange(length, dtype=float)
    scale = max(length, 1.0)  # keep the values of the size the weights handle exactly
    f = np.polynomial.Polynomial(coef)
    np.testing.assert_allclose(f(t_in / scale) @ cubic_prior(k, length), f(t_out / scale),
                               atol=1e-8 * (1 + np.abs(coef).sum()))


@pytest.mark.parametrize(("k", "length", "rate", "shrunk"),
                         [(8, 5, 100.0, True), (8, 9, 100.0, True), (8, 10, 100.0, False),
                          (2, 1, 50.0, True), (3, 10, 200.0, True)])
def test_shrink_prior_is_the_cubic_below_the_limit_and_read_only(k, length, rate, shrunk):
    got = shrink_prior(k, length, rate)
    if not shrunk:
        assert got is None
        return
    np.testing.assert_array_equal(got, cubic_prior(k, length))
    assert shrink_prior(k, length, rate) is got  # built once per (k, length)
    with pytest.raises(ValueError):
        got[0, 0] = 1.0  # shared between calls: nobody may change it


def test_shrinkage_keeps_exact_weights_and_shrinks_noise_towards_the_prior():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(40, 4))
    prior = np.array([[0.1], [0.4], [0.4], [0.1]])
    # noise-free examples of other weights: cross-validation keeps them (no shrinkage)
    w_true = np.array([[0.5], [-0.2], [0.9], [0.3]])
    w = learn_weights(x, x @ w_true, x[:1], prior=prior)
    np.testing.assert_allclose(w, w_true, atol=1e-8)
    # examples of the prior buried in noise: the weights go towards the prior, closer
    # than least squares' own (as far as the grid's strongest shrinkage takes them)
    y = x @ prior + rng.normal(0, 5.0, size=(40, 1))
    w_ls = learn_weights(x, y, x[:1])
    w_sh = learn_weights(x, y, x[:1], prior=prior)
    assert np.abs(w_sh - prior).sum() < 0.8 * np.abs(w_ls - prior).sum()


def test_linpred_shrinkage_helps_where_few_noisy_examples_are_seen(monkeypatch):
    # a marker seen 60 frames around a 6-frame gap, 1 mm of noise: the least-squares
    # weights from so few windows are noisy, the shrunk ones are closer on average
    # (20 trajectories; geometric mean of the RMSE ratio to the clean motion)
    import mocapinterp.interp._single as S

    logs = []
    for seed in range(20):
        rng = np.random.default_rng(seed)
        t = np.arange(400) / 100
        f1, f2 = rng.uniform(0.5, 1.5, 2)
        clean = np.stack([300 * np.sin(2 * np.pi * f1 * t + seed),
                          200 * np.cos(2 * np.pi * f2 * t), 1000 * t / 30], 1)[:, None]
        p = clean + rng.normal(0, 1.0, clean.shape)
        p[:170] = np.nan
        p[236:] = np.nan
        p[200:206] = np.nan
        gaps = GapSet(np.array([0]), np.array([200]), np.array([206]), 400)
        err = []
        for grid in ((), S.SHRINK_GRID):
            monkeypatch.setattr(S, "SHRINK_GRID", grid)
            v = S.fill_linpred(p, gaps, rate=100).values
            err.append(np.sqrt(np.mean(np.sum((v - clean[200:206, 0]) ** 2, axis=1))))
        logs.append(np.log(err[1] / err[0]))
    assert np.exp(np.mean(logs)) < 0.98


@pytest.mark.parametrize(
    ("n", "holes", "words"),
    [
        (40, [(10, 30)], "too little of the marker's own trajectory"),  # no whole window
        (400, [(200, 210), (198, 199)], "needs 2 valid samples before the gap, has 1"),
    ],
)
def test_linpred_says_why_it_cannot(n, holes, words):
    p = line(n)
    for a, b in holes:
        p[a:b] = np.nan
    gaps = GapSet(np.array([0]), np.array([200 if n == 400 else 10]),
                  np.array([210 if n == 400 else 30]), n)
    res = fill_linpred(p, gaps, rate=100.0)
    assert words in res.reasons[0]
    assert np.isnan(res.values).all()


def test_linpred_uses_fewer_neighbours_next_to_another_gap():
    # a hole 3 samples before the gap leaves 3 neighbours per side: still exact on a
    # signal that 3 + 3 neighbours predict (a quadratic)
    t = np.arange(300.0)
    p = np.stack([t, 0.01 * t**2, -0.02 * t**2 + t], 1)[:, None].copy()
    truth = p[150:156, 0].copy()
    p[150:156] = np.nan
    p[146] = np.nan
    gaps = GapSet(np.array([0]), np.array([150]), np.array([156]), 300)
    res = fill_linpred(p, gaps, rate=100.0)
    assert res.reasons == [None]
    np.testing.assert_allclose(res.values, truth, atol=1e-6)


@pytest.mark.parametrize("gap, length", [(430, 4), (430, 8), (380, 4), (380, 8)])
def test_linpred_weighs_examples_that_move_as_the_gap_does(monkeypatch, gap, length):
    # a trajectory whose pace changes at frame 400: the examples from the gap's own
    # regime weigh more, and the fill is better than with equal weights (the weighting
    # alone: the shrinkage's cross-validation averages over the examples, the windows
    # across the change included, and may shrink a little where this noise-free gap
    # needs none)
    import mocapinterp.interp._single as S

    monkeypatch.setattr(S, "SHRINK_GRID", ())
    t = np.arange(800.0)
    phase = np.where(t < 400, t / 40, 10 + (t - 400) / 6)
    p = np.stack([50 * np.sin(phase), 30 * np.cos(phase), 0.1 * t], 1)[:, None].copy()
    truth = p[gap:gap + length, 0].copy()
    p[gap:gap + length] = np.nan
    err = {}
    for sim in (0.0, S.LINPRED_SIMILARITY):
        monkeypatch.setattr(S, "LINPRED_SIMILARITY", sim)
        v = S.fill_linpred(p, find_gaps(p), rate=100).values
        err[sim] = np.sqrt(np.mean(np.sum((v - truth) ** 2, axis=1)))
    assert err[S.LINPRED_SIMILARITY] < 0.4 * err[0.0]


@given(st.integers(1, 40), st.integers(1, 4), st.integers(0, 2**31))
@settings(max_examples=60, deadline=None)
def test_median0_is_numpys_median_along_the_first_axis(n, cols, seed):
    from mocapinterp.interp._single import median0

    a = np.random.default_rng(seed).normal(size=(n, cols))
    np.testing.assert_array_equal(median0(a), np.median(a, axis=0))
    np.testing.assert_array_equal(median0(a[:, 0]), np.median(a[:, 0]))


@pytest.mark.parametrize("before, gap, after", [(12, 1, 12), (12, 5, 12), (3, 20, 12), (12, 20, 4)])
def test_gcv_shortcut_is_the_banded_solve(before, gap, after):
    # for gaps the GCV choice does not shorten, the fill comes from its own
    # eigendecomposition; it must be the full problem's banded solution
    from mocapinterp.interp._single import gcv_smooth

    rng = np.random.default_rng(gap)
    t = np.r_[0:before, before + gap:before + gap + after]
    y = np.cumsum(rng.normal(size=(t.size, 3)), axis=0) + 100.0
    tg = np.arange(before, before + gap)
    np.testing.assert_allclose(gcv_smooth(t, y, tg), gcv_smooth(t, y, tg, banded=True),
                               rtol=0, atol=1e-9)


# ---------------------------------------------------------------------- pchip, akima
def _scipy_local(kind):
    """scipy's interpolant through a gap's window (``_run_per_gap``'s fit): the oracle."""
    from scipy import interpolate

    def fit(t, y, tg, col):
        if kind == "pchip":
            return interpolate.PchipInterpolator(t, y, axis=0)(tg)
        if kind == "spline":
            return interpolate.CubicSpline(t, y, axis=0)(tg)  # not-a-knot
        return interpolate.Akima1DInterpolator(t, y, axis=0, method="makima")(tg)

    return fit


@settings(max_examples=40, deadline=None)
@given(st.integers(3, 14), st.integers(0, 2**31 - 1), st.booleans())
def test_local_slopes_are_scipys(n, seed, flat):
    """pchip_slopes, makima_slopes and not_a_knot_slopes are the slopes of scipy's
    PchipInterpolator, Akima1DInterpolator(method="makima") and CubicSpline at the
    knots, end rules included, for several windows at once (each with its own
    spacing; flat stretches too)."""
    from scipy import interpolate

    from mocapinterp.interp._tangents import makima_slopes, not_a_knot_slopes, pchip_slopes

    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.1, 5.0, size=(4, n)), axis=1)
    y = rng.normal(size=(4, n, 3)) * 10
    if flat:
        y[:, 1:3] = y[:, 1:2]
    pairs = [(pchip_slopes, lambda a, b: interpolate.PchipInterpolator(a, b)),
             (makima_slopes, lambda a, b: interpolate.Akima1DInterpolator(a, b,
                                                                          method="makima"))]
    if n >= 4:
        pairs.append((not_a_knot_slopes, lambda a, b: interpolate.CubicSpline(a, b)))
    for ours, theirs in pairs:
        got = ours(t, y)
        for w in range(4):
            want = theirs(t[w], y[w]).derivative()(t[w])
            np.testing.assert_allclose(got[w], want, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("method", ["pchip", "akima", "spline"])
def test_pchip_akima_and_spline_fill_as_scipy_through_the_same_window(method):
    """Every gap at once, through the package's evaluator: scipy's interpolant through
    each gap's window (runs of up to 6 valid samples, cut by other gaps), gap by gap,
    to rounding; and the same reasons where a gap cannot be filled."""
    from mocapinterp.interp._single import _run_per_gap

    rng = np.random.default_rng(4)
    t = np.arange(600.0)[:, None]
    p = np.stack([np.hstack([np.sin(t / (9 + k)) * 80, np.cos(t / 13) * 40 + k, t / 7])
                  for k in range(4)], 1) + rng.normal(scale=0.5, size=(600, 4, 3))
    for _ in range(60):  # gaps of 1-12 frames, some next to each other or to an end
        k, s = rng.integers(0, 4), rng.integers(0, 590)
        p[s:s + rng.integers(1, 13), k] = np.nan
    p[rng.integers(0, 600, 40), rng.integers(0, 4, 40), 1] = np.nan  # one coordinate
    g = find_gaps(p)
    got = SINGLE_METHODS[method][0](p, g, rate=100.0)
    want = _run_per_gap(p, g, 6, 2, _scipy_local(method))
    assert got.reasons == want.reasons
    assert sum(r is None for r in got.reasons) > 30
    assert any(r and r.startswith("needs 2 valid samples") for r in got.reasons)
    np.testing.assert_allclose(got.values, want.values, rtol=0, atol=1e-9)


def test_pchip_fills_as_pchip_through_the_whole_trajectory():
    """PCHIP is local: where it fills, its fill is scipy's PchipInterpolator through
    every valid sample of the marker, other gaps and all."""
    from scipy import interpolate

    rng = np.random.default_rng(8)
    t = np.arange(300.0)
    p = np.stack([np.sin(t / 11) * 50, np.cos(t / 17) * 30, t / 5], 1)[:, None].copy()
    p += rng.normal(scale=0.3, size=p.shape)
    for s, n in ((20, 3), (40, 1), (43, 6), (90, 12), (150, 2), (153, 4), (200, 30)):
        p[s:s + n] = np.nan
    g = find_gaps(p)
    res = SINGLE_METHODS["pchip"][0](p, g, rate=100.0)
    seen = ~np.isnan(p[:, 0, 0])
    whole = interpolate.PchipInterpolator(t[seen], p[seen, 0], axis=0)
    filled = 0
    for i, (s, e) in enumerate(zip(g.start, g.stop, strict=True)):
        if res.reasons[i] is None:
            at = slice(int(g.length[:i].sum()), int(g.length[:i + 1].sum()))
            np.testing.assert_allclose(res.values[at], whole(t[s:e]), rtol=0, atol=1e-9)
            filled += 1
    assert filled >= 5 and any(r is not None for r in res.reasons)


def test_hermite_every_gap_at_once_is_the_per_gap_fit_bitwise():
    """fill_hermite's batched tangents are the one-sided differences of a per-gap fit
    (one, two or three valid samples on a side, other gaps next to it, gap sets that are
    not whole runs)."""
    from mocapinterp.interp._single import _run_per_gap

    def end_velocity(col, frames, at_end):  # second order over 3 samples, else 2
        y = col[frames]
        if len(frames) >= 3:
            if at_end:
                return (3 * y[-1] - 4 * y[-2] + y[-3]) / 2.0
            return (-3 * y[0] + 4 * y[1] - y[2]) / 2.0
        return y[1] - y[0]

    def fit(t, y, tg, col):
        s, e = tg[0], tg[-1] + 1
        before, after = t[t < s], t[t >= e]
        dur = float(e - (s - 1))
        chord = (col[e] - col[s - 1]) / dur
        v0 = end_velocity(col, before, at_end=True) if before.size >= 2 else chord
        v1 = end_velocity(col, after, at_end=False) if after.size >= 2 else chord
        return hermite_segments(col[s - 1], col[e], v0 * dur, v1 * dur,
                                ((tg - (s - 1)) / dur)[:, None])

    rng = np.random.default_rng(3)
    p = rng.normal(size=(500, 6, 3)).cumsum(axis=0)
    for _ in range(150):
        p[rng.integers(0, 500), rng.integers(0, 6)] = np.nan
    p[0:3, 0] = np.nan
    p[-2:, 1] = np.nan
    odd = GapSet(np.array([0, 0, 1, 2]), np.array([5, 100, 7, 300]),
                 np.array([7, 103, 9, 301]), 500)
    for g in (find_gaps(p), odd):
        got = fill_hermite(p, g)
        want = _run_per_gap(p, g, 3, 1, fit)
        assert got.reasons == want.reasons
        assert np.array_equal(got.values, want.values, equal_nan=True)
