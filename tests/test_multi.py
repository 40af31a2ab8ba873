"""Multi-marker fillers: exact on rigid, translating and exactly low-rank motion."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mocapinterp.gaps import GapSet, find_gaps
from mocapinterp.interp._single import fill_linpred
from mocapinterp.multi import (
    MULTI_METHODS,
    fill_lpca,
    fill_lpred,
    fill_pattern,
    fill_pca,
    fill_rigid,
    fill_xpred,
    kabsch,
)
from mocapinterp.multi._common import INTERIOR_ONLY
from mocapinterp.multi._donors import choose_donors


def rotations(angles: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Rodrigues rotations about one unit axis, one per angle."""
    k = axis / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    a = angles[:, None, None]
    return np.eye(3) + np.sin(a) * kx + (1 - np.cos(a)) * (kx @ kx)


def rigid_cluster(n_frames=300, n_markers=6, seed=0):
    rng = np.random.default_rng(seed)
    shape = rng.normal(scale=80.0, size=(n_markers, 3))
    t = np.linspace(0, 3, n_frames)
    rot = rotations(1.3 * np.sin(2 * t) + 0.4 * t, np.array([0.3, 1.0, 0.2]))
    trans = np.stack([600 * t, 40 * np.sin(5 * t), 900 + 20 * np.cos(3 * t)], 1)
    return np.einsum("tij,mj->tmi", rot, shape) + trans[:, None, :]


def low_rank(n_frames=240, n_markers=12, rank=4, seed=1):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 4, n_frames)
    basis = np.stack([np.sin(2 * t), np.cos(3 * t), np.sin(5 * t + 1), np.cos(1.3 * t)], 1)
    basis = basis[:, :rank]
    return (basis @ rng.normal(scale=100.0, size=(rank, 3 * n_markers))).reshape(
        n_frames, n_markers, 3)


@pytest.mark.parametrize(("start", "stop"), [(100, 101), (100, 140), (50, 220)])
def test_rigid_recovers_a_rigid_cluster_exactly(start, stop):
    truth = rigid_cluster()
    p = truth.copy()
    p[start:stop, 0] = np.nan
    p[10:30, 3] = np.nan  # another marker's gap elsewhere does not matter
    res = fill_rigid(p, find_gaps(p).select([0]), rate=100.0)
    assert res.reasons == [None]
    np.testing.assert_allclose(res.values, truth[start:stop, 0], atol=1e-6)


def test_rigid_with_donors_missing_during_the_gap():
    truth = rigid_cluster(n_markers=7)
    p = truth.copy()
    p[100:150, 0] = np.nan
    p[120:130, 1] = np.nan  # not a donor: missing during the gap
    g = find_gaps(p)
    res = fill_rigid(p, g.select(g.marker == 0), rate=100.0)
    np.testing.assert_allclose(res.values, truth[100:150, 0], atol=1e-6)


def fill_marker0_at(fill, p, start):
    """``fill`` on marker 0's gap that starts at ``start``, the other gaps left alone."""
    g = find_gaps(p)
    return fill(p, g.select((g.marker == 0) & (g.start == start)), rate=100.0)


# the marker is seen in 60 frames outside a 200-frame gap, and its donors are missing in
# most of them (a short trial whose foot markers drop out together): none is seen in
# half of the marker's frames, but a rigid cluster needs only its shape at the gap's
# boundary samples, where every donor is seen; the donors must still be seen with the
# marker in RIGID_MIN_SEEN frames, where their distances can be measured
@pytest.mark.parametrize(("fill", "hidden_until", "hidden_from", "fills"), [
    (fill_rigid, 76, 284, True),   # seen with the marker in 4 frames before the gap, 4 after
    (fill_lpca, 76, 284, True),
    (fill_rigid, 79, 281, False),  # at the boundary samples only
])
def test_a_cluster_seen_with_the_marker_in_few_frames(fill, hidden_until, hidden_from, fills):
    truth = rigid_cluster(n_markers=5)
    p = truth.copy()
    p[:50, 0] = np.nan
    p[80:280, 0] = np.nan
    p[:hidden_until, 1:] = np.nan
    p[hidden_from:, 1:] = np.nan
    res = fill_marker0_at(fill, p, 80)
    if fills:
        assert res.reasons == [None]
        np.testing.assert_allclose(res.values, truth[80:280, 0], atol=1e-6)
    else:
        assert "3 donor" in res.reasons[0]


