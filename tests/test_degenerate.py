"""Degenerate but valid trials, through read, write, fill, resample, gaps and info.

Each trial is built with :class:`mocapinterp.Trial`, written with
:func:`mocapinterp.write` into a temporary folder (in several encodings) and read
back; then every command is run on the file, through the library and through
``mocapinterp.cli.main``, and the exact outcome is asserted. The trajectories are
straight lines with whole-number coordinates, so every encoding stores them
exactly and every sensible filler reproduces them.
"""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest

import mocapinterp
from mocapinterp import C3DFormat, Trial
from mocapinterp.cli import main
from mocapinterp.resample import resample

ENCODINGS = [("intel", "float"), ("intel", "int"), ("dec", "int"), ("dec", "float"),
             ("mips", "float"), ("mips", "int")]
FAST = [("intel", "float"), ("dec", "int")]  # for the heavier checks


def line(frames: int, markers: int) -> np.ndarray:
    """Marker k moves on a straight line with whole-number coordinates."""
    t = np.arange(frames, dtype=float)[:, None]
    k = np.arange(markers, dtype=float)[None, :]
    return np.stack([10 + t + 0 * k, 5 + 2 * t + 7 * k, 7 + 3 * t - 2 * k], axis=-1)


def make(points: np.ndarray, processor="intel", storage="float", rate=100.0, **kw) -> Trial:
    res = np.where(np.isnan(points).any(axis=2), -1.0, 1.0)
    return Trial(points, res, [f"M{k}" for k in range(points.shape[1])], rate=rate,
                 format=C3DFormat(processor, storage, 1.0), **kw)


def roundtrip(tmp_path, trial: Trial, name="t.c3d") -> tuple[Trial, str]:
    path = str(tmp_path / name)
    mocapinterp.write(trial, path)
    back = mocapinterp.read(path)
    assert back.warnings == []
    return back, path


