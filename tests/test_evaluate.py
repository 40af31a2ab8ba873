"""The evaluation harness: reproducible positions inside valid data, honest statistics, CLI."""

from __future__ import annotations

import argparse
import csv
import io
import json
import os
from importlib.resources import files
from pathlib import Path

import numpy as np
import pytest

from mocapinterp import evaluate as E
from mocapinterp._json import json_ready

SAMPLE = files("mocapinterp") / "data" / "Eb015pi.c3d"
CORPUS = Path(os.environ.get("MOCAPINTERP_CORPUS",
                             Path(__file__).parents[1] / "../shared/data/c3d"))


def test_positions_are_inside_valid_data_with_margin():
    rng = np.random.default_rng(0)
    valid = rng.random((500, 6)) > 0.02
    g = E.hide_positions(valid, 7, 40, 3, np.random.default_rng(1))
    assert len(g) == 40
    for m, s, e in zip(g.marker, g.start, g.stop, strict=True):
        assert e - s == 7 and valid[s - 3:e + 3, m].all()


def test_positions_are_reproducible_and_seeded():
    valid = np.ones((300, 4), bool)
    a = E.hide_positions(valid, 5, 10, 2, E._rng_for(0, "x", 5))
    b = E.hide_positions(valid, 5, 10, 2, E._rng_for(0, "x", 5))
    c = E.hide_positions(valid, 5, 10, 2, E._rng_for(1, "x", 5))
    assert a.start.tolist() == b.start.tolist() and a.marker.tolist() == b.marker.tolist()
    assert a.start.tolist() != c.start.tolist()


def test_targets_restrict_the_markers():
    valid = np.ones((100, 3), bool)
    g = E.hide_positions(valid, 5, 30, 2, np.random.default_rng(0),
                         np.array([False, True, False]))
    assert set(g.marker.tolist()) == {1}


def test_computed_points_are_left_out(tmp_path):
    """Model outputs and points exactly rigid with two others are no targets and no
    donors: they would still carry a hidden marker's true position."""
    import mocapinterp

    rng = np.random.default_rng(0)
    n = 200
    walk = np.cumsum(rng.normal(size=(n, 4, 3)), axis=0) + 500.0  # measured: M0..M3
    # a segment's origin and axis points, computed from M0..M2: rigid with each other only
    origin = walk[:, :3].mean(axis=1, keepdims=True)
    axes = origin + np.array([[[0.0, 0, 0], [100.0, 0, 0], [0, 100.0, 0]]])
    angle = rng.normal(size=(n, 1, 3))
    virtual = walk[:, 3:] + 20.0  # a virtual copy of M3: which of the two was measured?
    pts = np.concatenate([walk, axes, angle, virtual], axis=1)
    labels = ["M0", "M1", "M2", "M3", "SEGO", "SEGA", "SEGL", "LKneeAngles", "VM3"]
    tree = mocapinterp.ParameterTree()
    tree.set("POINT", mocapinterp.Parameter.from_strings("ANGLES", ["LKneeAngles"]))
    pts = np.concatenate([pts, walk[:, :1] + [[[30.0, -40.0, 5.0]]] + rng.normal(
        size=(n, 1, 3))], axis=1)  # VIRT: residual 0 wherever seen
    labels.append("VIRT")
    res = np.ones(pts.shape[:2])
    res[:, -1] = 0.0
    res[50:60, 1] = 0.0  # M1 interpolated by the capture software there
    trial = mocapinterp.Trial(pts, res, labels, 100.0, parameters=tree)
    path = tmp_path / "model.c3d"
    mocapinterp.write(trial, path)
    t = E.load_trial(path)
    assert t.labels == ["M0", "M1", "M2"]
    assert sorted(t.extra["computed"]) == ["LKneeAngles", "M3", "SEGA", "SEGL", "SEGO",
                                           "VIRT", "VM3"]
    assert t.points.shape == (n, 3, 3) and t.targets.all()
    # no artificial gap or its margin on M1's interpolated samples
    assert t.extra["interpolated"] == 10 and not t.measured[50:60, 1].any()
    recs = E.evaluate_trial(t, [5], {"linear": E.available_methods()["linear"]},
                            per_length=150, margin=3)
    on_m1 = [r["start"] for r in recs if r["marker"] == "M1"]
    assert on_m1 and all(s_ + 5 + 3 <= 50 or s_ - 3 >= 60 for s_ in on_m1)


