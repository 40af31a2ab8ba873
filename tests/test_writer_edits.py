"""The writer after a trial was edited in memory, and on the edges of the format.

A trial read from a file and then changed (markers dropped or reordered, analog
channels dropped or added, frames cut, residuals edited) must be written so that
every value and every parameter still describes what it sits beside; and the
writer must never put a regular file in place of a pipe or device.
"""

from __future__ import annotations

import os
import stat
import warnings

import numpy as np
import pytest

import mocapinterp
from mocapinterp import C3DError, Parameter, ParameterTree, Trial


def _trial(F: int = 40, M: int = 3, *, analog: np.ndarray | None = None, first_frame: int = 1,
           rate: float = 100.0, analog_rate: float = 0.0, seed: int = 0) -> Trial:
    rng = np.random.default_rng(seed)
    p = 200.0 + np.cumsum(rng.normal(size=(F, M, 3)), axis=0)
    res = np.ones((F, M))
    a = np.zeros((0, 0)) if analog is None else analog
    return Trial(p, res, [f"M{i}" for i in range(M)], rate, first_frame=first_frame, analog=a,
                 analog_labels=[f"A{i}" for i in range(a.shape[0])], analog_rate=analog_rate)


def _round(t: Trial, path, **kw) -> Trial:
    mocapinterp.write(t, path, overwrite=True, **kw)
    return mocapinterp.read(path)


# ------------------------------------------------------------------ special files
@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no named pipes on this system")
def test_a_pipe_is_never_read_nor_replaced(tmp_path, sample_path):
    pipe = tmp_path / "pipe.c3d"
    os.mkfifo(pipe)
    for read in (mocapinterp.read, mocapinterp.read_trc):
        with pytest.raises(C3DError, match="not a regular file"):
            read(pipe)  # opening it would block until a writer came
    t = mocapinterp.read(sample_path)
    with pytest.raises(C3DError, match="not a regular file .a named pipe.; refusing"):
        mocapinterp.write(t, pipe, overwrite=True)
    assert stat.S_ISFIFO(os.lstat(pipe).st_mode)
    with pytest.raises(C3DError, match="a folder"):
        mocapinterp.write(t, tmp_path, overwrite=True)


def test_a_symlinked_output_replaces_the_file_it_names(tmp_path, sample_path):
    target = tmp_path / "real.c3d"
    target.write_bytes(b"old")
    link = tmp_path / "link.c3d"
    link.symlink_to(target.name)
    t = mocapinterp.read(sample_path)
    mocapinterp.write(t, link, overwrite=True)
    assert link.is_symlink() and os.readlink(link) == "real.c3d"
    assert mocapinterp.read(target).n_frames == t.n_frames
    assert sorted(os.listdir(tmp_path)) == ["link.c3d", "real.c3d"]


# ------------------------------------------------------------------ frame ranges
@pytest.mark.parametrize(("frames", "first", "cut"), [
    (70_000, 5, 1000),    # a long trial cut short: its stale 32-bit range made 1,008 frames
    (70_000, 5, 70_000),  # written as it is
    (10, 70_000, 10),     # a first frame beyond the header's 16 bits
])
def test_the_frame_range_follows_the_frames(tmp_path, frames, first, cut):
    t = _trial(frames, 2, first_frame=first)
    r = _round(t, tmp_path / "a.c3d")
    r = r.replace(points=r.points[:cut], residuals=r.residuals[:cut], filled=r.filled[:cut],
                  camera_masks=r.camera_masks[:cut])
    back = _round(r, tmp_path / "b.c3d")
    assert (back.n_frames, back.first_frame, back.warnings) == (cut, first, [])
    np.testing.assert_allclose(back.points, t.points[:cut], rtol=1e-6)
    start = back.parameters.get("TRIAL", "ACTUAL_START_FIELD").value.astype(np.int64) & 0xFFFF
    end = back.parameters.get("TRIAL", "ACTUAL_END_FIELD").value.astype(np.int64) & 0xFFFF
    assert (start[0] + (start[1] << 16), end[0] + (end[1] << 16)) == (first, first + cut - 1)