def run(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def gap_rows(capsys, path) -> list[dict]:
    code, out, err = run(capsys, "gaps", path, "--json")
    assert code == 0 and err == ""
    return json.loads(out)


def info(capsys, path) -> dict:
    code, out, err = run(capsys, "info", path, "--json")
    assert code == 0 and err == ""
    return json.loads(out)


def assert_same_valid(a: Trial, b: Trial) -> None:
    """Samples valid in ``a`` are identical in ``b``."""
    ok = ~a.missing
    assert np.array_equal(a.points[ok], b.points[ok])


# ------------------------------------------------------------------- zero markers
@pytest.mark.parametrize("enc", ENCODINGS)
def test_zero_markers(tmp_path, capsys, enc):
    analog = np.tile(np.arange(20.0), (2, 1))  # 2 channels, 2 samples per frame
    t = make(np.zeros((10, 0, 3)), *enc, analog=analog, analog_labels=["F1", "F2"],
             analog_rate=200.0)
    back, path = roundtrip(tmp_path, t)
    assert back.points.shape == (10, 0, 3) and back.labels == []
    assert back.analog_labels == ["F1", "F2"] and back.analog_rate == 200.0
    np.testing.assert_allclose(back.analog, analog, atol=1e-3)
    i = info(capsys, path)
    assert (i["markers"], i["frames"], i["gaps"], i["missing_samples"]) == (0, 10, 0, 0)
    assert gap_rows(capsys, path) == []
    out, report = mocapinterp.fill(back, "cr")
    assert report == [] and out.points.shape == (10, 0, 3)
    code, text, err = run(capsys, "fill", path, "-o", tmp_path / "f.c3d", "--method", "cr")
    assert (code, err) == (0, "") and "filled 0 of 0 gaps" in text
    assert mocapinterp.read(tmp_path / "f.c3d").points.shape == (10, 0, 3)
    r = resample(back, frames=19)
    assert r.points.shape == (19, 0, 3) and r.rate == pytest.approx(200.0)
    code, text, err = run(capsys, "resample", path, "-o", tmp_path / "r.c3d", "--frames", 19)
    assert code == 0, err
    assert mocapinterp.read(tmp_path / "r.c3d").points.shape == (19, 0, 3)


@pytest.mark.parametrize("markers", [0, 3])
def test_zero_frames(tmp_path, capsys, markers):
    t = make(np.zeros((0, markers, 3)))
    back, path = roundtrip(tmp_path, t)
    assert back.points.shape == (0, markers, 3) and back.labels == t.labels
    i = info(capsys, path)
    assert (i["frames"], i["markers"], i["gaps"]) == (0, markers, 0)
    assert gap_rows(capsys, path) == []
    code, text, err = run(capsys, "fill", path, "-o", tmp_path / "f.c3d")
    assert code == 0 and "filled 0 of 0 gaps" in text
    assert mocapinterp.read(tmp_path / "f.c3d").points.shape == (0, markers, 3)
    code, text, err = run(capsys, "resample", path, "-o", tmp_path / "r.c3d", "--frames", 3)
    assert code == 2 and err == f"error: {path}: cannot resample a trial of 0 frame(s)\n"


# ------------------------------------------------------------------- one frame
@pytest.mark.parametrize("enc", ENCODINGS)
def test_one_frame(tmp_path, capsys, enc):
    p = line(1, 2)
    p[0, 1] = np.nan  # marker M1 is missing in the only frame: never visible
    back, path = roundtrip(tmp_path, make(p, *enc))
    assert back.points.shape == (1, 2, 3)
    assert np.array_equal(back.points[0, 0], [10.0, 5.0, 7.0])
    assert back.missing.tolist() == [[False, True]]
    i = info(capsys, path)
    assert (i["frames"], i["markers"], i["gaps"], i["never_visible"]) == (1, 2, 1, ["M1"])
    rows = gap_rows(capsys, path)
    assert [(r["marker"], r["start"], r["stop"], r["kind"]) for r in rows] == \
        [("M1", 0, 1, "never")]
    out, report = mocapinterp.fill(back, "cr")
    assert [(r.marker, r.filled, r.reason) for r in report] == \
        [("M1", False, "marker is never visible")]
    assert_same_valid(back, out)
    with pytest.raises(ValueError, match="cannot resample a trial of 1 frame"):
        resample(back, frames=5)
    code, text, err = run(capsys, "resample", path, "-o", tmp_path / "r.c3d", "--frames", 5)
    assert code == 2 and text == ""
    assert err.startswith("error: ") and "1 frame" in err and err.count("\n") == 1
    assert not (tmp_path / "r.c3d").exists()


# ------------------------------------------------------------- never visible
@pytest.mark.parametrize("enc", FAST)
def test_a_marker_that_is_never_visible(tmp_path, capsys, enc):
    p = line(30, 3)
    p[:, 1] = np.nan
    p[10:13, 2] = np.nan
    back, path = roundtrip(tmp_path, make(p, *enc))
    assert np.isnan(back.points[:, 1]).all() and (back.residuals[:, 1] == -1).all()
    i = info(capsys, path)
    assert (i["gaps"], i["interior_gaps"], i["never_visible"], i["missing_samples"]) == \
        (2, 1, ["M1"], 33)
    for method in mocapinterp.available_methods():
        out, report = mocapinterp.fill(back, method)
        by = {(r.marker, r.start): r for r in report}
        assert not by[("M1", 0)].filled and by[("M1", 0)].reason == "marker is never visible"
        assert np.isnan(out.points[:, 1]).all() and not out.filled[:, 1].any()
        assert_same_valid(back, out)
    code, text, err = run(capsys, "fill", path, "-o", tmp_path / "f.c3d", "--method", "linear")
    assert code == 0 and "filled 1 of 2 gaps (3 samples" in text
    assert "left M1 1..30 (30 frames): marker is never visible" in text
    f = mocapinterp.read(tmp_path / "f.c3d")
    assert np.array_equal(f.points[10:13, 2], line(30, 3)[10:13, 2])
    assert np.isnan(f.points[:, 1]).all()
    r = resample(back, frames=59)
    assert np.isnan(r.points[:, 1]).all() and not np.isnan(r.points[:, 0]).any()


# ------------------------------------------------------ every sample missing
def test_every_sample_missing_generated(tmp_path, capsys):
    p = np.full((12, 4, 3), np.nan)
    back, path = roundtrip(tmp_path, make(p, "intel", "int"))
    assert back.missing.all() and (back.residuals == -1).all()
    i = info(capsys, path)
    assert (i["missing_samples"], i["gaps"], i["interior_gaps"], i["longest_gap"]) == \
        (48, 4, 0, 12)
    assert i["never_visible"] == ["M0", "M1", "M2", "M3"]
    out, report = mocapinterp.fill(back, "auto")
    assert [r.reason for r in report] == ["marker is never visible"] * 4
    assert out.missing.all() and not out.filled.any()
    r = resample(back, frames=23)
    assert r.points.shape == (23, 4, 3) and r.missing.all()
    code, text, err = run(capsys, "fill", path, "-o", tmp_path / "f.c3d")
    assert code == 0 and "filled 0 of 4 gaps (0 samples" in text
    assert mocapinterp.read(tmp_path / "f.c3d").missing.all()


def test_every_sample_missing_golf(tmp_path, capsys):
    from conftest import corpus_file

    path = corpus_file("golf.c3d")
    t = mocapinterp.read(path)
    assert t.points.shape == (137, 21, 3) and t.missing.all() and t.rate == 200.0
    i = info(capsys, path)
    assert (i["missing_samples"], i["gaps"], i["interior_gaps"]) == (137 * 21, 21, 0)
    assert len(i["never_visible"]) == 21
    code, text, err = run(capsys, "fill", path, "-o", tmp_path / "g.c3d", "--method", "cr")
    assert code == 0 and "filled 0 of 21 gaps (0 samples" in text
    g = mocapinterp.read(tmp_path / "g.c3d")
    assert g.missing.all() and g.labels == t.labels
    code, text, err = run(capsys, "resample", path, "-o", tmp_path / "r.c3d", "--frames", 273)
    assert code == 0, err
    assert mocapinterp.read(tmp_path / "r.c3d").missing.all()


# ---------------------------------------------------------- gaps at both ends
@pytest.mark.parametrize("enc", FAST)
def test_gaps_at_both_ends(tmp_path, capsys, enc):
    p = line(40, 4)
    p[:5, 0] = np.nan
    p[33:, 0] = np.nan
    back, path = roundtrip(tmp_path, make(p, *enc))
    rows = gap_rows(capsys, path)
    assert [(r["start"], r["stop"], r["kind"]) for r in rows] == \
        [(0, 5, "leading"), (33, 40, "trailing")]
    i = info(capsys, path)
    assert (i["leading_gaps"], i["trailing_gaps"], i["interior_gaps"]) == (1, 1, 0)
    out, report = mocapinterp.fill(back, "cr")
    assert [r.filled for r in report] == [False, False]
    assert report[0].reason.startswith("leading gap: not extrapolated")
    assert report[1].reason.startswith("trailing gap: not extrapolated")
    assert np.isnan(out.points[:5, 0]).all() and np.isnan(out.points[33:, 0]).all()
    with pytest.raises(ValueError, match="cannot extrapolate"):
        mocapinterp.fill(back, "cr", extrapolate=True)
    # A multi-marker method extrapolates from the other markers (parallel lines: exactly).
    out, report = mocapinterp.fill(back, "pattern", extrapolate=True)
    assert [r.filled for r in report] == [True, True]
    np.testing.assert_allclose(out.points[:, 0], line(40, 4)[:, 0], atol=1e-6)
    assert out.filled[:5, 0].all() and out.filled[33:, 0].all() and out.filled.sum() == 12
    r = resample(back, frames=79)
    assert np.isnan(r.points[:9, 0]).all() and np.isnan(r.points[-13:, 0]).all()
    assert not np.isnan(r.points[10:-14, 0]).any()


# -------------------------------------------------------------- one-sample gap
@pytest.mark.parametrize("enc", ENCODINGS)
def test_a_gap_of_one_sample(tmp_path, capsys, enc):
    p = line(20, 2)
    p[9, 1] = np.nan
    back, path = roundtrip(tmp_path, make(p, *enc))
    rows = gap_rows(capsys, path)
    assert [(r["marker"], r["start"], r["stop"], r["length"], r["kind"]) for r in rows] == \
        [("M1", 9, 10, 1, "interior")]
    for method in mocapinterp.available_methods():
        out, report = mocapinterp.fill(back, method)
        assert_same_valid(back, out)
        if method in ("rigid", "lpca", "lpred"):  # need three donors; there is one
            assert not report[0].filled and "donor" in report[0].reason
            continue
        assert report[0].filled, (method, report[0].reason)
        np.testing.assert_allclose(out.points[9, 1], line(20, 2)[9, 1], atol=1e-6,
                                   err_msg=method)
    code, text, err = run(capsys, "fill", path, "-o", tmp_path / "f.c3d", "--method", "cr")
    assert code == 0 and "filled 1 of 1 gaps (1 samples" in text
    f = mocapinterp.read(tmp_path / "f.c3d")
    assert np.array_equal(f.points, line(20, 2)) and f.residuals[9, 1] == 0.0
    r = resample(back, frames=39)  # the gap stays missing in the resampled trial
    assert np.isnan(r.points[18, 1]).all() and not np.isnan(r.points[:, 0]).any()


# ------------------------------------------------- two gaps one sample apart
SINGLE_NEEDS_TWO = ("akima", "bp", "cmp", "cmp-published", "cr", "gcv", "pchip", "spline")


@pytest.mark.parametrize("enc", FAST)
def test_two_gaps_one_sample_apart(tmp_path, capsys, enc):
    p = line(20, 3)
    p[[4, 6], 2] = np.nan  # frame 5 alone between two one-sample gaps
    back, path = roundtrip(tmp_path, make(p, *enc))
    rows = gap_rows(capsys, path)
    assert [(r["start"], r["stop"], r["kind"]) for r in rows] == \
        [(4, 5, "interior"), (6, 7, "interior")]
    for method in SINGLE_NEEDS_TWO:
        out, report = mocapinterp.fill(back, method)
        assert [(r.filled, r.reason) for r in report] == [
            (False, "needs 2 valid samples after the gap, has 1"),
            (False, "needs 2 valid samples before the gap, has 1")], method
        assert np.isnan(out.points[[4, 6], 2]).all()
    for method in ("linear", "pattern", "pca", "auto"):
        out, report = mocapinterp.fill(back, method)
        assert [r.filled for r in report] == [True, True], method
        np.testing.assert_allclose(out.points[:, 2], line(20, 3)[:, 2], atol=1e-6,
                                   err_msg=method)
        assert out.filled[:, 2].tolist() == [k in (4, 6) for k in range(20)]
    code, text, err = run(capsys, "fill", path, "-o", tmp_path / "f.c3d", "--method", "linear")
    assert code == 0 and "filled 2 of 2 gaps (2 samples" in text


def test_hermite_two_gaps_one_sample_apart_reproduces_a_line():
    p = line(20, 3)
    p[[4, 6], 2] = np.nan
    out, report = mocapinterp.fill(make(p), "hermite")
    assert all(r.filled for r in report)
    np.testing.assert_allclose(out.points[:, 2], line(20, 3)[:, 2], atol=1e-6)


# -------------------------------------------- NaN coordinates, valid residual
def _float_words(path, processor):
    """Data-section words of a float file we wrote (header word 9 = data start block)."""
    raw = bytearray(open(path, "rb").read())
    fmt = ">H" if processor == "mips" else "<H"
    start = (struct.unpack_from(fmt, raw, 16)[0] - 1) * 512
    return raw, start


@pytest.mark.parametrize("processor", ["intel", "mips"])
def test_nan_coordinates_with_a_valid_residual(tmp_path, capsys, processor):
    """A float file may store NaN coordinates with residual >= 0: still missing."""
    p = line(15, 2)
    back, path = roundtrip(tmp_path, make(p, processor, "float"))
    raw, start = _float_words(path, processor)
    f4 = ">f" if processor == "mips" else "<f"
    # frame 7, marker 0: x = NaN; frame 8, marker 0: x, y, z = NaN; residual words stay 1.0
    at7 = start + (7 * 2 + 0) * 16
    at8 = start + (8 * 2 + 0) * 16
    struct.pack_into(f4, raw, at7, float("nan"))
    struct.pack_into(f4[0] + "fff", raw, at8, *(float("nan"),) * 3)
    assert struct.unpack_from(f4, raw, at7 + 12)[0] == 1.0
    nan_path = tmp_path / "nan.c3d"
    nan_path.write_bytes(bytes(raw))
    t = mocapinterp.read(nan_path)
    assert t.missing[:, 0].tolist() == [k in (7, 8) for k in range(15)]
    assert np.isnan(t.points[7:9, 0]).all() and (t.residuals[7:9, 0] == -1).all()
    rows = gap_rows(capsys, nan_path)
    assert [(r["marker"], r["start"], r["stop"]) for r in rows] == [("M0", 7, 9)]
    code, text, err = run(capsys, "fill", nan_path, "-o", tmp_path / "f.c3d", "--method",
                          "linear")
    assert code == 0 and "filled 1 of 1 gaps (2 samples" in text
    f = mocapinterp.read(tmp_path / "f.c3d")
    np.testing.assert_allclose(f.points, line(15, 2), rtol=1e-6)  # filled: float32 in the file
    assert_same_valid(t, f)
    assert (f.residuals[7:9, 0] == 0).all()
    # A Trial built with NaN and a non-negative residual is written as missing.
    q = line(15, 2)
    q[3, 1] = np.nan
    t2 = Trial(q, np.ones((15, 2)), ["A", "B"], rate=50.0,
               format=C3DFormat(processor, "float", 1.0))
    mocapinterp.write(t2, tmp_path / "t2.c3d")
    b2 = mocapinterp.read(tmp_path / "t2.c3d")
    assert b2.missing.sum() == 1 and b2.residuals[3, 1] == -1.0


# ----------------------------------------------------- a trial that starts late
@pytest.mark.parametrize("first", [65000, 65535])
def test_a_trial_starting_near_the_16_bit_frame_limit(tmp_path, capsys, first):
    """first frame + frames - 1 > 65535: the header saturates, POINT:FRAMES holds the count."""
    p = line(1000, 2)
    p[500:510, 1] = np.nan
    t = make(p, "intel", "int", first_frame=first)
    path = tmp_path / "late.c3d"
    mocapinterp.write(t, path)
    back = mocapinterp.read(path)
    assert back.points.shape == (1000, 2, 3) and back.first_frame == first
    assert np.array_equal(back.points[~back.missing], p[~np.isnan(p).any(2)])
    assert back.warnings == []
    rows = gap_rows(capsys, path)
    assert [(r["start"], r["stop"], r["start_frame"]) for r in rows] == [(500, 510, first + 500)]
