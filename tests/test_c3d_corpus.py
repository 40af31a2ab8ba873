"""The reader against ezc3d and python-c3d on every real file that either reads.

Tolerances are the file's own precision: float files must agree exactly;
integer files to half a scale step (python-c3d multiplies in float32, ezc3d
and we in float64).
"""

from __future__ import annotations

import numpy as np
import pytest

import mocapinterp
from conftest import corpus_file, read_with_python_c3d

ezc3d = pytest.importorskip("ezc3d")
pyc3d = pytest.importorskip("c3d")

# file -> which oracle reads it correctly (see docs/c3d.md for the choice)
EZC3D_FILES = [
    "BTS.c3d", "Basketball.c3d", "Eb015pi.c3d", "Eb015pr.c3d", "Eb015vi.c3d", "Eb015vr.c3d",
    "Gait_with_EMG.c3d", "Optotrak.c3d", "Qualisys.c3d", "TESTBPI.c3d", "TESTDPI.c3d",
    "Walk1.c3d", "Walking_Hybrid_1_1.c3d", "codamotion_gaitwands_19970212.c3d", "dec_int.c3d",
    "dec_real.c3d", "gait-raw.c3d", "golf.c3d", "newwalk.c3d",
    "parameterOverflow.c3d", "pc_int.c3d", "pc_real.c3d",
    "pyCGM2_lower_limb_CGM24_Walking01.c3d", "test1.c3d",
]
# ezc3d refuses these (MIPS processor, non-integer ANALOG:OFFSET, undocumented parameters)
# or misreads them (dynamic.C3D: it ignores the header's analog words; kyowadengyo.c3d,
# which neither reads right: ezc3d takes POINT:USED's 12 points, python-c3d refuses the
# disagreement; see docs/c3d.md and test_malformed.py).
PYC3D_FILES = [
    "BKINtechnologies.c3d", "Dance.c3d", "Eb015si.c3d", "Eb015sr.c3d", "dynamic.C3D",
    "sgi_int.c3d", "sgi_real.c3d", "BTS.c3d", "Eb015pi.c3d", "Walking_Hybrid_1_1.c3d",
]


def _ez_missing(points, residuals):
    return np.isnan(points).any(2) | (residuals < 0) | (points == 0).all(2)


@pytest.mark.corpus
@pytest.mark.parametrize("name", EZC3D_FILES)
def test_agrees_with_ezc3d(name):
    path = corpus_file(name)
    t = mocapinterp.read(path)
    c = ezc3d.c3d(str(path))
    ep = c["data"]["points"][:3].transpose(2, 1, 0)
    er = c["data"]["meta_points"]["residuals"][0].T
    assert ep.shape == t.points.shape
    assert c["header"]["points"]["frame_rate"] == pytest.approx(t.rate)
    labels = list(c["parameters"]["POINT"]["LABELS"]["value"])[: t.n_markers]
    if len(labels) == t.n_markers:
        assert labels == t.labels
    missing = _ez_missing(ep, er)
    np.testing.assert_array_equal(missing, t.missing)
    tol = 0.5 * t.format.scale if t.format.storage == "int" else 0.0
    np.testing.assert_allclose(t.points[~missing], ep[~missing], rtol=0, atol=tol + 1e-9)
    ea = c["data"]["analogs"]
    if t.n_analog:
        np.testing.assert_allclose(t.analog, ea[0], rtol=1e-12, atol=1e-9)
        assert c["header"]["analogs"]["frame_rate"] == pytest.approx(t.analog_rate)
    # ezc3d's residuals are not the C3D residual byte (0 for float files, the whole
    # word times the scale for int files); python-c3d's are checked below.


@pytest.mark.corpus
@pytest.mark.parametrize("name", PYC3D_FILES)
def test_agrees_with_python_c3d(name):
    path = corpus_file(name)
    t = mocapinterp.read(path)
    P, A = read_with_python_c3d(path)
    assert P.shape[:2] == (t.n_frames, t.n_markers)
    missing = (P[..., 3] < 0) | np.isnan(P[..., :3]).any(2) | (P[..., :3] == 0).all(2)
    np.testing.assert_array_equal(missing, t.missing)
    tol = 0.5 * t.format.scale if t.format.storage == "int" else 0.0
    np.testing.assert_allclose(t.points[~missing], P[..., :3][~missing], rtol=0, atol=tol + 1e-9)
    # residual = low byte of the fourth word x |POINT:SCALE| (python-c3d works in float32)
    np.testing.assert_allclose(t.residuals[~missing], P[..., 3][~missing], rtol=1e-6, atol=1e-5)
    if t.n_analog:
        an = A.transpose(1, 0, 2).reshape(A.shape[1], -1)
        np.testing.assert_allclose(t.analog, an, rtol=1e-6, atol=1e-6)


SIX = ["Eb015pi.c3d", "Eb015pr.c3d", "Eb015vi.c3d", "Eb015vr.c3d", "Eb015si.c3d", "Eb015sr.c3d"]
SAMPLE02 = ["pc_int.c3d", "pc_real.c3d", "dec_int.c3d", "dec_real.c3d", "sgi_int.c3d",
            "sgi_real.c3d"]


@pytest.mark.corpus
@pytest.mark.parametrize("group,steps", [(SIX, 0.5), (SAMPLE02, 1.0)], ids=["Eb015", "sample02"])
def test_all_encodings_agree(group, steps):
    """Same values to within integer rounding (sample02's REAL files were converted with
    their own rounding: 59 of its 8928 valid coordinates differ by one scale step)."""
    trials = [mocapinterp.read(corpus_file(n)) for n in group]
    ref = trials[0]
    procs = {(t.format.processor, t.format.storage) for t in trials}
    assert len(procs) == 6  # intel/dec/mips x int/float
    for t in trials[1:]:
        np.testing.assert_array_equal(t.missing, ref.missing)
        ok = ~ref.missing
        # the float files hold the integer values times the scale, rounded to float32
        np.testing.assert_allclose(t.points[ok], ref.points[ok], rtol=0,
                                   atol=steps * ref.format.scale * (1 + 1e-6))
        np.testing.assert_allclose(t.analog, ref.analog, rtol=1e-6, atol=1e-6)
        assert t.labels == ref.labels and t.rate == ref.rate


def test_sample_facts(sample):
    """Facts about Eb015pi from the corpus notes."""
    t = sample
    assert t.points.shape == (450, 26, 3)
    assert (t.rate, t.analog_rate, t.n_analog) == (50.0, 200.0, 16)
    assert (t.format.processor, t.format.storage) == ("intel", "int")
    assert len(t.parameters["POINT"]["LABELS"].strings) == 48  # POINT:USED = 26 cuts it
    assert t.labels[23] == "PV2" and t.labels[3] == "LFT1" and t.labels[-1] == "pv4"
    g = mocapinterp.find_gaps(t.points)
    pv2 = [(int(a), int(b)) for m, a, b in zip(g.marker, g.start, g.stop, strict=True) if m == 23]
    lft1 = [(int(a), int(b)) for m, a, b in zip(g.marker, g.start, g.stop, strict=True) if m == 3]
    assert pv2 == [(343, 355), (403, 450)]
    assert lft1 == [(0, 25), (445, 450)]
    assert len(g) == 12 and int((g.kind == "interior").sum()) == 1
    assert int(t.missing.sum()) == int(g.length.sum())
    assert (t.residuals[t.missing] == -1).all() and (t.residuals[~t.missing] >= 0).all()
