"""Batches: many trials, every core, a bad one never stopping the others."""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys

import pytest

import mocapinterp
from mocapinterp.cli import main


def test_batch_fill_goes_on_past_a_bad_file(tmp_path, sample_path, capsys):
    src = tmp_path / "in"
    (src / "sub").mkdir(parents=True)
    for name in ("a.c3d", "b.c3d", "sub/c.c3d"):
        shutil.copy(sample_path, src / name)
    (src / "broken.c3d").write_bytes(b"not a c3d file" * 100)
    out = tmp_path / "out"
    code = main(["batch", "fill", str(src), "--recursive", "--out-dir", str(out),
                 "--method", "cr", "--jobs", "2"])
    captured = capsys.readouterr()
    assert code == 2
    assert captured.err.count("error: ") == 1 and "broken.c3d: not a C3D file" in captured.err
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert [r["status"] for r in rows] == ["ok", "ok", "error", "ok"]
    ok = [r for r in rows if r["status"] == "ok"]
    assert all(r["filled_gaps"] == "1" and r["filled_samples"] == "12" for r in ok)
    # cr makes no estimate of its own: fill makes it, the same in every trial
    assert len({r["worst_estimate_mm"] for r in ok}) == 1 and float(ok[0]["worst_estimate_mm"]) > 0
    for name in ("a.c3d", "b.c3d", "c.c3d", "a.report.json"):
        assert (out / name).exists()
    filled = mocapinterp.read(out / "a.c3d")
    assert (filled.residuals[343:355, 23] == 0).all()
    # a second run refuses to overwrite without --force
    assert main(["batch", "fill", str(src), "--out-dir", str(out)]) == 2
    assert "exists" in capsys.readouterr().err


def test_batch_resample_and_info(tmp_path, sample_path, capsys):
    out = tmp_path / "out"
    assert main(["batch", "resample", str(sample_path), "--out-dir", str(out),
                 "--rate", "100"]) == 0
    assert mocapinterp.read(out / sample_path.name).rate == 100.0
    assert main(["batch", "info", str(sample_path), "--out-dir", str(tmp_path / "i")]) == 0
    rows = list(csv.DictReader((tmp_path / "i" / "summary.csv").open()))
    assert rows[0]["gaps"] == "12" and rows[0]["frames"] == "450"
    capsys.readouterr()


def test_batch_fill_extrapolates_and_stores_as_asked(tmp_path, sample_path, capsys):
    # the bundled sample is a 16-bit integer file with 11 leading / trailing gaps
    out = tmp_path / "out"
    assert main(["batch", "fill", str(sample_path), "--out-dir", str(out), "--method",
                 "pattern", "--extrapolate", "--storage", "float", "--jobs", "1"]) == 0
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert rows[0]["filled_gaps"] == rows[0]["gaps"] == "12"
    back = mocapinterp.read(out / sample_path.name)
    assert back.format.storage == "float" and not back.missing[:, back.labels.index("PV2")].any()
    capsys.readouterr()