# ------------------------------------------------------------------ numbers
def test_dec_floats_never_write_the_reserved_operand(tmp_path):
    a = np.array([[0.0, -0.0, -1e-39, 1e-39, -2.5, 3.0]])
    t = _trial(6, 1, analog=a, analog_rate=100.0)
    p = t.points.copy()
    p[1, 0, 0] = -0.0
    t = t.replace(points=p)
    back = _round(t, tmp_path / "dec.c3d", processor="dec", storage="float")
    assert not back.missing.any()
    np.testing.assert_array_equal(back.analog, [[0.0, 0.0, 0.0, 0.0, -2.5, 3.0]])
    assert back.points[1, 0, 0] == 0.0


def test_a_valid_sample_near_the_origin_stays_valid_as_integers(tmp_path):
    t = _trial(5, 2)
    p = t.points.copy()
    p[:, 1] = [[0.004, -0.005, 0.0], [0.0, 0.0, -0.006], [0.0, 0.0, 0.0], [400.0, 0, 0], [1, 1, 1]]
    back = _round(t.replace(points=p), tmp_path / "int.c3d", storage="int")
    assert not back.missing.any()
    step = back.format.scale
    assert step == pytest.approx(400 / 32000) and np.abs(back.points - p).max() <= step * 1.000001
    # the largest coordinate, with its sign, is the one moved a step off the origin
    np.testing.assert_allclose(back.points[:2, 1], [[0, -step, 0], [0, 0, -step]], atol=1e-9)


# ------------------------------------------------------------------ edited trials
def test_reordered_markers_keep_their_own_residuals_and_masks(tmp_path, sample_path):
    t = mocapinterp.read(sample_path)
    perm = np.arange(t.n_markers)[::-1]
    masks = (np.arange(t.n_markers, dtype=np.uint8) * 3)[None, :].repeat(t.n_frames, 0)
    t = _round(t.replace(camera_masks=np.where(t.missing, 0, masks).astype(np.uint8)),
               tmp_path / "m.c3d")
    r = t.replace(points=t.points[:, perm], residuals=t.residuals[:, perm],
                  camera_masks=t.camera_masks[:, perm], labels=[t.labels[i] for i in perm])
    back = _round(r, tmp_path / "r.c3d")
    np.testing.assert_array_equal(back.residuals, r.residuals)
    np.testing.assert_array_equal(back.camera_masks, r.camera_masks)
    # an edit of the residuals alone is written too
    step = t.format.scale
    edited = t.replace(residuals=np.where(t.missing, -1.0, 6 * step))
    back = _round(edited, tmp_path / "e.c3d")
    np.testing.assert_allclose(back.residuals[~t.missing], 6 * step)


def test_dropped_markers_take_their_descriptions_along(tmp_path, sample_path):
    t = mocapinterp.read(sample_path)
    desc = t.parameters.strings("POINT", "DESCRIPTIONS")
    keep = [2, 0, 5]
    r = t.replace(points=t.points[:, keep], residuals=t.residuals[:, keep],
                  filled=t.filled[:, keep], camera_masks=t.camera_masks[:, keep],
                  labels=[t.labels[i] for i in keep])
    back = _round(r, tmp_path / "d.c3d")
    assert back.labels == r.labels
    assert back.parameters.strings("POINT", "DESCRIPTIONS") == [desc[i] for i in keep]
    np.testing.assert_array_equal(back.residuals, r.residuals)


def _analog_edit(t: Trial, keep: list[int], extra: np.ndarray | None = None) -> Trial:
    a = t.analog[keep]
    labels = [t.analog_labels[i] for i in keep]
    if extra is not None:
        a = np.vstack([a, extra])
        labels = labels + ["EMG"]
    return t.replace(analog=a, analog_labels=labels)


