"""The command line: outputs, formats, and the one-line error contract."""

from __future__ import annotations

import csv
import io
import json

import pytest

import mocapinterp
from mocapinterp.cli import main


def run(capsys, *argv):
    try:
        code = main(list(argv))
    except SystemExit as exc:  # argparse usage errors
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def test_info_json(capsys, sample_path):
    code, out, err = run(capsys, "info", str(sample_path), "--json")
    assert code == 0 and err == ""
    info = json.loads(out)
    assert (info["markers"], info["frames"], info["rate"]) == (26, 450, 50.0)
    assert (info["analog_channels"], info["analog_rate"]) == (16, 200.0)
    assert (info["processor"], info["storage"], info["units"]) == ("intel", "int", "mm")
    assert (info["gaps"], info["interior_gaps"], info["longest_gap"]) == (12, 1, 47)
    assert info["missing_samples"] == 226


def test_gaps_csv_and_json(capsys, sample_path):
    code, out, _ = run(capsys, "gaps", str(sample_path), "--marker", "PV2", "--csv")
    assert code == 0
    rows = list(csv.DictReader(io.StringIO(out)))
    assert [(r["start"], r["stop"], r["start_frame"], r["stop_frame"], r["length"], r["kind"])
            for r in rows] == [("343", "355", "344", "356", "12", "interior"),
                               ("403", "450", "404", "451", "47", "trailing")]
    code, out, _ = run(capsys, "gaps", str(sample_path), "--json")
    assert len(json.loads(out)) == 12


def test_gaps_draws_every_marker(capsys, sample_path, tmp_path):
    png = tmp_path / "g.png"
    code, out, _ = run(capsys, "gaps", str(sample_path), "--csv", "--plot", str(png))
    assert code == 0 and len(out.splitlines()) == 13 and png.read_bytes()[:4] == b"\x89PNG"
    code, _, err = run(capsys, "gaps", str(sample_path), "--plot", str(png))
    assert code == 2 and err.strip() == f"error: {png}: exists (use --force to replace it)"


def test_fill_writes_report_and_refuses_to_overwrite(capsys, sample_path, tmp_path):
    out = tmp_path / "f.c3d"
    rep = tmp_path / "r.json"
    code, text, _ = run(capsys, "fill", str(sample_path), "-o", str(out), "--method", "cr",
                        "--report", str(rep))
    assert code == 0 and "filled 1 of 12 gaps (12 samples" in text
    records = json.loads(rep.read_text())
    assert len(records) == 12 and sum(r["filled"] for r in records) == 1
    code, _, err = run(capsys, "fill", str(sample_path), "-o", str(out), "--method", "cr")
    assert code == 2 and err.strip() == f"error: {out}: exists (use --force to replace it)"


def test_fill_refuses_an_existing_plot_without_force(capsys, sample_path, tmp_path):
    png = tmp_path / "p.png"
    png.write_bytes(b"mine")
    out = tmp_path / "f.c3d"
    code, _, err = run(capsys, "fill", str(sample_path), "-o", str(out), "--method", "cr",
                       "--plot", str(png))
    assert code == 2 and err.strip() == f"error: {png}: exists (use --force to replace it)"
    assert png.read_bytes() == b"mine" and not out.exists()  # nothing done
    code, _, _ = run(capsys, "fill", str(sample_path), "-o", str(out), "--method", "cr",
                     "--plot", str(png), "--force")
    assert code == 0 and png.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("flag", ["--plot", "--report"])
def test_fill_never_writes_its_report_or_plot_over_the_input(capsys, sample_path, tmp_path,
                                                               flag):
    import shutil

    inp = tmp_path / "in.c3d"
    shutil.copy(sample_path, inp)
    before = inp.read_bytes()
    code, _, err = run(capsys, "fill", str(inp), "-o", str(tmp_path / "f.c3d"), flag,
                       str(inp), "--force")
    assert code == 2 and err.strip() == (f"error: {inp}: is an input file; refusing to "
                                         "overwrite it")
    assert inp.read_bytes() == before


