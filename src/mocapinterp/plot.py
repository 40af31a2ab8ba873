"""Figures with matplotlib (Agg backend, imported only when a figure is drawn).

* :func:`plot_trajectories` — 3-D trajectories or their XY projection, each one
  offset from the previous so that they can be told apart (the paper's
  Figures 1–4 and 7–10).
* :func:`plot_error_curves` — error as a function of the sample count (Figures 5–6).
* :func:`plot_gaps` — every marker's samples, measured or missing, frame by frame.
* :func:`plot_fill` — what a gap filler invented: an overview of every marker
  (:func:`gap_map`: measured, filled, still missing, frame by frame), then each chosen
  marker's coordinates against time with the filled samples highlighted.

Missing samples (NaN) are not drawn, as in the paper.
"""

from __future__ import annotations

import io
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .trial import Trial, mm_per_unit

if TYPE_CHECKING:  # annotations only: importing this module stays light
    from .fill import FillRecord

__all__ = ["MEASURED", "FILLED", "MISSING", "check_figure_path", "gap_map", "markers_to_show",
           "plot_error_curves", "plot_fill", "plot_gaps", "plot_trajectories"]

#: the codes of :func:`gap_map`
MEASURED, FILLED, MISSING = 0, 1, 2


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def figure_formats() -> list[str]:
    """The picture formats matplotlib writes, as name endings (``png``, ``svg``, ...)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    return sorted(FigureCanvasAgg.get_supported_filetypes())


def check_figure_path(path: str | os.PathLike) -> None:
    """Refuse, before anything is drawn, a picture's name whose ending is no format
    matplotlib writes, or whose folder does not exist (it is not made: as for every other
    output). :class:`ValueError` or :class:`FileNotFoundError`, text ``PATH: what``.

    Examples
    --------
    >>> check_figure_path("/nonexistent/folder/p.png")
    Traceback (most recent call last):
    ...
    FileNotFoundError: /nonexistent/folder/p.png: folder /nonexistent/folder does not exist
    >>> check_figure_path("p.txt")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: p.txt: a picture's name ends in its format: one of ..., .png, ...
    """
    suffix = Path(path).suffix.lower().lstrip(".")
    formats = figure_formats()
    if suffix not in formats:
        raise ValueError(f"{os.fspath(path)}: a picture's name ends in its format: one of "
                         f"{', '.join('.' + f for f in formats)}")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise FileNotFoundError(f"{os.fspath(path)}: folder {folder} does not exist")


def _save(fig, path: str | os.PathLike) -> Path:
    """Save ``fig`` to ``path`` atomically (:func:`~mocapinterp.c3d.atomic_write_bytes`,
    as every other output: drawn into memory, then written and renamed into place)."""
    from .c3d import atomic_write_bytes

    check_figure_path(path)
    path = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, dpi=110, format=path.suffix.lower().lstrip("."))
    atomic_write_bytes(buf.getbuffer(), path, overwrite=True)
    return path


def _nothing_to_draw(trial: Trial, path: str | os.PathLike) -> Path | None:
    """For a trial with no frames or no markers: a picture that says there is nothing to
    draw (written to ``path``, returned); None for any other trial."""
    n_frames, n_markers = trial.points.shape[:2]
    if n_frames and n_markers:
        return None
    plt = _pyplot()
    fig = plt.figure(figsize=(6, 1.2))
    what = (f"no frames ({n_markers} marker{'s' if n_markers != 1 else ''})" if not n_frames
            else f"no markers ({n_frames} frame{'s' if n_frames != 1 else ''})")
    fig.text(0.5, 0.5, f"nothing to draw: the trial has {what}", ha="center", va="center",
             fontsize=10)
    out = _save(fig, path)
    plt.close(fig)
    return out


def plot_trajectories(trajectories: Sequence[np.ndarray], names: Sequence[str],
                      path: str | os.PathLike, *, title: str = "", offset: float | None = None,
                      projection: str = "3d", units: str = "mm",
                      highlight: Sequence[np.ndarray | None] | None = None) -> Path:
    """Draw trajectories, each offset from the previous one for viewing.

    Parameters
    ----------
    trajectories : sequence of ndarray, shape (n_i, 3)
        NaN rows are not drawn.
    names : sequence of str
        Legend entries.
    path : path-like
        PNG to write (atomically).
    title : str
    offset : float, optional
        Shift between successive trajectories, along the plotted axis in which
        they are thinnest; default 1.4 times their extent along it.
    projection : {"3d", "xy"}
    units : str
        Axis unit label.
    highlight : sequence of (bool ndarray or None), optional
        Per trajectory, samples to mark (e.g. filled samples).

    Returns
    -------
    Path

    Examples
    --------
    >>> import tempfile, os
    >>> t = np.linspace(0, 6, 50)
    >>> a = np.stack([t, np.sin(t), 0 * t], axis=1)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     plot_trajectories([a, a], ["a", "b"], os.path.join(d, "f.png")).exists()
    True
    """
    if projection not in ("3d", "xy"):
        raise ValueError(f"unknown projection {projection!r}; choose one of: 3d, xy")
    if len(trajectories) != len(names):
        raise ValueError(f"{len(trajectories)} trajectories but {len(names)} names")
    plt = _pyplot()
    arrs = [np.asarray(t, dtype=np.float64) for t in trajectories]
    dims = 3 if projection == "3d" else 2
    finite = [a[np.isfinite(a).all(axis=1)] for a in arrs]
    ext = np.zeros(3)
    for a in finite:
        if a.size:
            ext = np.maximum(ext, a.max(axis=0) - a.min(axis=0))
    # Shift along the plotted axis in which the trajectories are thinnest.
    axis = int(np.argmin(np.where(ext[:dims] > 0, ext[:dims], np.inf))) if ext[:dims].any() else 0
    if offset is None:
        offset = 1.4 * ext[axis] if ext[axis] > 0 else 1.0
    step = np.zeros(3)
    step[axis] = offset
    fig = plt.figure(figsize=(8, 6))
    ax = fig.add_subplot(111, projection="3d") if projection == "3d" else fig.add_subplot(111)
    for k, (a, name) in enumerate(zip(arrs, names, strict=True)):
        b = a + k * step
        style = "-" if len(b) > 150 else ".-"
        if projection == "3d":
            line, = ax.plot(b[:, 0], b[:, 1], b[:, 2], style, lw=1, ms=2, label=name)
        else:
            line, = ax.plot(b[:, 0], b[:, 1], style, lw=1, ms=2, label=name)
        if highlight is not None and highlight[k] is not None and np.any(highlight[k]):
            h = np.asarray(highlight[k], dtype=bool)
            if projection == "3d":
                ax.plot(b[h, 0], b[h, 1], b[h, 2], "o", ms=3, color=line.get_color(), mfc="none")
            else:
                ax.plot(b[h, 0], b[h, 1], "o", ms=3, color=line.get_color(), mfc="none")
    names_ax = [f"{c} [{units}]" + (" (offset)" if k == axis else "") for k, c in enumerate("XYZ")]
    ax.set_xlabel(names_ax[0])
    ax.set_ylabel(names_ax[1])
    if projection == "3d":
        ax.set_zlabel(names_ax[2])
    else:
        ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out = _save(fig, path)
    plt.close(fig)
    return out


def plot_error_curves(counts: np.ndarray, errors: Mapping[str, np.ndarray],
                      path: str | os.PathLike, *, title: str = "", units: str = "mm",
                      published: Mapping[str, Mapping[int, float]] | None = None) -> Path:
    """Error against the final sample count, one line per method (log scale).

    Parameters
    ----------
    counts : ndarray
        Sample counts.
    errors : mapping of method name to ndarray
        Error per count.
    path : path-like
        PNG to write.
    published : mapping of name to {count: value}, optional
        Published values drawn as markers.

    Returns
    -------
    Path

    Examples
    --------
    >>> import tempfile, os
    >>> n = np.arange(50, 60)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     plot_error_curves(n, {"bp": 1e4 / n}, os.path.join(d, "e.png")).exists()
    True
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for name, e in errors.items():
        ax.plot(counts, e, lw=0.8, label=name)
    if published:
        for (name, vals), mk in zip(published.items(), "os^v", strict=False):
            ks = sorted(vals)
            ax.plot(ks, [vals[k] for k in ks], mk, mfc="none", color="k", label=name)
    ax.set_yscale("log")
    ax.set_xlabel("number of samples after resampling")
    ax.set_ylabel(f"nearest-point error [{units}²]")
    ax.set_title(title, fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out = _save(fig, path)
    plt.close(fig)
    return out


def gap_map(trial_before: Trial, trial_after: Trial) -> np.ndarray:
    """Markers x frames: :data:`MEASURED` where the sample was there before the fill,
    :data:`FILLED` where the fill added it, :data:`MISSING` where it is missing still.

    Examples
    --------
    >>> from mocapinterp import Trial
    >>> p = np.ones((5, 1, 3)); q = p.copy(); q[1:3] = np.nan; r = p.copy(); r[2] = np.nan
    >>> gap_map(Trial(q, np.ones((5, 1)), ["M"], rate=1.0),
    ...         Trial(r, np.ones((5, 1)), ["M"], rate=1.0)).tolist()
    [[0, 1, 2, 0, 0]]
    """
    before = np.isnan(trial_before.points).any(axis=2)
    after = np.isnan(trial_after.points).any(axis=2)
    if before.shape != after.shape:
        raise ValueError("trial_before and trial_after must have the same frames and markers")
    codes = np.where(after, MISSING, np.where(before, FILLED, MEASURED)).astype(np.int8)
    return codes.T


def plot_gaps(trial: Trial, path: str | os.PathLike, trial_after: Trial | None = None,
              markers: Sequence[str] | None = None) -> Path:
    """Every marker's samples frame by frame: measured and missing (with ``trial_after``,
    a fill of ``trial``: also what it filled), one row per marker (:func:`gap_map`);
    ``markers``: only these (every marker of a label that several share), in the trial's
    order. A trial with no frames or no markers gets a picture that says there is nothing
    to draw.

    Examples
    --------
    >>> import tempfile, os
    >>> from mocapinterp import Trial
    >>> p = np.ones((30, 2, 3)); p[5:9, 1] = np.nan
    >>> with tempfile.TemporaryDirectory() as d:
    ...     plot_gaps(Trial(p, np.ones((30, 2)), ["A", "B"], rate=10.0),
    ...               os.path.join(d, "gaps.png")).exists()
    True
    """
    from ._validate import check_labels, check_trial

    check_trial("trial", trial)
    if trial_after is not None:
        check_trial("trial_after", trial_after)
    rows = np.arange(trial.points.shape[1]) if markers is None else np.array(
        sorted(set(check_labels("markers", markers, trial.labels))), dtype=int)
    empty = _nothing_to_draw(trial, path)
    if empty is not None:
        return empty
    plt = _pyplot()
    fig = plt.figure(figsize=(11, min(12.0, max(1.6, 0.14 * rows.size)) + 0.9))
    codes = gap_map(trial, trial if trial_after is None else trial_after)[rows]
    _draw_gap_map(fig.add_subplot(), codes, trial, (), rows)
    fig.tight_layout()
    out = _save(fig, path)
    plt.close(fig)
    return out


def markers_to_show(report: Sequence, n: int = 6) -> list[str]:
    """The ``n`` filled markers most worth a look: those with the largest estimated
    error of a filled gap first (gaps without an estimate count as the largest: nothing
    vouches for them), then those with the most filled samples.

    Examples
    --------
    >>> from mocapinterp.fill import FillRecord
    >>> r = [FillRecord("A", 0, 9, 9, "interior", "xpred", True, None, 0.5),
    ...      FillRecord("B", 0, 2, 2, "interior", "lpca", True, None, 4.0),
    ...      FillRecord("C", 3, 5, 2, "interior", "rigid", False, "no donors"),
    ...      FillRecord("D", 0, 30, 30, "interior", "xpred", True, None, 0.5)]
    >>> markers_to_show(r, 2)
    ['B', 'D']
    """
    worst: dict[str, float] = {}
    samples: dict[str, int] = {}
    for r in report:
        if not r.filled:
            continue
        est = np.inf if r.estimate_mm is None else r.estimate_mm
        worst[r.marker] = max(worst.get(r.marker, -np.inf), est)
        samples[r.marker] = samples.get(r.marker, 0) + int(r.length)
    return sorted(worst, key=lambda m: (-worst[m], -samples[m], m))[:n]


def _draw_gap_map(ax, codes: np.ndarray, trial, shown: Sequence[int],
                  rows: np.ndarray | None = None) -> None:
    """The map of ``codes`` (markers x frames) on ``ax``; ``rows``: the trial's marker
    index of each row (default: all of them, in order); ``shown``: markers in bold."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    rows = np.arange(codes.shape[0]) if rows is None else np.asarray(rows)
    shown = {int(np.flatnonzero(rows == m)[0]) for m in shown if (rows == m).any()}
    labels = [trial.labels[int(m)] for m in rows]

    colours = ["0.85", "C3", "0.15"]
    t = trial.times
    dt = 1.0 / trial.rate if trial.rate else 1.0
    ax.imshow(codes, aspect="auto", interpolation="nearest", cmap=ListedColormap(colours),
              vmin=0, vmax=2, extent=(t[0] - dt / 2, t[-1] + dt / 2, codes.shape[0] - 0.5,
                                      -0.5))
    n = codes.shape[0]
    # as many names as fit at 6 points, about 0.1 in each
    height_in = ax.get_position().height * ax.figure.get_figheight()
    step = max(1, int(np.ceil(n * 0.1 / max(height_in, 0.1))))
    ticks = sorted(set(range(0, n, step)) | set(shown))
    ax.set_yticks(ticks)
    ax.set_yticklabels([labels[i] for i in ticks], fontsize=6)
    computed = np.asarray(trial.computed, bool)[rows]  # model outputs: never filled
    for lab, i in zip(ax.get_yticklabels(), ticks, strict=True):
        if i in shown:
            lab.set_fontweight("bold")
        if computed[i]:
            lab.set_color("0.55")
            lab.set_fontstyle("italic")
    counts = [int((codes == c).sum()) for c in (MEASURED, FILLED, MISSING)]
    names = ["measured", "filled", "still missing" if counts[FILLED] else "missing"]
    ax.legend(handles=[Patch(color=colours[c], label=f"{names[c]} ({counts[c]:,} samples)")
                       for c in (MEASURED, FILLED, MISSING) if c != FILLED or counts[FILLED]],
              fontsize=7, loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=3,
              borderaxespad=0.2, frameon=False)
    n_computed = int(computed.sum())
    kind, total = ("point" if n_computed else "marker"), trial.points.shape[1]
    ax.set_title((f"every {kind} ({n})" if n == total else f"{n} of {total} {kind}s")
                 + ("; in bold, those drawn below" if len(shown) else "")
                 + (f"; in grey italics, {n_computed} computed points (model outputs, never "
                    "filled)" if n_computed else ""), fontsize=8, loc="left")
    ax.set_xlabel("time [s]", fontsize=8)


def plot_fill(trial_before: Trial, trial_after: Trial, marker_labels: Sequence[str] | str,
              path: str | os.PathLike, report: Sequence[FillRecord] | None = None, *,
              overview: bool = True) -> Path:
    """Show what was filled: X, Y, Z against time, filled samples highlighted.

    Parameters
    ----------
    trial_before, trial_after : Trial
        The trial before and after filling (same frames and markers).
    marker_labels : str or sequence of str
        Markers to draw (one row each; a label that several markers share draws every
        one of them).
    path : path-like
        PNG to write.
    report : sequence of FillRecord, optional
        The fill's report (:func:`mocapinterp.fill`). With it, each filled gap is
        shaded, its method and estimated RMSE (with its 80 % range) are named in the
        row's title, and the fill carries a band of ± the estimate / √3 on each axis
        (the per-axis share of the 3-D RMSE, were it spread evenly over the axes).
    overview : bool
        Draw, above the rows, every marker's samples frame by frame: measured, filled
        and still missing (:func:`gap_map`), the markers drawn below in bold.

    Returns
    -------
    Path

    Notes
    -----
    A trial with no frames or no markers gets a picture that says there is nothing to
    draw (``marker_labels`` may then be empty).

    Examples
    --------
    >>> import tempfile, os
    >>> from mocapinterp import Trial
    >>> t = np.arange(20.0)
    >>> p = np.stack([t, t ** 2, 0 * t], axis=1)[:, None, :]
    >>> a = Trial(np.where((t > 5) & (t < 9), np.nan, 1)[:, None, None] * p,
    ...           np.ones((20, 1)), ["M"], rate=10.0)
    >>> b = Trial(p, np.ones((20, 1)), ["M"], rate=10.0)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     plot_fill(a, b, ["M"], os.path.join(d, "fill.png")).exists()
    True
    """
    from ._validate import check_labels, check_trial

    check_trial("trial_before", trial_before)
    check_trial("trial_after", trial_after)
    if isinstance(marker_labels, str):
        marker_labels = [marker_labels]
    if trial_before.points.shape != trial_after.points.shape:
        raise ValueError("trial_before and trial_after must have the same frames and markers")
    marker_labels = list(marker_labels)
    if not marker_labels:
        empty = _nothing_to_draw(trial_after, path)
        if empty is not None:
            return empty
        raise ValueError("no markers to plot")
    # every marker of each label, in the order asked, each once
    idx = list(dict.fromkeys(check_labels("marker_labels", marker_labels,
                                          trial_after.labels)))
    empty = _nothing_to_draw(trial_after, path)
    if empty is not None:
        return empty
    plt = _pyplot()
    t = trial_after.times
    map_h = min(6.0, max(1.2, 0.12 * trial_after.points.shape[1])) if overview else 0.0
    fig = plt.figure(figsize=(11, 2.2 * len(idx) + 0.6 + map_h + (0.6 if overview else 0)))
    grid = fig.add_gridspec(len(idx) + bool(overview), 3,
                            height_ratios=([map_h] if overview else []) + [2.2] * len(idx))
    if overview:
        _draw_gap_map(fig.add_subplot(grid[0, :]), gap_map(trial_before, trial_after),
                      trial_after, idx)
    axes = np.empty((len(idx), 3), dtype=object)
    for row in range(len(idx)):
        for c in range(3):
            share = axes[0, 0] if (row or c) else None
            axes[row, c] = fig.add_subplot(grid[row + bool(overview), c], sharex=share)
    for row, m in enumerate(idx):
        before = trial_before.points[:, m]
        after = trial_after.points[:, m]
        new = np.isnan(before).any(axis=1) & ~np.isnan(after).any(axis=1)
        label = trial_after.labels[m]
        gaps = [r for r in (report or ()) if r.filled and (
            r.marker_index == m if r.marker_index is not None else r.marker == label)]
        for c, axis_name in enumerate("XYZ"):
            ax = axes[row, c]
            ax.plot(t, after[:, c], color="0.6", lw=0.8)
            ax.plot(t, before[:, c], color="C0", lw=1.2, label="measured")
            for k, r in enumerate(gaps):
                ax.axvspan(t[r.start], t[r.stop - 1], color="C3", alpha=0.08, lw=0)
                if r.estimate_mm is not None:
                    # the report's mm back in the trial's units
                    half = r.estimate_mm / mm_per_unit(trial_after.units) / np.sqrt(3.0)
                    sl = slice(r.start, r.stop)
                    ax.fill_between(t[sl], after[sl, c] - half, after[sl, c] + half,
                                    color="C3", alpha=0.25, lw=0,
                                    label="estimated error" if k == 0 else None)
            if new.any():
                ax.plot(t[new], after[new, c], ".", color="C3", ms=3, label="filled")
            if c == 0 and gaps:  # which gaps, by what, how uncertain: from the left edge,
                # a line each (one line ran into the next plot's title)
                ax.set_title(f"{label} X: {_gap_summary(gaps, sep=chr(10))}", fontsize=7,
                             loc="left")
            else:
                ax.set_title(f"{label} {axis_name}", fontsize=9)
            if row == len(idx) - 1:
                ax.set_xlabel("time [s]")
            if c == 0:
                ax.set_ylabel(trial_after.units)
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    out = _save(fig, path)
    plt.close(fig)
    return out


def _gap_summary(gaps: Sequence, shown: int = 2, sep: str = "; ") -> str:
    """'frames 344..355 xpred ±0.8 mm (0.4-1.9); ...' for a marker's filled gaps (the
    first ``shown``, joined by ``sep``; the file's frame numbers, first and last, as
    ``gaps`` and the command line's messages have them; the report's estimates, and their
    80 % range where there is one, in mm).

    Examples
    --------
    >>> from mocapinterp.fill import FillRecord
    >>> r = [FillRecord("PV2", 343, 355, 12, "interior", "xpred", True, None, 0.84,
    ...                 estimated_rmse_low=0.41, estimated_rmse_high=1.9),
    ...      FillRecord("PV2", 400, 402, 2, "interior", "gcv", True)]
    >>> _gap_summary(r)
    'frames 344..355 xpred ±0.84 mm (0.41-1.9); frames 401..402 gcv'
    >>> _gap_summary(r, shown=1)
    'frames 344..355 xpred ±0.84 mm (0.41-1.9); +1 more'
    """
    parts = []
    for r in gaps[:shown]:
        est = "" if r.estimate_mm is None else f" ±{r.estimate_mm:.2g} mm"
        if est and r.estimated_rmse_low is not None and r.estimated_rmse_high is not None:
            est += f" ({r.estimated_rmse_low:.2g}-{r.estimated_rmse_high:.2g})"
        parts.append(f"frames {r.start + r.first_frame}..{r.stop - 1 + r.first_frame} "
                     f"{r.method}{est}")
    more = f"; +{len(gaps) - shown} more" if len(gaps) > shown else ""
    return sep.join(parts) + more
