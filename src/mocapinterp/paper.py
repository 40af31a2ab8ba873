"""The seed paper, reproduced: its error measure, its Tables 1–2 and Figures 1–10.

Smółka J., Skublewska-Paszkowska M., *Comparison of interpolation methods based
on real human motion data*, Przegląd Elektrotechniczny 90 (2014) 10,
doi:10.12915/pe.2014.10.54.

:func:`compare` is the paper's resampling experiment on any marker of any
trial: the marker's trajectory is resampled to each frame count and the
nearest-point error of the paper's Tables 1 and 2 is computed per method.
Its defaults are the readings of the text that reproduce the published numbers
(``docs/paper.md`` gives the evidence):

* every frame of the trial enters the resampling, a missing sample as the
  C3D file stores it, ``(0, 0, 0)`` (``missing="zeros"``);
* the first and last segment repeat the end sample as the outer neighbour
  (``boundary="clamp"``);
* the error sums, over the *original* samples, the squared distance to the
  nearest *resampled* sample (``direction="original-to-resampled"``);
* the published CMP column is ``cmp-published``; ``cmp`` is equations (3)–(4)
  as printed.

:func:`run_paper` regenerates everything into a folder; ``mocapinterp compare``
and ``mocapinterp paper`` are the command-line forms (:func:`add_commands`).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import os
import time
from collections.abc import Sequence
from importlib import resources
from pathlib import Path

import numpy as np

from ._json import json_ready
from ._validate import check_choice, check_int
from .interp._paper import PAPER_METHODS, fill_paper, zero_denominators
from .metrics import DIRECTIONS, nearest_point_error, rmse
from .resample import BOUNDARIES, frame_positions, interpolate_at, resample_points
from .trial import Trial

__all__ = [
    "MISSING_READINGS",
    "PUBLISHED",
    "bundled_trial_path",
    "compare",
    "error_curve",
    "load_trial",
    "marker_series",
    "matches_printed",
    "run_paper",
    "add_commands",
]

#: How missing samples enter the paper's resampling: as the stored ``(0, 0, 0)``
#: (the reading of the published tables), dropped (valid samples joined up), or NaN
#: (missing stays missing; the error skips undefined samples).
MISSING_READINGS = ("zeros", "skip", "nan")

#: The published tables as printed (decimal comma kept, so that the printed digits
#: are known): marker -> {samples: (BP/CM1/2 error, CMP error, CMP - BP)}.
#: The most frames `compare` resamples a marker to (about 80 bytes each: 800 MB).
_MAX_COMPARE_FRAMES = 10_000_000

#: The samples the paper removes from LFT1 (0-based, stop exclusive: 100..200).
_LFT1_CUT = (100, 201)

PUBLISHED: dict[str, dict[int, tuple[str, str, str]]] = {
    "PV2": {
        100: ("22363,1", "22363,3", "0,2"),
        200: ("5859,4", "5855,3", "-4,1"),
        300: ("2870,0", "3310,7", "440,7"),
        400: ("1774,5", "1777,0", "2,5"),
        500: ("1164,2", "1165,9", "1,7"),
        600: ("759,8", "765,2", "5,4"),
        700: ("764,2", "829,2", "65,0"),
        800: ("615,1", "688,3", "73,2"),
    },
    "LFT1": {
        100: ("156987", "157145", "158"),
        200: ("33881,2", "33892,5", "11,3"),
        300: ("14838", "14872,7", "34,7"),
        400: ("11569,8", "11527,1", "-42,7"),
        500: ("6573,52", "6557,62", "-15,9"),
        600: ("4386,63", "4430,35", "43,72"),
        700: ("3156,55", "4854,44", "1697,89"),
        800: ("3394,42", "3369,12", "-25,3"),
    },
}

_TABLE_NO = {"PV2": 1, "LFT1": 2}
_FIG_NO = {"PV2": (1, 3, 5, 7, 9), "LFT1": (2, 4, 6, 8, 10)}


def _num(printed: str) -> float:
    return float(printed.replace(",", "."))


def matches_printed(value: float, printed: str) -> bool:
    """Whether ``value`` rounds to the printed number (decimal comma allowed).

    Examples
    --------
    >>> matches_printed(4386.6347, "4386,63"), matches_printed(765.48, "765,2")
    (True, False)
    """
    decimals = len(printed.split(",")[1]) if "," in printed else 0
    return abs(value - _num(printed)) <= 0.5 * 10.0 ** -decimals + 1e-9


def bundled_trial_path() -> Path:
    """Path of the bundled ``Eb015pi.c3d`` (the paper's trial).

    Examples
    --------
    >>> p = bundled_trial_path()
    >>> p.name, p.is_file()
    ('Eb015pi.c3d', True)
    """
    return Path(str(resources.files("mocapinterp") / "data" / "Eb015pi.c3d"))


def load_trial(path: str | os.PathLike | None = None) -> Trial:
    """Read a C3D file (default: the bundled ``Eb015pi.c3d``).

    Examples
    --------
    >>> t = load_trial()
    >>> t.n_frames, t.n_markers, t.labels[23], t.labels[3]
    (450, 26, 'PV2', 'LFT1')
    """
    path = bundled_trial_path() if path is None else Path(path)
    try:
        from .c3d import read
    except ImportError:  # pragma: no cover - the reader is not there yet
        read = None
    if read is not None:
        return read(path)
    import ezc3d  # pragma: no cover - fallback while the reader is being written

    c = ezc3d.c3d(str(path))  # pragma: no cover
    pts = c["data"]["points"][:3].transpose(2, 1, 0).astype(np.float64)  # pragma: no cover
    labels = list(c["parameters"]["POINT"]["LABELS"]["value"][: pts.shape[1]])  # pragma: no cover
    res = np.where(np.isnan(pts).any(axis=2), -1.0, 1.0)  # pragma: no cover
    return Trial(pts, res, labels, rate=float(c["header"]["points"]["frame_rate"]),
                 source=str(path))  # pragma: no cover


def _trial(trial: Trial | str | os.PathLike | None) -> Trial:
    return trial if isinstance(trial, Trial) else load_trial(trial)


def marker_series(trial: Trial, marker: str, missing: str = "zeros") -> np.ndarray:
    """One marker's trajectory as the paper's resampling sees it.

    Parameters
    ----------
    trial : Trial
    marker : str
        Label.
    missing : {"zeros", "skip", "nan"}
        ``"zeros"``: every frame, missing samples as the stored ``(0, 0, 0)``;
        ``"skip"``: only the present samples, joined up; ``"nan"``: every frame,
        missing as NaN.

    Returns
    -------
    ndarray, shape (n, 3)

    Examples
    --------
    >>> p = np.array([[[1.0, 2, 3]], [[np.nan] * 3], [[4.0, 5, 6]]])
    >>> t = Trial(p, np.ones((3, 1)), ["M"], rate=50.0)
    >>> marker_series(t, "M").tolist()
    [[1.0, 2.0, 3.0], [0.0, 0.0, 0.0], [4.0, 5.0, 6.0]]
    """
    check_choice("missing", missing, MISSING_READINGS)
    p = trial.points[:, trial.marker_index(marker)].copy()
    miss = np.isnan(p).any(axis=1)
    if missing == "zeros":
        p[miss] = 0.0
    elif missing == "skip":
        p = p[~miss]
    else:
        p[miss] = np.nan
    return p


def error_curve(series: np.ndarray, counts: Sequence[int], method: str, *,
                boundary: str = "clamp", direction: str = "original-to-resampled"
                ) -> np.ndarray:
    """The paper's error for each final sample count (its Figures 5 and 6).

    Examples
    --------
    >>> t = np.arange(10.0)
    >>> line = np.stack([t, t, t], axis=1)
    >>> error_curve(line, [10, 19], "bp", boundary="linear").tolist()
    [0.0, 0.0]
    """
    check_choice("method", method, PAPER_METHODS)
    out = np.empty(len(counts))
    for k, n in enumerate(counts):  # one resampling per count, each vectorised
        # The paper's formulations, sample by sample: tangents for cr, BP's own matrix.
        r = resample_points(series, int(n), method=method, boundary=boundary, engine="segments")
        out[k] = nearest_point_error(series, r, direction=direction)
    return out


def compare(trial: Trial | str | os.PathLike | None, marker: str, frames: Sequence[int],
            methods: Sequence[str] = ("cr", "bp", "cmp"), *, missing: str = "zeros",
            boundary: str = "clamp", direction: str = "original-to-resampled") -> list[dict]:
    """The paper's resampling error of one marker, per frame count and method.

    Parameters
    ----------
    trial : Trial, path, or None
        The trial (None: the bundled ``Eb015pi.c3d``).
    marker : str
        Marker label.
    frames : sequence of int
        Final sample counts (each at least 2).
    methods : sequence of str
        Any of ``cr``, ``bp``, ``cmp``, ``cmp-published``.
    missing, boundary, direction
        The readings of the text (defaults: those that reproduce the published
        tables); see :func:`marker_series`, :func:`mocapinterp.resample.interpolate_at`
        and :func:`mocapinterp.metrics.nearest_point_error`.

    Returns
    -------
    list of dict
        ``{"marker", "frames", "method", "error"}`` per count and method
        (error in the trial's units squared).

    Examples
    --------
    >>> rec = compare(None, "PV2", [100], ["bp"])
    >>> rec[0]["marker"], rec[0]["frames"], rec[0]["method"], round(rec[0]["error"], 1)
    ('PV2', 100, 'bp', 22363.1)
    """
    t = _trial(trial)
    series = marker_series(t, marker, missing)
    if series.shape[0] < 2:
        raise ValueError(f"marker {marker!r} has fewer than 2 samples to resample")
    frames = [check_int("frames", n, minimum=2) for n in frames]
    if any(n > _MAX_COMPARE_FRAMES for n in frames):  # ~80 bytes a frame: refused, not tried
        raise ValueError(f"frames: at most {_MAX_COMPARE_FRAMES:,} per count "
                         f"(got {max(frames):,})")
    if not frames:
        raise ValueError("give at least one frame count")
    methods = [check_choice("method", m, PAPER_METHODS) for m in methods]
    check_choice("boundary", boundary, BOUNDARIES)
    check_choice("direction", direction, DIRECTIONS)
    out = []
    for m in methods:
        errs = error_curve(series, frames, m, boundary=boundary, direction=direction)
        out.extend({"marker": marker, "frames": int(n), "method": m, "error": float(e)}
                   for n, e in zip(frames, errs, strict=True))
    return out


# ------------------------------------------------------------------------ run_paper
def _atomic_text(path: Path, text: str) -> None:
    from .c3d import atomic_write_bytes

    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(text.encode("utf-8"), path, overwrite=True)


def _csv_text(header: Sequence[str], rows: Sequence[Sequence]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def _md_table(header: Sequence[str], rows: Sequence[Sequence]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def _tables(trial: Trial, out: Path) -> tuple[dict, list[str]]:
    results: dict = {}
    summary: list[str] = []
    for marker, pub in PUBLISHED.items():
        counts = sorted(pub)
        series = marker_series(trial, marker)
        err = {m: error_curve(series, counts, m) for m in PAPER_METHODS}
        header = ["samples", "published BP/CM1/2", "ours bp", "ours cr", "bp - published",
                  "bp matches", "published CMP", "ours cmp-published", "cmp-published - published",
                  "rel. diff %", "cmp-published matches", "ours cmp (eqs 3-4 as printed)",
                  "published CMP - BP", "ours cmp-published - bp", "ours cmp - bp"]
        rows = []
        n_bp = n_cmp = 0
        worst = 0.0
        for k, n in enumerate(counts):
            p_bp, p_cmp, p_diff = pub[n]
            bp, cr = err["bp"][k], err["cr"][k]
            cp, cm = err["cmp-published"][k], err["cmp"][k]
            ok_bp = matches_printed(bp, p_bp) and matches_printed(cr, p_bp)
            ok_cmp = matches_printed(cp, p_cmp)
            rel = 100.0 * (cp - _num(p_cmp)) / _num(p_cmp)
            worst = max(worst, abs(rel))
            n_bp += ok_bp
            n_cmp += ok_cmp
            rows.append([n, p_bp.replace(",", "."), f"{bp:.4f}", f"{cr:.4f}",
                         f"{bp - _num(p_bp):+.3f}", "yes" if ok_bp else "no",
                         p_cmp.replace(",", "."), f"{cp:.4f}", f"{cp - _num(p_cmp):+.4f}",
                         f"{rel:+.4f}", "yes" if ok_cmp else "no", f"{cm:.3f}",
                         p_diff.replace(",", "."), f"{cp - bp:+.3f}", f"{cm - bp:+.3f}"])
        no = _TABLE_NO[marker]
        _atomic_text(out / f"table{no}_{marker}.csv", _csv_text(header, rows))
        md = (f"# Table {no}: nearest-point error, marker {marker} (mm²)\n\n"
              f"Published values beside ours (readings: missing samples as (0,0,0), clamped "
              f"ends, sum over original samples of the squared distance to the nearest "
              f"resampled sample). `cmp-published` is the reading that reproduces the "
              f"published CMP column; `cmp` is equations (3)-(4) as printed.\n\n"
              + _md_table(header, rows)
              + f"\nBP/CM1/2: {n_bp}/{len(counts)} match the printed digits. "
              f"CMP: {n_cmp}/{len(counts)} match the printed digits; largest relative "
              f"difference {worst:.3f} %.\n")
        _atomic_text(out / f"table{no}_{marker}.md", md)
        results[marker] = {"counts": counts, "errors": {m: e.tolist() for m, e in err.items()},
                           "bp_matches": int(n_bp), "cmp_matches": int(n_cmp),
                           "cmp_worst_rel_percent": float(worst)}
        summary.append(f"Table {no} ({marker}): BP/CM1/2 {n_bp}/{len(counts)} printed digits; "
                       f"CMP {n_cmp}/{len(counts)} printed digits, worst {worst:.3f} %")
    return results, summary


def _curves(trial: Trial, out: Path) -> dict:
    from .plot import plot_error_curves

    counts = np.arange(50, 1001)
    res = {}
    for marker in PUBLISHED:
        series = marker_series(trial, marker)
        methods = ("bp", "cmp-published", "cmp")
        errs = {m: error_curve(series, counts, m) for m in methods}
        rows = [[int(n)] + [f"{errs[m][k]:.6f}" for m in methods] for k, n in enumerate(counts)]
        fig = _FIG_NO[marker][2]
        _atomic_text(out / f"fig{fig:02d}_errors_{marker}.csv",
                     _csv_text(["samples", "bp (= cr)", "cmp-published", "cmp"], rows))
        pub = {"published BP/CM1/2": {n: _num(v[0]) for n, v in PUBLISHED[marker].items()},
               "published CMP": {n: _num(v[1]) for n, v in PUBLISHED[marker].items()}}
        plot_error_curves(counts, {"bp (= cr)": errs["bp"], "cmp-published": errs["cmp-published"],
                                   "cmp (as printed)": errs["cmp"]},
                          out / f"fig{fig:02d}_errors_{marker}.png", published=pub,
                          title=f"Fig. {fig}: interpolation error vs final sample count "
                                f"(marker {marker})")
        worse = errs["cmp-published"] > errs["bp"]
        pos = errs["bp"] > 0  # at 450 samples every method returns the data: error 0
        res[marker] = {
            "cmp_published_worse_than_bp_fraction": float(worse.mean()),
            "cmp_worse_than_bp_fraction": float((errs["cmp"] > errs["bp"]).mean()),
            "median_cmp_over_bp": float(np.median(errs["cmp"][pos] / errs["bp"][pos])),
            "median_cmp_published_over_bp": float(
                np.median(errs["cmp-published"][pos] / errs["bp"][pos])),
        }
    return res


def _resample_figures(trial: Trial, out: Path) -> None:
    from .plot import plot_trajectories

    for marker in PUBLISHED:
        f1, f3 = _FIG_NO[marker][:2]
        orig = marker_series(trial, marker, "nan")
        # Drawn with missing as NaN (the paper does not plot the zeros).
        curves = [orig] + [resample_points(orig, 100, method=m, boundary="clamp")
                           for m in ("bp", "cmp", "cmp-published")]
        plot_trajectories(curves, ["original (450)", "BP = CM1/2 (100)", "CMP as printed (100)",
                                   "CMP published reading (100)"],
                          out / f"fig{f1:02d}_resample_methods_{marker}.png",
                          title=f"Fig. {f1}: resampling 450 -> 100 samples, marker {marker} "
                                f"(offset for viewing)", units=trial.units)
        curves = [orig] + [resample_points(orig, n, method="bp", boundary="clamp")
                           for n in (50, 100, 300, 800)]
        plot_trajectories(curves, ["original (450)"] + [f"BP, {n} samples" for n in
                                                        (50, 100, 300, 800)],
                          out / f"fig{f3:02d}_resample_counts_{marker}.png",
                          title=f"Fig. {f3}: trajectory shape vs final sample count, marker "
                                f"{marker} (offset for viewing)", units=trial.units)


def _gap_experiments(trial: Trial, out: Path) -> tuple[dict, list[str]]:
    from .gaps import find_gaps
    from .plot import plot_trajectories

    methods = tuple(PAPER_METHODS)
    res: dict = {}
    rows = []
    summary = []
    for marker in PUBLISHED:
        m = trial.marker_index(marker)
        pts = trial.points[:, m:m + 1].copy()
        truth = None
        a, b = _LFT1_CUT
        if marker == "LFT1":  # the paper removes samples 100..200 (0-based, inclusive)
            truth = pts[a:b, 0].copy()
            pts[a:b] = np.nan
        gaps = find_gaps(pts)
        kinds = gaps.kind
        filled = {}
        for meth in methods:
            r = fill_paper(pts, gaps, method=meth)
            p = pts.copy()
            fr, mk, _ = gaps.sample_index()
            p[fr, mk] = r.values
            filled[meth] = p[:, 0]
            for gi in range(len(gaps)):
                s, e = int(gaps.start[gi]), int(gaps.stop[gi])
                # the removed samples, in whichever gap holds them (a sample missing next
                # to them in another trial makes that gap longer)
                err = (rmse(p[a:b, 0], truth) if truth is not None and s <= a and e >= b
                       else float("nan"))
                rows.append([marker, s, e, e - s, kinds[gi], meth,
                             "yes" if r.reasons[gi] is None else "no",
                             r.reasons[gi] or "", "" if np.isnan(err) else f"{err:.3f}"])
                if not np.isnan(err):
                    res.setdefault(marker, {})[meth] = err
        if marker == "PV2":
            g = (gaps.start == 343) & (gaps.stop == 355)
            if g.any():
                vals = np.stack([filled[k][343:355] for k in methods])
                spread = np.sqrt(((vals[:, None] - vals[None]) ** 2).sum(-1)).max()
                res["PV2"] = {"interior_gap_max_spread_between_methods": float(spread)}
                trailing = [f"{int(gaps.start[i])}..{int(gaps.stop[i]) - 1}"
                            for i in range(len(gaps)) if kinds[i] == "trailing"]
                summary.append(f"PV2 real gap 343..354: filled by all methods (they differ by "
                               f"at most {spread:.2f} {trial.units})"
                               + (f"; trailing gap {', '.join(trailing)} left missing as in "
                                  "the paper" if trailing else ""))
        if marker == "LFT1":
            got = res.get(marker, {})
            summary.append(f"LFT1 with samples {a}..{b - 1} removed, RMSE vs removed samples: "
                           + (", ".join(f"{k} {v:.1f} {trial.units}" for k, v in got.items())
                              or "none (no method could fill the gap holding them)"))
        f7, f9 = _FIG_NO[marker][3:5]
        curves = [trial.points[:, m]] + [filled[k] for k in ("bp", "cmp", "cmp-published")]
        names = ["original", "BP = CM1/2", "CMP as printed", "CMP published reading"]
        hl = [None] + [np.isnan(pts[:, 0]).any(1) & ~np.isnan(filled[k]).any(1)
                       for k in ("bp", "cmp", "cmp-published")]
        what = "removed 100..200" if marker == "LFT1" else "real gaps"
        plot_trajectories(curves, names, out / f"fig{f7:02d}_fill_{marker}.png",
                          title=f"Fig. {f7}: gap filling, marker {marker} ({what}; filled "
                                f"samples circled; offset for viewing)",
                          units=trial.units, highlight=hl)
        plot_trajectories(curves, names, out / f"fig{f9:02d}_fill_xy_{marker}.png",
                          projection="xy", highlight=hl, units=trial.units,
                          title=f"Fig. {f9}: gap filling, XY projection, marker {marker} "
                                f"({what}; offset for viewing)")
    header = ["marker", "start", "stop", "length", "kind", "method", "filled", "reason",
              "rmse vs removed"]
    _atomic_text(out / "gap_filling.csv", _csv_text(header, rows))
    _atomic_text(out / "gap_filling.md",
                 "# Gap-filling experiments (0-based frames, stop exclusive; RMSE in "
                 f"{trial.units})\n\n" + _md_table(header, rows))
    return res, summary


def _speed(trial: Trial, repeats: int = 7) -> dict:
    """Time the paper's speed claim: BP (matrix form, no tangents) vs CM1/2 (tangents)."""
    pts = np.nan_to_num(trial.points)
    s = frame_positions(pts.shape[0], 20000)
    best = {}
    for m in ("bp", "cr", "cmp"):
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            interpolate_at(pts, s, m, boundary="clamp", engine="segments")
            times.append(time.perf_counter() - t0)
        best[m] = min(times)
    return {"samples": int(s.size * pts.shape[1]), "seconds": best,
            "bp_over_cr": best["bp"] / best["cr"]}


def run_paper(path: str | os.PathLike | None = None, out_dir: str | os.PathLike = "paper-results",
              *, verbose: bool = True) -> dict:
    """Regenerate the paper's results into ``out_dir``.

    Writes Tables 1–2 (Markdown and CSV, published beside ours, with
    differences), the error curves of Figures 5–6 for every count from 50 to
    1000 (CSV and PNG), Figures 1–4 and 7–10 (PNG), the gap-filling experiments
    (PV2's real gaps; LFT1 with samples 100–200 removed) with RMSE against the
    removed samples, the BP-vs-CM1/2 speed measurement, ``summary.md`` and
    ``results.json``.

    Parameters
    ----------
    path : path-like, optional
        C3D file with markers ``PV2`` and ``LFT1`` (default: the bundled trial).
    out_dir : path-like
    verbose : bool
        Print a short summary.

    Returns
    -------
    dict
        Everything in ``results.json``.

    Examples
    --------
    Skipped when the doctests run: drawing every figure takes about 10 s.

    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:  # doctest: +SKIP
    ...     r = run_paper(out_dir=d, verbose=False)
    >>> r["tables"]["PV2"]["bp_matches"], r["tables"]["LFT1"]["bp_matches"]  # doctest: +SKIP
    (8, 8)
    """
    t0 = time.perf_counter()
    trial = load_trial(path)
    for marker in PUBLISHED:
        trial.marker_index(marker)  # KeyError naming the markers when absent
    if trial.n_frames < _LFT1_CUT[1] + 1:  # refused before anything is written
        raise ValueError(f"LFT1: the paper's samples {_LFT1_CUT[0]}..{_LFT1_CUT[1] - 1} "
                         f"cannot be removed inside a trial of {trial.n_frames} frames "
                         f"(it needs {_LFT1_CUT[1] + 1})")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tables, summary = _tables(trial, out)
    curves = _curves(trial, out)
    _resample_figures(trial, out)
    gaps, gsum = _gap_experiments(trial, out)
    summary += gsum
    zeros = {}
    for marker in PUBLISHED:
        zeros[marker] = {
            "as_stored_with_zeros": int(zero_denominators(marker_series(trial, marker))[0]),
            "missing_as_missing": int(zero_denominators(marker_series(trial, marker, "nan"))[0]),
        }
    summary.append("CMP zero denominators |P[i+1]-P[i-1]| = 0: " + "; ".join(
        f"{k} {v['as_stored_with_zeros']} with the stored zeros, {v['missing_as_missing']} "
        f"on present samples" for k, v in zeros.items()))
    speed = _speed(trial)
    verdict = "faster" if speed["bp_over_cr"] < 1 else "not faster"
    summary.append(f"Speed: BP {speed['seconds']['bp'] * 1e3:.1f} ms vs CM1/2 "
                   f"{speed['seconds']['cr'] * 1e3:.1f} ms for {speed['samples']} samples: BP is "
                   f"{verdict} (ratio {speed['bp_over_cr']:.2f})")
    for marker, c in curves.items():
        summary.append(f"{marker}, counts 50..1000: cmp-published > bp at "
                       f"{100 * c['cmp_published_worse_than_bp_fraction']:.0f} % of counts; "
                       f"cmp as printed > bp at {100 * c['cmp_worse_than_bp_fraction']:.0f} % "
                       f"(median cmp/bp {c['median_cmp_over_bp']:.2f})")
    results = {"source": str(trial.source or path or bundled_trial_path()), "tables": tables,
               "curves": curves, "gap_filling": gaps, "zero_denominators": zeros,
               "speed": speed, "seconds": time.perf_counter() - t0, "summary": summary}
    _atomic_text(out / "results.json",
                 json.dumps(json_ready(results), indent=2, allow_nan=False) + "\n")
    _atomic_text(out / "summary.md", "# Reproduction of Smółka & Skublewska-Paszkowska (2014)\n\n"
                 + "\n".join(f"- {s}" for s in summary) + "\n\nSee docs/paper.md for the "
                 "readings and the evidence.\n")
    if verbose:
        print(f"paper: results in {out}/ ({results['seconds']:.1f} s)")
        for s in summary:
            print(f"  {s}")
    return results


# ------------------------------------------------------------------------ commands
def _cmd_compare(args) -> int:
    recs = compare(args.file, args.marker, args.frames, args.methods, missing=args.missing,
                   boundary=args.boundary, direction=args.direction)
    if args.json:
        print(json.dumps(json_ready(recs), indent=1, allow_nan=False))
        return 0
    methods = list(dict.fromkeys(r["method"] for r in recs))
    by = {(r["method"], r["frames"]): r["error"] for r in recs}
    print(f"nearest-point error, marker {args.marker} ({', '.join(methods)})")
    print("frames " + " ".join(f"{m:>15s}" for m in methods))
    for n in dict.fromkeys(args.frames):
        print(f"{n:6d} " + " ".join(f"{by[(m, n)]:15.3f}" for m in methods))
    if any(m.startswith("cmp") for m in methods):
        t = load_trial(args.file)
        z = int(zero_denominators(marker_series(t, args.marker, args.missing))[0])
        how = ("tangent 0 in cmp, undefined in cmp-published" if z else "none")
        print(f"CMP zero denominators |P[i+1]-P[i-1]| = 0: {z} knots ({how})")
    return 0


def _cmd_paper(args) -> int:
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} exists and is not a folder")
    run_paper(args.file, out)
    return 0


def add_commands(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``compare`` and ``paper`` subcommands to an argparse subparsers object."""
    p = subparsers.add_parser(
        "compare", help="the paper's resampling error of one marker per frame count and method",
        description="Resample one marker's trajectory to each frame count and print the "
                    "nearest-point error of the paper's Tables 1-2 (units squared).")
    p.add_argument("file", help="C3D file")
    p.add_argument("--marker", required=True, help="marker label")
    p.add_argument("--frames", required=True, type=int, nargs="+", metavar="N",
                   help="final sample counts")
    p.add_argument("--methods", nargs="+", default=["cr", "bp", "cmp"],
                   choices=list(PAPER_METHODS), metavar="METHOD",
                   help=f"methods (default: cr bp cmp; any of {', '.join(PAPER_METHODS)})")
    p.add_argument("--missing", default="zeros", choices=MISSING_READINGS,
                   help="how missing samples enter (default: zeros, as the paper)")
    p.add_argument("--boundary", default="clamp", choices=BOUNDARIES,
                   help="outer neighbour of the end segments (default: clamp, as the paper)")
    p.add_argument("--direction", default="original-to-resampled", choices=DIRECTIONS,
                   help="which set the nearest-point sum runs over (default reproduces the paper)")
    p.add_argument("--json", action="store_true",
                   help='print a JSON list of {"marker", "frames", "method", "error"}')
    p.set_defaults(func=_cmd_compare)

    p = subparsers.add_parser(
        "paper", help="regenerate the paper's tables and figures",
        description="Reproduce Tables 1-2 and Figures 1-10 of Smolka & Skublewska-Paszkowska "
                    "(2014) from a trial (default: the bundled Eb015pi.c3d).")
    p.add_argument("file", nargs="?", default=None,
                   help="C3D file (default: the bundled Eb015pi.c3d)")
    p.add_argument("--out", default="paper-results", help="output folder (default: %(default)s)")
    p.set_defaults(func=_cmd_paper)