def test_fill_refuses_one_file_for_two_outputs(capsys, sample_path, tmp_path):
    out = tmp_path / "f.c3d"
    code, _, err = run(capsys, "fill", str(sample_path), "-o", str(out), "--report",
                       str(tmp_path / "r.json"), "--plot", str(tmp_path / "r.json"))
    assert code == 2 and "must be different files" in err and not out.exists()


def test_fill_writes_a_csv_report_by_its_name(capsys, sample_path, tmp_path):
    import csv

    rep = tmp_path / "r.CSV"
    code, _, _ = run(capsys, "fill", str(sample_path), "-o", str(tmp_path / "f.c3d"),
                     "--method", "cr", "--report", str(rep))
    rows = list(csv.DictReader(rep.open()))
    assert code == 0 and len(rows) == 12
    assert [r["start_frame"] for r in rows if r["filled"] == "True"] == ["344"]
    # cr's fill has an estimate, made as auto makes its own; --no-estimate skips it
    (done,) = [r for r in rows if r["filled"] == "True"]
    assert float(done["estimated_rmse_low"]) < float(done["estimated_rmse"]) < float(
        done["estimated_rmse_high"])
    assert done["estimate_how"].startswith("validation: 5 hidden 12-frame gaps")
    code, _, _ = run(capsys, "fill", str(sample_path), "-o", str(tmp_path / "g.c3d"),
                     "--method", "cr", "--no-estimate", "--report", str(rep), "--force")
    (bare,) = [r for r in csv.DictReader(rep.open()) if r["filled"] == "True"]
    assert code == 0 and bare["estimated_rmse"] == "" and bare["estimate_how"] == ""


def test_fill_sums_up_the_model_outputs_it_leaves(capsys, tmp_path):
    import numpy as np

    import mocapinterp

    k = np.arange(200.0)[:, None]
    pts = np.stack([np.hstack([k, 2 * k, 0 * k + j]) for j in range(5)], 1) + 100.0
    pts[50:55, 0] = np.nan  # a marker's gap: filled
    pts[60:70, 3:] = np.nan  # two angles' gaps: left, in one line
    pts[90:95, 4] = np.nan
    tree = mocapinterp.ParameterTree()
    tree.set("POINT", mocapinterp.Parameter.from_strings("ANGLES", ["LKneeAngles",
                                                                    "RKneeAngles"]))
    labels = ["A", "B", "C", "LKneeAngles", "RKneeAngles"]
    src = tmp_path / "model.c3d"
    mocapinterp.write(mocapinterp.Trial(pts, np.where(np.isnan(pts[..., 0]), -1.0, 1.0),
                                        labels, 100.0, parameters=tree), src)
    code, text, _ = run(capsys, "fill", str(src), "-o", str(tmp_path / "f.c3d"),
                        "--method", "linear")
    assert code == 0 and "filled 1 of 4 gaps (5 samples" in text
    assert text.splitlines()[2:] == [
        "  left 3 gaps of 2 computed points (model outputs the file lists under POINT): "
        "recompute them from the filled markers; --report lists them"]
    assert text.splitlines()[1].startswith("  estimated error of the fill: ")


