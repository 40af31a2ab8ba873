"""The paper's Tables 1-2 reproduced, `compare` against a naive reference, the commands."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import mocapinterp
from conftest import corpus_file
from mocapinterp.paper import (
    PUBLISHED,
    compare,
    load_trial,
    marker_series,
    matches_printed,
    run_paper,
)


@pytest.fixture(scope="module")
def trial():
    return load_trial()


def _num(s):
    return float(s.replace(",", "."))


CASES = [(m, n) for m in PUBLISHED for n in sorted(PUBLISHED[m])]


@pytest.fixture(scope="module")
def ours(trial):
    out = {}
    for marker in PUBLISHED:
        recs = compare(trial, marker, sorted(PUBLISHED[marker]),
                       ["cr", "bp", "cmp", "cmp-published"])
        out.update({(r["marker"], r["frames"], r["method"]): r["error"] for r in recs})
    return out


@pytest.mark.parametrize(("marker", "n"), CASES)
def test_bp_cm12_column_to_every_printed_digit(ours, marker, n):
    printed = PUBLISHED[marker][n][0]
    assert matches_printed(ours[(marker, n, "bp")], printed), ours[(marker, n, "bp")]
    assert matches_printed(ours[(marker, n, "cr")], printed), ours[(marker, n, "cr")]
    assert ours[(marker, n, "bp")] == pytest.approx(ours[(marker, n, "cr")], rel=1e-12)


@pytest.mark.parametrize(("marker", "n"), CASES)
def test_cmp_column_within_a_tenth_of_a_percent(ours, marker, n):
    published = _num(PUBLISHED[marker][n][1])
    assert abs(ours[(marker, n, "cmp-published")] / published - 1) < 1e-3


def test_cmp_column_printed_digits_all_but_one(ours):
    miss = [(m, n) for m, n in CASES
            if not matches_printed(ours[(m, n, "cmp-published")], PUBLISHED[m][n][1])]
    assert miss == [("PV2", 600)]  # 765.48 for a printed 765.2 (0.037 %)


@pytest.mark.parametrize(("marker", "n", "value"), [
    ("PV2", 100, 22363.880), ("PV2", 300, 2567.178), ("PV2", 800, 325.821),
    ("LFT1", 100, 156854.898), ("LFT1", 400, 7721.525), ("LFT1", 800, 1919.897),
])
def test_cmp_as_printed_values(ours, marker, n, value):
    # Equations (3)-(4) as printed: lower errors than BP at most counts.
    assert ours[(marker, n, "cmp")] == pytest.approx(value, abs=1e-3)


@pytest.mark.parametrize(("kwargs", "pv2_100"), [
    ({"missing": "skip"}, 17418.47),  # dropping the gaps: no
    ({"boundary": "linear"}, 22363.1),  # same at 100 ...
    ({"direction": "resampled-to-original"}, None),  # the wording of the text: no
])
def test_other_readings_do_not_reproduce(trial, kwargs, pv2_100):
    recs = compare(trial, "PV2", [100, 500], ["bp"], **kwargs)
    e100, e500 = recs[0]["error"], recs[1]["error"]
    if pv2_100 is not None:
        assert e100 == pytest.approx(pv2_100, abs=0.05)
    assert not (matches_printed(e100, "22363,1") and matches_printed(e500, "1164,2"))


def test_marker_series_reading(trial):
    z = marker_series(trial, "PV2")
    assert z.shape == (450, 3) and (z[343:355] == 0).all() and (z[403:] == 0).all()
    assert marker_series(trial, "LFT1", "skip").shape == (420, 3)
    assert np.isnan(marker_series(trial, "LFT1", "nan")[:25]).all()


# ----------------------------------------------------------- naive reference implementation
def _naive_resample(p, nd, method):
    """Straight from the paper's text, one sample at a time (slow, obvious)."""
    no = len(p)
    da = (no - 1) / (nd - 1)
    out = []
    for d in range(nd):
        if d == 0 or d == nd - 1:
            out.append(p[0] if d == 0 else p[-1])
            continue
        i = math.floor(da * d)
        u = da * d - i
        a, b, c, e = (p[min(max(k, 0), no - 1)] for k in (i - 1, i, i + 1, i + 2))
        if method == "cr":
            val = 0.5 * (2 * b + (c - a) * u + (2 * a - 5 * b + 4 * c - e) * u ** 2
                         + (-a + 3 * b - 3 * c + e) * u ** 3)
        else:
            def n(v):
                return math.sqrt(float(v @ v))

            d0, d1 = n(c - a), n(e - b)
            if method == "cmp":
                m0 = n(c - b) / d0 * (c - a) if d0 else 0 * a
                m1 = n(c - b) / d1 * (e - b) if d1 else 0 * a
            else:  # cmp-published
                m0 = n(b - a) / d0 * (c - a) if d0 else np.full(3, np.nan)
                m1 = n(e - c) / d1 * (e - b) if d1 else np.full(3, np.nan)
            h00, h10 = 2 * u ** 3 - 3 * u ** 2 + 1, u ** 3 - 2 * u ** 2 + u
            h01, h11 = -2 * u ** 3 + 3 * u ** 2, u ** 3 - u ** 2
            val = h00 * b + h10 * m0 + h01 * c + h11 * m1
        out.append(val)
    return np.array(out)