def test_dropped_analog_channels_keep_their_scales_units_and_plates(tmp_path, sample_path):
    t = mocapinterp.read(sample_path)  # an integer file with two force plates
    keep = [i for i in range(t.n_analog) if i != 3]  # MX1 out
    units = t.parameters.strings("ANALOG", "UNITS")
    before = t.parameters.get("FORCE_PLATFORM", "CHANNEL").value.astype(int)
    back = _round(_analog_edit(t, keep), tmp_path / "a.c3d")
    np.testing.assert_array_equal(back.analog, t.analog[keep])  # the same words: exact
    assert back.parameters.strings("ANALOG", "UNITS")[:len(keep)] == [units[i] for i in keep]
    after = back.parameters.get("FORCE_PLATFORM", "CHANNEL").value.astype(int)
    expected = np.array([keep.index(c - 1) + 1 if c - 1 in keep else 0 for c in before])
    np.testing.assert_array_equal(after, expected)


@pytest.mark.parametrize(("what", "factor"), [("added channel in volts", None),
                                              ("values beyond the stored range", 40.0)])
def test_changed_analog_in_an_integer_file_is_never_clipped(tmp_path, sample_path, what,
                                                            factor):
    t = mocapinterp.read(sample_path)
    if factor is None:
        emg = 0.002 * np.sin(np.arange(t.analog.shape[1]) / 7.0)
        r = _analog_edit(t, list(range(t.n_analog)), emg)
    else:
        r = t.replace(analog=t.analog * factor)
    back = _round(r, tmp_path / "c.c3d")
    assert back.format.storage == "int"
    err = np.abs(back.analog - r.analog).max(axis=1)
    gen = t.parameters.get("ANALOG", "GEN_SCALE").scalar()
    stored = np.abs(t.parameters.get("ANALOG", "SCALE").value[:t.n_analog]) * gen
    if factor is None:  # the old channels keep their steps, the new one gets its own
        step = np.append(stored, np.abs(r.analog[-1]).max() / 32000.0)
    else:  # a channel that outgrew its range gets a step of its peak / 32,000
        step = np.where(np.abs(r.analog).max(axis=1) > 32767 * stored,
                        np.abs(r.analog).max(axis=1) / 32000.0, stored)
    assert (err <= 0.5 * step * (1 + 1e-5)).all(), what


@pytest.mark.parametrize(("fmt", "gen"), [("SIGNED", 1.0), ("UNSIGNED", 1.0),
                                          ("SIGNED", -1.0)])  # Dance.c3d's GEN_SCALE
def test_float_analog_to_integers_keeps_its_sign_and_range(tmp_path, fmt, gen):
    a = np.array([[0.0, 1.0, 32767.0, 32768.0, 40000.0, 65535.0, -3.0, -32768.0]])
    t = _trial(8, 1, analog=a, analog_rate=100.0)
    tree = ParameterTree()
    tree.set("ANALOG", Parameter.from_strings("FORMAT", [fmt]))
    tree.set("ANALOG", Parameter.from_numbers("GEN_SCALE", np.float32(gen), 4))
    t = _round(t.replace(parameters=tree), tmp_path / "f.c3d", storage="float")
    out = tmp_path / "i.c3d"
    back = _round(t, out, storage="int")
    step = 65535.0 / 32000.0  # new scales: the words do not fit 16 bits either way
    np.testing.assert_allclose(back.analog, a, atol=0.5 * step * (1 + 1e-5))
    ezc3d = pytest.importorskip("ezc3d")  # another reader takes the words the same way
    np.testing.assert_allclose(ezc3d.c3d(str(out))["data"]["analogs"][0], back.analog,
                               rtol=1e-6)
    whole = np.array([[0.0, 1.0, 2.0, -3.0, 300.0]])  # whole words that fit: kept exactly
    t2 = _round(_trial(5, 1, analog=whole, analog_rate=100.0), tmp_path / "w.c3d",
                storage="float")
    np.testing.assert_array_equal(_round(t2, tmp_path / "wi.c3d", storage="int").analog, whole)