def test_a_fill_past_the_integer_range_needs_storage_float(capsys, tmp_path):
    # a 16-bit integer file at scale 0.1 holds coordinates up to 3276.7 mm; marker A,
    # 50 mm beyond B, left that range (so it is missing) and an extrapolated fill
    # follows it out: the file as it was cannot hold it, --storage float can
    import numpy as np

    import mocapinterp

    t = np.arange(100.0)[:, None]
    b = np.hstack([3000 + 2.5 * t, 0 * t + 10, 0 * t + 20])
    pts = np.stack([b + [50.0, 0, 0], b, b + [0, 30, 0]], 1)
    pts[91:, 0] = np.nan  # A past 3276.7
    src = tmp_path / "int.c3d"
    mocapinterp.write(mocapinterp.Trial(
        pts, np.where(np.isnan(pts[..., 0]), -1.0, 1.0), ["A", "B", "C"], 100.0,
        format=mocapinterp.C3DFormat("intel", "int", 0.1)), src)
    out = tmp_path / "f.c3d"
    argv = ["fill", str(src), "-o", str(out), "--method", "pattern", "--extrapolate"]
    code, _, err = run(capsys, *argv)
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "exceeds what 16-bit integers hold" in err and "--storage float" in err
    assert not out.exists()
    code, text, err = run(capsys, *argv, "--storage", "float")
    assert code == 0 and "filled 1 of 1 gaps (9 samples" in text
    back = mocapinterp.read(out)
    assert back.format.storage == "float"
    np.testing.assert_allclose(back.points[:, 0], b + [50.0, 0, 0], atol=0.06)


@pytest.mark.parametrize("argv,needle", [
    (["info", "/nonexistent/x.c3d"], "no such file"),
    (["fill", "{s}", "-o", "{o}", "--method", "nope"], "unknown method 'nope'"),
    (["fill", "{s}", "-o", "{o}", "--max-gap", "-3"], "max_gap must be at least 1"),
    (["fill", "{s}", "-o", "{o}", "--markers", "XX"], "no marker 'XX'"),
    (["resample", "{s}", "-o", "{o}", "--rate", "0"], "rate must be a finite number"),
    (["resample", "{s}", "-o", "{o}", "--frames", "1"], "frames"),
    (["gaps", "{s}", "--marker", "XX"], "no marker 'XX'"),
    (["fill", "{s}", "-o", "{o}", "--method", "cr", "--no-estimate", "--max-error", "2"],
     "max_error needs the error estimates"),
    (["info", "{d}"], "is a directory"),
])
def test_one_line_errors(capsys, sample_path, tmp_path, argv, needle):
    argv = [a.format(s=sample_path, o=tmp_path / "o.c3d", d=tmp_path) for a in argv]
    code, out, err = run(capsys, *argv)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0]
    assert "Traceback" not in err
    assert not (tmp_path / "o.c3d").exists()


def test_fill_sums_up_many_gaps_it_leaves_by_reason(capsys, tmp_path):
    import numpy as np

    import mocapinterp

    t = np.arange(300.0)[:, None]
    pts = np.stack([np.hstack([t + 10 * j, 0 * t + j, 0 * t]) for j in range(20)], axis=1)
    for j in range(20):  # a leading gap in every marker, and one interior gap of 3 + j % 2
        pts[:5, j] = np.nan
        pts[100:103 + j % 2, j] = np.nan
    src = tmp_path / "many.c3d"
    mocapinterp.write(mocapinterp.Trial(pts, np.ones(pts.shape[:2]),
                                        [f"M{j}" for j in range(20)], rate=100.0), src)
    code, out, _ = run(capsys, "fill", str(src), "-o", str(tmp_path / "f.c3d"),
                       "--method", "linear", "--max-gap", "2")
    lines = out.splitlines()
    assert code == 0 and lines[0].endswith("filled 0 of 40 gaps (0 samples, flagged with "
                                           "residual 0); method linear")
    # the gaps in the file's frame numbers, first and last, as `gaps` prints them
    assert lines[1] == ("  left 20 gaps of 20 markers: leading gap: not extrapolated (method "
                        "'linear' cannot; auto, lpca, pattern, pca, rigid can, with "
                        "extrapolate=True or --extrapolate); e.g. M0 1..5, M1 1..5, "
                        "M2 1..5, ...")
    # the gaps' own sizes differ (3 or 4 frames): "..." in their place
    assert lines[2] == ("  left 20 gaps of 20 markers: longer than max_gap (... > 2 frames); "
                        "e.g. M0 101..103, M1 101..104, M2 101..103, ...")
    assert lines[3] == "  --report R.json (or R.csv) lists every gap"


