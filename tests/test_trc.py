"""TRC files (OpenSim's marker format): written and read back, by us and by OpenSim.

OpenSim's own reader and writer (``opensim.TimeSeriesTableVec3``, the ``test`` extra
where wheels exist) are the oracle, run in a child process so that a crash of its
bindings could not take the test run with it; those tests skip when it is absent.
"""

from __future__ import annotations

import hashlib
import json
import re
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mocapinterp
from conftest import corpus_file
from mocapinterp import C3DError, Parameter, ParameterTree, Trial, read_trc, write_trc
from mocapinterp.cli import main


def _trial(points: np.ndarray, labels=None, **kw) -> Trial:
    labels = labels or [f"M{i}" for i in range(points.shape[1])]
    return Trial(points, np.where(np.isnan(points[..., 0]), -1.0, 1.0), labels, **kw)


def test_the_sample_round_trips_through_trc(tmp_path, sample_path):
    t = mocapinterp.read(sample_path)
    back = read_trc(write_trc(t, tmp_path / "s.trc"))
    assert back.labels == t.labels and back.rate == t.rate and back.units == "mm"
    assert back.first_frame == t.first_frame and back.n_frames == t.n_frames
    assert np.array_equal(back.missing, t.missing)
    ok = ~t.missing
    assert np.abs(back.points[ok] - t.points[ok]).max() <= 5e-7  # 6 decimals
    assert (back.residuals[ok] == 1).all() and (back.residuals[~ok] == -1).all()


def test_the_layout_is_opensims(tmp_path):
    p = np.arange(12.0).reshape(2, 2, 3)
    p[1, 1] = np.nan
    text = write_trc(_trial(p, ["A", "B"], rate=50.0, first_frame=7), tmp_path / "x.trc",
                     decimals=2).read_text().split("\n")
    assert text[0] == "PathFileType\t4\t(X/Y/Z)\tx.trc"
    assert text[1].split("\t")[:5] == ["DataRate", "CameraRate", "NumFrames", "NumMarkers",
                                       "Units"]
    assert text[2] == "50\t50\t2\t2\tmm\t50\t7\t2"
    assert text[3] == "Frame#\tTime\tA\t\t\tB\t\t\t"
    assert text[4] == "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\t"
    assert text[5] == ""
    assert text[6] == "7\t0.000000\t0.00\t1.00\t2.00\t3.00\t4.00\t5.00\t"
    assert text[7] == "8\t0.020000\t6.00\t7.00\t8.00\t\t\t\t"  # missing: empty cells


def test_model_outputs_are_left_out_unless_named(tmp_path):
    tree = ParameterTree()
    tree.set("POINT", Parameter.from_strings("ANGLES", ["LKneeAngles"]))
    t = _trial(np.ones((3, 2, 3)), ["LKNE", "LKneeAngles"], rate=100.0, parameters=tree)
    assert read_trc(write_trc(t, tmp_path / "a.trc")).labels == ["LKNE"]
    named = write_trc(t, tmp_path / "b.trc", markers=["LKneeAngles", "LKNE"])
    assert read_trc(named).labels == ["LKneeAngles", "LKNE"]
    with pytest.raises(KeyError, match="no marker 'NOPE'"):
        write_trc(t, tmp_path / "c.trc", markers=["NOPE"])
    bad = _trial(np.array([[[1.0, np.inf, 0.0]]]), rate=100.0)
    with pytest.raises(ValueError, match="infinite coordinates"):
        write_trc(bad, tmp_path / "d.trc")
    assert not (tmp_path / "d.trc").exists()


@pytest.mark.parametrize(("name", "text", "expected"), [
    # OpenSim's own writing: "nan" cells, a tab ending every line
    ("opensim", "PathFileType\t4\t(X/Y/Z)\tx.trc\n"
     "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame"
     "\tOrigNumFrames\n100\t100\t2\t2\tmm\t100\t0\t2\nFrame#\tTime\tA\t\t\tB\t\t\t\n"
     "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\t\n\n1\t0\t1.5\t2\t3\tnan\tnan\tnan\t\n"
     "2\t0.01\t2.5\t2\t3\t4\t5\t6\t\n", [[1.5, None], [2.5, 4]]),
    # empty cells, no blank line, Windows line ends, no trailing tab
    ("crlf", "PathFileType\t4\t(X/Y/Z)\tx.trc\r\nDataRate\tCameraRate\tNumFrames\tNumMarkers"
     "\tUnits\r\n100\t100\t2\t2\tm\r\nFrame#\tTime\tA\t\t\tB\r\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2"
     "\r\n1\t0\t\t\t\t4\t5\t6\r\n2\t0.01\t1\t2\t3\t\t\t\r\n", [[None, 4], [1, None]]),
    # rows that leave out a missing last marker's cells (with and without a last tab)
    ("ragged", "PathFileType\t4\t(X/Y/Z)\tx.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers"
     "\tUnits\n100\t100\t3\t2\tmm\nFrame#\tTime\tA\t\t\tB\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\n"
     "1\t0\t1\t2\t3\n2\t0.01\t1\t2\t3\t4\t5\t6\n3\t0.02\t\t\t\t4\t5\t6\n",
     [[1, None], [1, 4], [None, 4]]),
    # separated by spaces
    ("spaces", "PathFileType 4 (X/Y/Z) x.trc\nDataRate CameraRate NumFrames NumMarkers Units\n"
     "100 100 2 2 mm\nFrame# Time A B\nX1 Y1 Z1 X2 Y2 Z2\n1 0 1 2 3 4 5 6\n2 0.01 1 2 3 4 5 6\n",
     [[1, 4], [1, 4]]),
])
def test_trc_files_as_others_write_them(tmp_path, name, text, expected):
    p = tmp_path / f"{name}.trc"
    p.write_bytes(text.encode())
    t = read_trc(p)
    assert t.labels == ["A", "B"] and t.rate == 100.0
    got = [[None if np.isnan(v) else float(v) for v in row] for row in t.points[:, :, 0]]
    want = [[None if v is None else float(v) for v in row] for row in expected]
    assert got == want