@pytest.mark.parametrize("storage", ["int", "float"])
def test_more_than_255_analog_channels(tmp_path, storage):
    rng = np.random.default_rng(1)
    a = rng.normal(size=(300, 20)) * np.linspace(0.001, 100, 300)[:, None]
    t = _trial(10, 2, analog=a, analog_rate=200.0)
    back = _round(t, tmp_path / "a.c3d", storage=storage)
    assert back.n_analog == 300 and back.analog_labels == t.analog_labels
    tol = np.abs(a).max(axis=1, keepdims=True) / 64000 * (1 + 1e-5) if storage == "int" else \
        np.abs(a) * 1e-7
    assert (np.abs(back.analog - a) <= tol).all()
    assert back.parameters.get("ANALOG", "SCALE2") is not None


# ------------------------------------------------------------------ labels
def test_labels_beyond_latin1_survive_and_other_readers_agree(tmp_path):
    t = _trial(4, 4).replace(labels=["Größe", "标记", "角度", "Ω"])
    out = tmp_path / "u.c3d"
    back = _round(t, out)
    assert back.labels == ["Größe", "标记", "角度", "Ω"]
    ezc3d = pytest.importorskip("ezc3d")
    assert ezc3d.c3d(str(out))["parameters"]["POINT"]["LABELS"]["value"][1:] == \
        ["标记", "角度", "Ω"]


def test_many_long_labels_are_split_over_records(tmp_path):
    labels = [f"{i:03d}" + "x" * 197 for i in range(200)]  # 40,000 bytes: > one record
    back = _round(_trial(3, 200).replace(labels=labels), tmp_path / "l.c3d")
    assert back.labels == labels


def test_a_trial_without_markers_still_lists_its_labels(tmp_path):
    t = _trial(5, 0, analog=np.ones((2, 10)), analog_rate=200.0)
    out = tmp_path / "z.c3d"
    back = _round(t, out)
    assert back.parameters.get("POINT", "LABELS") is not None and back.labels == []
    c3d = pytest.importorskip("c3d")
    with open(out, "rb") as fh, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert list(c3d.Reader(fh).point_labels) == []


# ------------------------------------------------------------------ rates
@pytest.mark.parametrize("rate", [39.97772979736328, 30.010005950927734, 29.97, 59.94])
def test_the_stored_analog_rate_is_a_whole_multiple_for_other_readers(tmp_path, rate):
    ratio = 6
    t = _trial(12, 2, analog=np.arange(72.0)[None] * 0.5, rate=rate, analog_rate=rate * ratio)
    out = tmp_path / "r.c3d"
    back = _round(t, out, storage="float")
    a32 = back.parameters.get("ANALOG", "RATE").scalar()
    p32 = back.parameters.get("POINT", "RATE").scalar()
    assert a32 / p32 >= ratio and back.analog.shape == (1, 72)
    ezc3d = pytest.importorskip("ezc3d")
    e = ezc3d.c3d(str(out))
    np.testing.assert_allclose(e["data"]["analogs"][0, 0], t.analog[0], rtol=1e-6)


def test_an_analog_rate_beyond_float32_is_refused(tmp_path):
    t = _trial(2, 1, analog=np.ones((1, 4)), rate=3e38, analog_rate=6e38)
    with pytest.raises(C3DError, match="analog rate 6e.38 Hz: not a rate"):
        mocapinterp.write(t, tmp_path / "x.c3d")


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"overwrite": "no"}, ValueError, "overwrite must be True or False, got 'no'"),
    ({"overwrite": 1}, ValueError, "overwrite must be True or False"),
    ({"durable": None}, ValueError, "durable must be True or False"),
    ({"processor": ""}, ValueError, "unknown processor ''"),
    ({"storage": "double"}, ValueError, "unknown storage 'double'"),
])
@pytest.mark.parametrize("suffix", [".c3d", ".trc"])
def test_write_checks_its_arguments_first(tmp_path, kwargs, error, match, suffix):
    t = _trial(3, 1)
    out = tmp_path / f"x{suffix}"
    out.write_bytes(b"kept")
    if suffix == ".trc" and ("processor" in kwargs or "storage" in kwargs):
        match = "processor and storage are for C3D files"
    with pytest.raises(error, match=match):
        mocapinterp.write(t, out, **kwargs)
    assert out.read_bytes() == b"kept"
    with pytest.raises(TypeError, match="trial must be a mocapinterp.Trial"):
        mocapinterp.write(None, tmp_path / f"y{suffix}")
    mocapinterp.write(t, out, overwrite=np.True_)  # numpy's booleans are booleans