def test_a_midpoint_and_its_ends_are_left_out(tmp_path):
    """A virtual midpoint carries either end's true position while that end is hidden
    (the end is twice the midpoint less the other end): the midpoint and both ends are
    no targets and no donors (Walk1's VMID = (LSHO + RSHO) / 2)."""
    import mocapinterp

    rng = np.random.default_rng(1)
    walk = np.cumsum(rng.normal(size=(200, 4, 3)), axis=0) * 5 + 500.0
    pts = np.concatenate([walk, (walk[:, :1] + walk[:, 1:2]) / 2], axis=1)
    path = tmp_path / "virtual.c3d"
    mocapinterp.write(mocapinterp.Trial(pts, np.ones((200, 5)),
                                        ["L", "R", "A", "B", "VMID"], 100.0), path)
    t = E.load_trial(path)
    assert t.labels == ["A", "B"] and sorted(t.extra["computed"]) == ["L", "R", "VMID"]


def test_too_long_gives_no_positions():
    assert len(E.hide_positions(np.ones((10, 2), bool), 9, 5, 2, np.random.default_rng(0))) == 0


def test_exact_method_scores_zero_and_stats_are_right():
    t = np.arange(400.0)[:, None]
    pts = np.stack([np.hstack([t, -t, 0 * t + k]) for k in range(3)], 1)
    trial = E.EvalTrial("line", pts, 100.0, ["a", "b", "c"], np.ones(3, bool))
    methods = E.available_methods()
    recs = E.evaluate_trial(trial, [5, 20], {"linear": methods["linear"]}, per_length=8)
    assert len(recs) == 16
    assert max(r["rmse"] for r in recs) < 1e-9
    s = E.summarise(recs)
    assert {r["length"] for r in s["pooled"]} == {5, 20}
    assert all(r["n"] == 8 and r["median"] < 1e-9 for r in s["pooled"])


def test_stats_of_known_errors():
    recs = [dict(file="f", method="m", length=1, rmse=float(r), max_error=2.0 * r,
                 estimate=float(e), used=None, seconds=0.0)
            for r, e in [(1, 1.5), (2, 5), (3, 3), (4, float("nan")), (float("nan"), 1)]]
    (row,) = E.summarise(recs)["pooled"]
    assert row["n"] == 5 and row["n_unfilled"] == 1
    assert row["median"] == 2.5 and row["mean"] == 2.5 and row["median_max"] == 5.0
    assert row["p90"] == pytest.approx(3.7)
    assert row["estimate_within_2x"] == pytest.approx(2 / 3)
    # intervals over the filled gaps (1, 2, 3, 4) and the three estimated ones
    lo, hi = row["median_ci"]
    assert 1.0 <= lo <= 2.5 <= hi <= 4.0
    lo, hi = row["estimate_within_2x_ci"]
    assert 0.0 <= lo <= 2 / 3 <= hi <= 1.0
    assert "estimate_in_range" not in row  # no method here gave a range


@pytest.mark.parametrize(("ranges", "inside", "width"), [
    ([(0.5, 2.0), (1.0, 4.0), (3.5, 4.0), (4.5, 18.0)], 0.5, 4.0),  # 1 and 2 inside
    ([(0.5, 2.0), (float("nan"),) * 2, (1.0, 3.0), (3.0, 12.0)], 1.0, 4.0),  # nan: unranged
])
def test_share_of_actual_errors_inside_their_range(ranges, inside, width):
    recs = [dict(file="f", method="auto", length=1, rmse=float(r), max_error=r,
                 estimate=float(r), estimate_low=lo, estimate_high=hi, used=None,
                 seconds=0.0) for r, (lo, hi) in zip([1, 2, 3, 4], ranges, strict=True)]
    (row,) = E.summarise(recs)["pooled"]
    assert row["estimate_in_range"] == pytest.approx(inside)
    assert row["estimate_range_width"] == pytest.approx(width)
    lo, hi = row["estimate_in_range_ci"]
    assert 0.0 <= lo <= inside <= hi <= 1.0