def test_fill_shows_its_progress_on_a_terminal_only(capsys, monkeypatch):
    from mocapinterp import cli

    show = cli._Progress("t.c3d")
    show(1, 3)
    show(2, 3)  # within half a second of the last: not written
    show(3, 3)  # the last always is
    show.done()
    assert capsys.readouterr().err == ("\rt.c3d: 1 of 3 gaps done\rt.c3d: 3 of 3 gaps done"
                                       "\r\033[K")
    silent = cli._Progress("t.c3d")
    silent.done()  # nothing shown, nothing to clear
    assert capsys.readouterr().err == ""


def test_fill_and_batch_take_max_gap_as_a_duration(capsys, sample_path, tmp_path):
    import csv

    code, out, _ = run(capsys, "fill", str(sample_path), "-o", str(tmp_path / "f.c3d"),
                       "--method", "cr", "--max-gap", "239ms")
    assert code == 0 and "PV2 344..355 (12 frames): longer than max_gap (12 > 11 frames, " \
        "0.239 s at 50 Hz)" in out
    code, _, _ = run(capsys, "batch", "fill", str(sample_path), "--out-dir", str(tmp_path / "b"),
                     "--method", "cr", "--max-gap", "0.24s", "--jobs", "1")
    (row,) = csv.DictReader((tmp_path / "b" / "summary.csv").open())
    assert code == 0 and row["filled_gaps"] == "1"
    code, _, err = run(capsys, "batch", "fill", str(sample_path), "--out-dir",
                       str(tmp_path / "c"), "--max-gap", "soon")
    assert code == 2 and "max_gap must be frames (20) or a duration" in err


def test_fill_names_the_fills_that_may_be_far_off(capsys, tmp_path):
    import numpy as np

    import mocapinterp

    rng = np.random.default_rng(5)  # four markers wandering each their own way
    pts = np.cumsum(rng.normal(0, 3.0, (400, 4, 3)), axis=0)
    pts[150:250, 0] = np.nan
    src = tmp_path / "walk.c3d"
    mocapinterp.write(mocapinterp.Trial(pts, np.ones(pts.shape[:2]), list("ABCD"), rate=100.0),
                      src)
    code, out, _ = run(capsys, "fill", str(src), "-o", str(tmp_path / "f.c3d"))
    line = next(x for x in out.splitlines() if "estimated error over 10 mm" in x)
    assert code == 0 and line.startswith("  1 filled gap has an estimated error over 10 mm "
                                         "(the worst: A 151..250, ")
    assert line.endswith("); --max-error MM leaves such gaps unfilled")
    assert " mm, 80 % range " in line  # the estimate's range beside it
    code, out, _ = run(capsys, "fill", str(src), "-o", str(tmp_path / "g.c3d"),
                       "--max-error", "100000")
    assert code == 0 and "estimated error over" not in out  # the user set the bar
    report = tmp_path / "r.json"
    code, out, _ = run(capsys, "fill", str(src), "-o", str(tmp_path / "h.c3d"),
                       "--max-error", "100000", "--max-error-on", "high", "--report",
                       str(report))
    (rec,) = [r for r in json.loads(report.read_text()) if r["marker"] == "A"]
    assert code == 0 and rec["filled"] == (rec["estimated_rmse_high"] <= 100000)


def test_fill_names_the_fills_it_could_not_estimate(capsys, tmp_path):
    import numpy as np

    import mocapinterp

    # B, alone, is seen on frames 0-1 and 4-5 only: no stretch of it to hide a validation
    # gap in, and no other marker to hide over its frames ((0, 0, 0) would read missing)
    pts = np.arange(6.0)[:, None, None] * [1.0, 2.0, 0.0] + 10.0
    pts[2:4, 0] = np.nan
    src = tmp_path / "short.c3d"
    mocapinterp.write(mocapinterp.Trial(pts, np.where(np.isnan(pts[..., 0]), -1.0, 1.0),
                                        ["B"], rate=100.0), src)
    code, out, _ = run(capsys, "fill", str(src), "-o", str(tmp_path / "f.c3d"), "--method",
                       "cr")
    assert code == 0 and ("  1 filled gap has no error estimate (e.g. B 3..4: no estimate: "
                          "no valid stretch of this marker to validate a fill on); "
                          "--max-error MM leaves them unfilled") in out.splitlines()
    code, out, _ = run(capsys, "fill", str(src), "-o", str(tmp_path / "g.c3d"), "--method",
                       "cr", "--no-estimate")
    assert code == 0 and "no error estimate" not in out  # none was asked for


