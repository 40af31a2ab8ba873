"""The fill orchestrator: which gaps are eligible, the flags, the report, the refusals."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

import mocapinterp
from conftest import noisy_sines_with_gap, validation_reach
from mocapinterp import Trial, fill
from mocapinterp.fill import measured_samples
from mocapinterp.resample import resample


def line_trial(n=40, gaps=((10, 14),), markers=1):
    t = np.arange(n, dtype=float)
    pts = np.zeros((n, markers, 3))
    for m in range(markers):
        pts[:, m] = np.stack([2 * t + m, -t, 0.5 * t + 10], axis=1)
    for a, b in gaps:
        pts[a:b, 0] = np.nan
    res = np.where(np.isnan(pts[..., 0]), -1.0, 1.0)
    return Trial(pts, res, [f"M{i}" for i in range(markers)], rate=100.0)


def test_fills_flags_and_reports():
    t = line_trial(gaps=((10, 14), (0, 3), (37, 40)))
    out, report = fill(t, "linear")
    assert [(r.start, r.stop, r.kind, r.filled) for r in report] == [
        (0, 3, "leading", False), (10, 14, "interior", True), (37, 40, "trailing", False)]
    assert out.filled[10:14, 0].all() and out.filled.sum() == 4
    assert (out.residuals[10:14, 0] == 0).all()
    assert np.isnan(out.points[:3, 0]).all() and np.isnan(out.points[37:, 0]).all()
    # a straight constant-speed line is recovered exactly by linear interpolation
    np.testing.assert_allclose(out.points[10:14, 0, 0], 2 * np.arange(10, 14))
    # the input is untouched
    assert np.isnan(t.points[10:14, 0]).all() and not t.filled.any()
    assert report[0].reason.startswith("leading gap: not extrapolated")
    d = report[1].as_dict()
    assert (d["start_frame"], d["stop_frame"], d["method"]) == (11, 15, "linear")


def test_max_gap_leaves_longer_gaps():
    t = line_trial(gaps=((5, 8), (20, 30)))
    out, report = fill(t, "linear", max_gap=5)
    assert [r.filled for r in report] == [True, False]
    assert "longer than max_gap (10 > 5 frames)" in report[1].reason
    assert np.isnan(out.points[20:30, 0]).all()


def test_markers_selects_and_validates():
    t = line_trial(markers=2)
    out, report = fill(t, "linear", markers=["M1"])
    assert report == [] and np.isnan(out.points[10:14, 0]).all()
    with pytest.raises(KeyError, match="no marker 'X'.*M0, M1"):
        fill(t, "linear", markers=["X"])


@pytest.mark.parametrize("kwargs,message", [
    ({"method": "nope"}, "unknown method 'nope'; choose one of: "),
    ({"method": "linear", "max_gap": 0}, "max_gap must be at least 1"),
    ({"method": "linear", "max_gap": 2.5}, "max_gap must be an integer"),
    ({"method": "linear", "max_error": -1}, "max_error must be a finite number greater than 0"),
    ({"method": "linear", "extrapolate": True}, "uses one marker and cannot extrapolate"),
    ({"method": "xpred", "extrapolate": True},
     "'xpred' fills interior gaps only and cannot extrapolate leading or trailing gaps; "
     "methods that can: auto, lpca, pattern, pca, rigid$"),
])
def test_refusals(kwargs, message):
    with pytest.raises(ValueError, match=message):
        fill(line_trial(), **kwargs)


def test_max_error_needs_an_estimate():
    # the marker is seen on frames 0-1 and 4-5 only: no stretch to hide a validation gap in
    p = np.full((6, 1, 3), np.nan)
    p[[0, 1, 4, 5], 0] = np.arange(4.0)[:, None]
    t = Trial(p, np.where(np.isnan(p[..., 0]), -1.0, 1.0), ["A"], rate=100.0)
    _, report = fill(t, "cr")
    assert report[0].filled and report[0].estimated_rmse is None
    assert report[0].estimate_how == ("no estimate: no valid stretch of this marker to "
                                      "validate a fill on")
    out, report = fill(t, "cr", max_error=5.0)
    assert not report[0].filled and np.isnan(out.points[2:4, 0]).all()
    assert report[0].reason == "no error estimate (max_error asks for one)"
    with pytest.raises(ValueError, match="max_error needs the error estimates"):
        fill(line_trial(), "linear", max_error=5.0, estimate=False)
    with pytest.raises(ValueError, match="estimate must be True or False, got 'no'"):
        fill(line_trial(), "linear", estimate="no")
    with pytest.raises(ValueError, match="extrapolate must be True or False, got 1"):
        fill(line_trial(), "linear", extrapolate=1)


def _sines_trial():
    p = noisy_sines_with_gap()
    return Trial(p, np.where(np.isnan(p[..., 0]), -1.0, 1.0), [f"M{i}" for i in range(4)],
                 rate=100.0)


def _truth_of_noisy_sines():
    # noisy_sines_with_gap's samples before the gap was made
    rng = np.random.default_rng(3)
    t = np.arange(600.0)[:, None]
    p = np.stack([np.hstack([t, np.sin(t / 30) * 50, 0 * t + k]) for k in range(4)], 1)
    return p + rng.normal(scale=0.3, size=p.shape)


@pytest.mark.parametrize("method", ["cr", "linear", "pchip", "gcv", "linpred", "xpred",
                                    "rigid", "pca", "lpca"])
def test_every_method_gets_an_estimate_as_auto_makes_it(method):
    """Methods that do not estimate their fills get auto's estimate of them: the same
    fill as without, and an estimate within x2 of the actual error of this noisy gap,
    inside its range, made as the report says."""
    trial = _sines_trial()
    out, report = fill(trial, method)
    bare, plain = fill(trial, method, estimate=False)
    assert np.array_equal(out.points, bare.points, equal_nan=True)
    assert plain[0].estimated_rmse is None and plain[0].estimate_how is None
    r = report[0]
    truth = _truth_of_noisy_sines()[300:306, 0]
    actual = float(np.sqrt(np.mean(np.sum((out.points[300:306, 0] - truth) ** 2, axis=1))))
    assert r.filled and r.method == method
    assert actual / 2 <= r.estimated_rmse <= 2 * actual
    assert r.estimated_rmse_low < r.estimated_rmse < r.estimated_rmse_high
    assert r.estimated_rmse_low <= actual <= r.estimated_rmse_high
    assert r.estimate_how.startswith("validation: 5 hidden 6-frame gaps of this marker "
                                     "within ")
    assert "3 nearest markers hidden over the same frames" in r.estimate_how


def test_max_error_works_with_any_method():
    trial = _sines_trial()
    _, report = fill(trial, "pchip")
    mm = report[0].estimated_rmse
    _, kept = fill(trial, "pchip", max_error=2 * mm)
    out, left = fill(trial, "pchip", max_error=mm / 2)
    assert kept[0].filled and not left[0].filled and np.isnan(out.points[300:306, 0]).all()
    assert left[0].reason == f"estimated error {mm:.3g} mm exceeds max_error {mm / 2:g} mm"
    _, high = fill(trial, "pchip", max_error=mm * 1.01, max_error_on="high")
    assert not high[0].filled and "(80 % range)" in high[0].reason


def test_never_visible_marker():
    t = line_trial(markers=2)
    pts = t.points.copy()
    pts[:, 1] = np.nan
    t = t.replace(points=pts)
    _, report = fill(t, "linear")
    assert [(r.marker, r.kind, r.reason) for r in report if r.marker == "M1"] == [
        ("M1", "never", "marker is never visible")]


def _with_model_output(t: Trial, label: str, points: np.ndarray) -> Trial:
    """``t`` plus a point ``label`` that POINT:MODELED_MARKERS lists as computed."""
    tree = mocapinterp.ParameterTree()
    tree.set("POINT", mocapinterp.Parameter.from_strings("MODELED_MARKERS", [label]))
    pts = np.concatenate([t.points, points[:, None]], axis=1)
    return Trial(pts, np.where(np.isnan(pts[..., 0]), -1.0, 1.0), [*t.labels, label],
                 rate=t.rate, parameters=tree)


def test_model_outputs_are_neither_filled_nor_donors():
    t = line_trial()  # M0 has a gap at 10..14
    # a "joint centre" computed from the true M0 (a perfect donor), with a gap of its own
    k = np.arange(40.0)
    jc = np.stack([2 * k + 5, -k, 0.5 * k + 10], axis=1)
    jc[30:33] = np.nan
    t = _with_model_output(t, "JC", jc)
    assert t.computed.tolist() == [False, True]
    _, report = fill(t, "linear")
    assert [(r.marker, r.filled) for r in report] == [("M0", True), ("JC", False)]
    assert report[1].reason.startswith("computed point")
    # with JC as the only other point, a multi-marker method has no donor left
    _, report = fill(t, "pattern")
    assert not report[0].filled and "donor" in report[0].reason


def test_auto_validates_on_measured_samples_only():
    """fill hands auto the residuals' word on what was measured (residual > 0)."""
    p = noisy_sines_with_gap()
    res = np.where(np.isnan(p[..., 0]), -1.0, 1.0)
    res[200:300, 0] = res[306:400, 0] = 0.0  # interpolated by another tool
    _, report = fill(Trial(p, res, ["A", "B", "C", "D"], rate=100.0), "auto")
    assert report[0].filled and validation_reach(report[0].estimate_how) > 100
    assert not measured_samples(Trial(p, res, list("ABCD"), 100.0))[250, 0]