@pytest.mark.parametrize(("values", "groups", "stat", "expected"), [
    ([2.0] * 6, [0, 0, 0, 1, 1, 1], "median", (2.0, 2.0)),  # nothing to vary
    ([1.0, 1.0, 1.0, 5.0, 5.0, 5.0], [0, 0, 0, 1, 1, 1], "median", (3.0, 3.0)),  # strata kept
    ([0.0, 0.0, 1.0, 1.0], [0, 1, 2, 3], "mean", (0.5, 0.5)),  # one value per group
    ([], [], "median", None),
])
def test_bootstrap_interval_table(values, groups, stat, expected):
    lo, hi = E.bootstrap_interval(np.array(values), np.array(groups), stat)
    if expected is None:
        assert np.isnan(lo) and np.isnan(hi)
    else:
        assert (lo, hi) == pytest.approx(expected)


def test_bootstrap_interval_is_as_wide_as_the_draws_vary():
    # the median of 200 draws from a log-normal: the interval's width against the
    # spread of the median over many independent samples of the same size
    rng = np.random.default_rng(1)
    meds = [np.median(rng.lognormal(0, 1, 200)) for _ in range(400)]
    true_lo, true_hi = np.percentile(meds, [2.5, 97.5])
    lo, hi = E.bootstrap_interval(rng.lognormal(0, 1, 200), np.zeros(200, int))
    assert 0.6 < (hi - lo) / (true_hi - true_lo) < 1.6
    assert lo < 1.0 < hi  # the true median, exp(0)


def _recs(method, errors, file="f"):
    return [dict(file=file, method=method, length=1, marker="M", start=i, rmse=float(e),
                 max_error=float(e), estimate=float("nan"), used=None, seconds=0.0)
            for i, e in enumerate(errors)]


@pytest.mark.parametrize(("errors", "reference", "ratio", "better", "n_paired"), [
    ([1, 2, 4], [2, 2, 2], 1.0, 1 / 3, 3),  # x 0.5, 1, 2: as often better as worse
    ([1, 1, 1], [2, 4, 8], 0.25, 1.0, 3),  # x 0.5, 0.25, 0.125
    ([0, 0], [0, 0], 1.0, 0.0, 2),  # both exact: even
    ([1, float("nan"), 3], [2, 2, float("nan")], 0.5, 1.0, 1),  # gaps both filled only
])
def test_against_compares_gap_by_gap(errors, reference, ratio, better, n_paired):
    s = E.summarise(_recs("m", errors) + _recs("ref", reference), against="ref")
    row = next(r for r in s["pooled"] if r["method"] == "m")
    assert row["against"] == "ref" and row["n_paired"] == n_paired
    assert row["ratio"] == pytest.approx(ratio) and row["better"] == pytest.approx(better)
    lo, hi = row["ratio_ci"]
    assert lo <= row["ratio"] * (1 + 1e-12) and hi >= row["ratio"] * (1 - 1e-12)
    ref_row = next(r for r in s["pooled"] if r["method"] == "ref")
    assert "ratio" not in ref_row  # not against itself


def test_against_pairs_markers_that_share_a_label():
    # two markers labelled alike, hidden at the same start: each pairs with its own
    recs = []
    for method, errs in (("m", (1.0, 8.0)), ("ref", (2.0, 16.0))):
        for j, e in enumerate(errs):
            recs += [dict(r, marker_index=j) for r in _recs(method, [e])]
    row = next(r for r in E.summarise(recs, against="ref")["pooled"] if r["method"] == "m")
    # x 0.5 twice (paired by label, both would meet the one reference kept: 16)
    assert row["n_paired"] == 2 and row["ratio"] == pytest.approx(0.5)


def test_evaluate_records_carry_the_marker_and_file_index(tmp_path):
    # two files of one name in different folders keep their own per-file rows
    paths = []
    for d in ("s1", "s2"):
        (tmp_path / d).mkdir()
        paths.append(tmp_path / d / "walk.c3d")
        paths[-1].write_bytes(Path(SAMPLE).read_bytes())
    r = E.evaluate(paths, lengths=[0.1], methods=["linear"], per_length=2)
    assert {x["file_index"] for x in r["records"]} == {0, 1}
    assert all(isinstance(x["marker_index"], int) for x in r["records"])
    assert sorted(row["file"] for row in r["per_file"]) == sorted(["walk.c3d", str(paths[1])])
    assert all(row["n"] == 2 for row in r["per_file"])
    # the same draw of gaps for both copies: the seed goes by the file's own name
    a, b = ([(x["marker_index"], x["start"]) for x in r["records"] if x["file_index"] == i]
            for i in (0, 1))
    assert a == b


