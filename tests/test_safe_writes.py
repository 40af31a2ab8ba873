"""Nothing is lost: inputs are never modified, outputs appear whole or not at all.

- Every command leaves its input byte for byte as it was (sha256 before/after).
- Outputs are written to a temporary file in the target folder and renamed into
  place: a process killed (SIGKILL) in the middle of a large write leaves no
  partial file under the output name, and an older output stays intact.
- Writing onto the input is refused, even with ``--force`` (the command line never
  replaces its input); replacing any other existing output needs ``--force``.
- ``fill`` keeps every sample that was valid in the input bit for bit: the raw
  stored words (x, y, z and the residual/camera word) of the data section are
  compared, for integer and float files of all three processors, and so are the
  analog words and every parameter the operation does not need to change.
"""

from __future__ import annotations

import hashlib
import os
import signal
import struct
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import mocapinterp
from conftest import corpus_dir
from mocapinterp.cli import main

SAMPLE = mocapinterp.sample_path()


def sha(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def cli(*argv) -> tuple[int, str, str]:
    import contextlib
    import io

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in argv])
        except SystemExit as exc:
            code = exc.code
    return code, out.getvalue(), err.getvalue()


@pytest.fixture
def inp(tmp_path) -> Path:
    """A private, writable copy of the sample (so a bug could not harm the package)."""
    p = tmp_path / "in" / "trial.c3d"
    p.parent.mkdir()
    p.write_bytes(SAMPLE.read_bytes())
    return p


# --------------------------------------------------------- inputs untouched
COMMANDS = {
    "info": ["info", "{in}"],
    "info-json": ["info", "{in}", "--json"],
    "gaps": ["gaps", "{in}", "--csv"],
    "fill": ["fill", "{in}", "-o", "{out}/f.c3d", "--method", "cr", "--report", "{out}/r.json"],
    "fill-auto": ["fill", "{in}", "-o", "{out}/a.c3d", "--max-gap", "20"],
    "resample": ["resample", "{in}", "-o", "{out}/r.c3d", "--frames", "900"],
    "resample-rate": ["resample", "{in}", "-o", "{out}/r2.c3d", "--rate", "100"],
    "compare": ["compare", "{in}", "--marker", "PV2", "--frames", "100", "200"],
    "evaluate": ["evaluate", "{in}", "--frames", "5", "--per-length", "3",
                 "--methods", "linear", "spline"],
    "batch-fill": ["batch", "fill", "{in}", "--out-dir", "{out}/b", "--jobs", "1"],
    "batch-resample": ["batch", "resample", "{in}", "--out-dir", "{out}/c", "--jobs", "1",
                       "--frames", "100"],
    "batch-info": ["batch", "info", "{in}", "--out-dir", "{out}/d", "--jobs", "1"],
    "fill-trc": ["fill", "{in}", "-o", "{out}/f.trc", "--method", "cr"],
    "convert": ["convert", "{in}", "-o", "{out}/c.c3d", "--processor", "mips"],
    "convert-trc": ["convert", "{in}", "-o", "{out}/c.trc"],
    "batch-trc": ["batch", "fill", "{in}", "--out-dir", "{out}/e", "--jobs", "1", "--trc",
                  "--method", "cr"],
    "fill-refused": ["fill", "{in}", "-o", "{in}"],
    "fill-forced-elsewhere": ["fill", "{in}", "-o", "{out}/forced.c3d", "--force"],
}


def _argv(template, inp, out):
    return [a.replace("{in}", str(inp)).replace("{out}", str(out)) for a in template]


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_the_input_is_never_modified(tmp_path, inp, command):
    out = tmp_path / "out"
    out.mkdir()
    before, mtime = sha(inp), inp.stat().st_mtime_ns
    code, _, err = cli(*_argv(COMMANDS[command], inp, out))
    assert code == (2 if command == "fill-refused" else 0), err
    assert sha(inp) == before and inp.stat().st_mtime_ns == mtime
    assert sorted(p.name for p in inp.parent.iterdir()) == ["trial.c3d"]  # nothing beside it
    assert not [p for p in out.rglob("*") if p.name.endswith(".part")]