def test_every_method_is_listed_with_a_description():
    methods = mocapinterp.available_methods()
    for name in ("cr", "bp", "cmp", "linear", "spline", "pchip", "akima", "gcv", "hermite",
                 "rigid", "pattern", "pca", "auto"):
        assert name in methods and methods[name]


def test_valid_samples_are_untouched_by_every_method(sample):
    ok = ~sample.missing
    for name in mocapinterp.available_methods():
        out, _ = fill(sample, name)
        np.testing.assert_array_equal(out.points[ok], sample.points[ok], err_msg=name)
        assert (out.filled == (out.filled & sample.missing)).all()


def test_estimates_and_max_error_are_in_mm_whatever_the_units():
    """A trial in metres: the report's estimate is the filler's times 1000, and
    ``max_error`` is read in mm (BKINtechnologies and test1 store metres)."""
    t = np.linspace(0, 4, 400)[:, None]
    p = np.stack([np.hstack([np.sin(t) + i, np.cos(t), 0.3 * t]) for i in range(4)], 1)
    p[200:230, 0] = np.nan
    metres = Trial(p, np.where(np.isnan(p[..., 0]), -1.0, 0.001), [f"M{i}" for i in range(4)],
                   rate=100.0, units="m")
    _, report = fill(metres, "auto")
    from mocapinterp.auto import fill_auto
    from mocapinterp.gaps import find_gaps
    res = fill_auto(p, find_gaps(p), rate=100.0, jobs=1)
    raw = res.estimate[0]  # in metres
    assert report[0].filled and report[0].estimated_rmse == pytest.approx(1000 * raw)
    lo, hi = 1000 * res.estimate_range[0]  # its range too
    assert report[0].estimated_rmse_low == pytest.approx(lo)
    assert report[0].estimated_rmse_high == pytest.approx(hi)
    assert lo <= report[0].estimated_rmse <= hi
    mm = report[0].estimated_rmse
    _, kept = fill(metres, "auto", max_error=2 * mm)
    _, left = fill(metres, "auto", max_error=mm / 2)
    assert kept[0].filled and not left[0].filled
    assert left[0].reason == f"estimated error {mm:.3g} mm exceeds max_error {mm / 2:g} mm"
    # against the high end of the estimate's range: a bar between the two leaves it
    bar = (mm + report[0].estimated_rmse_high) / 2
    _, kept = fill(metres, "auto", max_error=bar)
    _, left = fill(metres, "auto", max_error=bar, max_error_on="high")
    assert kept[0].filled and not left[0].filled
    assert left[0].reason == (f"estimated error {mm:.3g} mm, up to "
                              f"{report[0].estimated_rmse_high:.3g} mm (80 % range), exceeds "
                              f"max_error {bar:g} mm")
    with pytest.raises(ValueError, match="max_error_on"):
        fill(metres, "auto", max_error=bar, max_error_on="low")