def test_rigid_needs_three_donors():
    truth = rigid_cluster(n_markers=3)
    p = truth.copy()
    p[100:150, 0] = np.nan
    res = fill_rigid(p, find_gaps(p), rate=100.0)
    assert "3 donor" in res.reasons[0] and np.isnan(res.values).all()


# lpca: one frame (a single cluster) and 0.4 s / 1.7 s at 100 Hz (nested clusters from
# 0.5 s); lpred: one frame, 0.12 and 0.3 s
@pytest.mark.parametrize(("fill", "start", "stop"), [
    (fill_lpca, 100, 101), (fill_lpca, 100, 140), (fill_lpca, 50, 220),
    (fill_lpred, 100, 101), (fill_lpred, 100, 112), (fill_lpred, 140, 170),
])
def test_cluster_frame_methods_recover_a_rigid_cluster_exactly(fill, start, stop):
    truth = rigid_cluster(n_markers=7)
    p = truth.copy()
    p[start:stop, 0] = np.nan
    p[10:30, 3] = np.nan
    p[120:125, 6] = np.nan  # a marker missing during (some of) the gap is no donor
    g = find_gaps(p)
    res = fill(p, g.select(g.marker == 0), rate=100.0)
    assert res.reasons == [None]
    np.testing.assert_allclose(res.values, truth[start:stop, 0], atol=1e-6)


def test_lpca_with_little_training_keeps_the_local_position():
    # the marker is seen for 0.1 s around a 1.5 s gap (under LPCA_MIN_TRAIN_S): no
    # regression, the marker keeps its place in the cluster's frame; exact when rigid
    truth = rigid_cluster(n_markers=7)
    p = truth.copy()
    p[:95, 0] = np.nan
    p[100:250, 0] = np.nan
    p[255:, 0] = np.nan
    res = fill_marker0_at(fill_lpca, p, 100)
    assert res.reasons == [None]
    np.testing.assert_allclose(res.values, truth[100:250, 0], atol=1e-6)


def test_lpred_follows_a_slow_drift_on_the_cluster():
    # the marker slides slowly across its segment (soft tissue): in the cluster's frame
    # that is a smooth path, which linpred learns; a rigid fill cannot follow it
    truth = rigid_cluster(n_markers=6)
    t = np.linspace(0, 3, truth.shape[0])
    drift = np.stack([8 * np.sin(1.7 * t), 5 * np.cos(1.1 * t), 3 * t], 1)
    rot = rotations(1.3 * np.sin(2 * t) + 0.4 * t, np.array([0.3, 1.0, 0.2]))
    truth[:, 0] += np.einsum("tij,tj->ti", rot, drift)
    p = truth.copy()
    p[150:165, 0] = np.nan
    g = find_gaps(p)
    lp = fill_lpred(p, g, rate=100.0).values
    rg = fill_rigid(p, g, rate=100.0).values
    err = np.abs(lp - truth[150:165, 0]).max()
    assert err < 0.05 and err < 0.2 * np.abs(rg - truth[150:165, 0]).max()


def test_lpca_needs_three_donors():
    p = rigid_cluster(n_markers=3)
    p[100:150, 0] = np.nan
    res = fill_lpca(p, find_gaps(p), rate=100.0)
    assert "3 donor" in res.reasons[0] and np.isnan(res.values).all()


@pytest.mark.parametrize("points", [
    np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]]),         # collinear: rotation not unique
    np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]),
])
def test_kabsch_gives_proper_rotations_for_reflections_and_degenerate_sets(points):
    mirrored = points * [1.0, 1.0, -1.0]  # a reflection of the set: no rotation maps it
    rot, _ca, _cb = kabsch(points, np.stack([points, mirrored, points[:, ::-1]]))
    np.testing.assert_allclose(np.linalg.det(rot), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.einsum("tki,tkj->tij", rot, rot), np.eye(3)[None].repeat(3, 0),
                               atol=1e-12)
    np.testing.assert_allclose(rot[0], np.eye(3), atol=1e-9)


@pytest.mark.parametrize(("start", "stop"), [(60, 61), (60, 100), (30, 200)])
def test_pca_recovers_exactly_low_rank_motion(start, stop):
    truth = low_rank()
    p = truth.copy()
    p[start:stop, 0] = np.nan
    p[5:25, 4] = np.nan  # other markers have gaps too
    p[150:170, 7] = np.nan
    g = find_gaps(p)
    res = fill_pca(p, g.select(g.marker == 0), rate=60.0)
    assert res.reasons == [None]
    np.testing.assert_allclose(res.values, truth[start:stop, 0], atol=1e-6 * 100)