@pytest.mark.slow
def test_paper_does_not_modify_its_input(tmp_path, inp):
    before = sha(inp)
    code, _, err = cli("paper", inp, "--out", tmp_path / "paper")
    assert code == 0, err
    assert sha(inp) == before


def test_reading_opens_read_only(tmp_path, monkeypatch):
    """The reader asks for nothing but read access: ``open(.., "rb")``, and a read-only
    memory map for large files (checked by spying, since root ignores file modes)."""
    import builtins
    import mmap

    import mocapinterp.c3d._reader as reader

    modes, maps = [], []
    real_open, real_mmap = builtins.open, mmap.mmap

    def spy_open(file, mode="r", *a, **k):
        modes.append(mode)
        return real_open(file, mode, *a, **k)

    def spy_mmap(fileno, length, *a, **k):
        maps.append(k.get("access"))
        return real_mmap(fileno, length, *a, **k)

    monkeypatch.setattr(reader, "open", spy_open, raising=False)
    monkeypatch.setattr(reader.mmap, "mmap", spy_mmap)
    mocapinterp.read(SAMPLE)
    big = tmp_path / "big.c3d"  # large enough to be memory-mapped
    t = np.arange(20000.0)[:, None]
    pts = np.stack([t + np.arange(40), 2 * t + 0 * np.arange(40), np.ones((20000, 40))], -1)
    mocapinterp.write(mocapinterp.Trial(pts, np.ones((20000, 40)),
                                        [f"M{k}" for k in range(40)], rate=100.0), big)
    before = sha(big)
    assert mocapinterp.read(big).points.shape == (20000, 40, 3)
    assert modes and set(modes) == {"rb"} and all(m == mmap.ACCESS_READ for m in maps)
    assert sha(big) == before


# ------------------------------------------------ refusing to overwrite
@pytest.mark.parametrize("force", [[], ["--force"]])
def test_writing_onto_the_input_is_refused_even_with_force(inp, force):
    before = sha(inp)
    code, out, err = cli("fill", inp, "-o", inp, *force)
    assert code == 2 and out == ""
    assert err == f"error: {inp}: is the input file; refusing to overwrite it\n"
    assert sha(inp) == before
    code, _, err = cli("resample", inp, "-o", inp, "--frames", "100", *force)
    assert code == 2 and "is the input file" in err and sha(inp) == before
    assert sorted(p.name for p in inp.parent.iterdir()) == ["trial.c3d"]


def test_the_api_refuses_the_source_file_unless_asked(inp):
    before = sha(inp)
    t = mocapinterp.read(inp)
    with pytest.raises(mocapinterp.C3DError, match="refusing to write onto the input file"):
        mocapinterp.write(t, inp)
    assert sha(inp) == before
    # a library user who asks for it explicitly (a "save") gets it, atomically
    t1, _ = mocapinterp.fill(t, method="cr")
    mocapinterp.write(t1, inp, overwrite=True)
    back = mocapinterp.read(inp)
    assert back.missing.sum() < t.missing.sum()
    ok = ~t.missing
    assert np.array_equal(t.points[ok], back.points[ok])
    assert sorted(p.name for p in inp.parent.iterdir()) == ["trial.c3d"]


@pytest.mark.parametrize("force", [[], ["--force"]])
def test_a_batch_into_its_inputs_folder_is_refused_before_any_work(inp, force):
    before = sha(inp)
    code, out, err = cli("batch", "fill", str(inp), "--out-dir", str(inp.parent), "--method", "cr",
                         *force)
    assert code == 2 and out == ""
    assert err == f"error: {inp}: is an input file; refusing to overwrite it\n"
    assert sha(inp) == before
    assert sorted(p.name for p in inp.parent.iterdir()) == ["trial.c3d"]