def test_auto_gives_the_same_fill_with_one_process_or_two():
    # jobs goes to the method that can share its work (auto); cr has no such thing
    t = np.linspace(0, 4, 400)[:, None]
    p = np.stack([np.hstack([np.sin(t + i), np.cos(1.3 * t) + i, 0.3 * t]) for i in range(5)], 1)
    for k, s in enumerate(range(60, 340, 40)):
        p[s:s + 6 + k, k % 5] = np.nan
    trial = Trial(p, np.where(np.isnan(p[..., 0]), -1.0, 1.0), [f"M{i}" for i in range(5)],
                  rate=100.0)
    one, r1 = fill(trial, "auto", jobs=1)
    two, r2 = fill(trial, "auto", jobs=2)
    assert len(r1) == 7 and all(r.filled for r in r1)
    assert np.array_equal(one.points, two.points) and r1 == r2
    assert np.array_equal(fill(trial, "cr", jobs=2)[0].points, fill(trial, "cr")[0].points)
    with pytest.raises(ValueError, match="jobs must be at least 0"):
        fill(trial, "auto", jobs=-1)


def test_report_text_json_and_csv():
    import csv as _csv
    import io
    import json as _json

    from mocapinterp.fill import REPORT_FIELDS, FillRecord, report_text

    recs = [FillRecord("PV2", 3, 9, 6, "interior", "xpred", True, None, 0.84, "validation",
                       0.4, 1.9),
            FillRecord("PV2", 20, 25, 5, "interior", "auto", True, None, float("nan"), "none"),
            FillRecord("LFT1", 0, 25, 25, "leading", None, False, "leading gap")]
    rows = _json.loads(report_text(recs))  # strict JSON: no NaN
    assert [r["estimated_rmse"] for r in rows] == [0.84, None, None]
    assert rows[0]["start_frame"] == 4 and rows[2]["filled"] is False
    table = list(_csv.DictReader(io.StringIO(report_text(recs, "csv"))))
    assert list(table[0]) == REPORT_FIELDS
    assert [r["estimated_rmse"] for r in table] == ["0.84", "", ""]
    assert [(r["estimated_rmse_low"], r["estimated_rmse_high"]) for r in table] == [
        ("0.4", "1.9"), ("", ""), ("", "")]
    assert rows[0]["estimated_rmse_high"] == 1.9 and rows[1]["estimated_rmse_low"] is None
    assert table[2]["reason"] == "leading gap" and table[2]["method"] == ""
    with pytest.raises(ValueError, match="kind"):
        report_text(recs, "xml")