def test_a_batch_worker_takes_one_core():
    # in a fresh process, as a pool worker starts: one BLAS thread, and auto stays serial
    # (scipy's own OpenBLAS too, though nothing had loaded it before the worker started)
    code = ("import numpy, threadpoolctl; from mocapinterp import auto, _blas; "
            "_blas.init_worker(); import scipy.linalg; "
            "print(auto._run.IN_WORKER, sorted({i['num_threads'] for i in "
            "threadpoolctl.threadpool_info()}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.split() == ["True", "[1]"]


def test_batch_gives_the_same_numbers_with_one_or_two_processes(tmp_path, sample_path):
    src = tmp_path / "in"
    src.mkdir()
    for name in ("a.c3d", "b.c3d"):
        shutil.copy(sample_path, src / name)
    outs = []
    for jobs in ("1", "2"):
        out = tmp_path / f"out{jobs}"
        assert main(["batch", "fill", str(src), "--out-dir", str(out), "--method", "lpca",
                     "--jobs", jobs]) == 0
        outs.append(out)
    for name in ("a.c3d", "b.c3d"):
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes()


def test_batch_summary_names_each_trials_worst_estimate(tmp_path, sample_path):
    src = tmp_path / "in"
    src.mkdir()
    shutil.copy(sample_path, src / "a.c3d")
    out = tmp_path / "out"
    assert main(["batch", "fill", str(src), "--out-dir", str(out), "--jobs", "1"]) == 0
    (row,) = csv.DictReader((out / "summary.csv").open())
    report = json.loads((out / "a.report.json").read_text())
    est = [r["estimated_rmse"] for r in report if r["filled"]]
    assert est and float(row["worst_estimate_mm"]) == pytest.approx(max(est), rel=1e-2)
    # --max-error-on high reaches every trial's fill: the bar between the estimate and
    # its range's high end leaves PV2's gap
    (pv2,) = [r for r in report if r["marker"] == "PV2" and r["filled"]]
    bar = str((pv2["estimated_rmse"] + pv2["estimated_rmse_high"]) / 2)
    out2 = tmp_path / "out2"
    assert main(["batch", "fill", str(src), "--out-dir", str(out2), "--jobs", "1",
                 "--max-error", bar, "--max-error-on", "high"]) == 0
    report2 = json.loads((out2 / "a.report.json").read_text())
    (left,) = [r for r in report2 if r["marker"] == "PV2" and r["start"] == pv2["start"]]
    assert not left["filled"] and "80 % range" in left["reason"]
    # any method's fills are estimated, unless --no-estimate says not to
    out3 = tmp_path / "out3"
    assert main(["batch", "fill", str(src), "--out-dir", str(out3), "--jobs", "1",
                 "--method", "pchip"]) == 0
    (row3,) = csv.DictReader((out3 / "summary.csv").open())
    assert float(row3["worst_estimate_mm"]) > 0
    out4 = tmp_path / "out4"
    assert main(["batch", "fill", str(src), "--out-dir", str(out4), "--jobs", "1",
                 "--method", "pchip", "--no-estimate"]) == 0
    (row4,) = csv.DictReader((out4 / "summary.csv").open())
    report4 = json.loads((out4 / "a.report.json").read_text())
    assert row4["worst_estimate_mm"] == "" and all(r["estimated_rmse"] is None for r in report4)
    assert main(["batch", "fill", str(src), "--out-dir", str(tmp_path / "out5"),
                 "--method", "pchip", "--no-estimate", "--max-error", "3"]) == 2


@pytest.mark.parametrize(("files", "expected"), [
    # cgroup v2: cpu.max is "quota period" or "max period"
    ({"cpu.max": "200000 100000\n"}, 2),
    ({"cpu.max": "150000 100000\n"}, 2),  # 1.5 cores of time: rounded up
    ({"cpu.max": "50000 100000\n"}, 1),
    ({"cpu.max": "max 100000\n"}, None),
    # cgroup v1: quota and period in two files, -1 for none
    ({"cpu/cpu.cfs_quota_us": "300000\n", "cpu/cpu.cfs_period_us": "100000\n"}, 3),
    ({"cpu/cpu.cfs_quota_us": "-1\n", "cpu/cpu.cfs_period_us": "100000\n"}, None),
    ({"cpu.max": "garbage\n"}, None),
    ({}, None),
])
def test_a_containers_cpu_quota_bounds_one_process_per_core(tmp_path, files, expected):
    """``jobs=0`` means one process per core the process may use: no more than its
    container's CPU quota (os.cpu_count() sees the host's CPUs)."""
    from mocapinterp import _blas

    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    assert _blas._cgroup_quota(str(tmp_path)) == expected
    allowed = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    assert _blas.cores(str(tmp_path)) == (min(allowed, expected) if expected else allowed)


def _copies(tmp_path, sample_path, names):
    src = tmp_path / "in"
    src.mkdir()
    for name in names:
        shutil.copy(sample_path, src / name)
    return src


@pytest.mark.parametrize("summary_written", [True, False])
def test_batch_resume_finishes_a_stopped_batch(tmp_path, sample_path, capsys,
                                               summary_written):
    src = _copies(tmp_path, sample_path, ["a.c3d", "b.c3d", "c.c3d"])
    out = tmp_path / "out"
    argv = ["batch", "fill", str(src), "--out-dir", str(out), "--method", "cr", "--jobs", "1"]
    assert main(argv) == 0
    first = list(csv.DictReader((out / "summary.csv").open()))
    # as if the batch had stopped after a.c3d: b's output not yet renamed in (its report,
    # written first, is there), c not started
    for name in ("b.c3d", "c.c3d", "c.report.json"):
        (out / name).unlink()
    if not summary_written:  # killed before the summary: a's counts come from its report
        (out / "summary.csv").write_bytes(b"\xff\xfe garbage, not a summary")
    a_before = (out / "a.c3d").stat().st_mtime_ns
    capsys.readouterr()
    assert main(argv + ["--resume"]) == 0
    assert "2 of 3 trials done, 1 kept from before, 0 failed" in capsys.readouterr().out
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert [r["status"] for r in rows] == ["kept", "ok", "ok"]
    assert (out / "a.c3d").stat().st_mtime_ns == a_before  # not done again
    fields = ["input", "output", "frames", "markers"] if summary_written else ["input", "output"]
    for f in fields + ["gaps", "filled_gaps", "filled_samples", "worst_estimate_mm"]:
        assert [r[f] for r in rows] == [r[f] for r in first], f
    assert rows[0]["message"].startswith("output exists from an earlier run")


def test_batch_resume_retries_the_failed_and_refuses_force(tmp_path, sample_path, capsys):
    src = _copies(tmp_path, sample_path, ["a.c3d"])
    (src / "b.c3d").write_bytes(b"not a c3d file" * 100)
    out = tmp_path / "out"
    argv = ["batch", "fill", str(src), "--out-dir", str(out), "--method", "cr", "--jobs", "1"]
    assert main(argv) == 2
    shutil.copy(sample_path, src / "b.c3d")  # repaired
    capsys.readouterr()
    assert main(argv + ["--resume"]) == 0
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert [r["status"] for r in rows] == ["kept", "ok"]
    assert main(argv + ["--resume", "--force"]) == 2
    assert "not with --force" in capsys.readouterr().err
    assert main(["batch", "info", str(src), "--out-dir", str(out), "--resume"]) == 2
    assert "not for info" in capsys.readouterr().err


def test_batch_reports_its_progress_by_trials(tmp_path, sample_path):
    from mocapinterp.batch import collect_inputs, run_batch

    src = _copies(tmp_path, sample_path, ["a.c3d", "b.c3d"])
    seen = []
    rows = run_batch("info", collect_inputs([str(src)]), tmp_path / "o", {}, jobs=1,
                     progress=lambda done, total: seen.append((done, total)))
    assert seen == [(1, 2), (2, 2)] and [r["status"] for r in rows] == ["ok", "ok"]


def test_batch_writes_trc_for_opensim(tmp_path, sample_path, capsys):
    src = _copies(tmp_path, sample_path, ["a.c3d", "b.c3d"])
    out = tmp_path / "out"
    assert main(["batch", "fill", str(src), "--out-dir", str(out), "--method", "cr",
                 "--trc", "--jobs", "1"]) == 0
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert [r["output"] for r in rows] == [str(out / "a.trc"), str(out / "b.trc")]
    t = mocapinterp.read_trc(out / "a.trc")
    assert t.n_markers == 26 and not t.missing[343:355, 23].any()
    # a TRC named as input is read as one; a second input of the same name is refused
    assert main(["batch", "resample", str(out / "a.trc"), "--out-dir", str(tmp_path / "r"),
                 "--rate", "100", "--trc"]) == 0
    assert mocapinterp.read_trc(tmp_path / "r" / "a.trc").n_frames == 899
    (src / "a.trc").write_bytes((out / "a.trc").read_bytes())
    capsys.readouterr()
    assert main(["batch", "fill", str(src / "a.c3d"), str(src / "a.trc"), "--out-dir",
                 str(tmp_path / "x"), "--trc"]) == 2
    assert "would both write" in capsys.readouterr().err
    assert main(["batch", "fill", str(src), "--out-dir", str(tmp_path / "y"), "--trc",
                 "--storage", "int"]) == 2
    assert "not with storage" in capsys.readouterr().err


def test_batch_resume_redoes_what_failed_or_changed_and_checks_the_options(
        tmp_path, sample_path, capsys):
    src = _copies(tmp_path, sample_path, ["a.c3d", "b.c3d"])
    out = tmp_path / "out"
    argv = ["batch", "fill", str(src), "--out-dir", str(out), "--method", "cr", "--jobs", "1"]
    assert main(argv) == 0
    # a's input broken after its output was written, and the batch run again: a fails,
    # its old output stays; --resume must not call that output "kept"
    (src / "a.c3d").write_bytes(b"not a c3d file" * 100)
    assert main(argv + ["--force"]) == 2
    capsys.readouterr()
    assert main(argv + ["--resume"]) == 2
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert [r["status"] for r in rows] == ["error", "kept"]
    # an input changed since its output was written is done again (b: the same bytes
    # put back with an older time, as cp -p does)
    shutil.copy(sample_path, src / "a.c3d")
    os.utime(src / "b.c3d", (1, 1))
    capsys.readouterr()
    assert main(argv + ["--resume"]) == 0
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert [r["status"] for r in rows] == ["ok", "ok"]
    # another operation or other options: refused, nothing touched
    before = sorted((p.name, p.stat().st_mtime_ns) for p in out.iterdir())
    capsys.readouterr()
    for other in (["batch", "resample", str(src), "--out-dir", str(out), "--rate", "100"],
                  argv[:-2] + ["--max-gap", "5", "--jobs", "1"]):
        assert main(other + ["--resume"]) == 2
        err = capsys.readouterr().err
        assert "the batch being resumed ran with other options" in err
        assert err.count("\n") == 1
    assert sorted((p.name, p.stat().st_mtime_ns) for p in out.iterdir()) == before
    # a new batch of other options into the folder of a stopped one (no summary yet)
    (out / "summary.csv").unlink()
    assert main(["batch", "resample", str(src), "--out-dir", str(out), "--rate", "100"]) == 2
    assert "the folder holds the outputs of another batch" in capsys.readouterr().err


def test_two_inputs_that_would_share_a_report_are_refused(tmp_path, sample_path, capsys):
    src = _copies(tmp_path, sample_path, ["a.c3d"])
    mocapinterp.write(mocapinterp.read(sample_path), src / "a.trc")
    assert main(["batch", "fill", str(src / "a.c3d"), str(src / "a.trc"), "--out-dir",
                 str(tmp_path / "o"), "--method", "cr"]) == 2
    assert "would both write" in capsys.readouterr().err
    assert not (tmp_path / "o" / "a.report.json").exists()


def test_batch_fill_reports_each_marker_of_a_shared_label(tmp_path, capsys):
    """A label two markers share: both are filled, the report beside the output tells them
    apart by marker_index, and a stopped batch's row read back from that report counts
    both (batch._row_from_report)."""
    import numpy as np

    from mocapinterp.batch import _row_from_report

    k = np.arange(60.0)[:, None]
    pts = np.stack([np.hstack([k + 10 * j, 2 * k, 0 * k + j]) for j in range(3)], 1) + 100.0
    pts[10:14, 0] = np.nan
    pts[30:33, 2] = np.nan
    src = tmp_path / "in"
    src.mkdir()
    mocapinterp.write(mocapinterp.Trial(pts, np.where(np.isnan(pts[..., 0]), -1.0, 1.0),
                                        ["A", "B", "A"], rate=100.0), src / "dup.c3d")
    out = tmp_path / "out"
    assert main(["batch", "fill", str(src), "--out-dir", str(out), "--method", "linear",
                 "--no-estimate", "--jobs", "1"]) == 0
    records = json.loads((out / "dup.report.json").read_text())
    assert [(r["marker"], r["marker_index"], r["start_frame"], r["filled"]) for r in records] \
        == [("A", 0, 11, True), ("A", 2, 31, True)]
    (row,) = csv.DictReader((out / "summary.csv").open())
    assert (row["gaps"], row["filled_gaps"], row["filled_samples"]) == ("2", "2", "7")
    assert _row_from_report(str(out / "dup.c3d"), "fill") == {
        "gaps": 2, "filled_gaps": 2, "filled_samples": 7, "worst_estimate_mm": ""}


def test_batch_resample_takes_analog_and_boundary_and_says_what_it_did(tmp_path, sample_path,
                                                                        capsys):
    """The sample's analog data are at 200 Hz: 30 Hz does not divide it. The error row's
    advice (--analog resample) works; --trc leaves the analog channels out (a TRC file
    holds none); the resample's own warnings go into the trial's row; --analog and
    --boundary are recorded, so --resume with others is refused."""
    src = _copies(tmp_path, sample_path, ["a.c3d"])
    out = tmp_path / "out"
    argv = ["batch", "resample", str(src), "--out-dir", str(out), "--rate", "30", "--jobs", "1"]
    assert main(argv) == 2
    (row,) = csv.DictReader((out / "summary.csv").open())
    assert row["status"] == "error" and "--analog resample" in row["message"]
    capsys.readouterr()
    assert main(argv + ["--analog", "resample", "--boundary", "clamp", "--force"]) == 0
    (row,) = csv.DictReader((out / "summary.csv").open())
    # the last frame's analog samples would lie after the recording's end: dropped
    assert row["status"] == "ok" and row["frames"] == "269"
    said = row["message"].split("; ")
    assert len(said) == 2 and said[0].startswith("resample: dropped the last 1 point frame(s)")
    assert said[1] == "resample: analog channels resampled linearly from 200 to 210 Hz"
    t = mocapinterp.read(out / "a.c3d")
    assert t.rate == 30.0 and t.analog_rate == 210.0
    assert json.loads((out / "batch.json").read_text())["options"]["analog"] == "resample"
    for other in (["--analog", "auto", "--boundary", "clamp"],
                  ["--analog", "resample", "--boundary", "linear"]):
        assert main(argv + other + ["--resume"]) == 2
        assert "ran with other options" in capsys.readouterr().err
    # --trc: no analog data, so the rate is free
    trc = tmp_path / "trc"
    assert main(argv[:4] + [str(trc)] + argv[5:] + ["--trc"]) == 0
    (row,) = csv.DictReader((trc / "summary.csv").open())
    assert row["status"] == "ok" and row["message"] == ""
    assert mocapinterp.read(trc / "a.trc").n_frames == 270
    # 100 Hz keeps the analog data, and says it dropped its last 2 samples
    assert main(argv[:4] + [str(tmp_path / "k")] + ["--rate", "100", "--jobs", "1"]) == 0
    (row,) = csv.DictReader((tmp_path / "k" / "summary.csv").open())
    assert row["message"] == "resample: dropped the last 2 analog samples (after the last " \
                             "point frame)"
    # bad values: one line, before any work
    for bad in (["--analog", "sideways"], ["--boundary", "wrap"]):
        with pytest.raises(SystemExit):
            main(argv + bad + ["--force"])
        assert capsys.readouterr().err.count("\n") == 1
    assert main(["batch", "fill", str(src), "--out-dir", str(tmp_path / "f"), "--analog",
                 "drop"]) == 2
    assert "resample" in capsys.readouterr().err


def test_batch_reports_the_frames_of_the_file_written(tmp_path, sample_path, capsys):
    """A trial numbered from frame 0 (a C3D header that says 0), written as C3D (numbered
    from 1): its report's frame numbers are those of the file written, as fill's are.
    The report is written once the output is there, so --resume redoes an output whose
    report is missing."""
    import struct

    src = tmp_path / "in"
    src.mkdir()
    mocapinterp.write(mocapinterp.read(sample_path), src / "t.c3d")
    raw = bytearray((src / "t.c3d").read_bytes())
    raw[6:10] = struct.pack("<HH", 0, 449)  # header words 4 and 5: first and last frame
    (src / "t.c3d").write_bytes(bytes(raw))
    assert mocapinterp.read(src / "t.c3d").first_frame == 0
    out = tmp_path / "out"
    argv = ["batch", "fill", str(src), "--out-dir", str(out), "--method", "cr",
            "--no-estimate", "--jobs", "1"]
    assert main(argv) == 0
    assert mocapinterp.read(out / "t.c3d").first_frame == 1
    records = json.loads((out / "t.report.json").read_text())
    pv2 = [r for r in records if r["marker"] == "PV2" and r["kind"] == "interior"]
    assert [(r["start"], r["start_frame"], r["stop_frame"]) for r in pv2] == [(343, 344, 356)]
    # as if stopped between the output and its report: done again
    (out / "t.report.json").unlink()
    capsys.readouterr()
    assert main(argv + ["--resume"]) == 0
    (row,) = csv.DictReader((out / "summary.csv").open())
    assert row["status"] == "ok" and (out / "t.report.json").exists()


def test_batch_resume_redoes_an_input_whose_size_or_time_changed(tmp_path, sample_path,
                                                                 capsys):
    """--resume compares each input's size and modification time (ns) with those recorded
    in batch.json when its output was made: another trial put in its place with an older
    time (cp -p, rsync -a), or one of another size with the very same time, is done
    again; an untouched input is kept, whatever its output's time."""
    src = _copies(tmp_path, sample_path, ["a.c3d", "b.c3d", "c.c3d"])
    out = tmp_path / "out"
    argv = ["batch", "fill", str(src), "--out-dir", str(out), "--method", "cr",
            "--no-estimate", "--jobs", "1"]
    assert main(argv) == 0
    inputs = json.loads((out / "batch.json").read_text())["inputs"]
    st = (src / "a.c3d").stat()
    assert inputs[str(src / "a.c3d")] == {"output": "a.c3d", "size": st.st_size,
                                          "mtime_ns": st.st_mtime_ns}
    # a: another trial (fewer frames), older than its output
    short = mocapinterp.read(sample_path)
    short = short.replace(points=short.points[:300], residuals=short.residuals[:300],
                          filled=short.filled[:300], camera_masks=short.camera_masks[:300],
                          analog=short.analog[:, :1200])
    mocapinterp.write(short, src / "a.c3d", overwrite=True)
    os.utime(src / "a.c3d", (1, 1))
    # b: other bytes of another size, with the recorded time to the nanosecond
    b = src / "b.c3d"
    ns = b.stat().st_mtime_ns
    b.write_bytes(b.read_bytes() + b"\0" * 512)
    os.utime(b, ns=(ns, ns))
    os.utime(out / "c.c3d", (1, 1))  # c: only its output's time changed
    capsys.readouterr()
    assert main(argv + ["--resume"]) == 0
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert [r["status"] for r in rows] == ["ok", "ok", "kept"]
    assert mocapinterp.read(out / "a.c3d").n_frames == 300
    # recorded again: a third run keeps all three
    capsys.readouterr()
    assert main(argv + ["--resume"]) == 0
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert [r["status"] for r in rows] == ["kept", "kept", "kept"]


def _tree(root, sample_path, names):
    for name in names:
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(sample_path, root / name)


def test_batch_mirrors_the_folders_of_inputs_that_share_a_name(tmp_path, sample_path,
                                                               capsys):
    """A subject/session/trial tree: trials of one name mirror their folders under
    --out-dir (from the folder searched); a name no other trial has stays flat."""
    lab = tmp_path / "lab"
    _tree(lab, sample_path, ["S01/Session1/walk.c3d", "S02/Session1/walk.c3d",
                             "S02/Session1/run.c3d"])
    out = tmp_path / "out"
    argv = ["batch", "fill", str(lab), "--recursive", "--out-dir", str(out), "--method", "cr",
            "--no-estimate", "--jobs", "1"]
    assert main(argv) == 0
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert sorted(os.path.relpath(r["output"], out) for r in rows) == [
        "S01/Session1/walk.c3d", "S02/Session1/walk.c3d", "run.c3d"]
    for name in ("S01/Session1/walk.report.json", "S02/Session1/walk.report.json",
                 "run.report.json"):
        assert (out / name).is_file()
    # --resume keeps them all where they are
    capsys.readouterr()
    assert main(argv + ["--resume"]) == 0
    assert "0 of 3 trials done, 3 kept from before" in capsys.readouterr().out
    # TRC outputs and named files: the same rule, from the named files' common folder
    trc = tmp_path / "trc"
    assert main(["batch", "resample", str(lab / "S01/Session1/walk.c3d"),
                 str(lab / "S02/Session1/walk.c3d"), "--out-dir", str(trc), "--rate", "30",
                 "--trc", "--jobs", "1"]) == 0
    assert (trc / "S01/Session1/walk.trc").is_file() and (trc / "S02/Session1/walk.trc").is_file()
    # one folder's files, named one by one: flat, as always
    flat = tmp_path / "flat"
    assert main(["batch", "resample", str(lab / "S02/Session1/walk.c3d"),
                 str(lab / "S02/Session1/run.c3d"), "--out-dir", str(flat), "--rate", "100",
                 "--jobs", "1"]) == 0
    assert (flat / "walk.c3d").is_file() and (flat / "run.c3d").is_file()


def test_batch_never_takes_its_outputs_as_inputs_nor_renames_them(tmp_path, sample_path,
                                                                  capsys):
    """--out-dir inside the folder searched: its files are never inputs, so --resume
    keeps everything. A trial added later whose name an earlier one has: the earlier
    output keeps its name (batch.json records it), the new one is mirrored."""
    nest = tmp_path / "nest"
    _tree(nest, sample_path, ["a.c3d", "sub/b.c3d"])
    argv = ["batch", "fill", str(nest), "--recursive", "--out-dir", str(nest / "out"),
            "--method", "cr", "--no-estimate", "--jobs", "1"]
    assert main(argv) == 0
    capsys.readouterr()
    assert main(argv + ["--resume"]) == 0
    assert "0 of 2 trials done, 2 kept from before, 0 failed" in capsys.readouterr().out
    assert sorted(p.name for p in (nest / "out").iterdir()) == [
        "a.c3d", "a.report.json", "b.c3d", "b.report.json", "batch.json", "summary.csv"]
    grow = tmp_path / "grow"
    _tree(grow, sample_path, ["S01/walk.c3d", "S02/walk.c3d"])
    out = tmp_path / "out"
    base = ["batch", "fill", "--out-dir", str(out), "--method", "cr", "--no-estimate",
            "--jobs", "1"]
    assert main(base + [str(grow / "S01")]) == 0
    first = (out / "walk.c3d").stat().st_mtime_ns
    capsys.readouterr()
    assert main(base + [str(grow / "S01"), str(grow / "S02"), "--resume"]) == 0
    assert "1 of 2 trials done, 1 kept from before" in capsys.readouterr().out
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert [(r["status"], os.path.relpath(r["output"], out)) for r in rows] == [
        ("kept", "walk.c3d"), ("ok", os.path.join("S02", "walk.c3d"))]
    assert (out / "walk.c3d").stat().st_mtime_ns == first
    assert sorted(p.name for p in out.iterdir()) == [
        "S02", "batch.json", "summary.csv", "walk.c3d", "walk.report.json"]


# ---------------------------------------------- the session's own diff, reviewed (28th)
def _statuses(out):
    return {r["input"]: r["status"] for r in csv.DictReader((out / "summary.csv").open())}


def test_resume_knows_its_inputs_however_they_are_spelled(tmp_path, sample_path, capsys,
                                                          monkeypatch):
    lab = tmp_path / "lab"
    for sub in ("S01", "S02"):
        (lab / sub).mkdir(parents=True)
    shutil.copy(sample_path, lab / "S01" / "a.c3d")
    shutil.copy(sample_path, lab / "S02" / "b.c3d")
    monkeypatch.chdir(tmp_path)
    args = ["--out-dir", "out", "--method", "cr", "--no-estimate", "--jobs", "1"]
    assert main(["batch", "fill", "lab", "--recursive", *args]) == 0
    monkeypatch.chdir(lab)  # the same batch from elsewhere, the inputs spelled otherwise
    assert main(["batch", "fill", str(lab), "--recursive", "--out-dir", str(tmp_path / "out"),
                 "--method", "cr", "--no-estimate", "--jobs", "1", "--resume"]) == 0
    assert set(_statuses(tmp_path / "out").values()) == {"kept"}
    assert sorted(os.listdir(tmp_path / "out")) == ["a.c3d", "a.report.json", "b.c3d",
                                                    "b.report.json", "batch.json",
                                                    "summary.csv"]


def test_resume_gives_a_new_input_a_name_no_earlier_output_has(tmp_path, sample_path, capsys):
    lab = tmp_path / "lab"
    (lab / "S1").mkdir(parents=True)
    shutil.copy(sample_path, lab / "S1" / "x.c3d")
    out = tmp_path / "out"
    args = ["--out-dir", str(out), "--method", "cr", "--no-estimate", "--jobs", "1"]
    assert main(["batch", "fill", str(lab), "--recursive", *args]) == 0
    shutil.copy(sample_path, lab / "x.c3d")  # added later, with the kept output's name
    assert main(["batch", "fill", str(lab), "--recursive", *args, "--resume"]) == 0
    st = _statuses(out)
    assert st == {str(lab / "S1" / "x.c3d"): "kept", str(lab / "x.c3d"): "ok"}
    assert (out / "x.c3d").exists() and (out / "x_2.c3d").exists()


def test_a_resample_batch_recorded_before_analog_and_boundary_resumes(tmp_path, sample_path,
                                                                       capsys):
    out = tmp_path / "out"
    args = ["batch", "resample", str(sample_path), "--out-dir", str(out), "--rate", "25"]
    assert main(args) == 0
    record = json.loads((out / "batch.json").read_text())
    for key in ("analog", "boundary"):  # as the twenty-seventh session's code wrote it
        del record["options"][key]
    (out / "batch.json").write_text(json.dumps(record))
    assert main([*args, "--resume"]) == 0
    assert set(_statuses(out).values()) == {"kept"}


def test_an_input_gone_before_a_resume_is_a_row_not_a_crash(tmp_path, sample_path):
    from pathlib import Path

    from mocapinterp.batch import run_batch

    a, b = tmp_path / "a.c3d", tmp_path / "b.c3d"
    shutil.copy(sample_path, a)
    shutil.copy(sample_path, b)
    opts = {"method": "cr", "estimate": False}
    run_batch("fill", [a, b], Path(tmp_path / "out"), opts, jobs=1)
    b.unlink()
    rows = run_batch("fill", [a, b], Path(tmp_path / "out"), opts, jobs=1, resume=True)
    assert [r["status"] for r in rows] == ["kept", "error"]
    assert "no such file" in rows[1]["message"]


def test_a_folder_and_a_link_to_it_are_one_set_of_inputs(tmp_path, sample_path, capsys):
    src = tmp_path / "in"
    src.mkdir()
    shutil.copy(sample_path, src / "a.c3d")
    (tmp_path / "link").symlink_to(src)
    out = tmp_path / "out"
    assert main(["batch", "fill", str(src), str(tmp_path / "link"), "--out-dir", str(out),
                 "--method", "cr", "--no-estimate", "--jobs", "1"]) == 0
    assert list(_statuses(out).values()) == ["ok"] and not (out / "in").exists()