@pytest.mark.parametrize("command", ["fill", "resample", "fill-report"])
def test_an_existing_output_is_kept_without_force(tmp_path, inp, command):
    old = tmp_path / "old.c3d"
    old.write_bytes(b"precious")
    argv = {"fill": ["fill", inp, "-o", old],
            "resample": ["resample", inp, "-o", old, "--frames", "100"],
            "fill-report": ["fill", inp, "-o", tmp_path / "new.c3d", "--report", old]}[command]
    code, out, err = cli(*argv)
    assert code == 2 and out == ""
    assert err == f"error: {old}: exists (use --force to replace it)\n"
    assert old.read_bytes() == b"precious"
    assert not (tmp_path / "new.c3d").exists()
    code, _, err = cli(*argv, "--force")
    assert code == 0, err
    assert old.read_bytes() != b"precious"


def test_library_write_refuses_an_existing_file(tmp_path):
    t = mocapinterp.read(SAMPLE)
    target = tmp_path / "x.c3d"
    target.write_bytes(b"old")
    with pytest.raises(mocapinterp.C3DError, match="exists"):
        mocapinterp.write(t, target)
    assert target.read_bytes() == b"old"
    mocapinterp.write(t, target, overwrite=True)
    assert mocapinterp.read(target).points.shape == (450, 26, 3)


def test_output_goes_through_a_temporary_file_in_the_target_folder(tmp_path, monkeypatch):
    """The only thing ever created under the output name is the finished file."""
    import mocapinterp.c3d._writer as writer

    seen = []
    real_replace = os.replace

    def spy(src, dst):
        src, dst = Path(src), Path(dst)
        seen.append((src, dst, dst.exists(), src.stat().st_size))
        real_replace(src, dst)

    monkeypatch.setattr(writer.os, "replace", spy)
    t = mocapinterp.read(SAMPLE)
    out = tmp_path / "sub" / "out.c3d"
    out.parent.mkdir()
    mocapinterp.write(t, out)
    assert len(seen) == 1
    src, dst, existed, size = seen[0]
    assert dst == out and not existed
    assert src.parent == out.parent and src.name.startswith(".out.c3d.") and \
        src.name.endswith(".part")
    assert size == out.stat().st_size
    assert sorted(p.name for p in out.parent.iterdir()) == ["out.c3d"]


def test_a_failing_write_leaves_nothing(tmp_path, monkeypatch):
    import mocapinterp.c3d._writer as writer

    t = mocapinterp.read(SAMPLE)
    out = tmp_path / "out.c3d"
    out.write_bytes(b"old output")

    real = writer.atomic_write_bytes

    def failing(chunks, path, **kw):
        def gen():
            yield b"x" * 1000
            raise OSError(28, "No space left on device")
        return real(gen(), path, **kw)

    monkeypatch.setattr(writer, "atomic_write_bytes", failing)
    with pytest.raises(mocapinterp.C3DError, match="No space left on device"):
        mocapinterp.write(t, out, overwrite=True)
    assert out.read_bytes() == b"old output"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.c3d"]


# ------------------------------------------------------- killed mid-write
_CHILD = textwrap.dedent("""
    import os, signal, sys
    import numpy as np
    import mocapinterp
    import mocapinterp.c3d._writer as writer
    out, mode, frames, markers = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
    t = np.arange(frames, dtype=float)[:, None]
    pts = np.stack([t + np.arange(markers), 2 * t + 0 * np.arange(markers),
                    np.ones((frames, markers))], axis=-1)
    trial = mocapinterp.Trial(pts, np.ones((frames, markers)),
                              [f"M{k}" for k in range(markers)], rate=100.0)
    die = lambda *a, **k: os.kill(os.getpid(), signal.SIGKILL)
    if mode == "after-first-chunk":   # killed between two chunks of the data
        real = writer.encode
        def encode(*a, **k):
            chunks = real(*a, **k)
            def gen():
                yield chunks[0]
                die()
            return gen()
        writer.encode = encode
    elif mode == "before-rename":     # everything written, killed before the rename
        writer.os.replace = die
    print("writing", flush=True)
    mocapinterp.write(trial, out, overwrite=True)
    print("done", flush=True)
""")