@pytest.mark.parametrize("suffix", [".c3d", ".trc"])
def test_a_missing_folder_is_said_once(tmp_path, suffix):
    out = tmp_path / "nowhere" / f"x{suffix}"
    with pytest.raises(C3DError) as err:
        mocapinterp.write(_trial(3, 1), out)
    assert str(err.value) == f"{out}: cannot write: folder {out.parent} does not exist"


# ---------------------------------------------- the session's own diff, reviewed (28th)
@pytest.mark.parametrize("latin1", [False, True])
def test_text_comes_back_in_the_encoding_it_was_read_in(tmp_path, latin1):
    tree = ParameterTree()
    tree.latin1 = latin1  # as read from a file whose text is Latin-1 (or UTF-8)
    tree.set("POINT", Parameter.from_strings("DESCRIPTIONS", ["Größe", "µV", "°"]))
    t = _trial(4, 3).replace(labels=["Größe", "µV", "°"], parameters=tree)
    first, second = tmp_path / "1.c3d", tmp_path / "2.c3d"
    back = _round(t, first)
    assert back.labels == t.labels and back.parameters.latin1 == latin1
    assert (b"Gr\xf6\xdfe" in first.read_bytes()) == latin1
    assert ("Größe".encode() in first.read_bytes()) == (not latin1)
    mocapinterp.write(back, second)
    assert second.read_bytes() == first.read_bytes()


def test_a_channel_of_a_shared_label_keeps_its_own_scale_when_another_is_dropped(tmp_path):
    t = _trial(20, 1, analog=np.vstack([np.linspace(-1000.0, 1000.0, 40),  # a force
                                        np.linspace(-0.6, 0.7, 40)]), analog_rate=200.0)
    t = t.replace(analog_labels=["EMG", "EMG"])
    t = _round(t, tmp_path / "i.c3d", storage="int")
    r = t.replace(analog=t.analog[1:].copy(), analog_labels=["EMG"])  # the second kept
    back = _round(r, tmp_path / "d.c3d")
    assert np.abs(back.analog - r.analog).max() <= 0.7 / 32000 * (1 + 1e-5)


def test_an_edited_float_channel_leaves_the_others_bit_for_bit(tmp_path, sample_path):
    t = _round(mocapinterp.read(sample_path), tmp_path / "f.c3d", storage="float")
    a = t.analog.copy()
    a[0] *= 1.5
    back = _round(t.replace(analog=a), tmp_path / "e.c3d")
    np.testing.assert_array_equal(back.analog[1:], t.analog[1:])
    np.testing.assert_allclose(back.analog[0], a[0], rtol=1e-6)
    assert len(back.parameters.get("ANALOG", "SCALE").value) == \
        len(t.parameters.get("ANALOG", "SCALE").value)  # entries past USED stay


def test_a_sample_half_a_step_from_the_origin_on_every_axis_stays_valid(tmp_path):
    t = _trial(4, 2)
    p = t.points.copy()
    p[3, 0] = [400.0, 0, 0]
    step = float(np.float32(400 / 32000))  # the step the writer takes: exact halves
    p[:3, 1] = [[0.5 * step] * 3, [-0.5 * step, 0.5 * step, -0.5 * step], [0.49 * step] * 3]
    back = _round(t.replace(points=p), tmp_path / "h.c3d", storage="int")
    assert not back.missing.any()