def test_against_must_be_evaluated():
    with pytest.raises(ValueError, match="'cr' is not among the methods evaluated"):
        E.evaluate([SAMPLE], lengths=[0.1], methods=["linear"], against="cr")


def test_evaluate_the_bundled_trial():
    r = E.evaluate([SAMPLE], lengths=[0.1, 0.5], methods=["linear", "pca"], per_length=6)
    rows = {(x["method"], x["length"]): x for x in r["pooled"]}
    assert set(rows) == {("linear", 0.1), ("linear", 0.5), ("pca", 0.1), ("pca", 0.5)}
    assert all(x["n"] == 6 and np.isfinite(x["median"]) for x in rows.values())
    # the other markers know better than a straight line over half a second
    assert rows[("pca", 0.5)]["median"] < rows[("linear", 0.5)]["median"]
    again = E.evaluate([SAMPLE], lengths=[0.1, 0.5], methods=["linear", "pca"], per_length=6)
    assert [x["rmse"] for x in again["records"]] == [x["rmse"] for x in r["records"]]


def test_estimates_are_scored_for_every_method_when_asked():
    r = E.evaluate([SAMPLE], lengths=[0.1], methods=["linear", "lpca"], per_length=6)
    assert all(np.isnan(x["estimate"]) for x in r["records"])
    assert all("estimate_within_2x" not in x for x in r["pooled"])
    e = E.evaluate([SAMPLE], lengths=[0.1], methods=["linear", "lpca"], per_length=6,
                   estimates=True, jobs=2)
    assert [x["rmse"] for x in e["records"]] == [x["rmse"] for x in r["records"]]
    assert all(np.isfinite(x["estimate"]) and x["estimate_low"] < x["estimate"]
               < x["estimate_high"] for x in e["records"])
    for row in e["pooled"]:  # the estimates of these fills are honest on this trial
        assert row["estimate_within_2x"] >= 0.5 and row["estimate_in_range"] >= 0.5


@pytest.mark.parametrize(("kw", "msg"), [
    (dict(methods=["nope"]), "unknown method 'nope'"),
    (dict(per_length=0), "per_length must be at least 1"),
    (dict(lengths=[-1.0]), "lengths must be a finite number greater than 0"),
    (dict(lengths=[0.1], frames=[3]), "not both"),
    (dict(jobs=-1), "jobs must be at least 0"),
    (dict(estimates="yes"), "estimates must be True or False, got 'yes'"),
])
def test_bad_parameters(kw, msg):
    with pytest.raises(ValueError, match=msg):
        E.evaluate([SAMPLE], **kw)


def _parser():
    p = argparse.ArgumentParser()
    sub = p.add_subparsers()
    E.add_commands(sub)
    return p