def test_pca_fills_a_trailing_gap_from_other_markers():
    truth = low_rank(rank=3)
    p = truth.copy()
    p[200:, 0] = np.nan
    res = fill_pca(p, find_gaps(p), rate=60.0)
    np.testing.assert_allclose(res.values, truth[200:, 0], atol=1e-4)


def test_pattern_copies_a_translating_donor():
    t = np.linspace(0, 2, 100)
    d = np.stack([100 * np.sin(3 * t), 50 * t**2, 10 * np.cos(t)], 1)
    truth = np.stack([d + [20.0, -5.0, 3.0], d, 3 * d + 7], 1)
    p = truth.copy()
    p[30:70, 0] = np.nan
    res = fill_pattern(p, find_gaps(p), rate=50.0)
    np.testing.assert_allclose(res.values, truth[30:70, 0], atol=1e-9)


@pytest.mark.parametrize("method", sorted(set(MULTI_METHODS) - {"xpred"}))
def test_no_donor_visible_during_the_gap(method):
    truth = rigid_cluster(n_markers=4)
    p = truth.copy()
    p[100:150] = np.nan  # everything missing
    gaps = GapSet(np.array([0]), np.array([100]), np.array([150]), p.shape[0])
    res = MULTI_METHODS[method][0](p, gaps, rate=100.0)
    assert res.reasons[0] and np.isnan(res.values).all()


@pytest.mark.parametrize("method", sorted(MULTI_METHODS))
def test_never_visible(method):
    p = rigid_cluster(n_markers=4)
    p[:, 0] = np.nan
    res = MULTI_METHODS[method][0](p, find_gaps(p), rate=100.0)
    assert res.reasons == ["the marker is never visible"]


def test_choose_donors_excludes_markers_missing_in_the_gap():
    vis = np.ones((50, 4), bool)
    vis[20:30, 0] = False
    vis[25, 2] = False
    donors, rows = choose_donors(vis, 0, 20, 30)
    assert donors.tolist() == [1, 3]
    assert not rows[20:30].any() and rows[:20].all()


@settings(max_examples=30, deadline=None)
@given(st.floats(-3.1, 3.1), st.lists(st.floats(-1, 1), min_size=3, max_size=3),
       st.integers(3, 8))
def test_kabsch_recovers_any_rotation(angle, axis, n):
    ax = np.asarray(axis) + [0.0, 0.0, 1.5]
    r = rotations(np.array([angle]), ax)[0]
    a = np.random.default_rng(n).normal(size=(n, 3))
    rot, ca, cb = kabsch(a, a @ r.T + [1.0, 2.0, 3.0])
    np.testing.assert_allclose(rot, r, atol=1e-9)
    np.testing.assert_allclose((a - ca) @ rot.T + cb, a @ r.T + [1.0, 2.0, 3.0], atol=1e-9)