def test_fill_passes_progress_to_a_method_that_reports_it(sample_path):
    trial = mocapinterp.read(sample_path)
    calls = []
    mocapinterp.fill(trial, method="auto", progress=lambda d, t: calls.append((d, t)))
    assert calls and calls[-1][0] == calls[-1][1]  # the interior gaps auto was given
    calls.clear()
    mocapinterp.fill(trial, method="cr", progress=lambda d, t: calls.append((d, t)))
    assert calls and calls[-1][0] == calls[-1][1]  # its fills' estimates report
    calls.clear()
    mocapinterp.fill(trial, method="cr", estimate=False,
                     progress=lambda d, t: calls.append((d, t)))
    assert calls == []  # cr itself does not report (and is not asked to)


@pytest.mark.parametrize(("value", "expected"), [
    (20, 20), ("20", 20), ("0.2s", 0.2), ("0.2 s", 0.2), ("200ms", 0.2), ("1.5S", 1.5),
    (None, None),
])
def test_check_max_gap(value, expected):
    from mocapinterp._validate import check_max_gap

    out = check_max_gap("max_gap", value)
    assert out == pytest.approx(expected) if expected is not None else out is None
    assert type(out) is type(expected)


@pytest.mark.parametrize(("value", "needle"), [
    (0, "at least 1"), ("-3", "at least 1"), ("0s", "positive duration"),
    ("-1ms", "positive duration"), ("abc", "frames (20) or a duration"),
    ("2.5", "frames (20) or a duration"), (2.5, "must be an integer"), (True, "integer"),
])
def test_check_max_gap_refuses(value, needle):
    from mocapinterp._validate import check_max_gap

    with pytest.raises(ValueError, match=re.escape(needle)):
        check_max_gap("max_gap", value)