def _naive_error(orig, res):
    res = res[~np.isnan(res).any(axis=1)]
    return float(sum(((res - o) ** 2).sum(axis=1).min() for o in orig))


@pytest.mark.parametrize("method", ["cr", "cmp", "cmp-published"])
@pytest.mark.parametrize(("marker", "frames"), [("RFT1", [77, 333]), ("LTH3", [120, 901])])
def test_compare_matches_a_naive_implementation(trial, method, marker, frames):
    series = marker_series(trial, marker)
    recs = compare(trial, marker, frames, [method])
    for r, n in zip(recs, frames, strict=True):
        want = _naive_error(series, _naive_resample(series, n, method))
        assert r == {"marker": marker, "frames": n, "method": method,
                     "error": pytest.approx(want, rel=1e-9)}


@pytest.mark.corpus
@pytest.mark.parametrize(("name", "marker"), [("pc_real.c3d", None), ("BTS.c3d", None)])
def test_compare_on_other_files(name, marker):
    t = load_trial(corpus_file(name))
    label = marker or t.labels[int(np.argmax(t.missing.sum(axis=0)))]  # a marker with gaps
    series = marker_series(t, label)
    for method in ("cr", "cmp"):
        rec = compare(t, label, [57], [method])[0]
        want = _naive_error(series, _naive_resample(series, 57, method))
        assert rec["error"] == pytest.approx(want, rel=1e-9)


def test_compare_validation(trial):
    with pytest.raises(KeyError, match="no marker 'XX'"):
        compare(trial, "XX", [100])
    with pytest.raises(ValueError, match="at least 2"):
        compare(trial, "PV2", [1])
    with pytest.raises(ValueError, match="unknown method"):
        compare(trial, "PV2", [100], ["spline"])


# ----------------------------------------------------------- commands
def test_compare_command_json(capsys):
    from mocapinterp.cli import main
    from mocapinterp.paper import bundled_trial_path

    rc = main(["compare", str(bundled_trial_path()), "--marker", "LFT1", "--frames", "500",
               "700", "--methods", "bp", "cmp-published", "--json"])
    assert rc in (0, None)
    recs = json.loads(capsys.readouterr().out)
    assert [(r["frames"], r["method"]) for r in recs] == [
        (500, "bp"), (700, "bp"), (500, "cmp-published"), (700, "cmp-published")]
    assert set(recs[0]) == {"marker", "frames", "method", "error"}
    assert matches_printed(recs[0]["error"], "6573,52")
    assert matches_printed(recs[3]["error"], "4854,44")


def test_compare_command_bad_marker(capsys):
    from mocapinterp.cli import main
    from mocapinterp.paper import bundled_trial_path

    try:
        rc = main(["compare", str(bundled_trial_path()), "--marker", "XX", "--frames", "5"])
    except SystemExit as exc:
        rc = exc.code
    assert rc == 2
    err = capsys.readouterr().err
    assert "no marker 'XX'" in err and "Traceback" not in err


def test_run_paper(tmp_path):
    res = run_paper(None, tmp_path / "out", verbose=False)
    out = tmp_path / "out"
    for name in ["table1_PV2.md", "table1_PV2.csv", "table2_LFT1.md", "table2_LFT1.csv",
                 "fig05_errors_PV2.csv", "fig06_errors_LFT1.csv", "gap_filling.csv",
                 "summary.md", "results.json"] + [
                     f"fig{k:02d}_{s}.png" for k, s in [
                         (1, "resample_methods_PV2"), (2, "resample_methods_LFT1"),
                         (3, "resample_counts_PV2"), (4, "resample_counts_LFT1"),
                         (5, "errors_PV2"), (6, "errors_LFT1"), (7, "fill_PV2"),
                         (8, "fill_LFT1"), (9, "fill_xy_PV2"), (10, "fill_xy_LFT1")]]:
        assert (out / name).stat().st_size > 0, name
    assert res["tables"]["PV2"]["bp_matches"] == 8 and res["tables"]["LFT1"]["bp_matches"] == 8
    assert res["tables"]["LFT1"]["cmp_matches"] == 8
    assert res["tables"]["PV2"]["cmp_worst_rel_percent"] < 0.1
    curve = np.loadtxt(out / "fig05_errors_PV2.csv", delimiter=",", skiprows=1)
    assert curve.shape == (951, 4) and curve[0, 0] == 50 and curve[-1, 0] == 1000
    assert curve[50, 1] == pytest.approx(22363.064, abs=1e-3)  # 100 samples
    lft1 = res["gap_filling"]["LFT1"]
    assert set(lft1) == {"cr", "bp", "cmp", "cmp-published"}
    assert lft1["cr"] == pytest.approx(lft1["bp"], rel=1e-12)
    assert "BP is" in (out / "summary.md").read_text()