# ------------------------------------------------------------ review 28 of fill
def _write_trial(path, labels=("A", "B", "A"), frames=60, first_frame=1):
    """A small trial: marker 0 missing on 10..13, the last marker on 30..32."""
    import numpy as np

    import mocapinterp

    k = np.arange(float(frames))[:, None]
    pts = np.stack([np.hstack([k + 10 * j, 2 * k, 0 * k + j]) for j in range(len(labels))],
                   1) if labels else np.zeros((frames, 0, 3))
    pts += 100.0  # (0, 0, 0) reads as missing in a C3D file
    if frames and labels:
        pts[10:14, 0] = np.nan
        pts[30:33, -1] = np.nan
    mocapinterp.write(mocapinterp.Trial(pts, np.where(np.isnan(pts[..., 0]), -1.0, 1.0),
                                        list(labels), rate=100.0, first_frame=first_frame),
                      path)
    return path


@pytest.mark.parametrize("unbuffered", [True, False])
@pytest.mark.parametrize("command", ["fill", "gaps"])
def test_a_closed_stdout_loses_no_file_and_says_nothing(tmp_path, sample_path, unbuffered,
                                                        command):
    """`mocapinterp fill ... | head -1` once head has quit: every file is written, exit 0,
    nothing on stderr (no "Exception ignored"), with or without PYTHONUNBUFFERED."""
    import os
    import subprocess
    import sys

    out, rep, png = tmp_path / "f.c3d", tmp_path / "r.json", tmp_path / "p.png"
    argv = (["fill", str(sample_path), "-o", str(out), "--method", "cr", "--no-estimate",
             "--report", str(rep), "--plot", str(png)] if command == "fill" else
            ["gaps", str(sample_path), "--plot", str(png)])
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    if unbuffered:
        env["PYTHONUNBUFFERED"] = "1"
    r, w = os.pipe()
    os.close(r)  # the reader has gone away
    try:
        p = subprocess.run([sys.executable, "-m", "mocapinterp", *argv], stdout=w,
                           stderr=subprocess.PIPE, text=True, env=env, timeout=120)
    finally:
        os.close(w)
    assert (p.returncode, p.stderr) == (0, "")
    assert png.read_bytes()[:4] == b"\x89PNG"
    if command == "fill":
        assert len(json.loads(rep.read_text())) == 12 and out.stat().st_size > 0


def test_a_label_that_markers_share_selects_all_of_them(capsys, tmp_path):
    src = _write_trial(tmp_path / "dup.c3d")
    rep = tmp_path / "r.json"
    code, out, _ = run(capsys, "fill", str(src), "-o", str(tmp_path / "f.c3d"), "--method",
                       "linear", "--no-estimate", "--markers", "A", "--report", str(rep))
    assert code == 0 and "filled 2 of 2 gaps (7 samples" in out
    assert [(r["marker"], r["marker_index"], r["start_frame"], r["filled"])
            for r in json.loads(rep.read_text())] == [("A", 0, 11, True), ("A", 2, 31, True)]
    code, out, _ = run(capsys, "gaps", str(src), "--marker", "A", "--json")
    assert code == 0 and [(r["marker"], r["marker_index"], r["start"], r["stop"])
                          for r in json.loads(out)] == [("A", 0, 10, 14), ("A", 2, 30, 33)]
    code, out, _ = run(capsys, "gaps", str(src), "--marker", "A", "--csv")
    assert out.splitlines()[:2] == ["marker,marker_index,start,stop,start_frame,stop_frame,"
                                    "length,kind", "A,0,10,14,11,15,4,interior"]