def test_max_gap_as_a_duration_is_whole_frames_at_the_trials_rate(sample_path):
    trial = mocapinterp.read(sample_path)  # 50 Hz; PV2's interior gap is 12 frames
    for max_gap, filled in (("0.24s", True), ("239ms", False), (12, True), (11, False)):
        _, report = mocapinterp.fill(trial, method="linear", max_gap=max_gap)
        (pv2,) = [r for r in report if r.marker == "PV2" and r.kind == "interior"]
        assert pv2.filled is filled
    _, report = mocapinterp.fill(trial, method="linear", max_gap="0.239s")
    (pv2,) = [r for r in report if r.marker == "PV2" and r.kind == "interior"]
    assert pv2.reason == "longer than max_gap (12 > 11 frames, 0.239 s at 50 Hz)"
    with pytest.raises(ValueError, match="shorter than one frame at 50 Hz"):
        mocapinterp.fill(trial, method="linear", max_gap="10ms")


def _shared_label_trial():
    """Three markers, the first and the last both labelled A (files do that: dynamic.C3D
    has eight such pairs), each with its own interior gap."""
    t = line_trial(n=40, gaps=(), markers=3)
    pts = t.points.copy()
    pts[10:14, 0] = np.nan
    pts[20:23, 2] = np.nan
    return Trial(pts, np.where(np.isnan(pts[..., 0]), -1.0, 1.0), ["A", "B", "A"], rate=100.0)


@pytest.mark.parametrize(("markers", "expected"), [
    (["A"], [(0, 10, 14), (2, 20, 23)]),  # every marker of the label, not the first only
    (["A", "A"], [(0, 10, 14), (2, 20, 23)]),
    (["B"], []),
    (None, [(0, 10, 14), (2, 20, 23)]),
])
def test_a_label_selects_every_marker_that_carries_it(markers, expected):
    out, report = fill(_shared_label_trial(), "linear", markers=markers, estimate=False)
    assert [(r.marker_index, r.start, r.stop) for r in report] == expected
    assert all(r.filled and r.marker == "A" for r in report)
    assert not np.isnan(out.points).any() if expected else np.isnan(out.points).any()
    rows = [r.as_dict() for r in report]  # the report tells the two A's apart
    assert [(d["marker"], d["marker_index"]) for d in rows] == [("A", m) for m, _, _ in expected]


def test_check_labels_keeps_the_order_asked():
    from mocapinterp._validate import check_labels

    assert check_labels("markers", ["B", "A"], ["A", "B", "A"]) == [1, 0, 2]
    assert check_labels("markers", "A", ["A", "B", "A"]) == [0, 2]
    assert check_labels("markers", None, ["A", "B"]) == [0, 1]


