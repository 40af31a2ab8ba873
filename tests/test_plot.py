"""The picture of what was filled: drawn from the fill's own report."""

from __future__ import annotations

import numpy as np
import pytest

import mocapinterp
from mocapinterp.plot import plot_fill


def test_plot_fill_with_the_report(tmp_path, sample_path):
    trial = mocapinterp.read(sample_path)
    out, report = mocapinterp.fill(trial, method="auto", markers=["PV2"])
    filled = [r for r in report if r.filled]
    assert filled and filled[0].estimated_rmse is not None
    png = plot_fill(trial, out, ["PV2"], tmp_path / "f.png", report=report)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # a report with a gap left unfilled and one without an estimate draws as well
    report[0].estimated_rmse = float("nan")
    assert plot_fill(trial, out, ["PV2", "LFT1"], tmp_path / "g.png", report=report).exists()
    assert np.array_equal(trial.points[~trial.missing], out.points[~trial.missing])


def test_gap_map_codes_every_sample(sample_path):
    from mocapinterp.plot import FILLED, MEASURED, MISSING, gap_map

    trial = mocapinterp.read(sample_path)
    out, _ = mocapinterp.fill(trial, method="linear")
    codes = gap_map(trial, out)
    assert codes.shape == (trial.points.shape[1], trial.points.shape[0])
    missing_before = np.isnan(trial.points).any(axis=2).T
    missing_after = np.isnan(out.points).any(axis=2).T
    assert np.array_equal(codes == MEASURED, ~missing_before)
    assert np.array_equal(codes == FILLED, missing_before & ~missing_after)
    assert np.array_equal(codes == MISSING, missing_after)
    assert (codes == FILLED).sum() == out.filled.sum() - trial.filled.sum()


def _rec(marker, length, est, filled=True):
    from mocapinterp.fill import FillRecord

    return FillRecord(marker, 0, length, length, "interior", "m", filled, None, est)


@pytest.mark.parametrize(("records", "n", "expected"), [
    ([_rec("A", 5, 1.0), _rec("B", 5, 3.0)], 6, ["B", "A"]),  # the worst estimate first
    ([_rec("A", 5, 9.0), _rec("B", 5, None)], 6, ["B", "A"]),  # no estimate: worst of all
    ([_rec("A", 5, float("nan")), _rec("B", 5, 9.0)], 6, ["A", "B"]),
    ([_rec("A", 5, 1.0), _rec("B", 50, 1.0)], 6, ["B", "A"]),  # then the most samples
    ([_rec("A", 5, 1.0), _rec("A", 5, 7.0), _rec("B", 5, 5.0)], 6, ["A", "B"]),  # per marker
    ([_rec("A", 5, 1.0, filled=False), _rec("B", 5, 1.0)], 6, ["B"]),  # filled gaps only
    ([_rec(m, 5, float(i)) for i, m in enumerate("ABCDEFGH")], 3, ["H", "G", "F"]),
    ([], 6, []),
])
def test_markers_to_show(records, n, expected):
    from mocapinterp.plot import markers_to_show

    assert markers_to_show(records, n) == expected


def test_plot_fill_without_the_overview(tmp_path, sample_path):
    trial = mocapinterp.read(sample_path)
    out, report = mocapinterp.fill(trial, method="linear")
    assert plot_fill(trial, out, ["PV2"], tmp_path / "n.png", report=report,
                     overview=False).exists()


def test_plot_gaps_of_some_markers(tmp_path, sample_path):
    from mocapinterp.plot import plot_gaps

    trial = mocapinterp.read(sample_path)
    assert plot_gaps(trial, tmp_path / "a.png", markers=["PV2", "LFT1"]).exists()
    with pytest.raises(KeyError, match="no marker 'XX'"):  # as fill's markers=
        plot_gaps(trial, tmp_path / "b.png", markers=["XX"])
