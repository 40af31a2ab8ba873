"""read -> write -> read returns the same trial, for every file and encoding."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mocapinterp
from conftest import corpus_dir
from mocapinterp import Trial

ENCODINGS = [(p, s) for p in ("intel", "dec", "mips") for s in ("int", "float")]
# Parameters the writer must set to describe the data it writes.
DERIVED = {"POINT:DATA_START", "POINT:FRAMES", "POINT:RATE", "POINT:SCALE", "POINT:USED",
           "ANALOG:RATE", "ANALOG:USED", "POINT:UNITS", "POINT:LABELS", "ANALOG:LABELS",
           "ANALOG:SCALE", "ANALOG:OFFSET", "ANALOG:GEN_SCALE", "ANALOG:UNITS", "ANALOG:FORMAT"}


def _readable_corpus():
    d = corpus_dir()
    if not d.is_dir():
        return []
    out = []
    for p in sorted(d.iterdir()):
        if p.suffix.lower() != ".c3d":
            continue
        try:
            mocapinterp.read(p)
        except mocapinterp.C3DError:
            continue
        out.append(p.name)
    return out


def assert_same(t: Trial, u: Trial, *, exact: bool, params: bool = True) -> None:
    np.testing.assert_array_equal(u.missing, t.missing)
    ok = ~t.missing
    if exact:
        np.testing.assert_array_equal(u.points[ok], t.points[ok])
        np.testing.assert_array_equal(u.analog, t.analog)
    else:
        tol = 0.5 * max(t.format.scale, u.format.scale)
        np.testing.assert_allclose(u.points[ok], t.points[ok], rtol=2e-7, atol=tol)
    np.testing.assert_array_equal(u.residuals < 0, t.residuals < 0)
    np.testing.assert_array_equal(u.filled, t.filled)
    assert u.labels == t.labels and u.analog_labels == t.analog_labels
    assert u.rate == pytest.approx(t.rate) and u.first_frame == t.first_frame
    if params:
        # the writer may add the groups a valid file needs (phasespace_sample has none)
        diffs = [d for d in t.parameters.differences(u.parameters)
                 if d.split(" ")[0] not in DERIVED
                 and d not in ("group POINT only in second", "group ANALOG only in second")]
        assert diffs == []


@pytest.mark.corpus
@pytest.mark.parametrize("name", _readable_corpus() or ["(corpus absent)"])
def test_corpus_round_trip_same_encoding(name, tmp_path):
    if name == "(corpus absent)":
        pytest.skip(f"corpus not found in {corpus_dir()} (set MOCAPINTERP_CORPUS)")
    t = mocapinterp.read(corpus_dir() / name)
    out = tmp_path / "out.c3d"
    mocapinterp.write(t, out)
    u = mocapinterp.read(out)
    assert_same(t, u, exact=True)
    np.testing.assert_array_equal(u.residuals, t.residuals)
    # and a second pass changes nothing at all
    mocapinterp.write(u, tmp_path / "again.c3d")
    assert (tmp_path / "again.c3d").read_bytes() == out.read_bytes()


@pytest.mark.parametrize("processor,storage", ENCODINGS)
def test_sample_round_trip_every_encoding(sample, tmp_path, processor, storage):
    out = tmp_path / "out.c3d"
    mocapinterp.write(sample, out, processor=processor, storage=storage)
    u = mocapinterp.read(out)
    assert (u.format.processor, u.format.storage) == (processor, storage)
    assert_same(sample, u, exact=storage == "int")
    # and back into the source encoding: identical to the source values
    back = tmp_path / "back.c3d"
    mocapinterp.write(u, back, processor="intel", storage="int")
    v = mocapinterp.read(back)
    np.testing.assert_array_equal(v.points[~v.missing], sample.points[~sample.missing])
    np.testing.assert_array_equal(v.analog, sample.analog)


def test_filled_samples_get_residual_zero(sample, tmp_path):
    filled, report = mocapinterp.fill(sample, "cr")
    assert any(r.filled for r in report)
    out = tmp_path / "filled.c3d"
    mocapinterp.write(filled, out)
    u = mocapinterp.read(out)
    newly = filled.filled & ~sample.filled
    assert newly.sum() == 12  # PV2's interior gap of 12 frames; edges are left alone
    assert (u.residuals[newly] == 0).all()
    assert (u.residuals[u.missing] == -1).all()
    np.testing.assert_array_equal(u.points[~sample.missing], sample.points[~sample.missing])


def test_write_refuses_overwrite(sample, tmp_path):
    out = tmp_path / "out.c3d"
    mocapinterp.write(sample, out)
    before = out.read_bytes()
    with pytest.raises(mocapinterp.C3DError, match="exists"):
        mocapinterp.write(sample, out)
    assert out.read_bytes() == before
    mocapinterp.write(sample, out, overwrite=True)


def test_long_trial_beyond_65535_frames(tmp_path):
    n = 70_000
    rng = np.random.default_rng(1)
    pts = np.cumsum(rng.normal(size=(n, 2, 3)), axis=0)
    pts[100:110, 0] = np.nan
    res = np.where(np.isnan(pts[..., 0]), -1.0, 1.0)
    t = Trial(pts, res, ["A", "B"], rate=1000.0, format=mocapinterp.C3DFormat("intel", "float"))
    out = tmp_path / "long.c3d"
    mocapinterp.write(t, out)
    u = mocapinterp.read(out)
    assert u.n_frames == n
    np.testing.assert_array_equal(u.missing, t.missing)
    np.testing.assert_allclose(u.points[~u.missing], pts[~t.missing].astype(np.float32))
    assert u.parameters["POINT"]["LONG_FRAMES"].scalar() == n


@st.composite
def trials(draw):
    frames = draw(st.integers(1, 60))
    markers = draw(st.integers(0, 6))
    channels = draw(st.integers(0, 3))
    ratio = draw(st.integers(1, 4)) if channels else 0
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-2000, 2000, size=(frames, markers, 3)).round(2)
    miss = rng.random((frames, markers)) < draw(st.floats(0, 0.5))
    pts[miss] = np.nan
    res = np.where(miss, -1.0, rng.integers(1, 200, size=(frames, markers)) * 0.01)
    analog = rng.normal(0, 3, size=(channels, frames * ratio))
    rate = draw(st.sampled_from([50.0, 60.0, 100.0, 120.0, 200.0]))
    return Trial(pts, res, [f"M{i}" for i in range(markers)], rate=rate, analog=analog,
                 analog_labels=[f"A{i}" for i in range(channels)],
                 analog_rate=rate * ratio if channels else 0.0,
                 format=mocapinterp.C3DFormat("intel", "float", 0.01))


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(t=trials(), enc=st.sampled_from(ENCODINGS))
def test_generated_round_trip(tmp_path, t, enc):
    processor, storage = enc
    out = tmp_path / f"g_{processor}_{storage}.c3d"
    mocapinterp.write(t, out, processor=processor, storage=storage, overwrite=True)
    u = mocapinterp.read(out)
    assert u.points.shape == t.points.shape
    np.testing.assert_array_equal(u.missing, t.missing)
    ok = ~t.missing
    scale = u.format.scale
    np.testing.assert_allclose(u.points[ok], t.points[ok], rtol=1e-6,
                               atol=0.5 * scale + 1e-9 if storage == "int" else 1e-3)
    if t.n_analog:
        peak = np.abs(t.analog).max()
        atol = peak / 32000 if storage == "int" else 1e-5 * peak
        np.testing.assert_allclose(u.analog, t.analog, rtol=1e-6, atol=atol + 1e-12)
    # residual byte has a resolution of one scale step
    np.testing.assert_allclose(u.residuals[ok], t.residuals[ok], atol=0.5 * scale + 1e-9)
    # a second round trip in the same encoding is exact
    out2 = tmp_path / f"g2_{processor}_{storage}.c3d"
    mocapinterp.write(u, out2, overwrite=True)
    v = mocapinterp.read(out2)
    assert_same(u, v, exact=True)


def test_more_than_255_labels_use_labels2(tmp_path):
    n = 300
    rng = np.random.default_rng(3)
    pts = rng.uniform(-500, 500, size=(5, n, 3))
    t = Trial(pts, np.ones((5, n)), [f"MARKER_{i:03d}" for i in range(n)], rate=100.0,
              format=mocapinterp.C3DFormat("intel", "float"))
    out = tmp_path / "wide.c3d"
    mocapinterp.write(t, out)
    u = mocapinterp.read(out)
    assert u.labels == t.labels
    assert len(u.parameters["POINT"]["LABELS"].strings) == 255
    assert len(u.parameters["POINT"]["LABELS2"].strings) == 45


def test_parameters_of_every_type_and_lock_survive(sample, tmp_path):
    from mocapinterp import Parameter

    tree = sample.parameters.copy()
    tree.set("CUSTOM", Parameter.from_numbers("MATRIX", np.arange(12.0).reshape(3, 4), 4))
    tree.set("CUSTOM", Parameter.from_numbers("BYTES", np.array([1, -2, 3], np.int8), 1))
    tree.set("CUSTOM", Parameter.from_strings("NAMES", ["a", "bb", "ccc"]))
    locked = Parameter.from_numbers("LOCKED", np.int16(7), 2)
    locked.locked = True
    tree.set("CUSTOM", locked)
    out = tmp_path / "params.c3d"
    mocapinterp.write(sample.replace(parameters=tree), out)
    g = mocapinterp.read(out).parameters["CUSTOM"]
    np.testing.assert_array_equal(g["MATRIX"].array, np.arange(12.0).reshape(3, 4))
    assert g["MATRIX"].dims == (3, 4)
    assert g["BYTES"].array.tolist() == [1, -2, 3]
    assert g["NAMES"].strings == ["a", "bb", "ccc"]
    assert g["LOCKED"].locked and g["LOCKED"].scalar() == 7