@pytest.mark.parametrize(("kwargs", "error", "message"), [
    ({"trial": None}, TypeError, "trial must be a mocapinterp.Trial (mocapinterp.read(path) "
                                 "gives one), got None"),
    ({"trial": "walk.c3d"}, TypeError, "trial must be a mocapinterp.Trial (mocapinterp.read("
                                       "path) gives one), got str 'walk.c3d'"),
    ({"trial": np.zeros((5, 1, 3))}, TypeError, "trial must be a mocapinterp.Trial "
                                                "(mocapinterp.read(path) gives one), got ndarray"),
    ({"markers": 5}, TypeError, "markers must be a list of marker labels (str), got 5"),
    ({"markers": [0]}, TypeError, "markers must be marker labels (str), got 0 among them"),
    ({"markers": []}, ValueError, "markers is empty: name at least one marker (or None for "
                                  "every marker)"),
    ({"progress": 5}, TypeError, "progress must be a function progress(done, total) or None, "
                                 "got 5"),
    ({"max_gap": np.float64(2.5)}, ValueError, "max_gap must be an integer"),
    ({"max_gap": np.bool_(True)}, ValueError, "max_gap must be an integer"),
    ({"max_error": np.bool_(True)}, ValueError, "max_error must be a number"),
    ({"max_gap": "1e307s"}, ValueError, "max_gap must be a duration of at most 1e+09 s, got "
                                        "'1e307s'"),
    ({"max_gap": "1e10s"}, ValueError, "max_gap must be a duration of at most 1e+09 s"),
    ({"max_gap": "infs"}, ValueError, "max_gap must be a positive duration"),
    ({"max_gap": "nanms"}, ValueError, "max_gap must be a positive duration"),
    ({"max_gap": float("inf")}, ValueError, "max_gap must be an integer, got inf"),
    ({"max_error_on": "high"}, ValueError, "max_error_on='high' (--max-error-on high) "
                                           "compares max_error"),
])
def test_parameter_checks_name_the_parameter(kwargs, error, message):
    kwargs = {"trial": line_trial(), "method": "linear", **kwargs}
    with pytest.raises(error, match="^" + re.escape(message)):
        fill(**kwargs)


def test_a_duration_at_a_huge_rate_is_refused_naming_max_gap():
    # 1e9 s is the longest duration taken; at 1e300 Hz it is more frames than a float holds
    t = line_trial()
    fast = Trial(t.points, t.residuals, t.labels, rate=1e300)
    with pytest.raises(ValueError, match=r"^max_gap 1e\+09 s at 1e\+300 Hz is more frames"):
        fill(fast, "linear", max_gap="1e9s")
    _, report = fill(t, "linear", max_gap="1e9s")  # the longest duration: every gap
    assert [r.filled for r in report] == [True]


@pytest.mark.parametrize(("kwargs", "python"), [
    ({"max_gap": np.int64(5)}, {"max_gap": 5}),
    ({"max_gap": np.uint8(5)}, {"max_gap": 5}),
    ({"max_gap": np.float64(5)}, {"max_gap": 5}),
    ({"max_gap": np.int64(3)}, {"max_gap": 3}),  # the 4-frame gap left
    ({"jobs": np.int64(1)}, {"jobs": 1}),
    ({"max_error": np.float32(1e5)}, {"max_error": 1e5}),
    ({"max_error": np.int64(100000)}, {"max_error": 100000}),
])
def test_numpy_numbers_are_taken_as_python_numbers(kwargs, python):
    t = line_trial()
    out, report = fill(t, "linear", **kwargs)
    same, expected = fill(t, "linear", **python)
    assert report == expected
    assert np.array_equal(out.points, same.points, equal_nan=True)


@pytest.mark.parametrize(("method", "how"), [
    ("linear", "(method 'linear' cannot; auto, lpca, pattern, pca, rigid can, with "
               "extrapolate=True or --extrapolate)"),
    ("xpred", "(method 'xpred' cannot; auto, lpca, pattern, pca, rigid can, with "
              "extrapolate=True or --extrapolate)"),
    ("lpca", "(ask with extrapolate=True, or --extrapolate)"),
])
def test_an_edge_gap_says_how_to_extrapolate_to_python_and_cli_users_alike(method, how):
    t = line_trial(gaps=((0, 3), (10, 14)), markers=3)
    _, report = fill(t, method, estimate=False)
    assert report[0].reason == f"leading gap: not extrapolated {how}"
    assert report[0].method is None  # no method was tried on it


