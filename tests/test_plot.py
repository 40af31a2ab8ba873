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


def _empty_trial(frames, markers):
    shape = (frames, markers, 3)
    return mocapinterp.Trial(np.ones(shape), np.ones(shape[:2]),
                             [f"M{i}" for i in range(markers)], rate=100.0)


@pytest.mark.parametrize(("frames", "markers", "text"), [
    (0, 3, "nothing to draw: the trial has no frames (3 markers)"),
    (0, 1, "nothing to draw: the trial has no frames (1 marker)"),
    (10, 0, "nothing to draw: the trial has no markers (10 frames)"),
    (0, 0, "nothing to draw: the trial has no frames (0 markers)"),
])
@pytest.mark.parametrize("draw", ["gaps", "fill"])
def test_a_trial_with_nothing_to_draw_gets_a_picture_saying_so(tmp_path, monkeypatch, frames,
                                                              markers, text, draw):
    import warnings

    from mocapinterp import plot

    drawn = []
    save = plot._save
    monkeypatch.setattr(plot, "_save", lambda fig, path: drawn.append(
        [t.get_text() for t in fig.texts]) or save(fig, path))
    t = _empty_trial(frames, markers)
    png = tmp_path / "p.png"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no matplotlib warning either
        if draw == "gaps":
            plot.plot_gaps(t, png)
        else:
            plot.plot_fill(t, t, t.labels[:1], png, report=[])
    assert drawn == [[text]] and png.read_bytes()[:4] == b"\x89PNG"


def test_plot_fill_draws_every_marker_of_a_shared_label_with_its_own_gaps(tmp_path, monkeypatch):
    from mocapinterp import plot

    k = np.arange(60.0)[:, None]
    pts = np.stack([np.hstack([k + 10 * j, 2 * k, 0 * k + j]) for j in range(3)], 1)
    pts[10:14, 0] = np.nan
    pts[30:33, 2] = np.nan
    trial = mocapinterp.Trial(pts, np.where(np.isnan(pts[..., 0]), -1.0, 1.0), ["A", "B", "A"],
                              rate=100.0)
    out, report = mocapinterp.fill(trial, "linear", estimate=False)
    titles = []
    save = plot._save
    monkeypatch.setattr(plot, "_save", lambda fig, path: titles.append(
        [ax.get_title(loc="left") for ax in fig.axes]) or save(fig, path))
    plot_fill(trial, out, ["A"], tmp_path / "a.png", report=report, overview=False)
    (shown,) = titles
    # two rows of three axes; each A's X titled with its own gap, in the file's frames
    assert len(shown) == 6
    assert shown[0] == "A X: frames 11..14 linear" and shown[3] == "A X: frames 31..33 linear"


def test_a_picture_is_not_written_into_a_folder_that_does_not_exist(tmp_path, sample):
    from mocapinterp.plot import plot_gaps

    with pytest.raises(FileNotFoundError, match="folder .*new.* does not exist"):
        plot_gaps(sample, tmp_path / "new" / "deep" / "g.png")
    assert list(tmp_path.iterdir()) == []  # no folder made
    with pytest.raises(ValueError, match=r"g\.txt: a picture's name ends in its format"):
        plot_gaps(sample, tmp_path / "g.txt")
    assert list(tmp_path.iterdir()) == []
    assert plot_gaps(sample, tmp_path / "g.svg").read_bytes()[:5] in (b"<?xml", b"<svg ")


@pytest.mark.parametrize("call", ["gaps", "fill"])
def test_a_picture_of_something_else_than_a_trial_is_refused(tmp_path, sample, call):
    from mocapinterp.plot import plot_gaps

    with pytest.raises(TypeError, match=r"must be a mocapinterp\.Trial"):
        if call == "gaps":
            plot_gaps(sample.points, tmp_path / "g.png")
        else:
            plot_fill(sample, "filled.c3d", ["PV2"], tmp_path / "g.png")