def _child(tmp_path, out, mode, frames=2000, markers=20):
    script = tmp_path / "child.py"
    script.write_text(_CHILD)
    return subprocess.Popen([sys.executable, str(script), str(out), mode, str(frames),
                             str(markers)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _assert_intact(folder: Path, out: Path, old: bytes | None):
    names = [p.name for p in folder.iterdir() if p.name.startswith(out.name) or
             p.name == out.name]
    if old is None:
        assert not out.exists(), "a partial file was left under the output name"
    else:
        assert out.read_bytes() == old, "the old output was damaged"
    assert all(n == out.name for n in names)
    # Only the hidden temporary file of the killed process may remain (never under OUT).
    for p in folder.iterdir():
        assert p == out or p.name == "child.py" or \
            (p.name.startswith(f".{out.name}.") and p.name.endswith(".part")), p


@pytest.mark.parametrize("mode", ["after-first-chunk", "before-rename"])
@pytest.mark.parametrize("with_old", [False, True])
def test_a_write_killed_at_a_chosen_point(tmp_path, mode, with_old):
    out = tmp_path / "out.c3d"
    old = SAMPLE.read_bytes() if with_old else None
    if old is not None:
        out.write_bytes(old)
    p = _child(tmp_path, out, mode)
    stdout, stderr = p.communicate(timeout=120)
    assert p.returncode == -signal.SIGKILL, (p.returncode, stderr)
    assert "writing" in stdout and "done" not in stdout
    _assert_intact(tmp_path, out, old)
    if old is not None:
        assert mocapinterp.read(out).points.shape == (450, 26, 3)


@pytest.mark.parametrize("with_old", [False, True])
def test_a_large_write_killed_from_outside(tmp_path, with_old):
    """SIGKILL from another process as soon as the temporary file is growing."""
    out = tmp_path / "big.c3d"
    old = SAMPLE.read_bytes() if with_old else None
    if old is not None:
        out.write_bytes(old)
    caught = False
    for frames in (40_000, 80_000):  # ~13 MB, then ~26 MB of data
        p = _child(tmp_path, out, "normal", frames=frames, markers=20)
        deadline = time.monotonic() + 120
        while p.poll() is None and time.monotonic() < deadline:
            try:
                growing = any(q.stat().st_size > 0 for q in tmp_path.iterdir()
                              if q.name.endswith(".part"))
            except FileNotFoundError:  # renamed between listing and stat
                growing = False
            if growing:
                p.send_signal(signal.SIGKILL)
                caught = True
                break
            time.sleep(0.0005)
        p.communicate(timeout=120)
        if caught and p.returncode == -signal.SIGKILL:
            _assert_intact(tmp_path, out, old)
            break
        # The write won the race: then the output is complete and valid.
        assert p.returncode == 0
        assert mocapinterp.read(out).points.shape == (frames, 20, 3)
        old = out.read_bytes()
        caught = False
    assert caught, "the write finished every time before it could be killed"


# --------------------------------------------- valid samples bit for bit
def raw_data(path: Path, trial: mocapinterp.Trial) -> tuple[np.ndarray, np.ndarray]:
    """The raw stored words of the data section, undecoded: (F x M x 4, F x analog words)."""
    buf = Path(path).read_bytes()
    big = trial.format.processor == "mips"
    start = (struct.unpack_from(">H" if big else "<H", buf, 16)[0] - 1) * 512
    per_frame = struct.unpack_from(">H" if big else "<H", buf, 4)[0]
    F, M = trial.n_frames, trial.n_markers
    word = np.dtype("u4") if trial.format.storage == "float" else np.dtype("u2")
    W = 4 * M + per_frame
    words = np.frombuffer(buf, word, F * W, start).reshape(F, W)
    return words[:, :4 * M].reshape(F, M, 4), words[:, 4 * M:]


# Parameters that ``fill`` may have to change (the data section may move, and a
# damaged file's inconsistent counts, scale or labels are written consistently).
MAY_CHANGE = {"POINT:DATA_START", "POINT:FRAMES", "POINT:SCALE", "POINT:RATE", "POINT:UNITS",
              "POINT:LABELS", "POINT:USED", "ANALOG:RATE", "ANALOG:USED", "group POINT"}


def _check_fill_keeps_valid_samples(src: Path, tmp_path: Path, method="linear"):
    t = mocapinterp.read(src)
    out = tmp_path / f"filled_{src.name}"
    code, _, err = cli("fill", src, "-o", out, "--method", method)
    assert code == 0, err
    f = mocapinterp.read(out)
    assert f.points.shape == t.points.shape and f.format == t.format
    pin, ain = raw_data(src, t)
    pout, aout = raw_data(out, f)
    valid = ~t.missing
    assert np.array_equal(pin[valid], pout[valid]), "a valid sample's stored words changed"
    assert np.array_equal(ain, aout), "analog words changed"
    newly = t.missing & ~f.missing  # filled: stored with residual 0
    assert (f.residuals[newly] == 0).all()
    still = f.missing
    assert (f.residuals[still] == -1).all()
    diffs = t.parameters.differences(f.parameters)
    clean = not t.warnings
    allowed = {"POINT:DATA_START"} if clean else MAY_CHANGE
    assert {d.replace(" differs", "").replace(" only in second", "") for d in diffs} <= allowed
    return int(newly.sum())


@pytest.mark.parametrize("storage", ["int", "float"])
@pytest.mark.parametrize("processor", ["intel", "dec", "mips"])
def test_fill_keeps_valid_samples_bit_for_bit_generated(tmp_path, processor, storage):
    """The bundled trial re-encoded in each processor and storage, then filled."""
    src = tmp_path / f"sample_{processor}_{storage}.c3d"
    mocapinterp.write(mocapinterp.read(SAMPLE), src, processor=processor, storage=storage)
    assert _check_fill_keeps_valid_samples(src, tmp_path, "cr") == 12


BIT_FILES = ["Eb015pi.c3d", "Eb015pr.c3d", "Eb015vi.c3d", "Eb015vr.c3d", "Eb015si.c3d",
             "Eb015sr.c3d", "pc_int.c3d", "dec_real.c3d", "sgi_int.c3d", "gait-raw.c3d",
             "codamotion_gaitwands_19970212.c3d", "Walking_Hybrid_1_1.c3d", "BTS.c3d",
             "pyCGM2_lower_limb_CGM24_Walking01.c3d", "TESTDPI.c3d"]


@pytest.mark.corpus
@pytest.mark.parametrize("name", BIT_FILES)
def test_fill_keeps_valid_samples_bit_for_bit_corpus(tmp_path, name):
    src = corpus_dir() / name
    if not src.is_file():
        pytest.skip(f"corpus file {name} not found in {corpus_dir()}")
    newly = _check_fill_keeps_valid_samples(src, tmp_path)
    # pyCGM2's gaps are all in model outputs (left for the model to recompute) or in
    # points never visible
    assert newly == 0 if name.startswith("pyCGM2") else newly > 0


def test_outputs_get_the_usual_permissions(tmp_path):
    mask = os.umask(0)
    os.umask(mask)
    out = tmp_path / "o.c3d"
    mocapinterp.write(mocapinterp.read(SAMPLE), out)
    assert (out.stat().st_mode & 0o777) == (0o666 & ~mask)