def test_method_names_what_was_tried_on_a_gap_it_left():
    # documented in FillRecord: a gap tried and left keeps the method; one never tried, None
    p = noisy_sines_with_gap()  # marker 0 missing on 300..305: filled, its error 0.3 mm
    p[400:450, 1] = np.nan
    t = Trial(p, np.where(np.isnan(p[..., 0]), -1.0, 1.0), list("ABCD"), rate=100.0)
    _, report = fill(t, "pchip", max_gap=10, max_error=1e-6)
    assert [(r.marker, r.filled, r.method) for r in report] == [("A", False, "pchip"),
                                                                ("B", False, None)]
    assert report[0].reason.startswith("estimated error ")
    assert report[1].reason == "longer than max_gap (50 > 10 frames)"


# ------------------------------------------------- odd inputs (review, 28th session)
@pytest.mark.parametrize("value", [np.inf, -np.inf, 1e39, 1e155])
@pytest.mark.parametrize("op", ["fill", "resample"])
def test_a_coordinate_no_file_could_hold_is_refused(value, op):
    p = np.cumsum(np.ones((30, 2, 3)), axis=0)
    p[10:13, 0] = np.nan
    p[20, 1, 2] = value
    t = Trial(p, np.where(np.isnan(p[..., 0]), -1.0, 1.0), ["A", "B"], rate=100.0)
    with pytest.raises(ValueError, match=r"trial.points: 1 sample has a coordinate that is "
                                         r"infinite or beyond 3.4e\+38 \(first: B at frame 20\)"):
        if op == "fill":
            mocapinterp.fill(t, "linpred")
        else:
            resample(t, rate=50.0)


def test_an_exact_validation_case_does_not_widen_the_range_to_decades():
    from mocapinterp.auto import estimate_range

    lo, hi = estimate_range(0.25, np.array([0.25, 0.16, 0.25, 0.38, 0.0]))
    assert 0.0025 < lo < 0.25 < hi < 25  # was 2e-6 .. 3e4 with an absolute floor of 1e-12


def test_auto_on_two_frames_says_why_without_numpy_warnings():
    p = np.array([[[np.nan, np.nan, np.nan], [0.0, 0, 0], [10.0, 0, 0]],
                  [[1.0, 2, 3], [1.0, 0, 0], [np.nan, np.nan, np.nan]]])
    t = Trial(p, np.where(np.isnan(p[..., 0]), -1.0, 1.0), ["A", "B", "C"], rate=100.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out, report = mocapinterp.fill(t, "auto", extrapolate=True, jobs=1)
    assert [r.filled for r in report] == [False, False]
    assert all(r.reason for r in report)


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"name": "cr"}, ValueError, "method 'cr' is already registered .replace=True"),
    ({"name": None}, TypeError, "name must be a method name"),
    ({"name": " "}, TypeError, "name must be a method name"),
    ({"func": 5}, TypeError, "func must be"),
    ({"multi_marker": "no"}, ValueError, "multi_marker must be True or False"),
    ({"extrapolates": 1}, ValueError, "extrapolates must be True or False"),
    ({"description": None}, TypeError, "description must be a string"),
])
def test_register_filler_checks_what_it_is_given(kwargs, error, match):
    from mocapinterp.fill import available_methods, register_filler

    before = available_methods()
    args = {"name": "mine", "func": lambda *a, **k: None, "multi_marker": False,
            "description": "mine"} | kwargs
    with pytest.raises(error, match=match):
        register_filler(args.pop("name"), args.pop("func"), **args)
    assert available_methods() == before  # nothing half-registered, the list still sorts


def test_numpy_booleans_are_booleans():
    p = np.cumsum(np.ones((30, 2, 3)), axis=0)
    p[10:13, 0] = np.nan
    t = Trial(p, np.where(np.isnan(p[..., 0]), -1.0, 1.0), ["A", "B"], rate=100.0)
    out, report = fill(t, "linear", extrapolate=np.False_, estimate=np.True_)
    assert report[0].filled and np.isfinite(report[0].estimated_rmse)