def test_cli_json_csv_table_and_plot(tmp_path, capsys):
    base = ["evaluate", str(SAMPLE), "--frames", "3", "--methods", "linear", "hermite",
            "--per-length", "4"]
    args = _parser().parse_args(base + ["--json"])
    assert args.func(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert {r["method"] for r in out["pooled"]} == {"linear", "hermite"}
    assert out["unit"] == "frames"
    args = _parser().parse_args(base + ["--csv"])
    args.func(args)
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("scope,file,method,length") and len(lines) == 1 + 2 + 2
    png = tmp_path / "p.png"
    args = _parser().parse_args(base + ["--plot", str(png)])
    args.func(args)
    table = capsys.readouterr().out
    assert "median" in table and "95% CI" in table and png.stat().st_size > 1000
    args = _parser().parse_args(base + ["--against", "linear"])
    args.func(args)
    table = capsys.readouterr().out
    assert "x linear" in table and "better" in table
    args = _parser().parse_args(base + ["--against", "linear", "--json"])
    args.func(args)
    out = json.loads(capsys.readouterr().out)
    (row,) = [r for r in out["pooled"] if r["method"] == "hermite"]
    assert out["against"] == "linear" and row["n_paired"] == 4 and row["ratio"] > 0
    args = _parser().parse_args(base + ["--plot", str(png)])
    with pytest.raises(ValueError, match="exists \\(use --force to replace it\\)"):
        args.func(args)


def test_csv_and_table_carry_the_share_inside_the_80_percent_range(capsys):
    base = ["evaluate", str(SAMPLE), "--frames", "3", "--methods", "auto", "linear",
            "--per-length", "4"]
    args = _parser().parse_args(base + ["--csv"])
    args.func(args)
    rows = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    auto = [r for r in rows if r["method"] == "auto"]
    assert auto and all(0.0 <= float(r["estimate_in_range"]) <= 1.0 for r in auto)
    assert all(float(r["estimate_range_width"]) > 1.0 for r in auto)
    assert all(r["estimate_in_range"] == "" for r in rows if r["method"] == "linear")
    args = _parser().parse_args(base)
    args.func(args)
    assert "in 80%" in capsys.readouterr().out


def test_evaluate_refuses_a_plot_over_an_input(tmp_path, capsys):
    import shutil

    from mocapinterp.cli import main

    inp = tmp_path / "t.c3d"
    shutil.copy(SAMPLE, inp)
    before = inp.read_bytes()
    code = main(["evaluate", str(inp), "--lengths", "0.1", "--plot", str(inp), "--force"])
    err = capsys.readouterr().err
    assert code == 2 and err.strip() == f"error: {inp}: is an input file; refusing to overwrite it"
    assert inp.read_bytes() == before
    png = tmp_path / "p.png"
    png.write_bytes(b"mine")
    assert main(["evaluate", str(inp), "--lengths", "0.1", "--plot", str(png)]) == 2
    assert capsys.readouterr().err.strip() == f"error: {png}: exists (use --force to replace it)"
    assert png.read_bytes() == b"mine"


def test_a_file_without_room_for_a_gap_is_named_with_why(tmp_path, capsys):
    """No silent empty table: where no artificial gap could be hidden, ``evaluate`` says
    which file, which lengths and why, on stderr, and the other files' results stand."""
    import mocapinterp

    t = np.linspace(0, 1, 60)[:, None]
    walk = np.stack([np.hstack([np.sin((3 + i) * t), np.cos((2 + i) * t), i * t * t])
                     for i in range(3)], axis=1) * 100  # three markers moving on their own
    path = tmp_path / "short.c3d"
    mocapinterp.write(mocapinterp.Trial(walk, np.ones((60, 3)), ["A", "B", "C"], 100.0), path)
    args = _parser().parse_args(["evaluate", str(SAMPLE), str(path), "--lengths", "0.1", "1",
                                 "--methods", "linear", "--per-length", "2", "--json"])
    assert args.func(args) == 0
    cap = capsys.readouterr()
    assert cap.err.splitlines() == [
        "note: short.c3d: no 1 s gap fits in measured data with 3 valid samples on each side"]
    out = json.loads(cap.out)
    assert out["notes"] == [cap.err.splitlines()[0][len("note: "):]]
    assert {(r["file"], r["length"]) for r in out["per_file"]} == {
        ("Eb015pi.c3d", 0.1), ("Eb015pi.c3d", 1.0), ("short.c3d", 0.1)}
    copies = tmp_path / "copies.c3d"  # every point exactly rigid with another
    mocapinterp.write(mocapinterp.Trial(np.concatenate([walk, walk + 5.0], axis=1),
                                        np.ones((60, 6)), list("ABCDEF"), 100.0), copies)
    assert E.evaluate([copies], lengths=[0.05], methods=["linear"])["notes"] == [
        "copies.c3d: no measured marker to hide a gap in (6 points left out: computed from "
        "others, virtual copies, or interpolated wherever seen)"]


def test_cli_json_and_csv_exclude_each_other():
    with pytest.raises(SystemExit):
        _parser().parse_args(["evaluate", "x.c3d", "--json", "--csv"])


def test_cli_missing_file():
    args = _parser().parse_args(["evaluate", "/nonexistent/x.c3d"])
    with pytest.raises(ValueError, match="no such file"):
        args.func(args)
    assert args.file == "/nonexistent/x.c3d"


@pytest.mark.corpus
def test_auto_on_a_real_trial_it_has_never_seen():
    path = CORPUS / "codamotion_gaitwands_19970212.c3d"
    if not path.is_file():
        pytest.skip(f"corpus not found at {CORPUS} (set MOCAPINTERP_CORPUS)")
    r = E.evaluate([path], lengths=[0.05], methods=["auto", "linear"], per_length=5)
    rows = {x["method"]: x for x in r["pooled"]}
    assert rows["auto"]["n_unfilled"] == 0
    assert rows["auto"]["median"] <= rows["linear"]["median"]
    assert "estimate_within_2x" in rows["auto"] and "estimate_in_range" in rows["auto"]
    assert "estimate_in_range" not in rows["linear"]


@pytest.mark.parametrize(("value", "expected"), [
    (float("nan"), None),
    (float("inf"), None),
    (np.float64(-np.inf), None),
    (np.float32(0.5), 0.5),
    (np.int64(7), 7),
    (np.bool_(True), True),
    ((1.0, float("nan")), [1.0, None]),
    ({"a": [np.nan, {"b": np.float64(2.0)}]}, {"a": [None, {"b": 2.0}]}),
    ("text", "text"),
    (None, None),
])
def test_json_ready(value, expected):
    out = json_ready(value)
    assert out == expected and type(out) is type(expected)
    json.dumps(out, allow_nan=False)  # strict JSON


def test_evaluate_json_is_strict_json(capsys):
    from mocapinterp.cli import main

    def refuse(name):  # NaN, Infinity: not JSON
        raise AssertionError(f"{name} in the JSON")

    assert main(["evaluate", str(SAMPLE), "--lengths", "0.1", "--methods", "cr", "auto",
                 "--per-length", "3", "--json", "--records"]) == 0
    json.loads(capsys.readouterr().out, parse_constant=refuse)
    # a method that filled none of its gaps has no median: null, not NaN
    recs = [dict(r, rmse=float("nan"), max_error=float("nan")) for r in _recs("m", [1, 2])]
    row = E.json_ready(E.summarise(recs))["pooled"][0]
    assert row["median"] is None and row["n_unfilled"] == 2


def test_three_files_of_one_name_give_three_per_file_rows(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for d in ("s1", "s2", "."):
        (tmp_path / d).mkdir(exist_ok=True)
        (tmp_path / d / "walk.c3d").write_bytes(Path(SAMPLE).read_bytes())
    files = ["s1/walk.c3d", "s2/walk.c3d", "walk.c3d"]  # the last: name and path taken
    r = E.evaluate(files, lengths=[0.1], methods=["linear"], per_length=2)
    names = [row["file"] for row in r["per_file"]]
    assert names == ["walk.c3d", "s2/walk.c3d", "walk.c3d (2)"]
    assert [row["n"] for row in r["pooled"]] == [6]


@pytest.mark.parametrize(("files", "msg"), [
    (["walk.c3d", "walk.c3d"], "walk.c3d: given twice; its gaps would count twice"),
    (["walk.c3d", "./walk.c3d"], "./walk.c3d: given twice \\(also as walk.c3d\\)"),
    (["walk.c3d", "link.c3d"], "link.c3d: given twice \\(also as walk.c3d\\)"),
])
def test_a_file_given_twice_is_refused(tmp_path, monkeypatch, files, msg):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "walk.c3d").write_bytes(Path(SAMPLE).read_bytes())
    (tmp_path / "link.c3d").symlink_to(tmp_path / "walk.c3d")
    with pytest.raises(ValueError, match=msg):
        E.evaluate(files, lengths=[0.1], methods=["linear"], per_length=2)


def _without_times(records: list[dict]) -> str:
    """The records but their times, comparable (NaN as null)."""
    return json.dumps(json_ready([{k: v for k, v in x.items() if k != "seconds"}
                                  for x in records]))


def test_one_process_or_two_give_the_same_numbers(tmp_path):
    # two files (the second too short for 40-frame gaps), 11 gaps a length: tasks of
    # TASK_GAPS gaps, done in any order by two workers, and put back in order
    import mocapinterp

    t = np.linspace(0, 1, 40)[:, None]
    walk = np.stack([np.hstack([np.sin((3 + i) * t), np.cos((2 + i) * t), i * t * t])
                     for i in range(3)], axis=1) * 100
    short = tmp_path / "short.c3d"
    mocapinterp.write(mocapinterp.Trial(walk, np.ones((40, 3)), ["A", "B", "C"], 100.0), short)
    kw = dict(frames=[3, 40], methods=["auto", "linear"], per_length=11)
    calls: dict[int, list] = {1: [], 2: []}
    one = E.evaluate([SAMPLE, short], jobs=1, progress=lambda *a: calls[1].append(a), **kw)
    two = E.evaluate([SAMPLE, short], jobs=2, progress=lambda *a: calls[2].append(a), **kw)
    n_gaps = len(one["records"]) // 2  # two methods
    for c in calls.values():  # after each task, in gaps, up to all of them
        assert c[-1] == (n_gaps, n_gaps) and len(c) == -(-11 // E.TASK_GAPS) * 2 + 2
        assert [d for d, _ in c] == sorted(d for d, _ in c)
    assert len(one["records"]) > 2 * E.TASK_GAPS
    a, b = _without_times(one["records"]), _without_times(two["records"])
    assert a == b
    assert one["notes"] == two["notes"]
    assert [x["median"] for x in one["pooled"]] == [x["median"] for x in two["pooled"]]


def test_a_share_of_the_gaps_is_scored_as_in_the_whole():
    trial = E.load_trial(SAMPLE)
    methods = {k: v for k, v in E.available_methods().items() if k in ("linear", "xpred")}
    whole = E.evaluate_trial(trial, [5], methods, per_length=7, seed=3)
    gaps = E.hidden_gaps(trial, 5, per_length=7, seed=3)
    parts = (E.score_gaps(trial, gaps.select(np.arange(0, 3)), methods)
             + E.score_gaps(trial, gaps.select(np.arange(3, 7)), methods))
    assert len(gaps) == 7
    assert _without_times(parts) == _without_times(whole)


def test_a_worker_that_dies_leaves_its_tasks_to_this_process(monkeypatch):
    # a worker killed (out of memory, say) breaks the pool: the tasks not done are then
    # done here, and the numbers are the ones one process gives
    import importlib

    F = importlib.import_module("mocapinterp.fill")  # the module, not the function

    parent = os.getpid()
    linear = E.available_methods()["linear"]

    def dies_in_a_worker(points, gaps, **kw):
        if os.getpid() != parent:
            os._exit(3)
        return linear(points, gaps, **kw)

    monkeypatch.setitem(F._REGISTRY, "fragile", F._Method(dies_in_a_worker, False, "test", False))
    kw = dict(lengths=[0.1], methods=["fragile"], per_length=12)
    calls = []
    two = E.evaluate([SAMPLE], jobs=2, progress=lambda *a: calls.append(a), **kw)
    one = E.evaluate([SAMPLE], jobs=1, **kw)
    assert _without_times(two["records"]) == _without_times(one["records"])
    assert len(two["records"]) == 12 and calls[-1] == (12, 12)


# ------------------------------------------------------------------------------------------
# lengths that are the same number of frames in a file keep their own rows

@pytest.fixture(scope="module")
def at_100_hz(tmp_path_factory):
    """The bundled trial's samples labelled 100 Hz (a second rate, all measured)."""
    import mocapinterp

    t = mocapinterp.read(SAMPLE)
    path = tmp_path_factory.mktemp("e100") / "e100.c3d"
    mocapinterp.write(t.replace(rate=100.0, analog_rate=2 * t.analog_rate), path)
    return path


def test_two_lengths_of_one_frame_count_both_get_rows():
    # at 50 Hz: 0.04 s is 2 frames, 0.05 s too (2.5, halves to even), 0.06 s is 3
    r = E.evaluate([SAMPLE], lengths=[0.04, 0.05, 0.06], methods=["linear"], per_length=4)
    rows = {x["length"]: x for x in r["pooled"]}
    assert sorted(rows) == [0.04, 0.05, 0.06]
    assert [rows[k]["frames"] for k in (0.04, 0.05, 0.06)] == [[2], [2], [3]]
    assert all(rows[k]["n"] == 4 for k in rows)
    assert rows[0.04]["median"] == rows[0.05]["median"]  # the same gaps
    assert {x["length"] for x in r["per_file"]} == {0.04, 0.05, 0.06}
    gaps = {k: [(x["marker_index"], x["start"]) for x in r["records"]
                if x["length_key"] == k] for k in (0.04, 0.05)}
    assert gaps[0.04] == gaps[0.05] and len(gaps[0.04]) == 4
    assert r["notes"] == ["Eb015pi.c3d: 0.04 s and 0.05 s are both 2 frames at 50 Hz: the same "
                          "gaps are scored under each"]


def test_pooled_rows_say_which_frame_counts_they_hold(at_100_hz):
    r = E.evaluate([SAMPLE, at_100_hz], lengths=[0.04, 0.05], methods=["linear"],
                   per_length=3, against="linear")
    pooled = {x["length"]: x for x in r["pooled"]}
    assert {k: (v["n"], v["frames"]) for k, v in pooled.items()} == {
        0.04: (6, [2, 4]), 0.05: (6, [2, 5])}
    per_file = {(x["file"], x["length"]): x["frames"] for x in r["per_file"]}
    assert per_file == {("Eb015pi.c3d", 0.04): [2], ("Eb015pi.c3d", 0.05): [2],
                        ("e100.c3d", 0.04): [4], ("e100.c3d", 0.05): [5]}
    assert len(r["notes"]) == 1 and r["notes"][0].startswith("Eb015pi.c3d: 0.04 s and 0.05 s")
    table = E.format_table(r)
    assert "frames" in table.splitlines()[0]
    assert any(line.split()[:3] == ["0.04s", "2,4", "linear"] for line in table.splitlines())


# ------------------------------------------------------------------------------------------
# command-line details: conflicting options, the seed, the CSV

@pytest.mark.parametrize(("argv", "msg"), [
    (["--frames", "3", "--lengths", "0.1"], "give lengths \\(seconds\\) or frames, not both"),
    (["--seed", "-1"], "seed must be at least 0, got -1"),
])
def test_cli_refuses_conflicting_or_bad_options(argv, msg):
    args = _parser().parse_args(["evaluate", str(SAMPLE), "--methods", "linear"] + argv)
    with pytest.raises(ValueError, match=msg):
        args.func(args)


def test_cli_default_lengths_are_the_documented_ones(capsys):
    args = _parser().parse_args(["evaluate", str(SAMPLE), "--methods", "linear",
                                 "--per-length", "1", "--json"])
    assert args.lengths is None
    assert args.func(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert sorted({r["length"] for r in out["pooled"]}) == list(E.DEFAULT_LENGTHS)


def test_csv_quotes_names_and_leaves_missing_values_empty(tmp_path, capsys):
    import shutil

    odd = tmp_path / "walk,1.c3d"
    shutil.copy(SAMPLE, odd)
    args = _parser().parse_args(["evaluate", str(odd), "--frames", "3", "--methods", "linear",
                                 "--per-length", "2", "--csv"])
    assert args.func(args) == 0
    text = capsys.readouterr().out
    rows = list(csv.reader(io.StringIO(text)))
    assert all(len(row) == len(rows[0]) for row in rows) and rows[0][-1] == "frames"
    (per_file,) = [dict(zip(rows[0], row, strict=True)) for row in rows[1:]
                   if row[0] == "file"]
    assert per_file["file"] == "walk,1.c3d" and per_file["frames"] == "3"
    assert "nan" not in text
    res = {"pooled": [dict(method="m", length=3, frames=[3], n=2, n_unfilled=2,
                           median=float("nan"), mean=float("nan"), p90=float("inf"),
                           median_max=float("nan"),
                           median_ci=(float("nan"), float("nan")))], "per_file": []}
    row = dict(zip(rows[0], next(csv.reader(io.StringIO(E._csv(res).splitlines()[1]))),
                   strict=True))
    assert row["median"] == row["mean"] == row["p90"] == row["median_ci_low"] == ""
    assert row["n_unfilled"] == "2" and row["frames"] == "3"


def test_the_plot_gets_the_mode_of_any_other_output_and_no_rows_no_warning(tmp_path):
    import warnings

    r = E.evaluate([SAMPLE], frames=[3], methods=["linear"], per_length=2)
    E.plot(r, tmp_path / "p.png")
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / "p.png").stat().st_mode & 0o777 == 0o666 & ~umask
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"
    assert os.listdir(tmp_path) == ["p.png"]  # no temporary file left
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # matplotlib's "No artists with labels" is a warning
        E.plot({"pooled": [], "per_file": []}, tmp_path / "empty.png")
    with pytest.raises(ValueError, match="exists; use --force"):
        E.plot(r, tmp_path / "p.png")


@pytest.mark.parametrize("name", ["nofolder/p.png", "p.xyz"])
def test_a_bad_plot_path_is_refused_before_the_evaluation(tmp_path, capsys, monkeypatch, name):
    """A missing folder or an ending that is no picture format: one line, before any work
    (the evaluation is never started)."""
    from mocapinterp.cli import main

    def no_work(*a, **k):
        raise AssertionError("the evaluation ran")

    monkeypatch.setattr(E, "evaluate", no_work)
    path = tmp_path / name
    assert main(["evaluate", str(SAMPLE), "--lengths", "0.1", "--plot", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"error: {path}: ")
    assert not path.exists()