@pytest.mark.parametrize(("argv", "bad", "needle"), [
    (["--report", "{t}/nofolder/r.json"], "{t}/nofolder/r.json",
     "folder {t}/nofolder does not exist"),
    (["--report", "{t}/r.json", "--plot", "{t}/p.txt"], "{t}/p.txt",
     "a picture's name ends in its format: one of "),
    (["--plot", "{t}/p.jpeg2"], "{t}/p.jpeg2", "a picture's name ends in its format"),
    (["--plot", "{t}/p"], "{t}/p", "a picture's name ends in its format"),
    (["--plot", "{t}/new/deep/p.png"], "{t}/new/deep/p.png",
     "folder {t}/new/deep does not exist"),
    (["--report", "{t}/old.json"], "{t}/old.json", "exists (use --force to replace it)"),
    (["--plot", "{t}/old.png"], "{t}/old.png", "exists (use --force to replace it)"),
])
@pytest.mark.parametrize("command", ["fill", "gaps"])
def test_a_bad_report_or_plot_is_refused_before_any_work(capsys, sample_path, tmp_path, argv,
                                                         bad, needle, command):
    (tmp_path / "old.json").write_text("mine")
    (tmp_path / "old.png").write_text("mine")
    if command == "gaps":
        if "--report" in argv:
            return  # gaps writes no report
        head = ["gaps", str(sample_path)]
    else:
        head = ["fill", str(sample_path), "-o", str(tmp_path / "f.c3d"), "--method", "cr"]
    before = sorted(p.name for p in tmp_path.iterdir())
    code, out, err = run(capsys, *head, *(a.format(t=tmp_path) for a in argv))
    assert (code, out) == (2, "")
    (line,) = err.splitlines()
    assert line.startswith(f"error: {bad.format(t=tmp_path)}: {needle.format(t=tmp_path)}")
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written, no folder
    assert (tmp_path / "old.json").read_text() == "mine"


@pytest.mark.parametrize(("suffix", "first"), [(".c3d", 1), (".trc", 0)])
def test_the_reports_frames_are_those_of_the_file_written(capsys, tmp_path, suffix, first):
    """A TRC file numbered from 0 filled to C3D (numbered from 1): the report's frames
    are the C3D's; to TRC they stay the TRC's. `gaps` of the input says the same."""
    import mocapinterp

    src = _write_trial(tmp_path / "in.trc", labels=("A", "B", "C"), first_frame=0)
    out, rep = tmp_path / f"out{suffix}", tmp_path / "r.json"
    code, text, _ = run(capsys, "fill", str(src), "-o", str(out), "--method", "linear",
                        "--no-estimate", "--max-gap", "3", "--report", str(rep))
    assert code == 0 and mocapinterp.read(out).first_frame == first
    records = json.loads(rep.read_text())
    assert [(r["marker"], r["start"], r["start_frame"], r["stop_frame"]) for r in records] == [
        ("A", 10, 10 + first, 14 + first), ("C", 30, 30 + first, 33 + first)]
    # what fill prints is in the written file's frames too: first..last, as gaps has them
    assert f"  left A {10 + first}..{13 + first} (4 frames): longer than max_gap" in text
    code, text, _ = run(capsys, "gaps", str(out), "--json")  # A's gap, left, in the output
    assert [(r["marker"], r["start_frame"], r["stop_frame"]) for r in json.loads(text)] == [
        ("A", records[0]["start_frame"], records[0]["stop_frame"])]