def _svd_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The textbook least-squares proper rotation (SVD with the determinant correction),
    to check the quaternion solution against."""
    u, _s, vt = np.linalg.svd((a - a.mean(axis=0)).T @ (b - b.mean(axis=0)))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    return vt.T @ np.diag([1.0, 1.0, d]) @ u.T


@settings(max_examples=40, deadline=None)
@given(st.floats(-3.1, 3.1), st.lists(st.floats(-1, 1), min_size=3, max_size=3),
       st.integers(3, 8), st.floats(0.0, 0.5), st.integers(0, 10_000))
def test_kabsch_is_the_least_squares_rotation_for_noisy_sets(angle, axis, n, noise, seed):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, 3)) * 50.0 + 400.0  # far from the origin, as markers are
    r = rotations(np.array([angle]), np.asarray(axis) + [0.0, 0.0, 1.5])[0]
    b = (a @ r.T + [900.0, -300.0, 1000.0])[None] + rng.normal(size=(4, n, 3)) * 50.0 * noise
    rot, _ca, _cb = kabsch(a, b)
    for t in range(4):
        np.testing.assert_allclose(rot[t], _svd_rotation(a, b[t]), atol=1e-9)


def _residual_case(residual: np.ndarray, gs: int, ge: int):
    """A window where the reconstruction is zero and the marker is ``residual``."""
    w = residual[:, None, :].copy()
    w[gs:ge] = np.nan
    return np.zeros_like(residual), w


def test_bridge_pin_is_the_straight_pin_for_a_slow_residual():
    from mocapinterp.multi._common import _bridge_pin, _pin

    t = np.arange(600.0)
    res = np.stack([np.sin(t / 900), np.cos(t / 700), t / 300], 1) * 5.0  # memory >> gap
    pred, w = _residual_case(res, 250, 350)
    np.testing.assert_allclose(_bridge_pin(pred, w, 0, 250, 350, 5),
                               _pin(pred, w, 0, 250, 350), atol=0.05)


def test_bridge_pin_fades_a_memoryless_residual_to_its_mean():
    from mocapinterp.multi._common import _bridge_pin

    rng = np.random.default_rng(0)
    res = rng.normal(size=(600, 3)) + [3.0, -2.0, 1.0]
    pred, w = _residual_case(res, 250, 350)
    out = _bridge_pin(pred, w, 0, 250, 350, 5)
    ok = np.ones(600, bool)
    ok[250:350] = False
    np.testing.assert_allclose(out[20:80], np.broadcast_to(res[ok].mean(axis=0), (60, 3)),
                               atol=1e-9)


def test_bridge_pin_keeps_a_constant_offset():
    from mocapinterp.multi._common import _bridge_pin

    res = np.broadcast_to([1.0, 2.0, 3.0], (300, 3)).copy()
    pred, w = _residual_case(res, 100, 200)
    np.testing.assert_allclose(_bridge_pin(pred, w, 0, 100, 200, 5), res[100:200])


def test_pca_local_regression_follows_a_nonlinear_relation():
    # the marker turns twice as fast as its donor: no single linear map of the donor
    # gives it, a local one per chunk of the gap comes closer
    from mocapinterp.multi._pca import pca_reconstruct

    t = np.arange(600)
    th = 2 * np.pi * t / 150
    donor = np.stack([100 * np.cos(th), 100 * np.sin(th), 0 * th], 1)
    other = np.stack([np.sin(t / 7), np.cos(t / 11), 500 + np.sin(t / 13)], 1) / 10
    marker = np.stack([40 * np.cos(2 * th), 40 * np.sin(2 * th), 10 + 0 * th], 1)
    w = np.stack([marker, donor, other], 1)
    vis = np.ones((600, 3), bool)
    vis[300:340, 0] = False
    w[300:340, 0] = np.nan
    err = {}
    for local in (0.0, 2.0):
        pred, why = pca_reconstruct(w, vis, 0, 300, 340, local=local, chunk=10)
        assert why is None
        err[local] = np.sqrt(np.mean(np.sum((pred[300:340] - marker[300:340]) ** 2, axis=1)))
    assert err[2.0] < 0.9 * err[0.0]


# --------------------------------------------------------------------------------------
# xpred


def shared_motion(n_frames=800, n_markers=5, seed=3):
    """Markers that share a random walk (a body's jolts) and each add a slow motion of
    their own: the marker's own neighbours cannot tell the walk inside a gap, the
    other markers show it."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_frames, dtype=float)[:, None]
    walk = np.cumsum(rng.normal(0, 2.0, (n_frames, 3)), axis=0)
    out = []
    for j in range(n_markers):
        a, b = rng.uniform(0.01, 0.03, 2)
        out.append(np.hstack([50 * np.sin(a * t), 40 * np.cos(b * t), 2 * t]) + walk + 100 * j)
    return np.stack(out, 1)


def test_xpred_reads_the_motion_the_neighbours_share():
    truth = shared_motion()
    p = truth.copy()
    p[400:406, 0] = np.nan
    g = find_gaps(p)
    xp = fill_xpred(p, g, rate=100.0)
    lp = fill_linpred(p, g, rate=100.0)
    assert xp.reasons == [None]
    err_x = np.abs(xp.values - truth[400:406, 0]).max()
    err_l = np.abs(lp.values - truth[400:406, 0]).max()
    # (0.59 against 4.16: the ridge keeps a little of the walk out)
    assert err_x < 0.2 * err_l


@pytest.mark.parametrize("donors_gone", ["in the gap", "everywhere"])
def test_xpred_without_donors_is_linpred(donors_gone):
    truth = shared_motion()
    p = truth.copy()
    p[400:406, 0] = np.nan
    if donors_gone == "in the gap":
        p[403, 1:] = np.nan
    else:
        p[:, 1:] = np.nan
    gap = GapSet(np.array([0]), np.array([400]), np.array([406]), p.shape[0])
    np.testing.assert_array_equal(fill_xpred(p, gap, rate=100.0).values,
                                  fill_linpred(p, gap, rate=100.0).values)


def test_xpred_passes_over_a_donor_missing_in_the_gap():
    truth = shared_motion()
    p = truth.copy()
    p[400:406, 0] = np.nan
    gap = GapSet(np.array([0]), np.array([400]), np.array([406]), p.shape[0])
    # the nearest donor (marker 1) missing for one frame inside the gap: the fill is
    # the one without that marker at all
    q = p.copy()
    q[402, 1] = np.nan
    without = np.delete(p, 1, axis=1)
    np.testing.assert_allclose(fill_xpred(q, gap, rate=100.0).values,
                               fill_xpred(without, gap, rate=100.0).values, atol=1e-9)


@pytest.mark.parametrize("rate, thinned", [(100.0, False), (1000.0, True)])
def test_xpred_learns_from_every_second_window_when_there_are_many(monkeypatch, rate,
                                                                   thinned):
    """``XPRED_THIN_ABOVE``: at 1000 Hz the 2 s on each side hold ~4,000 whole windows,
    and xpred learns from every second one; at 100 Hz (~400) from all. A straight
    constant-speed line stays exact either way."""
    from mocapinterp.multi import _pred

    n = int(6 * rate)
    t = np.arange(n, dtype=float)[:, None] / rate
    p = np.stack([t * [30.0, -20.0, 5.0] + [0.0, 0.0, 100.0 * j] for j in range(4)], 1)
    s = n // 2
    truth = p[s:s + 5, 0].copy()
    p[s:s + 5, 0] = np.nan
    rows = []
    real = _pred.learn_weights

    def spy(x, y, q, **kw):
        rows.append(x.shape[0])
        return real(x, y, q, **kw)

    monkeypatch.setattr(_pred, "learn_weights", spy)
    res = fill_xpred(p, find_gaps(p), rate=rate)
    np.testing.assert_allclose(res.values, truth, atol=1e-6)
    windows = rows[0] // 3  # three axes an example each
    # all the windows of 2 x 2 s less the gap's neighbourhood: 360 at 100 Hz; at 1000 Hz
    # half of 3,960
    assert windows == (1980 if thinned else 360)


@settings(max_examples=25, deadline=None)
@given(v=st.lists(st.floats(-30, 30), min_size=3, max_size=3),
       start=st.integers(60, 500), length=st.integers(1, 40))
def test_xpred_recovers_a_straight_constant_speed_line(v, start, length):
    t = np.arange(600.0)[:, None]
    p = np.stack([t * v + [0.0, 0.0, 100.0 * j] for j in range(4)], 1)
    truth = p[start:start + length, 0].copy()
    p[start:start + length, 0] = np.nan
    res = fill_xpred(p, find_gaps(p), rate=100.0)
    assert res.reasons == [None]
    np.testing.assert_allclose(res.values, truth, atol=1e-6 * (1 + np.abs(truth).max()))


@pytest.mark.parametrize(("method", "edge", "word"), [
    ("xpred", slice(0, 10), "leading"), ("xpred", slice(-10, None), "trailing"),
    ("lpred", slice(0, 10), "leading"), ("lpred", slice(-10, None), "trailing"),
])
def test_interior_only_methods_leave_edge_gaps_and_say_so(method, edge, word):
    p = shared_motion()
    p[edge, 0] = np.nan
    res = MULTI_METHODS[method][0](p, find_gaps(p), rate=100.0)
    assert res.reasons[0] == f"{word} gap: {method} fills interior gaps only"
    assert np.isnan(res.values).all() and method in INTERIOR_ONLY


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), holes=st.sampled_from([0.02, 0.3, 0.7]),
       burst=st.integers(1, 60))
def test_every_multi_marker_method_copes_with_sparse_visibility(seed, holes, burst):
    # markers seen in scattered bursts: donors seen with the marker in a frame or two,
    # or at the boundary samples only; each method fills a gap with finite values or
    # says why not, one answer per gap
    rng = np.random.default_rng(seed)
    p = rigid_cluster(n_frames=160, n_markers=6, seed=seed % 7)
    for m in range(6):
        for s0 in rng.integers(0, 160, size=int(holes * 160 / max(burst, 1)) + 1):
            p[s0:s0 + int(rng.integers(1, burst + 1)), m] = np.nan
    g = find_gaps(p)
    g = g.select(g.kind == "interior")
    for fill in (fill_rigid, fill_pattern, fill_pca, fill_lpca, fill_lpred, fill_xpred):
        res = fill(p, g, rate=100.0)
        assert len(res.reasons) == len(g)
        assert res.values.shape == (int(g.length.sum()), 3)
        at = np.concatenate([[0], np.cumsum(g.length)])
        for i, why in enumerate(res.reasons):
            part = res.values[at[i]:at[i + 1]]
            assert np.isfinite(part).all() if why is None else np.isnan(part).all()