def test_compare_command_text(capsys):
    from mocapinterp.cli import main
    from mocapinterp.paper import bundled_trial_path

    rc = main(["compare", str(bundled_trial_path()), "--marker", "PV2", "--frames", "100",
               "--methods", "bp", "cmp"])
    assert rc in (0, None)
    out = capsys.readouterr().out.splitlines()
    assert out[1].split() == ["frames", "bp", "cmp"]
    assert out[2].split() == ["100", "22363.064", "22363.880"]
    assert out[3].startswith("CMP zero denominators") and ": 55 knots" in out[3]


# ----------------------------------------------------------- edges (review, 28th session)
def test_compare_refuses_a_frame_count_it_could_not_hold(trial):
    with pytest.raises(ValueError, match="at most 10,000,000 per count"):
        compare(trial, "PV2", [100, 10**8])


def test_an_empty_comparison_is_no_error_rather_than_a_perfect_one(trial):
    from mocapinterp.metrics import nearest_point_error

    o = trial.points[:, trial.marker_index("PV2")]
    nan = np.full((5, 3), np.nan)
    assert math.isnan(nearest_point_error(o, nan))
    assert math.isnan(nearest_point_error(nan, o, direction="resampled-to-original"))
    p = trial.points.copy()
    p[:, trial.marker_index("PV2")] = np.nan
    rec = compare(trial.replace(points=p), "PV2", [17], ["bp"], missing="nan")
    assert math.isnan(rec[0]["error"])


@pytest.mark.parametrize("scale", [1e155, 1e-160])
@pytest.mark.parametrize("method", ["cmp", "cmp-published"])
def test_cmp_does_not_depend_on_the_scale(trial, method, scale):
    from mocapinterp.resample import resample_points

    pv2 = marker_series(trial, "PV2", "nan")[:120]
    ref = resample_points(pv2, 77, method=method)
    got = resample_points(pv2 * scale, 77, method=method) / scale
    np.testing.assert_array_equal(np.isnan(got), np.isnan(ref))
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize(("what", "frames"), [("a sample missing next to the cut", 99),
                                             ("a sample missing after it", 201)])
def test_the_lft1_experiment_takes_the_gap_that_holds_the_cut(trial, tmp_path, what, frames):
    from mocapinterp.paper import _gap_experiments

    p = trial.points.copy()
    p[frames, trial.marker_index("LFT1")] = np.nan
    res, summary = _gap_experiments(trial.replace(points=p), tmp_path)
    assert set(res["LFT1"]) == {"cr", "bp", "cmp", "cmp-published"}, what
    assert all(np.isfinite(v) and v > 0 for v in res["LFT1"].values())
    assert "RMSE vs removed samples: cr " in summary[-1]


def test_paper_on_a_trial_too_short_for_the_cut_writes_nothing(trial, tmp_path):
    short = tmp_path / "short.c3d"
    mocapinterp.write(trial.replace(points=trial.points[:150], residuals=trial.residuals[:150],
                                    filled=trial.filled[:150],
                                    camera_masks=trial.camera_masks[:150],
                                    analog=trial.analog[:, :150 * 4].copy()), short)
    with pytest.raises(ValueError, match="inside a trial of 150 frames .it needs 202."):
        run_paper(short, tmp_path / "out")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("method", ["cmp", "cmp-published"])
@pytest.mark.parametrize("tiny", [5e-324, -5e-324, 1e-310])
def test_cmp_through_its_knots_beside_a_subnormal_chord(method, tiny):
    """hypothesis found it once the lengths were taken by hypot: a chord over a subnormal
    denominator overflowed to inf, and 0 x inf made the whole segment NaN."""
    from mocapinterp.interp._paper import paper_segments

    pm1, p0, p1, p2 = np.array([[tiny, 0, 0], [1.0, 0, 0], [0, 0, 0], [0, 0, 0]])
    got = paper_segments(method, pm1, p0, p1, p2, np.array([[0.0], [0.5], [1.0]]))
    assert np.isfinite(got).all()
    np.testing.assert_allclose(got[[0, 2]], [p0, p1], atol=1e-12)
