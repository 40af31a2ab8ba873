"""Malformed and odd corpus files, and the command-line error contract.

Part 1: every malformed or non-standard file of the corpus (``SOURCES.md`` marks
them ODD, or describes a quirk) has an exact expected outcome: the shape and
format it reads as, with the warnings that say what was assumed, or the one
message it is refused with. Where python-c3d (or, failing that, ezc3d) reads the
file, our values are checked against it.

Part 2: every command, given bad input or bad usage, prints exactly one line
starting ``error: `` on stderr (warnings about a damaged but readable input may
precede it), exits with status 2, prints no traceback, and leaves no output file.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import mocapinterp
from conftest import corpus_dir, corpus_file, read_with_python_c3d
from mocapinterp import C3DError
from mocapinterp.cli import main

# ------------------------------------------------------------- part 1: the files
# name: (frames, markers, analog channels, analog samples, rate, processor, storage,
#        missing samples, first frame, warnings that must appear (substrings))
READS = {
    "bad_parameter_section.c3d": (332, 45, 32, 3320, 120.0, "intel", "int", 6044, 1,
                                  ["parameter LABELS: description runs into the next record",
                                   "extends past the declared parameter section"]),
    "MACsample.c3d": (180, 33, 16, 3060, 60.0, "mips", "int", 3565, 1,
                      ["header scale 0.0551136 and POINT:SCALE 0.0215412 disagree; "
                       "used the header's"]),
    "mocap36.c3d": (1380, 36, 0, 1380, 100.0, "intel", "float", 8244, 1,
                    ["parameter LABELS has no description byte; read it as empty"]),
    "Optotrak.c3d": (29, 54, 0, 29, 30.0, "intel", "float", 59, 1,
                     ["data section holds only 29 complete frames of the 1149 declared"]),
    "kyowadengyo.c3d": (152, 11, 24, 152, 60.0, "dec", "int", 26, 33,
                        ["header says 11 points, POINT:USED says 12; with 12 the data "
                         "section holds only 145 of the 152 frames, with the header's 11 "
                         "all of them: used the header's"]),
    "parameterOverflow.c3d": (101, 142, 36, 101, 100.0, "dec", "float", 11996, 1, []),
    "phasespace_sample.c3d": (701, 40, 0, 701, 30.0, "intel", "float", 1281, 1,
                              ["the parameter section is empty"]),
    "Dance.c3d": (499, 40, 8, 499, 65.0533447265625, "intel", "float", 0, 1,
                  ["POINT:FRAMES (500) disagrees with the header's 499 frames"]),
    "golf.c3d": (137, 21, 0, 137, 200.0, "intel", "float", 137 * 21, 1, []),
    "BKINtechnologies.c3d": (5065, 2, 20, 5065, 1000.0, "intel", "float", 0, 1, []),
    "dynamic.C3D": (296, 34, 6, 296, 100.0, "intel", "float", 3572, 1, []),
}
REFUSED = {
    "Empty.c3d": "empty file (0 bytes)",
    "badParameterOffset.c3d": "corrupt parameter section: parameter UNITS claims 128 bytes of "
                              "data (dimensions [4, 32]), past the next record",
}
# python-c3d 0.6 reads these (and agrees with us); kyowadengyo it refuses (see below).
PY_C3D = ["Optotrak.c3d", "parameterOverflow.c3d", "phasespace_sample.c3d", "Dance.c3d",
          "golf.c3d", "BKINtechnologies.c3d", "dynamic.C3D"]


@pytest.mark.corpus
@pytest.mark.parametrize("name", sorted(READS))
def test_odd_file_reads_as_expected(name):
    path = corpus_file(name)
    F, M, A, S, rate, proc, storage, missing, first, warns = READS[name]
    t = mocapinterp.read(path)
    assert t.points.shape == (F, M, 3)
    assert t.analog.shape == (A, S if A else t.analog.shape[1])
    assert len(t.labels) == M and len(t.analog_labels) == A
    assert t.rate == rate and (t.format.processor, t.format.storage) == (proc, storage)
    assert int(t.missing.sum()) == missing and t.first_frame == first
    for w in warns:
        assert any(w in have for have in t.warnings), (w, t.warnings)
    if not warns:
        assert t.warnings == []
    # the trial is internally consistent, whatever the file's damage
    assert np.array_equal(t.missing, t.residuals < 0)
    assert np.isfinite(t.points[~t.missing]).all() and np.isfinite(t.analog).all()


@pytest.mark.corpus
@pytest.mark.parametrize("name", sorted(REFUSED))
def test_odd_file_is_refused_with_its_reason(name):
    path = corpus_file(name)
    with pytest.raises(C3DError) as info:
        mocapinterp.read(path)
    assert info.value.reason == REFUSED[name]
    assert str(info.value) == f"{path}: {REFUSED[name]}"


def test_kyowadengyo_labels_and_frame_numbers():
    t = mocapinterp.read(corpus_file("kyowadengyo.c3d"))
    assert t.labels == ["LSHO", "RSHO", "PELR", "LTRO", "RTRO", "LKNE", "RKNE", "LANK",
                        "RANK", "LMT5", "RMT5"]  # POINT:LABELS has 11: the header's count
    assert t.first_frame == 33 and t.n_frames == 184 - 33 + 1  # the header's frames, all


def test_dynamic_duplicate_labels_are_kept():
    t = mocapinterp.read(corpus_file("dynamic.C3D"))
    assert len(t.labels) == 34 and len(set(t.labels)) == 26  # BTS repeats labels


_py_c3d = read_with_python_c3d


@pytest.mark.corpus
@pytest.mark.parametrize("name", PY_C3D)
def test_odd_file_values_agree_with_python_c3d(name):
    path = corpus_file(name)
    t = mocapinterp.read(path)
    P, A = _py_c3d(path)
    assert P.shape[:2] == (t.n_frames, t.n_markers)
    theirs_missing = (P[..., 3] < 0) | np.isnan(P[..., :3]).any(2) | (P[..., :3] == 0).all(2)
    assert np.array_equal(theirs_missing, t.missing)
    ok = ~t.missing
    np.testing.assert_allclose(t.points[ok], P[..., :3][ok], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(t.residuals[ok], P[..., 3][ok], rtol=1e-5, atol=1e-5)
    if t.n_analog:
        an = A.transpose(1, 0, 2).reshape(A.shape[1], -1)
        np.testing.assert_allclose(t.analog, an, rtol=1e-6, atol=1e-9)


@pytest.mark.corpus
def test_kyowadengyo_has_the_header_s_11_points_not_point_used_s_12():
    """The header says 11 points, POINT:USED 12. With 11 (136-byte frames) the 152
    declared frames fill the data section to its last block; with 12 (144 bytes) only
    145 fit, and they are noise: ezc3d, which takes 12, reads markers that jump by
    hundreds of millimetres between frames (python-c3d refuses the file)."""
    path = corpus_file("kyowadengyo.c3d")
    t = mocapinterp.read(path)
    data = path.stat().st_size - (t.parameters.get("POINT", "DATA_START").value[0] - 1) * 512
    frame = (4 * 11 + 24) * 2  # 11 points and 24 analog words of 16 bits
    assert data - 512 < t.n_frames * frame <= data
    ours = np.nanmedian(np.linalg.norm(np.diff(t.points, 2, axis=0), axis=2))
    assert ours < 3.0  # mm per frame^2 at 60 Hz: walking
    ezc3d = pytest.importorskip("ezc3d")
    theirs = ezc3d.c3d(str(path))["data"]["points"][:3].transpose(2, 1, 0)
    assert theirs.shape[1] == 12
    assert np.nanmedian(np.linalg.norm(np.diff(theirs, 2, axis=0), axis=2)) > 100 * ours


# -------------------------------------------------- part 2: the error contract
def cli(argv) -> tuple[int, str, str]:
    """Run ``mocapinterp.cli.main`` in-process; (exit status, stdout, stderr)."""
    import contextlib
    import io

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in argv])
        except SystemExit as exc:  # argparse usage errors
            code = exc.code
    return code, out.getvalue(), err.getvalue()


def assert_one_error(code, out, err, *needles):
    lines = err.splitlines()
    errors = [ln for ln in lines if ln.startswith("error: ")]
    assert code == 2, (code, out, err)
    assert len(errors) == 1, err
    assert all(ln.startswith("warning: ") for ln in lines if not ln.startswith("error: ")), err
    assert "Traceback" not in err and "Traceback" not in out
    for n in needles:
        assert n in errors[0], (n, errors[0])
    return errors[0]


@pytest.fixture(scope="module")
def bad_inputs(tmp_path_factory):
    """name -> (path, what the message must say)."""
    d = tmp_path_factory.mktemp("bad")
    sample = mocapinterp.sample_path().read_bytes()
    (d / "text.c3d").write_text("this is not a C3D file at all\n" * 40)
    (d / "empty.c3d").write_bytes(b"")
    (d / "short.c3d").write_bytes(sample[:100])
    (d / "cut_params.c3d").write_bytes(sample[:700])
    (d / "cut_data.c3d").write_bytes(sample[:5200])
    bad_proc = bytearray(sample)
    bad_proc[512 + 3] = 99
    (d / "processor.c3d").write_bytes(bytes(bad_proc))
    (d / "folder.c3d").mkdir()
    return {
        "missing": (d / "no_such_file.c3d", "no such file"),
        "directory": (d / "folder.c3d", "is a directory"),
        "not-c3d": (d / "text.c3d", "not a C3D file"),
        "empty": (d / "empty.c3d", "empty file (0 bytes)"),
        "short": (d / "short.c3d", "too short for a C3D file"),
        "cut-params": (d / "cut_params.c3d", "parameter section"),
        "cut-data": (d / "cut_data.c3d", "truncated"),
        "processor": (d / "processor.c3d", "unknown processor type 99"),
    }


def _commands(path, out_dir):
    """Every command, with ``path`` as its input (outputs in ``out_dir``)."""
    return {
        "info": ["info", path],
        "info-json": ["info", path, "--json"],
        "gaps": ["gaps", path],
        "fill": ["fill", path, "-o", out_dir / "fill.c3d"],
        "resample": ["resample", path, "-o", out_dir / "res.c3d", "--frames", "100"],
        "compare": ["compare", path, "--marker", "PV2", "--frames", "100"],
        "paper": ["paper", path, "--out", out_dir / "paper"],
        "evaluate": ["evaluate", path, "--frames", "5", "--per-length", "2"],
    }


BAD = ["missing", "directory", "not-c3d", "empty", "short", "cut-params", "cut-data",
       "processor"]
COMMANDS = ["info", "info-json", "gaps", "fill", "resample", "compare", "paper", "evaluate"]


@pytest.mark.parametrize("bad", BAD)
@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_on_bad_input(tmp_path, bad_inputs, bad, command, request):
    path, needle = bad_inputs[bad]
    argv = _commands(path, tmp_path)[command]
    code, out, err = cli(argv)
    line = assert_one_error(code, out, err, needle)
    assert line.startswith(f"error: {path}: "), line
    assert out == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == [], "no output may be left"


@pytest.mark.corpus
@pytest.mark.parametrize("name", sorted(REFUSED))
@pytest.mark.parametrize("command", ["info", "gaps", "fill", "resample"])
def test_every_command_on_refused_corpus_files(tmp_path, name, command):
    path = corpus_file(name)
    code, out, err = cli(_commands(path, tmp_path)[command])
    assert_one_error(code, out, err, f"{path}: {REFUSED[name]}")
    assert list(tmp_path.iterdir()) == []


SAMPLE = str(mocapinterp.sample_path())
USAGE = {
    # name: (argv after the command name, substrings of the message)
    "fill unknown method": (["fill", SAMPLE, "-o", "{out}", "--method", "nope"],
                            ["nope", "cr", "linear", "spline"]),
    "fill negative max-gap": (["fill", SAMPLE, "-o", "{out}", "--max-gap", "-3"],
                              ["max_gap must be at least 1, got -3"]),
    "fill zero max-gap": (["fill", SAMPLE, "-o", "{out}", "--max-gap", "0"],
                          ["max_gap must be at least 1, got 0"]),
    "fill text max-gap": (["fill", SAMPLE, "-o", "{out}", "--max-gap", "ten"], ["ten"]),
    "fill unknown marker": (["fill", SAMPLE, "-o", "{out}", "--markers", "PV2", "NOPE"],
                            ["NOPE", "PV2", "RFT1"]),
    "fill negative max-error": (["fill", SAMPLE, "-o", "{out}", "--max-error", "-1"],
                                ["max_error must be a finite number greater than 0"]),
    "fill extrapolate single": (["fill", SAMPLE, "-o", "{out}", "--method", "cr",
                                 "--extrapolate"], ["cannot extrapolate", "pca"]),
    "gaps unknown marker": (["gaps", SAMPLE, "--marker", "NOPE"], ["NOPE", "PV2"]),
    "resample rate 0": (["resample", SAMPLE, "-o", "{out}", "--rate", "0"],
                        ["rate must be a finite number greater than 0, got 0"]),
    "resample rate negative": (["resample", SAMPLE, "-o", "{out}", "--rate", "-50"],
                               ["rate must be a finite number greater than 0, got -50"]),
    "resample rate nan": (["resample", SAMPLE, "-o", "{out}", "--rate", "nan"],
                          ["rate must be a finite number greater than 0, got nan"]),
    "resample frames 1": (["resample", SAMPLE, "-o", "{out}", "--frames", "1"],
                          ["frames must be at least 2, got 1"]),
    "resample frames 0": (["resample", SAMPLE, "-o", "{out}", "--frames", "0"],
                          ["frames must be at least 2, got 0"]),
    "resample unknown method": (["resample", SAMPLE, "-o", "{out}", "--frames", "100",
                                 "--method", "nope"], ["nope", "cr", "bp", "cmp"]),
    "resample no frames or rate": (["resample", SAMPLE, "-o", "{out}"], ["--frames", "--rate"]),
    "compare unknown marker": (["compare", SAMPLE, "--marker", "NOPE", "--frames", "100"],
                               ["NOPE", "PV2"]),
    "compare frames 1": (["compare", SAMPLE, "--marker", "PV2", "--frames", "1"],
                         ["frames must be at least 2, got 1"]),
    "compare unknown method": (["compare", SAMPLE, "--marker", "PV2", "--frames", "100",
                                "--methods", "nope"], ["nope", "cr"]),
    "evaluate unknown method": (["evaluate", SAMPLE, "--methods", "nope", "--frames", "5"],
                                ["nope", "linear"]),
    "evaluate frames 0": (["evaluate", SAMPLE, "--frames", "0"],
                          ["frames must be at least 1, got 0"]),
    "unknown command": (["frobnicate", SAMPLE], ["frobnicate"]),
    "no command": ([], ["COMMAND"]),
}


@pytest.mark.parametrize("case", sorted(USAGE))
def test_bad_usage_is_refused_naming_the_choices(tmp_path, case):
    argv, needles = USAGE[case]
    argv = [str(a).replace("{out}", str(tmp_path / "out.c3d")) for a in argv]
    code, out, err = cli(argv)
    assert_one_error(code, out, err, *needles)
    assert not (tmp_path / "out.c3d").exists()


@pytest.mark.parametrize("argv", [["info", "{d}/none.c3d"], ["fill", "{d}/none.c3d", "-o",
                                                              "{d}/o.c3d"], []])
def test_python_dash_m_contract(tmp_path, argv):
    """The real process: ``python -m mocapinterp``, exit status 2, one line, no traceback."""
    argv = [a.replace("{d}", str(tmp_path)) for a in argv]
    p = subprocess.run([sys.executable, "-m", "mocapinterp", *argv], capture_output=True,
                       text=True, timeout=120)
    assert_one_error(p.returncode, p.stdout, p.stderr)


def test_python_dash_m_runs_a_command():
    p = subprocess.run([sys.executable, "-m", "mocapinterp", "info", SAMPLE, "--json"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and '"markers": 26' in p.stdout


def test_corpus_location_is_reported_when_absent(monkeypatch, tmp_path):
    monkeypatch.setenv("MOCAPINTERP_CORPUS", str(tmp_path / "nowhere"))
    assert corpus_dir() == tmp_path / "nowhere"


# ------------------------------------------------------------------ batch
@pytest.mark.parametrize("bad", BAD)
def test_batch_on_bad_input(tmp_path, bad_inputs, bad):
    """batch: one error line per failed trial, a summary on stdout, exit 2, no C3D output."""
    path, needle = bad_inputs[bad]
    needle = {"missing": "no such file", "directory": "no .c3d files found"}.get(bad, needle)
    out = tmp_path / "out"
    code, text, err = cli(["batch", "fill", path, "--out-dir", out, "--jobs", "1"])
    line = assert_one_error(code, text, err, needle)
    assert line.startswith(f"error: {path}: "), line
    assert not [p for p in out.rglob("*.c3d")] if out.exists() else True


@pytest.mark.parametrize("argv, needle", [
    (["fill", "--method", "nope"], "unknown method 'nope'; choose one of: "),
    (["fill", "--max-gap", "-2"], "max_gap must be at least 1, got -2"),
    (["resample", "--rate", "0"], "rate must be a finite number greater than 0, got 0"),
    (["resample", "--frames", "1"], "frames must be at least 2, got 1"),
])
def test_batch_bad_usage(tmp_path, argv, needle):
    out = tmp_path / "out"
    code, text, err = cli(["batch", argv[0], SAMPLE, "--out-dir", out, "--jobs", "1", *argv[1:]])
    assert_one_error(code, text, err, needle)
    assert not [p for p in out.rglob("*.c3d")] if out.exists() else True
