"""The cubic evaluator and the paper's methods: analytic cases, and the gap filler."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from mocapinterp.gaps import find_gaps
from mocapinterp.interp import (
    BP_M,
    CR_M,
    HERMITE_M,
    PAPER_METHODS,
    basis_weights,
    bp_matrix,
    cmp_tangents,
    evaluate,
    fill_paper,
    hermite,
    paper_segments,
    power_basis,
    zero_denominators,
)

METHODS = list(PAPER_METHODS)
coords = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
four_points = arrays(np.float64, (4, 3), elements=coords)


# ------------------------------------------------------------------ evaluator
def test_power_basis_and_weights():
    assert power_basis(np.array(2.0)).tolist() == [8.0, 4.0, 2.0, 1.0]
    # Hermite basis functions at u = 0.5: h00 = h01 = 1/2, h10 = 1/8, h11 = -1/8.
    assert basis_weights(HERMITE_M, np.array(0.5)).tolist() == [0.5, 0.5, 0.125, -0.125]
    with pytest.raises(ValueError, match="4 x 4"):
        basis_weights(np.eye(3), np.array(0.5))


def test_evaluate_matches_polynomial_and_broadcasts():
    rng = np.random.default_rng(1)
    m = rng.normal(size=(4, 4))
    g = rng.normal(size=(4, 7, 5, 3))  # 7 segments x 5 markers x 3 axes
    u = rng.uniform(size=7)
    got = evaluate(m, g, u[:, None, None])
    coef = np.einsum("jk,k...->j...", m, g)  # polynomial coefficients u^3..1 per segment
    want = (coef[0] * u[:, None, None] ** 3 + coef[1] * u[:, None, None] ** 2
            + coef[2] * u[:, None, None] + coef[3])
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    # Many u for one segment: u of shape (k, 1) against geometry (3,).
    one = evaluate(m, [g[k, 0, 0] for k in range(4)], u[:, None])
    assert one.shape == (7, 3)
    with pytest.raises(ValueError, match="4 entries"):
        evaluate(m, g[:3], u)


def test_hermite_ends_and_tangents():
    p0, p1 = np.array([1.0, 2, 3]), np.array([4.0, -1, 0])
    m0, m1 = np.array([1.0, 0, 0]), np.array([0.0, 2, 0])
    np.testing.assert_allclose(hermite(p0, p1, m0, m1, np.array([[0.0], [1.0]])), [p0, p1])
    h = 1e-6
    d0 = (hermite(p0, p1, m0, m1, np.array([[h]])) - p0) / h
    np.testing.assert_allclose(d0[0], m0, atol=1e-4)
    d1 = (p1 - hermite(p0, p1, m0, m1, np.array([[1 - h]]))) / h
    np.testing.assert_allclose(d1[0], m1, atol=1e-4)


# ------------------------------------------------------------------ matrices
def test_cr_matrix_is_the_textbook_one():
    want = 0.5 * np.array([[-1, 3, -3, 1], [2, -5, 4, -1], [-1, 0, 1, 0], [0, 2, 0, 0]])
    np.testing.assert_array_equal(CR_M, want)


def test_bp_matrix_equals_cr_to_rounding():
    assert np.abs(bp_matrix() - CR_M).max() <= 1e-15
    np.testing.assert_array_equal(BP_M, bp_matrix())


@settings(deadline=None)
@given(four_points, st.floats(0, 1))
def test_bp_is_the_blend_of_its_two_parabolas(p, u):
    pm1, p0, p1, p2 = p
    q = p0 + u * (p1 - pm1) / 2 + u * u * (pm1 - 2 * p0 + p1) / 2
    r = p0 + u * (p1 - p0) + u * (u - 1) * (p0 - 2 * p1 + p2) / 2
    want = (1 - u) * q + u * r
    got = paper_segments("bp", pm1, p0, p1, p2, np.array([u]))
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)


@settings(deadline=None)
@given(arrays(np.float64, (50, 4, 3), elements=coords), st.floats(0, 1))
def test_bp_equals_cr_to_rounding(p, u):
    a = paper_segments("bp", p[:, 0], p[:, 1], p[:, 2], p[:, 3], np.array([[u]]))
    b = paper_segments("cr", p[:, 0], p[:, 1], p[:, 2], p[:, 3], np.array([[u]]))
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)


# ------------------------------------------------------------------ analytic cases
@pytest.mark.parametrize("method", METHODS)
@settings(deadline=None, max_examples=60)
@given(p=four_points)
def test_every_method_passes_through_its_knots(method, p):
    pm1, p0, p1, p2 = p
    if method == "cmp-published" and cmp_tangents(pm1, p0, p1, p2)[2].any():
        return  # tangent undefined by definition (tested below)
    got = paper_segments(method, pm1, p0, p1, p2, np.array([[0.0], [1.0]]))
    np.testing.assert_allclose(got, [p0, p1], rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("method", ["cr", "bp"])
@settings(deadline=None)
@given(coef=arrays(np.float64, (3, 3), elements=st.floats(-100, 100)),
       h=st.floats(0.1, 10), t0=st.floats(-50, 50))
def test_cr_and_bp_reproduce_quadratics_on_even_samples(method, coef, h, t0):
    t = t0 + h * np.arange(-1, 3)
    p = coef[0] + np.outer(t, coef[1]) + np.outer(t * t, coef[2])
    u = np.linspace(0, 1, 9)[:, None]
    tt = t[1] + h * u
    want = coef[0] + tt * coef[1] + tt * tt * coef[2]
    got = paper_segments(method, p[0], p[1], p[2], p[3], u)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-6)


@pytest.mark.parametrize("method", ["cmp", "cmp-published"])
@settings(deadline=None)
@given(start=arrays(np.float64, 3, elements=coords),
       step=arrays(np.float64, 3, elements=st.floats(-10, 10)).filter(
           lambda v: np.linalg.norm(v) > 1e-3))
def test_cmp_equals_cr_on_evenly_spaced_collinear_points(method, start, step):
    p = start + np.arange(4)[:, None] * step
    u = np.linspace(0, 1, 7)[:, None]
    a = paper_segments(method, p[0], p[1], p[2], p[3], u)
    b = paper_segments("cr", p[0], p[1], p[2], p[3], u)
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)


def test_cmp_tangents_as_printed_and_published():
    # P[i-1], P[i], P[i+1], P[i+2] on a line with chords 1, 3, 2.
    p = np.array([[0.0, 0, 0], [1, 0, 0], [4, 0, 0], [6, 0, 0]])
    m0, m1, z = cmp_tangents(p[0], p[1], p[2], p[3])
    # As printed: both scaled by the segment's own chord |P[i+1]-P[i]| = 3.
    np.testing.assert_allclose(m0, [3 / 4 * 4, 0, 0])
    np.testing.assert_allclose(m1, [3 / 5 * 5, 0, 0])
    m0, m1, z = cmp_tangents(p[0], p[1], p[2], p[3], published=True)
    np.testing.assert_allclose(m0, [1 / 4 * 4, 0, 0])  # chord before, |P[i]-P[i-1]| = 1
    np.testing.assert_allclose(m1, [2 / 5 * 5, 0, 0])  # chord after, |P[i+2]-P[i+1]| = 2
    assert not z.any()


def test_cmp_zero_denominator_is_defined_and_counted():
    # P[i+1] == P[i-1]: a there-and-back; the tangent at P[i] is 0/0.
    p = np.array([[1.0, 1, 1], [2, 2, 2], [1, 1, 1], [5, 5, 5]])
    m0, m1, z = cmp_tangents(p[0], p[1], p[2], p[3])
    assert z.tolist() == [True, False]
    assert m0.tolist() == [0.0, 0.0, 0.0]  # defined as 0, like cr's tangent there
    v = paper_segments("cmp", p[0], p[1], p[2], p[3], np.linspace(0, 1, 5)[:, None])
    assert np.isfinite(v).all()
    w = paper_segments("cmp-published", p[0], p[1], p[2], p[3], np.array([[0.5]]))
    assert np.isnan(w).all()  # the published reading: undefined
    pts = np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, 0], [1, 0, 0], [2, 0, 0], [np.nan] * 3,
                    [2, 0, 0]])
    # Knots 1 (P0 == P2) and 2 (P1 == P3) count; knot 4 has a missing neighbour and
    # knot 5 (P4 == P6) is itself missing: not counted.
    assert zero_denominators(pts).tolist() == [2]
    assert zero_denominators(pts[:, None, :]).tolist() == [2]


def test_unknown_method():
    with pytest.raises(ValueError, match="choose one of: cr, bp, cmp, cmp-published"):
        paper_segments("spline", *np.zeros((4, 3)), np.array([0.5]))


# ------------------------------------------------------------------ gap filling
def _line(n=30, v=(2.0, -1.0, 0.5), a=(10.0, 20.0, 30.0)):
    f = np.arange(n, dtype=float)
    return np.asarray(a) + f[:, None] * np.asarray(v)


@pytest.mark.parametrize("length", [1, 2, 5, 12])
@pytest.mark.parametrize("method", METHODS)
def test_gap_fill_on_a_line_gives_the_derived_curve(method, length):
    # On P(f) = a + v f the segment from P[s-1] to P[e] spans L + 1 frames while the
    # neighbours are one frame away. With B = the chord (L+1) v and
    # h(u) = h10 + h11 = u (u - 1)(2u - 1), a Hermite fill is line(u) + (m - B) h(u):
    #   cr/bp:          m = (L + 2) v / 2  ->  line - (L / 2) v h(u)
    #   cmp (printed):  m = (L + 1) v      ->  the line exactly
    #   cmp-published:  m = v              ->  line - L v h(u)
    v = np.array([2.0, -1.0, 0.5])
    pts = _line(v=v)[:, None, :].copy()
    s = 10
    e = s + length
    pts[s:e] = np.nan
    res = fill_paper(pts, find_gaps(pts), method=method)
    assert res.reasons == [None]
    f = np.arange(s, e)
    u = (f - s + 1) / (length + 1)
    h = u * (u - 1) * (2 * u - 1)
    k = {"cr": length / 2, "bp": length / 2, "cmp": 0.0, "cmp-published": float(length)}[method]
    want = _line(v=v)[f] - k * h[:, None] * v
    np.testing.assert_allclose(res.values, want, rtol=0, atol=1e-9)
    if length == 1:  # u = 1/2: every method is exact on one missing frame
        np.testing.assert_allclose(res.values, _line(v=v)[f], atol=1e-9)


def test_gap_fill_reasons_for_too_few_neighbours():
    pts = _line(40)[:, None, :].copy()
    pts[0:3] = np.nan      # leading
    pts[4:7] = np.nan      # one valid sample (3) before -> needs 2 before, has 1
    pts[9:12] = np.nan     # 7, 8 between: two valid samples on each side -> filled
    pts[14:16] = np.nan    # 12, 13 before; 16 after only -> needs 2 after, has 1
    pts[17:20] = np.nan    # 16 before only
    pts[38:] = np.nan      # trailing
    gaps = find_gaps(pts)
    res = fill_paper(pts, gaps, method="cr")
    assert res.reasons == [
        "leading gap: the paper's methods interpolate only (no sample before)",
        "needs 2 valid samples before the gap, has 1",
        None,
        "needs 2 valid samples after the gap, has 1",
        "needs 2 valid samples before the gap, has 1",
        "trailing gap: the paper's methods interpolate only (no sample after)",
    ]
    frames, _, g = gaps.sample_index()
    assert np.isfinite(res.values[g == 2]).all()
    assert np.isnan(res.values[g != 2]).all()
    assert res.values.shape == (int(gaps.length.sum()), 3)


def test_gap_fill_is_batched_across_markers_and_gaps():
    rng = np.random.default_rng(5)
    n, m = 400, 6
    t = np.arange(n)[:, None, None]
    pts = np.sin(t / 17.0 + rng.uniform(0, 6, (1, m, 3))) * 100 + rng.normal(0, 0.1, (n, m, 3))
    mask = rng.uniform(size=(n, m)) < 0.05
    mask[:3] = False
    mask[-3:] = False
    pts[mask] = np.nan
    gaps = find_gaps(pts)
    res = fill_paper(pts, gaps, method="bp")
    frames, mk, g = gaps.sample_index()
    for gi in range(len(gaps)):  # reference: one gap at a time
        one = gaps.select(np.array([gi]))
        r1 = fill_paper(pts, one, method="bp")
        np.testing.assert_array_equal(r1.values, res.values[g == gi])
        assert r1.reasons == [res.reasons[gi]]


def test_cmp_published_fill_with_undefined_tangent():
    pts = np.array([[0.0, 0, 0], [1, 0, 0], [np.nan] * 3, [0, 0, 0], [3, 0, 0]])[:, None, :]
    # Segment from P[1] to P[3]; P[i-1] = P[0] = (0,0,0) = P[3]: denominator 0 at P[1].
    res = fill_paper(pts, find_gaps(pts), method="cmp-published")
    assert res.reasons[0].startswith("CMP tangent undefined")
    assert np.isnan(res.values).all()
    ok = fill_paper(pts, find_gaps(pts), method="cmp")
    assert ok.reasons == [None] and np.isfinite(ok.values).all()


def test_registered_with_fill():
    import importlib

    from mocapinterp import Trial

    fill_mod = importlib.import_module("mocapinterp.fill")

    assert set(METHODS) <= set(fill_mod.available_methods())
    pts = _line(30)[:, None, :].copy()
    pts[10:14] = np.nan
    trial = Trial(pts, np.where(np.isnan(pts[..., 0]), -1.0, 1.0), ["M"], rate=50.0)
    out, report = fill_mod.fill(trial, "cmp")
    assert report[0].filled and report[0].method == "cmp"
    np.testing.assert_allclose(out.points[:, 0], _line(30), atol=1e-9)
    assert (out.residuals[10:14, 0] == 0).all() and out.filled[10:14, 0].all()
    assert (out.residuals[:10, 0] == 1).all()
