"""The picture of what was filled: drawn from the fill's own report."""

from __future__ import annotations

import numpy as np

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
