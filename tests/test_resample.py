"""Resampling: the paper's frame-count procedure, exact rates, missing data, trial consistency."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from mocapinterp import Trial
from mocapinterp.interp import PAPER_METHODS
from mocapinterp.resample import (
    frame_positions,
    interpolate_at,
    rate_positions,
    resample,
    resample_points,
)

METHODS = list(PAPER_METHODS)


def _line(n, v=(1.5, -2.0, 0.25), a=(100.0, 50.0, 900.0)):
    return np.asarray(a) + np.arange(n, dtype=float)[:, None] * np.asarray(v)


@pytest.mark.parametrize(("n_in", "n_out", "first"), [
    (450, 100, [0.0, 449 / 99, 2 * 449 / 99]),
    (5, 3, [0.0, 2.0, 4.0]),
    (4, 7, [0.0, 0.5, 1.0]),
])
def test_frame_positions_follow_the_paper(n_in, n_out, first):
    s = frame_positions(n_in, n_out)
    assert s.size == n_out
    np.testing.assert_allclose(s[:3], first, rtol=1e-15)
    assert s[0] == 0.0 and s[-1] == n_in - 1
    i = np.floor(s[:-1]).astype(int)
    u = s[:-1] - i
    assert ((u >= 0) & (u < 1)).all()


def test_rate_positions_exact_time_axis():
    s = rate_positions(450, 50.0, 200.0)
    assert s.size == 449 * 4 + 1
    assert s[4] == 1.0 and s[-1] == 449.0  # exact, not accumulated
    assert rate_positions(5, 50.0, 20.0).tolist() == [0.0, 2.5]


@pytest.mark.parametrize("method", METHODS)
@settings(deadline=None)
@given(n_out=st.integers(2, 200))
def test_line_at_constant_speed_is_reproduced_by_count(method, n_out):
    line = _line(30)
    got = resample_points(line, n_out, method=method)
    want = _line(30)[0] + frame_positions(30, n_out)[:, None] * np.array([1.5, -2.0, 0.25])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("new_rate", [200.0, 120.0, 33.0, 50.0])
def test_line_at_constant_speed_is_reproduced_by_rate(method, new_rate):
    line = _line(40)[:, None, :]
    got = resample_points(line, rate=50.0, new_rate=new_rate, method=method)
    t = np.arange(got.shape[0]) / new_rate
    want = _line(40)[0] + (t * 50.0)[:, None] * np.array([1.5, -2.0, 0.25])
    np.testing.assert_allclose(got[:, 0], want, rtol=0, atol=1e-9)


def test_clamped_boundary_is_the_papers_and_bends_the_ends():
    line = _line(10)
    clamp = resample_points(line, 19, method="cr", boundary="clamp")
    lin = resample_points(line, 19, method="cr", boundary="linear")
    # Interior segments use real neighbours: identical. End segments differ.
    np.testing.assert_allclose(clamp[2:-2], lin[2:-2], atol=1e-12)
    # First segment, u = 1/2, clamped: P(1/2) = P0 + (P1 - P0) * (1/2 - 1/16) (tangent at
    # P0 is (P1 - P0)/2 instead of P1 - P0).
    np.testing.assert_allclose(clamp[1], line[0] + (line[1] - line[0]) * (0.5 - 1 / 16))
    assert clamp[0].tolist() == line[0].tolist() and clamp[-1].tolist() == line[-1].tolist()


@pytest.mark.parametrize("method", ["cr", "bp"])
def test_quadratic_interior_exact(method):
    t = np.arange(20.0)
    q = np.stack([t, t * t, 3 - 2 * t * t], axis=1)
    s = np.linspace(1, 18, 35)
    got = interpolate_at(q, s, method)
    np.testing.assert_allclose(got, np.stack([s, s * s, 3 - 2 * s * s], axis=1), atol=1e-9)


@pytest.mark.parametrize("method", METHODS)
def test_missing_stays_missing_and_nothing_crosses_a_gap(method):
    rng = np.random.default_rng(0)
    p = np.cumsum(rng.normal(size=(60, 2, 3)), axis=0)
    p[20:25, 0] = np.nan
    s = np.linspace(0, 59, 237)
    out = interpolate_at(p, s, method)
    inside = (s > 19) & (s < 25)
    assert np.isnan(out[inside, 0]).all()
    assert np.isfinite(out[~inside, 0]).all()
    assert np.isfinite(out[:, 1]).all()  # the other marker is untouched by the gap
    # Values in a run do not depend on the samples beyond the gap.
    q = p.copy()
    q[25:, 0] += 1000.0
    out2 = interpolate_at(q, s, method)
    left = s <= 19
    np.testing.assert_array_equal(out[left, 0], out2[left, 0])
    # Positions on original frames next to the gap are those frames.
    k = np.flatnonzero(np.isclose(s, 19.0) | np.isclose(s, 25.0))
    for j in k:
        np.testing.assert_allclose(out[j, 0], p[int(round(s[j])), 0])


def test_single_sample_between_gaps_survives():
    p = _line(12)[:, None, :].copy()
    p[3:5] = np.nan
    p[6:8] = np.nan
    out = interpolate_at(p, np.array([4.5, 5.0, 5.5]), "cr")
    assert np.isnan(out[0]).all() and np.isnan(out[2]).all()
    np.testing.assert_array_equal(out[1, 0], p[5, 0])


def test_resample_points_validation():
    with pytest.raises(ValueError, match="either n_frames or new_rate"):
        resample_points(_line(5))
    with pytest.raises(ValueError, match="unknown method"):
        resample_points(_line(5), 3, method="spline")
    with pytest.raises(ValueError, match="at least 2"):
        resample_points(_line(5), 1)
    with pytest.raises(ValueError, match="within"):
        interpolate_at(_line(5), np.array([4.5]))


def _trial(n=100, rate=50.0, analog_rate=200.0, gaps=True):
    rng = np.random.default_rng(2)
    p = np.cumsum(rng.normal(size=(n, 3, 3)), axis=0) + 500
    if gaps:
        p[40:45, 1] = np.nan
        p[:3, 2] = np.nan
    res = np.where(np.isnan(p[..., 0]), -1.0, 2.5)
    k = int(analog_rate / rate)
    ana = rng.normal(size=(2, n * k))
    return Trial(p, res, ["A", "B", "C"], rate=rate, analog=ana, analog_labels=["F1", "F2"],
                 analog_rate=analog_rate)


def test_trial_resample_by_rate_keeps_analog_in_step():
    t = _trial()
    out = resample(t, rate=200.0)
    assert out.rate == 200.0 and out.n_frames == 99 * 4 + 1
    assert out.analog_rate == 200.0
    assert out.analog.shape == (2, out.n_frames * 1)
    np.testing.assert_array_equal(out.analog, t.analog[:, :out.n_frames])
    # Original frames are kept with their residuals; new samples are flagged.
    np.testing.assert_array_equal(out.points[::4], t.points)
    assert (out.residuals[::4][~t.missing] == 2.5).all()
    assert out.filled[1::4][~np.isnan(out.points[1::4, :, 0])].all()
    assert not out.filled[::4].any()
    assert (out.residuals[np.isnan(out.points[..., 0])] == -1).all()
    assert np.isnan(out.points[160:180, 1]).all()  # the gap 40..44 is still missing
    down = resample(t, rate=25.0)
    assert down.n_frames == 50 and down.analog.shape == (2, 50 * 8)
    np.testing.assert_array_equal(down.analog, t.analog)


def test_trial_resample_refuses_rates_that_break_the_analog():
    with pytest.raises(ValueError, match="valid rates: 200, 100, 66.666667, 50"):
        resample(_trial(), rate=120.0)
    out = resample(_trial(), rate=120.0, analog="resample")
    assert out.analog_rate == 240.0 and out.analog.shape[1] == out.n_frames * 2
    no_analog = _trial().replace(analog=np.zeros((0, 0)), analog_labels=[], analog_rate=0.0)
    assert resample(no_analog, rate=120.0).rate == 120.0


def test_trial_resample_by_frames():
    t = _trial()
    out = resample(t, frames=199)
    assert out.n_frames == 199 and out.rate == pytest.approx(100.0)
    assert out.analog_rate == 200.0 and out.analog.shape == (2, 199 * 2)
    up = resample(t, frames=301, method="bp")  # upsampling: the analog data cover it
    assert up.n_frames == 301 and up.analog.shape[1] == 301 * round(up.analog_rate / up.rate)
    np.testing.assert_array_equal(up.points[0], t.points[0])
    np.testing.assert_array_equal(up.points[-1], t.points[-1])
    with pytest.raises(ValueError, match="either frames or rate"):
        resample(t)
    with pytest.raises(ValueError, match="unknown analog"):
        resample(t, rate=100.0, analog="discard")


def test_resampled_trial_writes_and_reads_back(tmp_path):
    import mocapinterp as mi
    from mocapinterp.paper import bundled_trial_path

    if not hasattr(mi, "write") or not hasattr(mi, "read"):
        pytest.skip("C3D reader/writer not available")
    t = mi.read(bundled_trial_path())
    out = resample(t, rate=100.0)
    mi.write(out, tmp_path / "r.c3d")
    back = mi.read(tmp_path / "r.c3d")
    assert back.n_frames == out.n_frames == 899 and back.rate == 100.0
    assert back.analog.shape == out.analog.shape == (16, 899 * 2)
    np.testing.assert_allclose(back.points, out.points, atol=0.05, equal_nan=True)
    np.testing.assert_allclose(back.analog, out.analog, atol=1e-3)


@pytest.mark.parametrize("boundary", ["linear", "clamp"])
@pytest.mark.parametrize("method", ["cr", "bp"])
def test_sparse_engine_equals_segment_by_segment(method, boundary):
    rng = np.random.default_rng(3)
    p = np.cumsum(rng.normal(size=(300, 7, 3)), axis=0)
    miss = rng.uniform(size=(300, 7)) < 0.08
    miss[:2, 0] = True
    miss[-1, 1] = True
    p[miss] = np.nan
    for s in (frame_positions(300, 1001), rate_positions(300, 50.0, 120.0),
              frame_positions(300, 77)):
        a = interpolate_at(p, s, method, boundary=boundary)
        b = interpolate_at(p, s, method, boundary=boundary, engine="segments")
        np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-9, equal_nan=True)


def test_cmp_zero_denominators_are_reported():
    p = np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, 0], [1, 0, 0], [2, 0, 0]])[:, None, :]
    t = Trial(p, np.ones((5, 1)), ["M"], rate=50.0)
    out = resample(t, rate=100.0, method="cmp")
    assert any("2 knots" in w and "defined as 0" in w for w in out.warnings)
    assert np.isfinite(out.points).all()
    assert not any("knots" in w for w in resample(t, rate=100.0, method="cr").warnings)


# ------------------------------------------------------------------------------------------
# samples on original frames are those frames (never lost next to a gap)

@settings(deadline=None, max_examples=150)
@given(a=st.integers(1, 60), b=st.integers(1, 60), c=st.floats(0.05, 500.0),
       n=st.integers(3, 120), miss=st.integers(0, 119))
def test_samples_on_frames_are_those_frames_by_rate(a, b, c, n, miss):
    """rate a·c -> b·c Hz: sample k lies on frame k·a/b whenever b divides k·a; its position
    is that whole number and its value, residual and flag are that frame's, bit for bit,
    even when the frame beside it is missing."""
    assume((n - 1) * b >= a)  # at least 2 output frames
    rate, new_rate = a * c, b * c
    s = rate_positions(n, rate, new_rate)
    assert s.size == (n - 1) * b // a + 1
    k = np.arange(s.size)
    on = (k * a) % b == 0
    np.testing.assert_array_equal(s[on], (k[on] * a) // b)
    p = _line(n)[:, None, :] + np.sin(np.arange(n))[:, None, None]
    p[miss % n] = np.nan
    res = np.where(np.isnan(p[..., 0]), -1.0, 1.0 + np.arange(n)[:, None] / 8)
    out = resample(Trial(p, res, ["M"], rate=rate), rate=new_rate)
    f = (k[on] * a) // b
    np.testing.assert_array_equal(out.points[on], p[f])  # NaN only on the missing frame
    np.testing.assert_array_equal(out.residuals[on], res[f])
    assert not out.filled[on].any()


@settings(deadline=None, max_examples=150)
@given(n_in=st.integers(2, 1500), n_out=st.integers(2, 400), miss=st.integers(0, 1499))
@example(n_in=1000, n_out=100, miss=112)  # Δa·11 was 111.00000000000001
def test_samples_on_frames_are_those_frames_by_count(n_in, n_out, miss):
    s = frame_positions(n_in, n_out)
    d = np.arange(n_out)
    on = (d * (n_in - 1)) % (n_out - 1) == 0
    np.testing.assert_array_equal(s[on], d[on] * (n_in - 1) // (n_out - 1))
    p = _line(n_in)[:, None, :] + np.cos(np.arange(n_in))[:, None, None]
    p[miss % n_in] = np.nan
    res = np.where(np.isnan(p[..., 0]), -1.0, 3.0)
    out = resample(Trial(p, res, ["M"], rate=100.0), frames=n_out)
    f = d[on] * (n_in - 1) // (n_out - 1)
    np.testing.assert_array_equal(out.points[on], p[f])
    np.testing.assert_array_equal(out.residuals[on], res[f])


@pytest.mark.parametrize(("n", "kw", "sample", "frame", "gap"), [
    (40, dict(rate=59.94), 22, 11, 10),     # 29.97 -> 59.94 Hz: 22 · 29.97 / 59.94 < 11
    (1000, dict(frames=100), 11, 111, 112),  # Δa·11 = 111.00000000000001
    (1000, dict(frames=100), 11, 111, 110),
])
def test_the_reviewed_cases_keep_their_frame(n, kw, sample, frame, gap):
    p = _line(n)[:, None, :]
    p[gap] = np.nan
    tr = Trial(p, np.where(np.isnan(p[..., 0]), -1.0, 1.0), ["M"],
               rate=29.97 if "rate" in kw else 100.0)
    out = resample(tr, **kw)
    assert out.points[sample, 0].tolist() == p[frame, 0].tolist()
    assert out.residuals[sample, 0] == 1.0


def test_interpolate_at_snaps_positions_next_to_frames():
    p = _line(12)[:, None, :]
    p[4] = np.nan
    s = np.array([5.0 - 2e-15, 5.0 + 5e-10, 3.0 + 1e-12, 4.5])
    got = interpolate_at(p, s)
    np.testing.assert_array_equal(got[:3, 0], p[[5, 5, 3], 0])
    assert np.isnan(got[3]).all()
    assert s[0] == 5.0 - 2e-15  # the caller's positions are not changed


# ------------------------------------------------------------------------------------------
# the first sample keeps its time: first frame number and events move with the rate

def _tree_with_events(times_s):
    from mocapinterp import Parameter, ParameterTree

    tree = ParameterTree()
    v = np.array([[m, sec] for m, sec in times_s], dtype=float).T  # 2 x n (minutes, seconds)
    tree.set("EVENT", Parameter.from_numbers("TIMES", v))
    tree.set("EVENT", Parameter.from_numbers("USED", [len(times_s)], type=2))
    return tree


def _header_with_events(times):
    from mocapinterp.c3d._header import Header

    return Header(param_block=2, key=0x50, n_points=1, analog_per_frame=0, first_frame=1,
                  last_frame=1, max_gap=0, scale=-1.0, data_start=3, analog_ratio=0, rate=1.0,
                  events={"times": list(times), "flags": [1] * len(times),
                          "labels": ["E"] * len(times), "key": 12345})


@pytest.mark.parametrize(("rate", "first", "kw", "new_first", "shift"), [
    (100.0, 63, dict(rate=50.0), 32, 0.0),          # 0.62 s is frame 32 at 50 Hz
    (100.0, 64, dict(rate=50.0), 33, 0.01),          # 0.63 s: frame 33 (0.64 s)
    (100.0, 705, dict(rate=30.0), 212, 211 / 30 - 7.04),
    (50.0, 10, dict(rate=200.0), 37, 0.0),
    (50.0, 1, dict(rate=25.0), 1, 0.0),
    (50.0, 11, dict(frames=399), 21, 0.0),           # 100 Hz
    (120.0, 7, dict(rate=50.0), 3, 2 / 50 - 6 / 120),  # 2.5 frames: to even
])
def test_events_stay_at_the_same_point_of_the_data(rate, first, kw, new_first, shift):
    n = 200
    events = [(0, 0.9), (0, 1.25), (1, 0.001)]  # (minutes, seconds)
    tree = _tree_with_events(events)
    header = _header_with_events([0.9, 1.25])
    tr = Trial(_line(n)[:, None, :], np.ones((n, 1)), ["M"], rate=rate, first_frame=first,
               parameters=tree, _header=header)
    out = resample(tr, **kw)
    assert out.first_frame == new_first
    v = out.parameters.get("EVENT", "TIMES").value.reshape(-1, 2).astype(float)
    before = np.array([60 * m + sec for m, sec in events]) - (first - 1) / rate
    after = 60 * v[:, 0] + v[:, 1] - (new_first - 1) / out.rate
    np.testing.assert_allclose(after, before, atol=1e-5)  # float32 storage
    assert (v[:, 1] >= 0).all()  # a shift below 0 s borrows a minute
    np.testing.assert_allclose(np.array(out._header.events["times"]),
                               np.array([0.9, 1.25]) + shift, rtol=0, atol=1e-12)
    assert out._header.events["labels"] == ["E", "E"] and out._header.key == 0x50
    # the input is not modified
    assert tree.get("EVENT", "TIMES").value.reshape(-1, 2)[:, 1].tolist() == pytest.approx(
        [sec for _, sec in events])
    assert header.events["times"] == [0.9, 1.25] and tr.first_frame == first


def test_events_survive_a_write_and_a_read(tmp_path):
    import mocapinterp as mi
    from mocapinterp.paper import bundled_trial_path

    t = mi.read(bundled_trial_path())  # 50 Hz, header events at 2.72, 5.4, 7.32 s
    tree = t.parameters.copy()
    for p in _tree_with_events([(0, 2.72), (0, 5.4)])["EVENT"].params.values():
        tree.set("EVENT", p)
    t = t.replace(first_frame=64, parameters=tree)  # the first sample at 1.26 s
    out = resample(t, rate=25.0)  # 1.26 s is 31.5 frames at 25 Hz: to even, 32 (1.28 s)
    mi.write(out, tmp_path / "r.c3d")
    back = mi.read(tmp_path / "r.c3d")
    assert back.first_frame == 33 and back.rate == 25.0
    got = back.parameters.get("EVENT", "TIMES").value.reshape(-1, 2)[:, 1] - 32 / 25
    np.testing.assert_allclose(got, np.array([2.72, 5.4]) - 63 / 50, atol=1e-5)
    np.testing.assert_allclose(np.array(back._header.events["times"]) - 32 / 25,
                               np.array([2.72, 5.4, 7.32]) - 63 / 50, atol=1e-5)


# ------------------------------------------------------------------------------------------
# analog data are never extrapolated; valid rates can be typed back; analog="drop"

@pytest.mark.parametrize(("kw", "n_frames", "k", "dropped"), [
    (dict(frames=37), 36, 11, "dropped the last 1 point frame(s), kept 36 of the 37 asked"),
    (dict(frames=2), None, 0, r"leaves 1 frame\(s\) of a 1.98 s trial \(the analog"),
    (dict(frames=34), 33, 12, "dropped the last 1 point frame(s), kept 33 of the 34 asked"),
    (dict(rate=29.97, analog="resample"), 59, 7, "kept 59 of the 60 up to the last frame"),
    (dict(frames=199), 199, 2, None),
    (dict(frames=301), 301, 2, None),
    (dict(rate=120.0, analog="resample"), 238, 2, None),
])
def test_analog_data_are_never_invented(kw, n_frames, k, dropped):
    t = _trial()  # 100 frames at 50 Hz; 400 analog samples at 200 Hz (to 1.995 s)
    if n_frames is None:
        with pytest.raises(ValueError, match=dropped):
            resample(t, **kw)
        return
    out = resample(t, **kw)
    assert out.n_frames == n_frames and out.analog.shape == (2, n_frames * k)
    assert round(out.analog_rate / out.rate) == k
    last = (out.analog.shape[1] - 1) / out.analog_rate
    assert last <= (t.analog.shape[1] - 1) / t.analog_rate + 1e-12  # inside the recording
    t_new = np.arange(out.analog.shape[1]) / out.analog_rate
    want = np.stack([np.interp(t_new, np.arange(400) / 200.0, c) for c in t.analog])
    np.testing.assert_allclose(out.analog, want, rtol=0, atol=1e-12)
    said = [w for w in out.warnings if "point frame(s)" in w]
    assert (said and dropped in said[0] and "not extrapolated" in said[0]) if dropped \
        else not said
    if "frames" in kw:  # the frames kept are the paper's first ones
        np.testing.assert_array_equal(
            out.points, resample_points(t.points, kw["frames"])[:n_frames])


def test_drop_keeps_every_frame_without_analog():
    t = _trial()
    out = resample(t, frames=37, analog="drop")
    assert out.n_frames == 37 and out.n_analog == 0 and out.analog_rate == 0.0
    assert out.analog_labels == []
    trc = resample(t, rate=29.97, analog="drop")  # the rate is free: a TRC output
    assert trc.rate == 29.97 and trc.n_frames == 60 and trc.n_analog == 0
    assert t.n_analog == 2  # the input keeps its channels


def test_every_listed_valid_rate_is_accepted_back():
    t = _trial()
    with pytest.raises(ValueError, match="valid rates: ") as info:
        resample(t, rate=29.97)
    listed = str(info.value).split("valid rates: ")[1].split(" ...")[0].split(", ")
    assert listed[:4] == ["200", "100", "66.666667", "50"] and len(listed) == 12
    for k, text in enumerate(listed, start=1):
        out = resample(t, rate=float(text))
        assert out.rate == 200.0 / k and out.analog_rate == 200.0  # exactly in step
        assert out.analog.shape[1] == out.n_frames * k
        np.testing.assert_array_equal(out.analog, t.analog[:, :out.n_frames * k])


@pytest.mark.parametrize(("typed", "exact", "warned"), [
    (66.6667, 200 / 3, True),
    (28.5714, 200 / 7, True),
    (50.0, 50.0, False),
])
def test_a_rounded_valid_rate_is_taken_as_the_exact_one(typed, exact, warned):
    out = resample(_trial(), rate=typed)
    assert out.rate == exact
    assert any("taken as" in w for w in out.warnings) is warned
    with pytest.raises(ValueError, match="does not divide"):
        resample(_trial(), rate=typed * (1 + 3e-6))


@pytest.mark.parametrize(("kw", "msg"), [
    (dict(rate=1e300, analog="drop"), "more than the 1.07e\\+09 allowed"),
    (dict(frames=10**20), "more than the 1.07e\\+09 allowed"),
    (dict(rate=0.2), "leaves 0 frame\\(s\\) of a 1.98 s trial \\(the analog data cover 0"),
    (dict(rate=1e300), "does not divide the analog rate"),
    (dict(rate=1e-6), "leaves 0 frame\\(s\\) of a 1.98 s trial \\(the analog data cover 0"),
    (dict(rate=0.2, analog="drop"), "leaves 1 frame\\(s\\) of a 1.98 s trial; at least 2"),
])
def test_outputs_too_small_or_too_large_are_refused_with_their_own_message(kw, msg):
    with pytest.raises(ValueError, match=msg):
        resample(_trial(), **kw)