@pytest.mark.parametrize(("text", "message"), [
    ("", "the first line does not start with PathFileType"),
    ("PathFileType\t4\nDataRate\n", "lines, the header alone has 5"),
    ("PathFileType\t4\nA\tB\n1\t2\nFrame#\tTime\n\t\t\n", "no DataRate or NumMarkers"),
    ("PathFileType\t4\nDataRate\tNumMarkers\nfast\t1\nFrame#\tTime\tA\n\t\tX1\n",
     "DataRate is 'fast', not a number"),
    ("PathFileType\t4\nDataRate\tNumMarkers\n0\t1\nFrame#\tTime\tA\n\t\tX1\n",
     "DataRate is 0: not a positive rate"),
    ("PathFileType\t4\nDataRate\tNumMarkers\n100\t1.5\nFrame#\tTime\tA\n\t\tX1\n",
     "NumMarkers is 1.5: not a count"),
    ("PathFileType\t4\nDataRate\tNumMarkers\n100\tinf\nFrame#\tTime\tA\n\t\tX1\n",
     "NumMarkers is inf: not a count"),
    ("PathFileType\t4\nDataRate\tNumMarkers\n100\tnan\nFrame#\tTime\tA\n\t\tX1\n",
     "NumMarkers is nan: not a count"),
    ("PathFileType\t4\nDataRate\tNumMarkers\n1e40\t1\nFrame#\tTime\tA\n\t\tX1\n",
     "DataRate is 1e40: not a positive rate a file can hold"),
    ("PathFileType\t4\nDataRate\tNumMarkers\n100\t3\nFrame#\tTime\tA\t\t\tB\n\t\tX1\n\n"
     "1\t0\t1\t2\t3\t4\t5\t6\t7\t8\t9\n",
     "frame line 1 has 7 in column 9, past the 8 columns of its 2 named markers"),
    ("PathFileType\t4\nDataRate\tNumMarkers\n100\t2\nFrame#\tTime\tA\t\t\tB\n\t\tX1\n\n"
     "1\t0\t1\t2\n", "its frames are not 8 numbers each"),
    ("PathFileType\t4\nDataRate\tNumMarkers\n100\t1\nFrame#\tTime\tA\n\t\tX1\n\n"
     "1\t0\t1\tx\t3\n", "its frames are not 5 numbers each"),
    ("PathFileType\t4\nDataRate\tNumMarkers\n100\t1\nFrame#\tTime\tA\n\t\tX1\n\n"
     "1\t0\t1\t2\t3\n2\t0.01\t1\t1e999\t3\n", "frame line 2 has a coordinate out of range"),
])
def test_a_bad_trc_file_gets_one_clear_line(tmp_path, capsys, text, message):
    p = tmp_path / "bad.trc"
    p.write_text(text)
    with pytest.raises(C3DError, match=message):
        read_trc(p)
    assert main(["fill", str(p), "-o", str(tmp_path / "out.trc")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {p}: ") and err.count("\n") == 1 and message in err
    assert not (tmp_path / "out.trc").exists()


_TWO = ("PathFileType\t4\t(X/Y/Z)\tx.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n"
        "100\t100\t3\t2\tmm\nFrame#\tTime\tA\t\t\tB\t\t\t\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\t\n\n")


@pytest.mark.parametrize(("rows", "message"), [
    # a third marker's numbers in every frame, or only from the second on (it was not
    # seen in the first): refused alike, naming the first frame that has them
    ("1\t0\t1\t2\t3\t4\t5\t6\t7\t8\t9\n2\t0.01\t1\t2\t3\t4\t5\t6\t7\t8\t9\n",
     "frame line 1 has 7 in column 9, past the 8 columns of its 2 named markers"),
    ("1\t0\t1\t2\t3\t4\t5\t6\t\t\t\n2\t0.01\t1\t2\t3\t4\t5\t6\t7\t8\t9\n"
     "3\t0.02\t1\t2\t3\t4\t5\t6\t7\t8\t9\tjunk\n",
     "frame line 2 has 7 in column 9, past the 8 columns"),
    ("1\t0\t1\t2\t3\t4\t5\t6\t\n2\t0.01\t1\t2\t3\t4\t5\t6\t\t\t9.5\t\n",
     "frame line 2 has 9.5 in column 11"),
    # rows of different widths (a missing last marker's cells left out), a blank line
    ("1\t0\t1\t2\t3\n\n2\t0.01\t1\t2\t3\t4\t5\t6\t7\n", "frame line 2 has 7 in column 9"),
    ("1\t0\t1\t2\t3\t4\t5\t6\n2\t0.01\t1\t2\t3\t4\t5\t6\tjunk\n",
     "frame line 2 has 'junk' in column 9"),
    # separated by spaces
    ("1 0 1 2 3 4 5 6\n2 0.01 1 2 3 4 5 6 7\n", "frame line 2 has 7 in column 9"),
])
def test_numbers_past_the_named_markers_are_refused_in_any_frame(tmp_path, rows, message):
    p = tmp_path / "wide.trc"
    p.write_bytes((_TWO + rows).encode())
    with pytest.raises(C3DError, match=message):
        read_trc(p)


@pytest.mark.parametrize("rows", [
    "1\t0\t1\t2\t3\t4\t5\t6\tnan\tnan\t\t\n2\t0.01\t1\t2\t3\t4\t5\t6\t\t\t\n",
    "1\t0\t1\t2\t3\n2\t0.01\t1\t2\t3\t4\t5\t6\t \tNaN\t\n",  # rows of different widths
])
def test_empty_or_nan_cells_past_the_named_markers_are_not_data(tmp_path, rows):
    p = tmp_path / "wide.trc"
    p.write_bytes((_TWO + rows).encode())
    t = read_trc(p)
    assert t.labels == ["A", "B"] and t.points[1, 1].tolist() == [4.0, 5.0, 6.0]


def test_without_names_the_widest_frame_says_how_many_markers(tmp_path):
    p = tmp_path / "anon.trc"
    p.write_text("PathFileType\t4\nDataRate\tNumMarkers\n100\t2\nFrame#\tTime\n\t\tX1\n\n"
                 "1\t0\t1\t2\t3\n2\t0.01\t1\t2\t3\t4\t5\t6\n")
    t = read_trc(p)
    assert t.labels == ["M1", "M2"] and t.warnings == ["no marker names; named them M1 to M2"]
    assert t.missing.tolist() == [[False, True], [False, False]]


@pytest.mark.parametrize(("name", "text"), [
    ("tabs", "PathFileType\t4\t(X/Y/Z)\tx.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers"
     "\tUnits\n100\t100\t3\t1\tmm\nFrame#\tTime\tA\t\t\n"
     "1\t0.00\t1.0\t2.0\t3.0\n2\t0.01\t1.1\t2.1\t3.1\n3\t0.02\t1.2\t2.2\t3.2\n"),
    # no NumFrames to say a frame went missing; a blank line before the others
    ("spaces", "PathFileType 4 (X/Y/Z) x.trc\nDataRate NumMarkers\n100 1\nFrame# Time A\n"
     "1 0.00 1.0 2.0 3.0\n\n2 0.01 1.1 2.1 3.1\n3 0.02 1.2 2.2 3.2\n"),
    ("first_missing", "PathFileType\t4\nDataRate\tNumMarkers\n100\t1\nFrame#\tTime\tA\n"
     "1\t0.00\t\t\t\n2\t0.01\t1.1\t2.1\t3.1\n3\t0.02\t1.2\t2.2\t3.2\n"),
])
def test_a_file_without_the_xyz_line_keeps_its_first_frame(tmp_path, name, text):
    p = tmp_path / f"{name}.trc"
    p.write_bytes(text.encode())
    t = read_trc(p)
    assert t.n_frames == 3 and t.first_frame == 1 and t.labels == ["A"]
    x = t.points[:, 0, 0].tolist()
    assert x[1:] == [1.1, 1.2] and (np.isnan(x[0]) if name == "first_missing" else x[0] == 1.0)
    assert t.warnings == ["no X1 Y1 Z1 line under the marker names: its line 5 is a frame, "
                          "read as the first"]


@pytest.mark.parametrize(("rate", "times", "warning"), [
    # times 0.01 s apart under DataRate 60: said once, from the first frame beyond the
    # rounding of their two decimals
    (60, ["0.00", "0.01", "0.02", "0.03"], "from frame line 3 on, its times are up to 0.02 s "
     "from those of DataRate (its median step is 0.01 s, DataRate's 0.0166667 s)"),
    (100, ["0", "0.01", "0.02", "0.03", "0.04", "0", "0.01"], "from frame line 6 on, its "
     "times are up to 0.05 s"),  # the clock reset
    (59.94, [f"{i / 60:.6f}" for i in range(5)], "from frame line 2 on"),
    # rounded as written: two decimals, %g's six significant digits, from 1.5 s, %.6f
    (60, ["0.00", "0.02", "0.03", "0.05", "0.07", "0.08"], None),
    (60, [f"{i / 60:g}" for i in range(3000)], None),
    (29.97, [f"{1.5 + i / 29.97:.6f}" for i in range(300)], None),
    (100, ["0", "", "0.02", "nan"], None),  # missing times say nothing
])
def test_a_time_column_that_contradicts_the_rate_is_said_once(tmp_path, rate, times, warning):
    p = tmp_path / "t.trc"
    p.write_text(f"PathFileType\t4\nDataRate\tNumMarkers\n{rate}\t1\nFrame#\tTime\tA\n"
                 "\t\tX1\tY1\tZ1\n\n"
                 + "".join(f"{i + 1}\t{s}\t1\t2\t3\n" for i, s in enumerate(times)))
    t = read_trc(p)
    assert t.rate == rate and t.n_frames == len(times)  # read by DataRate, as documented
    if warning is None:
        assert t.warnings == []
    else:
        assert len(t.warnings) == 1 and warning in t.warnings[0]
        assert t.warnings[0].startswith(f"its Time column does not follow DataRate {rate:g} Hz")


@pytest.mark.parametrize(("labels", "written", "renamed"), [
    (["L ASI", "L  ASI", "L\tASI", "", "M4"], ["L ASI", "L ASI_2", "L ASI_3", "M4_2", "M4"],
     "renamed 3 labels that would be written as another's (a run of blanks is written as "
     "one space, an empty label as M<position>): 'L  ASI' as 'L ASI_2', 'L\\tASI' as "
     "'L ASI_3', '' as 'M4_2'"),
    (["L  ASI", "L ASI_2", "L ASI"], ["L ASI_3", "L ASI_2", "L ASI"],
     "renamed 1 label that would be written as another's"),
    ([f"P {i}" for i in range(12)] + [f"P  {i}" for i in range(12)],
     [f"P {i}" for i in range(12)] + [f"P {i}_2" for i in range(12)],
     "'P  9' as 'P 9_2' and 2 more"),
    # no name taken from another label: nothing renamed, nothing said
    (["RTHI", "RTHI", "RTHI"], ["RTHI", "RTHI", "RTHI"], None),  # the trial's own, kept
    (["X  Y", "X  Y", "", ""], ["X Y", "X Y", "M3", "M4"], None),
])
def test_labels_the_writing_would_merge_stay_distinct(tmp_path, recwarn, labels, written,
                                                      renamed):
    t = _trial(np.zeros((2, len(labels), 3)), labels, rate=100.0)
    back = read_trc(write_trc(t, tmp_path / "l.trc"))
    assert back.labels == written
    said = [str(w.message) for w in recwarn.list if issubclass(w.category, UserWarning)]
    if renamed is None:
        assert said == []
    else:
        assert len(said) == 1 and renamed in said[0] and said[0].startswith(f"{tmp_path}")
        assert len(set(back.labels)) == len(set(labels))


def test_the_command_line_fills_into_and_from_trc(tmp_path, sample_path, capsys):
    src = tmp_path / "in.trc"
    write_trc(mocapinterp.read(sample_path), src)
    before = hashlib.sha256(src.read_bytes()).hexdigest()
    # C3D in, TRC out: the line says the flags are not in the file
    assert main(["fill", str(sample_path), "-o", str(tmp_path / "f.trc"), "--method", "cr",
                 "--report", str(tmp_path / "r.json")]) == 0
    out = capsys.readouterr().out
    assert "filled 1 of 12 gaps (12 samples, TRC holds no flags: the report names them)" in out
    filled = read_trc(tmp_path / "f.trc")
    rec = [r for r in json.loads((tmp_path / "r.json").read_text()) if r["filled"]]
    assert rec[0]["marker"] == "PV2" and not filled.missing[343:355, 23].any()
    # TRC in, C3D out (a C3D written from scratch: residual 0 on the filled samples)
    assert main(["fill", str(src), "-o", str(tmp_path / "f.c3d"), "--method", "cr"]) == 0
    c3d = mocapinterp.read(tmp_path / "f.c3d")
    assert (c3d.residuals[343:355, 23] == 0).all() and c3d.labels == filled.labels
    assert main(["info", str(src)]) == 0
    assert "format        TRC text" in capsys.readouterr().out
    assert main(["resample", str(src), "-o", str(tmp_path / "r.trc"), "--rate", "100"]) == 0
    assert read_trc(tmp_path / "r.trc").n_frames == 899
    capsys.readouterr()
    assert main(["fill", str(src), "-o", str(tmp_path / "s.trc"), "--storage", "int"]) == 2
    assert "--storage is for C3D outputs" in capsys.readouterr().err
    assert main(["fill", str(src), "-o", str(src), "--force"]) == 2
    assert "is the input file" in capsys.readouterr().err
    assert hashlib.sha256(src.read_bytes()).hexdigest() == before


@settings(max_examples=40, deadline=None)
@given(frames=st.integers(1, 30), markers=st.integers(0, 4), seed=st.integers(0, 2**32 - 1),
       decimals=st.integers(3, 9))
def test_random_trials_round_trip(tmp_path_factory, frames, markers, seed, decimals):
    rng = np.random.default_rng(seed)
    p = rng.uniform(-1e4, 1e4, (frames, markers, 3))
    p[rng.random((frames, markers)) < 0.3] = np.nan
    rate = float(rng.choice([50.0, 100.0, 119.88, 1000.0, 1000 / 3]))
    t = _trial(p, [f"m {i}" for i in range(markers)], rate=rate,
               first_frame=int(rng.integers(0, 500)))
    back = read_trc(write_trc(t, tmp_path_factory.mktemp("r") / "t.trc", decimals=decimals))
    assert back.labels == t.labels and back.first_frame == t.first_frame
    assert back.rate == rate and not back.warnings
    assert np.array_equal(back.missing, t.missing)
    ok = ~t.missing
    assert np.all(np.abs(back.points[ok] - p[ok]) <= 0.5 * 10.0 ** -decimals + 1e-9)


# ------------------------------------------------------------------ OpenSim
_OPENSIM = textwrap.dedent("""
    import json, sys
    import numpy as np
    import opensim as osim
    mode, path, out = sys.argv[1:4]
    if mode == "read":
        tab = osim.TimeSeriesTableVec3(path)
        n, m = tab.getNumRows(), tab.getNumColumns()
        pts = np.empty((n, m, 3))
        for i in range(n):
            row = tab.getRowAtIndex(i)
            for j in range(m):
                v = row[j]
                pts[i, j] = (v.get(0), v.get(1), v.get(2))
        np.save(out, pts)
        times = [tab.getIndependentColumn()[i] for i in range(n)]
        meta = {k: tab.getTableMetaDataAsString(k) for k in ("DataRate", "Units")}
        print(json.dumps({"labels": list(tab.getColumnLabels()), "times": times, **meta}))
    else:  # write: what a small table looks like written by OpenSim
        tab = osim.TimeSeriesTableVec3()
        tab.setColumnLabels(["A", "B"])
        for i in range(3):
            row = osim.RowVectorVec3(2)
            row[0] = osim.Vec3(1.5 + i, 2.0, 3.0)
            row[1] = osim.Vec3(float("nan"), 0, 0) if i == 1 else osim.Vec3(4.0, 5.0, 6.0)
            tab.appendRow(0.01 * i, row)
        tab.addTableMetaDataString("DataRate", "100")
        tab.addTableMetaDataString("Units", "mm")
        osim.TRCFileAdapter().write(tab, path)
""")


def _opensim(*args: str) -> str:
    probe = subprocess.run([sys.executable, "-c", "import opensim"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip("OpenSim's Python bindings (opensim) are not installed")
    r = subprocess.run([sys.executable, "-c", _OPENSIM, *args], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout


@pytest.mark.parametrize("name", [None, "BKINtechnologies.c3d", "Qualisys.c3d",
                                  "pyCGM2_lower_limb_CGM24_Walking01.c3d", "Eb015sr.c3d"])
def test_opensim_reads_what_we_write(tmp_path, sample_path, name):
    t = mocapinterp.read(sample_path if name is None else corpus_file(name))
    cols = [i for i in range(t.n_markers) if not t.computed[i]]  # pyCGM2 has model outputs
    path = write_trc(t, tmp_path / "s.trc")
    meta = json.loads(_opensim("read", str(path), str(tmp_path / "pts.npy")))
    pts = np.load(tmp_path / "pts.npy")
    assert meta["labels"] == [t.labels[i] for i in cols] and meta["Units"] == t.units
    assert float(meta["DataRate"]) == t.rate and np.allclose(meta["times"], t.times)
    ref, missing = t.points[:, cols], t.missing[:, cols]
    assert np.array_equal(np.isnan(pts).any(axis=2), missing)
    # to the nearest nanometre: half of the last of 6 decimals in mm, of 9 in m
    step = 1e-6 * (1e-3 if t.units == "m" else 1.0)
    assert np.abs(pts[~missing] - ref[~missing]).max() <= 0.5 * step * (1 + 1e-6)


def test_we_read_what_opensim_writes(tmp_path):
    path = tmp_path / "os.trc"
    _opensim("write", str(path), "")
    t = read_trc(path)
    assert t.labels == ["A", "B"] and t.rate == 100.0 and t.units == "mm"
    assert t.points[:, 0, 0].tolist() == [1.5, 2.5, 3.5]
    assert t.missing[:, 1].tolist() == [False, True, False]
    assert t.points[2, 1].tolist() == [4.0, 5.0, 6.0]


def test_evaluate_takes_a_trc_file(tmp_path, sample_path):
    from mocapinterp.evaluate import evaluate, load_trial

    trc = write_trc(mocapinterp.read(sample_path), tmp_path / "s.trc")
    a, b = load_trial(trc), load_trial(sample_path)
    assert a.labels == b.labels and a.rate == b.rate
    assert np.allclose(a.points, b.points, atol=5e-7, equal_nan=True)
    r = evaluate([trc], lengths=[0.1], methods=["linear", "cr"], per_length=4, seed=0, jobs=1)
    assert len(r["records"]) == 8 and all(np.isfinite(x["rmse"]) for x in r["records"])


@pytest.mark.parametrize(("processor", "storage"), [("dec", None), ("mips", "float"),
                                                    ("intel", "float")])
def test_convert_changes_the_encoding_and_nothing_else(tmp_path, sample_path, capsys,
                                                       processor, storage):
    out = tmp_path / "c.c3d"
    argv = ["convert", str(sample_path), "-o", str(out), "--processor", processor]
    assert main(argv + (["--storage", storage] if storage else [])) == 0
    assert f"(C3D, {processor} {storage or 'int'})" in capsys.readouterr().out
    a, b = mocapinterp.read(sample_path), mocapinterp.read(out)
    assert b.format.processor == processor and b.format.storage == (storage or "int")
    assert np.array_equal(a.missing, b.missing) and a.labels == b.labels
    ok = ~a.missing
    assert np.abs(a.points[ok] - b.points[ok]).max() <= 0.5 * a.format.scale
    assert np.array_equal(a.analog, b.analog) and a.analog_labels == b.analog_labels


def test_convert_to_and_from_trc(tmp_path, sample_path, capsys):
    trc = tmp_path / "c.trc"
    assert main(["convert", str(sample_path), "-o", str(trc), "--markers", "PV2", "RFT1"]) == 0
    t = read_trc(trc)
    assert t.labels == ["PV2", "RFT1"]
    back = tmp_path / "back.c3d"
    assert main(["convert", str(trc), "-o", str(back)]) == 0
    c = mocapinterp.read(back)
    assert c.labels == ["PV2", "RFT1"] and c.format.processor == "intel"
    assert np.allclose(c.points, t.points, equal_nan=True)
    capsys.readouterr()
    for argv, message in [
            (["-o", str(tmp_path / "x.trc"), "--processor", "dec"], "--processor is for C3D"),
            (["-o", str(tmp_path / "x.c3d"), "--markers", "PV2"], "--markers is for TRC"),
            (["-o", str(tmp_path / "x.trc"), "--storage", "int"], "--storage is for C3D"),
            (["-o", str(tmp_path / "x.trc"), "--markers", "NOPE"], "no marker 'NOPE'")]:
        assert main(["convert", str(sample_path), *argv]) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1
    assert not (tmp_path / "x.trc").exists() and not (tmp_path / "x.c3d").exists()


def test_a_frame_count_that_disagrees_is_read_as_the_file_holds_it(tmp_path, capsys):
    p = tmp_path / "n.trc"
    p.write_text("PathFileType\t4\nDataRate\tNumFrames\tNumMarkers\n100\t5\t1\n"
                 "Frame#\tTime\tA\n\t\tX1\n\n1\t0\t1\t2\t3\n2\t0.01\t1\t2\t3\n")
    t = read_trc(p)
    assert t.n_frames == 2
    assert t.warnings == ["the header says NumFrames 5; read the 2 frames the file holds"]
    assert main(["info", str(p)]) == 0
    assert capsys.readouterr().err == f"warning: {p}: {t.warnings[0]}\n"


@pytest.mark.parametrize(("names", "labels", "warning"), [
    ("Frame#\tTime\tA\t\t\tB\t\t\t", ["A", "B"],
     "the header says NumMarkers 3 but names 2 markers; read 2"),
    ("Frame#\tTime", ["M1", "M2"], None),
])
def test_marker_names_and_count_that_disagree(tmp_path, names, labels, warning):
    count = 3 if warning else 2
    p = tmp_path / "m.trc"
    p.write_text(f"PathFileType\t4\nDataRate\tNumMarkers\n100\t{count}\n{names}\n\t\tX1\n\n"
                 "1\t0\t1\t2\t3\t4\t5\t6\n")
    t = read_trc(p)
    assert t.labels == labels and t.points[0, 1].tolist() == [4.0, 5.0, 6.0]
    assert t.warnings == [warning or "no marker names; named them M1 to M2"]


def test_the_packages_read_and_write_choose_the_format_by_name(tmp_path, sample_path):
    t = mocapinterp.read(sample_path)
    mocapinterp.write(t, tmp_path / "t.TRC")  # not C3D bytes under a TRC name
    assert (tmp_path / "t.TRC").read_bytes().startswith(b"PathFileType\t4")
    back = mocapinterp.read(tmp_path / "t.TRC")
    assert back.labels == t.labels and mocapinterp.read_info(tmp_path / "t.TRC")["gaps"] == 12
    with pytest.raises(ValueError, match="processor and storage are for C3D files"):
        mocapinterp.write(t, tmp_path / "u.trc", storage="int")
    with pytest.raises(C3DError, match="exists"):
        mocapinterp.write(t, tmp_path / "t.TRC")
    # the format modules keep to their format
    with pytest.raises(C3DError, match="not a C3D file"):
        mocapinterp.c3d.read(tmp_path / "t.TRC")


def test_mutated_trc_files_are_read_or_refused_never_crash(tmp_path, sample_path):
    """300 seeded mutants of a small TRC file (bytes changed, cut, deleted, inserted,
    lines repeated): each is read as a consistent trial or refused with C3DError."""
    import random

    t = mocapinterp.read(sample_path)
    base = write_trc(t.replace(points=t.points[:40], residuals=t.residuals[:40],
                               filled=t.filled[:40], camera_masks=t.camera_masks[:40]),
                     tmp_path / "base.trc").read_bytes()
    rng = random.Random(27)
    inserts = [b"\t", b"\n", b"\t\t", b"1e999", b"nan", b"-", b"\n\n", "é".encode(),
               b"inf", b"1e40", b"300000000", b"\xef\xbb\xbf", b" ", b"\t\n"]
    outcomes = {"read": 0, "refused": 0}
    for _ in range(300):
        b = bytearray(base)
        for _ in range(rng.randint(1, 6)):
            op, at = rng.random(), rng.randrange(len(b) + 1)
            if op < 0.3 and at < len(b):
                b[at] = rng.choice(b"\t\n\r 0123456789.-+eEnaNxX\x00\xff")
            elif op < 0.5:
                b = b[:at]
            elif op < 0.7:
                del b[at:at + rng.randint(1, 200)]
            elif op < 0.85:
                b[at:at] = rng.choice(inserts)
            else:
                lines = bytes(b).split(b"\n")
                lines.insert(rng.randrange(len(lines)), rng.choice(lines))
                b = bytearray(b"\n".join(lines))
        p = tmp_path / "m.trc"
        p.write_bytes(bytes(b))
        try:
            r = read_trc(p)
        except C3DError:
            outcomes["refused"] += 1
            continue
        outcomes["read"] += 1
        assert r.points.shape == (r.n_frames, len(r.labels), 3)
        assert np.array_equal(r.missing, np.isnan(r.points).any(axis=2))
        assert not np.isinf(r.points).any()
    assert outcomes["read"] > 10 and outcomes["refused"] > 100


@pytest.mark.parametrize("via_trc", [False, True])
def test_float_data_to_integers_gets_a_step_that_keeps_it(tmp_path, via_trc):
    # a trial in metres: a float file's scale (1) as the integer step would lose 0.5 m
    rng = np.random.default_rng(5)
    p = rng.uniform(-1.3, 2.6, (60, 4, 3))
    p[10:14, 1] = np.nan
    t = _trial(p, rate=100.0, units="m")
    src = tmp_path / ("t.trc" if via_trc else "t.c3d")
    mocapinterp.write(t, src)
    out = tmp_path / "i.c3d"
    assert main(["convert", str(src), "-o", str(out), "--storage", "int"]) == 0
    back = mocapinterp.read(out)
    step = np.nanmax(np.abs(p)) / 32000
    assert back.format.storage == "int" and back.format.scale == pytest.approx(step, rel=1e-6)
    assert np.array_equal(back.missing, t.missing)
    assert np.nanmax(np.abs(back.points - p)) <= 0.5 * step * (1 + 1e-5) + 1e-6



@pytest.mark.parametrize(("name", "text", "labels", "warnings"), [
    # a byte-order mark, as Windows editors save
    ("bom", "\ufeffPathFileType\t4\nDataRate\tNumMarkers\n100\t1\nFrame#\tTime\tA\n"
     "\t\tX1\n\n1\t0\t1\t2\t3\n", ["A"], []),
    # no names and a huge NumMarkers: the first frame says how many (not 300 million)
    ("huge", "PathFileType\t4\nDataRate\tNumMarkers\n100\t300000000\nFrame#\tTime\n"
     "\t\tX1\n\n1\t0\t1\t2\t3\n", ["M1"],
     ["no marker names; named them M1 to M1 (the header says NumMarkers 300000000)"]),
    # a header split by spaces over frames split by tabs, frame numbers that jump, and a
    # stray line of a tab at the end
    ("mixed", "PathFileType 4\nDataRate NumMarkers\n100 1\nFrame# Time A\nX1 Y1 Z1\n\n"
     "1\t0\t1\t2\t3\n3\t0.01\t1\t2\t3\n\t\n", ["A"],
     ["its frame numbers do not count up by one; read as consecutive frames at 100 Hz"]),
    ("twice", "PathFileType\t4\nDataRate\tNumMarkers\n100\t2\nFrame#\tTime\tA\t\t\tA\n"
     "\t\tX1\n\n1\t0\t1\t2\t3\t4\t5\t6\n", ["A", "A"], ["marker names used twice: A"]),
])
def test_trc_quirks_are_read_with_a_warning(tmp_path, name, text, labels, warnings):
    p = tmp_path / f"{name}.trc"
    p.write_bytes(text.encode())
    t = read_trc(p)
    assert t.labels == labels and t.warnings == warnings
    assert t.points[0, 0].tolist() == [1.0, 2.0, 3.0]



def test_saving_over_the_source_needs_overwrite_as_for_c3d(tmp_path, sample_path):
    src = write_trc(mocapinterp.read(sample_path), tmp_path / "own.trc")
    t = read_trc(src)
    with pytest.raises(C3DError, match="refusing to write onto the input file"):
        mocapinterp.write(t, src)
    filled, _ = mocapinterp.fill(t, "cr", estimate=False)
    mocapinterp.write(filled, src, overwrite=True)  # a library user's explicit save
    assert read_trc(src).missing.sum() < t.missing.sum()


def test_a_rate_a_c3d_file_cannot_hold_is_refused_before_writing(tmp_path):
    t = _trial(np.zeros((3, 1, 3)), rate=1e40)
    with pytest.raises(ValueError, match="not a positive rate a C3D file"):
        mocapinterp.write(t, tmp_path / "r.c3d")
    assert not (tmp_path / "r.c3d").exists()


@pytest.mark.parametrize("rate", [0.0, -50.0, float("nan"), float("inf"), 1e40, 1e-50])
def test_a_rate_a_trc_file_cannot_hold_is_refused_before_writing(tmp_path, rate):
    t = _trial(np.zeros((3, 1, 3)), rate=rate)
    said = f"point rate {rate:g} Hz: not a positive rate a TRC file can hold"
    with pytest.raises(C3DError, match=re.escape(said)):
        write_trc(t, tmp_path / "r.trc")
    assert not (tmp_path / "r.trc").exists()


def test_a_missing_folder_is_one_line_as_for_c3d(tmp_path):
    t = _trial(np.zeros((3, 1, 3)), rate=100.0)
    for name in ("x.trc", "x.c3d"):
        out = tmp_path / "nodir" / name
        with pytest.raises(C3DError) as err:
            mocapinterp.write(t, out)
        assert str(err.value).startswith(f"{out}: cannot write: ")
        assert "does not exist" in str(err.value) and "\n" not in str(err.value)
    assert not (tmp_path / "nodir").exists()


@pytest.mark.parametrize(("count", "said"), [
    (8, ", ".join(f"D{i}" for i in range(8))),
    (12, ", ".join(f"D{i:02d}" for i in range(10)) + " and 2 more"),
])
def test_every_name_used_twice_is_said_or_counted(tmp_path, count, said):
    names = [f"D{i}" if count < 10 else f"D{i:02d}" for i in range(count)] * 2
    back = read_trc(write_trc(_trial(np.zeros((2, len(names), 3)), names, rate=100.0),
                              tmp_path / "d.trc"))
    assert back.labels == names and back.warnings == [f"marker names used twice: {said}"]


def test_a_coordinate_line_of_numbers_is_not_taken_for_a_frame(tmp_path):
    """Line 5 with empty Frame# and Time cells and numbers after them is the coordinate
    line (some writers number it 1 2 3), not a first frame (review of the session's diff)."""
    p = tmp_path / "n.trc"
    p.write_text("PathFileType\t4\t(X/Y/Z)\tn.trc\n"
                 "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
                 "OrigDataStartFrame\tOrigNumFrames\n"
                 "100\t100\t3\t1\tmm\t100\t1\t3\n"
                 "Frame#\tTime\tA\t\t\t\n"
                 "\t\t1\t2\t3\n\n"
                 "1\t0.00\t1.0\t2.0\t3.0\n2\t0.01\t1.1\t2.1\t3.1\n3\t0.02\t1.2\t2.2\t3.2\n")
    t = mocapinterp.read_trc(p)
    assert t.n_frames == 3 and t.points[0, 0].tolist() == [1.0, 2.0, 3.0]