@pytest.mark.parametrize(("frames", "labels"), [(0, ("A", "B", "C")), (10, ())])
def test_plot_of_a_trial_with_no_frames_or_no_markers(capsys, tmp_path, frames, labels):
    import warnings

    src = _write_trial(tmp_path / "empty.c3d", labels=labels, frames=frames)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no matplotlib warning on stderr either
        code, out, err = run(capsys, "gaps", str(src), "--plot", str(tmp_path / "g.png"))
        assert (code, err) == (0, "") and out.startswith("marker")
        code, out, err = run(capsys, "fill", str(src), "-o", str(tmp_path / "f.c3d"),
                             "--method", "cr", "--plot", str(tmp_path / "p.png"),
                             "--report", str(tmp_path / "r.json"))
    assert (code, err) == (0, "")
    assert out == (f"{tmp_path / 'f.c3d'}: filled 0 of 0 gaps (no gaps to fill: every sample "
                   "written as it was); method cr\n")
    assert json.loads((tmp_path / "r.json").read_text()) == []
    for png in ("g.png", "p.png"):
        assert (tmp_path / png).read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("value", ["1e307s", "1e10s", "1e400s", "infs", "nans", "nan"])
@pytest.mark.parametrize("command", ["fill", "batch"])
def test_a_huge_max_gap_duration_is_one_error_line(capsys, sample_path, tmp_path, value,
                                                   command):
    argv = (["fill", str(sample_path), "-o", str(tmp_path / "f.c3d")] if command == "fill"
            else ["batch", "fill", str(sample_path), "--out-dir", str(tmp_path / "b")])
    code, out, err = run(capsys, *argv, "--method", "cr", "--max-gap", value)
    assert (code, out) == (2, "")
    (line,) = err.splitlines()
    assert line.startswith("error: ") and "max_gap must be " in line and "internal" not in line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", ["fill", "batch"])
def test_max_error_on_needs_max_error(capsys, sample_path, tmp_path, command):
    argv = (["fill", str(sample_path), "-o", str(tmp_path / "f.c3d")] if command == "fill"
            else ["batch", "fill", str(sample_path), "--out-dir", str(tmp_path / "b")])
    code, out, err = run(capsys, *argv, "--method", "cr", "--max-error-on", "high")
    assert (code, out) == (2, "")
    (line,) = err.splitlines()
    assert line.startswith("error: ") and line.endswith(
        "max_error_on='high' (--max-error-on high) compares max_error (--max-error MM) with "
        "the estimates' range: it needs max_error")
    assert list(tmp_path.iterdir()) == []


def test_a_trial_without_gaps_is_said_to_have_none(capsys, tmp_path):
    import numpy as np

    import mocapinterp

    pts = np.arange(60.0).reshape(20, 1, 3)
    src = tmp_path / "full.c3d"
    mocapinterp.write(mocapinterp.Trial(pts, np.ones((20, 1)), ["A"], rate=100.0), src)
    code, out, _ = run(capsys, "fill", str(src), "-o", str(tmp_path / "f.c3d"), "--method",
                       "cr")
    assert code == 0 and out == (f"{tmp_path / 'f.c3d'}: filled 0 of 0 gaps (no gaps to fill: "
                                 "every sample written as it was); method cr\n")
    dup = _write_trial(tmp_path / "dup.c3d")
    code, out, _ = run(capsys, "fill", str(dup), "-o", str(tmp_path / "g.c3d"), "--method",
                       "cr", "--markers", "B")
    assert code == 0 and out.endswith("g.c3d: filled 0 of 0 gaps (no gaps to fill in the markers "
                                      "chosen: every sample written as it was); method cr\n")


def test_fill_says_one_frame_not_one_frames(capsys, tmp_path):
    import numpy as np

    import mocapinterp

    pts = np.arange(60.0).reshape(20, 1, 3)
    pts[:1] = np.nan
    src = tmp_path / "lead.c3d"
    mocapinterp.write(mocapinterp.Trial(pts, np.ones((20, 1)), ["A"], rate=100.0), src)
    code, out, _ = run(capsys, "fill", str(src), "-o", str(tmp_path / "f.c3d"), "--method",
                       "cr")
    assert code == 0 and out.splitlines()[1] == (
        "  left A 1..1 (1 frame): leading gap: not extrapolated (method 'cr' cannot; auto, "
        "lpca, pattern, pca, rigid can, with extrapolate=True or --extrapolate)")


def test_resample_to_trc_leaves_the_analog_channels_out(tmp_path, capsys, sample_path):
    """A TRC file holds no analog data: the sample's 200 Hz analog rate does not refuse
    30 Hz (it does for a C3D output, unless --analog drop)."""
    import mocapinterp

    out = tmp_path / "r.trc"
    code, text, err = run(capsys, "resample", str(sample_path), "-o", str(out), "--rate", "30")
    assert code == 0 and err == "", err
    assert text == f"{out}: 450 frames at 50 Hz -> 270 frames at 30 Hz (cr); no analog " \
                   "channels (a TRC file holds none)\n"
    t = mocapinterp.read(out)
    assert t.rate == 30.0 and t.n_frames == 270
    code, _, err = run(capsys, "resample", str(sample_path), "-o", str(tmp_path / "r.c3d"),
                       "--rate", "30")
    assert code == 2 and "does not divide the analog rate" in err
    code, _, err = run(capsys, "resample", str(sample_path), "-o", str(tmp_path / "r.c3d"),
                       "--rate", "30", "--analog", "drop")
    assert code == 0 and err == "" and _.endswith("; no analog channels (left out)\n")
    assert mocapinterp.read(tmp_path / "r.c3d").n_analog == 0
    code, _, err = run(capsys, "resample", "-h")
    assert "drop: leave the analog channels out" in " ".join(_.split())


def test_resample_prints_its_own_warnings_after_the_input_s(tmp_path, capsys, sample_path,
                                                            monkeypatch):
    """What resample did to the data (analog samples dropped, analog channels resampled)
    is said on stderr as 'warning: OUTPUT: ...', once the output is written; the input's
    own warnings are not repeated under the output's name."""
    import mocapinterp

    out = tmp_path / "r.c3d"
    code, text, err = run(capsys, "resample", str(sample_path), "-o", str(out), "--rate", "100")
    assert code == 0 and text.startswith(f"{out}: 450 frames")
    assert err == f"warning: {out}: resample: dropped the last 2 analog samples (after the " \
                  "last point frame)\n"
    out2 = tmp_path / "f.c3d"
    code, _, err = run(capsys, "resample", str(sample_path), "-o", str(out2), "--frames", "451")
    assert code == 0
    lines = err.splitlines()
    assert lines and all(ln.startswith(f"warning: {out2}: resample: ") for ln in lines)
    assert any("analog channels resampled linearly" in ln for ln in lines)
    # an input with a warning of its own: said once, under the input's name
    import mocapinterp.cli as cli

    t = mocapinterp.read(sample_path)
    t.warnings.append("a warning of the input")
    monkeypatch.setattr(cli, "read", lambda path: t)
    out3 = tmp_path / "w.c3d"
    code, _, err = run(capsys, "resample", str(sample_path), "-o", str(out3), "--rate", "100")
    assert code == 0
    assert err.splitlines() == [f"warning: {sample_path}: a warning of the input",
                                f"warning: {out3}: resample: dropped the last 2 analog "
                                "samples (after the last point frame)"]


@pytest.mark.parametrize(("markers", "said", "written"), [
    (["RFT1", "RFT1"], "1 marker)", ["RFT1"]),        # a label named twice: written once
    (["RFT1", "PV2"], "2 markers)", ["RFT1", "PV2"]),
])
def test_convert_counts_the_markers_it_writes(capsys, sample_path, tmp_path, markers, said,
                                              written):
    out = tmp_path / "m.trc"
    code, text, err = run(capsys, "convert", str(sample_path), "-o", str(out), "--markers",
                          *markers)
    assert code == 0 and said in text
    assert mocapinterp.read(out).labels == written
