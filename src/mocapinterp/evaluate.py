"""Evaluation harness: hide artificial gaps in truly valid data, fill them, measure the error.

For every file and every gap length, gaps are placed at random but reproducible
positions (seeded by ``seed``, the file's name and the length) where the marker is
valid over the gap *and* a margin of samples on each side. Each gap is hidden on its
own (all other data as recorded, real gaps included), filled by each method, and
compared with the hidden truth: per gap the 3-D RMSE and the maximum 3-D error.
Statistics are pooled over files and also given per file; for methods that estimate
their own error (``auto``), the fraction of gaps whose estimate is within a factor 2
of the actual RMSE is reported too. The median and that share come with 95 % bootstrap
intervals (gaps resampled within each file): how far another draw of gaps from the same
trials could move them.

Measured markers only: computed points (those a file lists as angles, forces, moments,
powers, scalars, reactions or modelled markers, those exactly rigid with another point,
such as segment axes or virtual copies of a marker, and markers interpolated wherever
seen) are left out of the data, as targets and as donors. They are functions of the
markers, so they would still hold a hidden marker's true position; ``fill`` never uses
the listed ones as donors either. Artificial gaps and their margins lie on measured
samples (residual above 0) only: what the capture software already interpolated is no
truth to score against.
"""

from __future__ import annotations

import argparse
import csv
import functools
import hashlib
import io
import json
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ._blas import one_blas_thread, workers
from ._json import json_ready
from ._validate import check_bool, check_int, check_positive_float
from .auto import BLEND_PREFIX
from .fill import accepts_measured, estimating, measured_samples
from .gaps import GapSet
from .trial import mm_per_unit

__all__ = [
    "DEFAULT_LENGTHS",
    "EvalTrial",
    "add_commands",
    "available_methods",
    "bootstrap_interval",
    "evaluate",
    "evaluate_trial",
    "hidden_gaps",
    "hide_positions",
    "load_trial",
    "score_gaps",
]

DEFAULT_LENGTHS = (0.05, 0.1, 0.25, 0.5, 1.0, 2.0)


@dataclass
class EvalTrial:
    """What the harness needs from a trial: points, rate, labels and the eligible targets.

    Examples
    --------
    >>> import numpy as np
    >>> s = np.linspace(0, 6, 200)
    >>> p = np.stack([np.sin(s), np.cos(s), s], axis=1)[:, None] * 100  # one marker
    >>> t = EvalTrial("walk.c3d", p, 100.0, ["M"], np.array([True]))
    >>> t.points.shape, t.units, t.measured is None
    ((200, 1, 3), 'mm', True)
    """

    name: str
    points: np.ndarray
    rate: float
    labels: list[str]
    targets: np.ndarray  # bool per marker: may be used as an artificial-gap target
    units: str = "mm"
    extra: dict = field(default_factory=dict)
    #: frames x markers: where the sample was measured (not interpolated by the capture
    #: software); artificial gaps and their margins lie in measured data only. None: all
    #: valid samples
    measured: np.ndarray | None = None


def load_trial(path: str | os.PathLike) -> EvalTrial:
    """Read a C3D trial (or a TRC file, by its name) for evaluation: its measured
    markers only.

    Computed points are left out, as targets and as donors: those the file lists as
    model outputs (:attr:`Trial.computed <mocapinterp.Trial.computed>`: angles, forces,
    joint centres ...) and those exactly rigid with another point
    (:func:`~mocapinterp.multi._donors.computed_points`: segment axes, or a marker and its
    virtual copy, of which the harness cannot tell the measured one), points that are a
    fixed affine combination of others, and those others
    (:func:`~mocapinterp.multi._donors.affine_points`: a midpoint and its two ends, the
    markers of a noise-free rigid-body solution), and markers with
    residual 0 (interpolated) wherever they are seen, in a file whose other samples
    carry residuals (virtual markers). They are computed from the markers, so while a
    marker is hidden they would still carry its true position. ``extra["computed"]``
    lists their labels.

    ``measured`` marks the samples with a residual above 0: samples the capture
    software interpolated (residual 0) stay in the data, as in a real fill, but no
    artificial gap or its margin lies on them (they are not a measured truth). A file
    with no residual above 0 (processed output) counts every sample as measured;
    ``extra["interpolated"]`` is the number of samples left out that way.

    Examples
    --------
    >>> from importlib.resources import files
    >>> t = load_trial(files("mocapinterp") / "data" / "Eb015pi.c3d")
    >>> t.points.shape, t.rate, t.extra["computed"]
    ((450, 26, 3), 50.0, [])
    """
    from ._files import read  # C3D, or TRC for a name ending in .trc
    from .multi._donors import affine_points, computed_points

    path = Path(path)
    trial = read(path)
    points = np.asarray(trial.points, dtype=float)
    valid = ~np.isnan(points).any(axis=2)
    measured = measured_samples(trial)
    keep = ~trial.computed & (measured.any(axis=0) | ~valid.any(axis=0))
    idx = np.flatnonzero(keep)
    keep[idx[computed_points(points[:, idx], valid[:, idx], np.arange(idx.size),
                             partners=1)]] = False
    idx = np.flatnonzero(keep)
    keep[idx[affine_points(points[:, idx], valid[:, idx])]] = False
    labels = [str(s).strip() for s in trial.labels]
    return EvalTrial(path.name, points[:, keep], float(trial.rate),
                     [lab for lab, k in zip(labels, keep, strict=True) if k],
                     np.ones(int(keep.sum()), bool), str(trial.units or "mm"),
                     extra={"computed": [lab for lab, k in zip(labels, keep, strict=True)
                                         if not k],
                            "interpolated": int((valid & ~measured)[:, keep].sum())},
                     measured=measured[:, keep])


def hide_positions(valid: np.ndarray, length: int, n: int, margin: int, rng: np.random.Generator,
                   targets: np.ndarray | None = None) -> GapSet:
    """Random positions for ``n`` artificial gaps of ``length`` frames inside valid data.

    A position (marker, start) qualifies when the marker is valid on
    ``[start - margin, start + length + margin)``. Positions are drawn uniformly
    without replacement among all qualifying ones.

    Examples
    --------
    >>> import numpy as np
    >>> v = np.ones((20, 2), bool); v[:, 1] = False
    >>> g = hide_positions(v, 4, 3, 2, np.random.default_rng(0))
    >>> len(g), set(g.marker.tolist()), bool(((g.start >= 2) & (g.stop <= 18)).all())
    (3, {0}, True)
    """
    n_frames, n_markers = valid.shape
    width = length + 2 * margin
    if width > n_frames:
        return GapSet(*(np.zeros(0, np.int64),) * 3, n_frames)
    c = np.concatenate([np.zeros((1, n_markers), np.int64), np.cumsum(valid, axis=0)])
    ok = (c[width:] - c[:-width]) == width  # (n_frames - width + 1) x markers
    if targets is not None:
        ok &= np.asarray(targets, bool)[None, :]
    t, m = np.nonzero(ok)
    if t.size == 0:
        return GapSet(*(np.zeros(0, np.int64),) * 3, n_frames)
    pick = rng.choice(t.size, size=min(n, t.size), replace=False)
    start = t[pick] + margin
    order = np.lexsort((start, m[pick]))
    mk = m[pick][order].astype(np.int64)
    st = start[order].astype(np.int64)
    return GapSet(mk, st, st + length, n_frames)


def available_methods() -> dict[str, Callable]:
    """Name -> filler of every registered method (:func:`mocapinterp.fill.fillers`).

    Examples
    --------
    >>> methods = available_methods()
    >>> "linear" in methods, callable(methods["cr"])
    (True, True)
    """
    from .fill import fillers

    return fillers()


def _rng_for(seed: int, name: str, length: int) -> np.random.Generator:
    h = int(hashlib.sha256(f"{name}\0{length}".encode()).hexdigest()[:12], 16)
    return np.random.default_rng([int(seed), h])


def hidden_gaps(trial: EvalTrial, length: int, *, per_length: int = 30, seed: int = 0,
                margin: int = 3, labels_for_seed: str | None = None) -> GapSet:
    """The artificial gaps of ``length`` frames that :func:`evaluate_trial` hides in
    ``trial``: reproducible from the seed, the file's name (``labels_for_seed``, default
    ``trial.name``) and the length alone, so any share of them can be scored apart.

    Examples
    --------
    >>> from importlib.resources import files
    >>> t = load_trial(files("mocapinterp") / "data" / "Eb015pi.c3d")
    >>> g = hidden_gaps(t, 10, per_length=5)
    >>> len(g), set(g.length.tolist())
    (5, {10})
    >>> bool((hidden_gaps(t, 10, per_length=5).start == g.start).all())  # the same draw
    True
    """
    valid = ~np.isnan(trial.points).any(axis=2)
    if trial.measured is not None:
        valid &= np.asarray(trial.measured, bool)
    rng = _rng_for(seed, labels_for_seed or trial.name, int(length))
    return hide_positions(valid, int(length), per_length, margin, rng, trial.targets)


def score_gaps(trial: EvalTrial, gaps: GapSet, methods: dict[str, Callable]) -> list[dict]:
    """Hide each of ``gaps`` on its own (the rest of the trial as recorded), fill it with
    each method and score it against the hidden truth: one record per (gap, method), as
    :func:`evaluate_trial` describes.

    Examples
    --------
    A straight line, which linear interpolation fills exactly:

    >>> import numpy as np
    >>> s = np.arange(100.0)
    >>> t = EvalTrial("line", np.stack([s, 2 * s, 0 * s], 1)[:, None], 100.0, ["M"],
    ...               np.ones(1, bool))
    >>> recs = score_gaps(t, hidden_gaps(t, 5, per_length=2),
    ...                   {"linear": available_methods()["linear"]})
    >>> [(r["method"], r["length"], r["rmse"]) for r in recs]
    [('linear', 5, 0.0), ('linear', 5, 0.0)]
    """
    points = np.array(trial.points, dtype=float)  # our own copy: we hide in place
    scale = mm_per_unit(trial.units)
    # the measured samples, for the methods that validate on them (auto)
    extra = {name: ({"measured": trial.measured}
                    if trial.measured is not None and accepts_measured(func) else {})
             for name, func in methods.items()}
    records: list[dict] = []
    for i in range(len(gaps)):
        m, s, e = int(gaps.marker[i]), int(gaps.start[i]), int(gaps.stop[i])
        truth = points[s:e, m].copy()
        points[s:e, m] = np.nan
        one = gaps.select([i])
        for name, func in methods.items():
            t0 = time.perf_counter()
            try:
                res = func(points, one, rate=trial.rate, labels=trial.labels, **extra[name])
                vals = np.asarray(res.values, dtype=float)
                est = None if res.estimate is None else float(np.asarray(res.estimate)[0])
                rng = (None if res.estimate_range is None
                       else np.asarray(res.estimate_range, dtype=float).reshape(-1, 2)[0])
                used = None if not res.used else res.used[0]
            except (ValueError, np.linalg.LinAlgError) as exc:  # a method that refuses
                vals = np.full_like(truth, np.nan)
                est, rng, used = None, None, f"error: {exc}"
            dt = time.perf_counter() - t0
            err = np.linalg.norm(vals - truth, axis=1) * scale
            rmse = float(np.sqrt(np.mean(err**2)))
            records.append(dict(
                file=trial.name, method=name, length=e - s,
                seconds_length=(e - s) / trial.rate, marker=trial.labels[m],
                marker_index=m, start=s,
                rmse=rmse, max_error=float(np.max(err)),
                estimate=(est * scale if est is not None else float("nan")),
                estimate_low=(float(rng[0]) * scale if rng is not None else float("nan")),
                estimate_high=(float(rng[1]) * scale if rng is not None else float("nan")),
                used=used, seconds=dt,
            ))
        points[s:e, m] = truth
    return records


def evaluate_trial(trial: EvalTrial, lengths_frames: Sequence[int], methods: dict[str, Callable],
                   *, per_length: int = 30, seed: int = 0, margin: int = 3,
                   labels_for_seed: str | None = None) -> list[dict]:
    """Hide, fill and score artificial gaps in one trial; one record per (gap, method).

    Returns a list of dicts with keys ``file, method, length, marker, marker_index,
    start, rmse, max_error, estimate, estimate_low, estimate_high, used, seconds``
    (errors in mm; NaN when the method did not fill the gap, or gives no estimate or
    range; ``marker_index`` tells apart markers that share a label).
    The gaps of each length are :func:`hidden_gaps`, scored by :func:`score_gaps`.

    Examples
    --------
    >>> from importlib.resources import files
    >>> t = load_trial(files("mocapinterp") / "data" / "Eb015pi.c3d")
    >>> m = available_methods()
    >>> recs = evaluate_trial(t, [5, 25], {"linear": m["linear"], "cr": m["cr"]}, per_length=3)
    >>> len(recs), sorted({(r["method"], r["length"]) for r in recs})
    (12, [('cr', 5), ('cr', 25), ('linear', 5), ('linear', 25)])
    """
    records: list[dict] = []
    for length in lengths_frames:
        gaps = hidden_gaps(trial, int(length), per_length=per_length, seed=seed,
                           margin=margin, labels_for_seed=labels_for_seed)
        records.extend(score_gaps(trial, gaps, methods))
    return records


#: the most artificial gaps of one file and length that one task of a parallel
#: evaluation scores (``evaluate``'s ``jobs``): 30 gaps make three tasks, small enough
#: that two processes end together
TASK_GAPS = 10


@functools.lru_cache(maxsize=2)
def _worker_trial(path: str, name: str) -> EvalTrial:
    """A worker's copy of a trial (the tasks of one file come one after another)."""
    trial = load_trial(path)
    trial.name = name
    return trial


class _Task(NamedTuple):
    """A share of one file's gaps of one length: those ``lo`` to ``hi`` of its draw."""

    path: str
    name: str  # the file's name in the results
    seed_name: str  # the name its gaps are drawn by
    length: int
    lo: int
    hi: int
    methods: list[str]
    per_length: int
    seed: int
    margin: int
    estimates: bool = False


def _task(t: _Task) -> list[dict]:
    """One task of an evaluation, in a worker or in this process: its gaps drawn as the
    whole evaluation draws them, and scored."""
    trial = _worker_trial(t.path, t.name)
    reg = available_methods()
    gaps = hidden_gaps(trial, t.length, per_length=t.per_length, seed=t.seed,
                       margin=t.margin, labels_for_seed=t.seed_name)
    return score_gaps(trial, gaps.select(np.arange(t.lo, t.hi)),
                      {m: estimating(m, reg[m]) if t.estimates else reg[m]
                       for m in t.methods})


def _pool(n: int):
    """A process pool of ``n`` one-core workers (forked where the platform can, so that
    methods registered at run time are there too)."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    from ._blas import init_worker

    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    return ProcessPoolExecutor(n, mp_context=ctx, initializer=init_worker)


#: bootstrap resamples for the 95 % intervals of the median and of the estimates' share
BOOTSTRAP = 1000


def bootstrap_interval(values: np.ndarray, groups: np.ndarray, stat: str = "median",
                       n_boot: int = BOOTSTRAP, level: float = 0.95) -> tuple[float, float]:
    """A percentile bootstrap interval of ``stat`` ("median" or "mean") of ``values``.

    Each resample draws, within each group (file), as many values as the group has,
    with replacement: the harness draws a fixed number of gaps per file, and so does the
    bootstrap. It says how far the figure could move with another draw of gaps from the
    same trials. Reproducible (a fixed seed); ``(nan, nan)`` for no values.

    Examples
    --------
    >>> import numpy as np
    >>> v = np.arange(1.0, 101.0)
    >>> lo, hi = bootstrap_interval(v, np.zeros(100, int))
    >>> bool(40 < lo < 50.5 < hi < 61)
    True
    >>> bootstrap_interval(np.full(5, 2.0), np.arange(5))
    (2.0, 2.0)
    """
    values = np.asarray(values, float)
    groups = np.asarray(groups)
    if values.size == 0:
        return float("nan"), float("nan")
    rng = np.random.default_rng(0)
    parts = []
    for g in np.unique(groups):
        v = values[groups == g]
        parts.append(v[rng.integers(0, v.size, (n_boot, v.size))])
    sample = np.concatenate(parts, axis=1)  # n_boot x values
    reps = np.median(sample, axis=1) if stat == "median" else sample.mean(axis=1)
    a = 100 * (1 - level) / 2
    lo, hi = np.percentile(reps, [a, 100 - a])
    return float(lo), float(hi)


def _stats(recs: list[dict]) -> dict:
    r = np.array([x["rmse"] for x in recs], float)
    mx = np.array([x["max_error"] for x in recs], float)
    files = np.array([x["file"] for x in recs])
    ok = np.isfinite(r)
    out = dict(n=int(r.size), n_unfilled=int((~ok).sum()))
    if ok.any():
        out.update(median=float(np.median(r[ok])),
                   median_ci=bootstrap_interval(r[ok], files[ok]), mean=float(np.mean(r[ok])),
                   p90=float(np.percentile(r[ok], 90)), median_max=float(np.median(mx[ok])))
    else:
        out.update(median=float("nan"), median_ci=(float("nan"), float("nan")),
                   mean=float("nan"), p90=float("nan"), median_max=float("nan"))
    est = np.array([x["estimate"] for x in recs], float)
    has = np.isfinite(est) & ok
    if has.any():
        ratio = est[has] / np.maximum(r[has], 1e-9)
        within = (ratio >= 0.5) & (ratio <= 2.0)
        out["estimate_within_2x"] = float(np.mean(within))
        out["estimate_within_2x_ci"] = bootstrap_interval(within, files[has], "mean")
        out["estimate_median_ratio"] = float(np.median(ratio))
    lo = np.array([x.get("estimate_low", np.nan) for x in recs], float)
    hi = np.array([x.get("estimate_high", np.nan) for x in recs], float)
    ranged = np.isfinite(lo) & np.isfinite(hi) & ok
    if ranged.any():
        inside = (r[ranged] >= lo[ranged]) & (r[ranged] <= hi[ranged])
        out["estimate_in_range"] = float(np.mean(inside))
        out["estimate_in_range_ci"] = bootstrap_interval(inside, files[ranged], "mean")
        out["estimate_range_width"] = float(np.median(hi[ranged] / np.maximum(lo[ranged],
                                                                                1e-12)))
    out["seconds"] = float(sum(x["seconds"] for x in recs))
    return out


def _gap_key(x: dict) -> tuple:
    """What identifies one artificial gap across methods: the file (its place in the
    list where known: two files may share a name), the length, the marker (its index
    where known: labels can repeat) and the start."""
    return (x.get("file_index", x["file"]), x.get("length_key", x["length"]),
            x.get("marker_index", x["marker"]), x["start"])


#: errors below this (mm) count as this in the ratio of two methods' errors (exact fills)
RATIO_FLOOR = 1e-9


def _paired(recs: list[dict], against: str, ref: dict) -> dict:
    """One method's errors against the reference method's on the same gaps: the geometric
    mean of the per-gap ratio with its 95 % bootstrap interval, and the share of gaps
    where the method's error is lower (gaps both filled)."""
    pairs = [(ref[_gap_key(x)], x["rmse"], x["file"]) for x in recs if _gap_key(x) in ref]
    a = np.array([p[1] for p in pairs], float)
    b = np.array([p[0] for p in pairs], float)
    both = np.isfinite(a) & np.isfinite(b)
    out = dict(against=against, n_paired=int(both.sum()))
    if not both.any():
        return out | dict(ratio=float("nan"), ratio_ci=(float("nan"), float("nan")),
                          better=float("nan"))
    lr = np.log(np.maximum(a[both], RATIO_FLOOR) / np.maximum(b[both], RATIO_FLOOR))
    files = np.array([p[2] for p in pairs])[both]
    lo, hi = bootstrap_interval(lr, files, "mean")
    return out | dict(ratio=float(np.exp(lr.mean())), ratio_ci=(float(np.exp(lo)),
                                                                  float(np.exp(hi))),
                      better=float(np.mean(a[both] < b[both])))


def _frame_counts(recs: list[dict]) -> list[int]:
    """The distinct gap lengths (frames) of ``recs``, sorted.

    Examples
    --------
    >>> _frame_counts([{"length": 5}, {"length": 2}, {"length": 5}])
    [2, 5]
    """
    return sorted({int(x["length"]) for x in recs})


def summarise(records: list[dict], lengths_label: dict[int, str] | None = None, *,
              against: str | None = None) -> dict:
    """Pooled and per-file statistics of :func:`evaluate_trial` records.

    Rows are keyed by ``length_key`` (the length asked for, where the records carry it)
    and say in ``frames`` the gap lengths in frames they hold, sorted: a length in
    seconds is a different number of frames at different rates.

    With ``against`` (a method among the records), every other method's rows also say how
    its errors compare with that method's on the same gaps (:func:`_paired`): ``ratio``
    (the geometric mean of the per-gap RMSE ratio), ``ratio_ci``, ``better`` (the share
    of gaps where its error is lower) and ``n_paired``.
    """
    ref = ({_gap_key(x): x["rmse"] for x in records if x["method"] == against}
           if against is not None else {})

    def stats(method: str, v: list[dict]) -> dict:
        out = _stats(v)
        if against is not None and method != against:
            out.update(_paired(v, against, ref))
        return out

    by: dict[tuple, list] = {}
    for x in records:
        key = (x["method"], x.get("length_key", x["length"]))
        by.setdefault(key, []).append(x)
    pooled = [dict(method=k[0], length=k[1], frames=_frame_counts(v), **stats(k[0], v))
              for k, v in by.items()]
    per_file: dict[tuple, list] = {}
    for x in records:
        key = (x["file"], x["method"], x.get("length_key", x["length"]))
        per_file.setdefault(key, []).append(x)
    files = [dict(file=k[0], method=k[1], length=k[2], frames=_frame_counts(v),
                  **stats(k[1], v))
             for k, v in per_file.items()]
    used: dict[tuple, dict] = {}
    for x in records:
        if x["used"]:
            d = used.setdefault((x["method"], x.get("length_key", x["length"])), {})
            # a blend counts by its heaviest part (its parts vary from gap to gap)
            key = (x["used"] if not x["used"].startswith(BLEND_PREFIX)
                   else x["used"].split("+")[0] + "+...")
            d[key] = d.get(key, 0) + 1
    return dict(pooled=pooled, per_file=files,
                chosen=[dict(method=k[0], length=k[1], counts=v) for k, v in used.items()])


def evaluate(files: Sequence[str | os.PathLike], *, lengths: Sequence[float] | None = None,
             frames: Sequence[int] | None = None, methods: Sequence[str] | None = None,
             per_length: int = 30, seed: int = 0, margin: int = 3,
             against: str | None = None, jobs: int = 1, estimates: bool = False,
             progress: Callable[[int, int], None] | None = None) -> dict:
    """Run the harness on files and return ``{"pooled", "per_file", "chosen", "records",
    "notes"}``.

    ``lengths`` are in seconds (converted per file with its rate to the nearest frame,
    halves to even as Python's ``round``, at least one frame); ``frames`` gives lengths
    in frames instead. The ``length`` key of every result is the length in seconds (or
    in frames when ``frames`` was given), and ``frames`` lists the gap lengths in frames
    the row holds (a pooled row of a length in seconds holds each file's own). Every
    length asked for gets its rows in every file: where two lengths are the same number
    of frames in a file, the same gaps are scored under each, and a note says so. A file
    given twice (the same file by any path) is refused: its gaps would count twice.
    ``notes`` says, per file, where no artificial gap could be hidden, and why (see
    :func:`_no_gap_note`).
    ``against`` names one of the methods: the others are then also compared with it gap
    by gap (see :func:`summarise`). ``jobs`` worker processes share the work (0: one
    per core), a few gaps of one file and length at a time; the numbers are the same
    with any ``jobs`` (every fill runs with one BLAS thread), only the order in which
    the work is done differs. ``estimates`` gives the methods that make no estimate of
    their own (all but ``auto``) the one ``fill`` gives them (:func:`~mocapinterp.fill.
    estimating`), so that their estimates are scored too; it costs their validation
    fills. ``progress``, if given, is called as ``progress(done, total)`` (gaps) in this
    process as the work goes on.

    Examples
    --------
    >>> from importlib.resources import files
    >>> f = files("mocapinterp") / "data" / "Eb015pi.c3d"
    >>> r = evaluate([f], lengths=[0.1], methods=["linear"], per_length=5)
    >>> r["pooled"][0]["method"], r["pooled"][0]["n"]
    ('linear', 5)
    >>> r = evaluate([f], lengths=[0.5], methods=["cr", "lpca"], per_length=5, against="cr")
    >>> row = next(x for x in r["pooled"] if x["method"] == "lpca")
    >>> row["n_paired"], bool(row["ratio"] < 1)  # lpca's errors are a fraction of cr's
    (5, True)
    """
    per_length = check_int("per_length", per_length, minimum=1)
    margin = check_int("margin", margin, minimum=1)
    seed = check_int("seed", seed, minimum=0)
    jobs = check_int("jobs", jobs, minimum=0)
    estimates = check_bool("estimates", estimates)
    if frames is not None and lengths is not None:
        raise ValueError("give lengths (seconds) or frames, not both")
    if frames is not None:
        frames = [check_int("frames", f, minimum=1) for f in frames]
    else:
        lengths = list(DEFAULT_LENGTHS if lengths is None else lengths)
        lengths = [check_positive_float("lengths", x) for x in lengths]
    reg = available_methods()
    if methods is None:
        methods = list(reg)
    for name in methods:
        if name not in reg:
            raise ValueError(f"unknown method {name!r}; choose one of: {', '.join(reg)}")
    if against is not None and against not in methods:
        raise ValueError(f"against: {against!r} is not among the methods evaluated")
    chosen = {name: reg[name] for name in methods}
    # the plan: each file's gaps of each length, TASK_GAPS at a time (the parent reads
    # each file here; a task reads it again where it runs)
    tasks: list[_Task] = []
    where: list[tuple[dict, int]] = []  # per task: its lengths' keys and its file's index
    notes: list[str] = []
    names: set[str] = set()
    seen: dict[str, str] = {}
    for f in files:
        real = os.path.realpath(f)
        if real in seen:
            also = "" if seen[real] == str(f) else f" (also as {seen[real]})"
            raise ValueError(f"{f}: given twice{also}; its gaps would count twice: give "
                             "each file once")
        seen[real] = str(f)
    for file_index, f in enumerate(files):
        trial = load_trial(f)
        seed_name = trial.name
        # files of one name from different folders (subject1/walk.c3d, subject2/walk.c3d)
        # keep their own rows: the later ones go by their path as given (then numbered)
        trial.name = next(c for c in _unique_names(trial.name, str(f)) if c not in names)
        names.add(trial.name)
        if frames is not None:
            lf = list(frames)
            keys = lf
        else:
            lf = [max(1, int(round(x * trial.rate))) for x in lengths]
            keys = list(lengths)
        key_of: dict[int, list] = {}  # frame count -> every length asked that is it
        for f_, key in zip(lf, keys, strict=True):
            if key not in key_of.setdefault(f_, []):
                key_of[f_].append(key)
        for f_, same in key_of.items():
            if len(same) > 1:
                notes.append(
                    f"{trial.name}: {' and '.join(f'{x:g} s' for x in same)} are "
                    f"{'both' if len(same) == 2 else 'all'} {f_} frames at {trial.rate:g} Hz: "
                    "the same gaps are scored under each")
        found = set()
        for length in sorted(key_of):
            n = len(hidden_gaps(trial, length, per_length=per_length, seed=seed,
                                margin=margin, labels_for_seed=seed_name))
            if n:
                found.add(length)
            for lo in range(0, n, TASK_GAPS):
                tasks.append(_Task(str(f), trial.name, seed_name, length, lo,
                                   min(lo + TASK_GAPS, n), list(chosen), per_length, seed,
                                   margin, estimates))
                where.append((key_of[length], file_index))
        note = _no_gap_note(trial, [k for f_, k in zip(lf, keys, strict=True)
                                    if f_ not in found],
                            out_unit="frames" if frames is not None else "s", margin=margin)
        if note:
            notes.append(note)
    records: list[dict] = []
    for (same, file_index), recs in zip(where, _run_tasks(tasks, jobs, progress),
                                        strict=True):
        for j, key in enumerate(same):  # one copy of each record per length it is
            for x in recs:
                y = x if j == 0 else dict(x)
                y["length_key"] = key
                y["file_index"] = file_index
                records.append(y)
    out = summarise(records, against=against)
    out["against"] = against
    out["records"] = records
    out["notes"] = notes
    out["unit"] = "frames" if frames is not None else "s"
    return out


def _unique_names(name: str, path: str):
    """The names a file may go by in the results, first choice first: its own name, its
    path as given, then the path numbered from 2.

    Examples
    --------
    >>> import itertools
    >>> list(itertools.islice(_unique_names("walk.c3d", "s2/walk.c3d"), 4))
    ['walk.c3d', 's2/walk.c3d', 's2/walk.c3d (2)', 's2/walk.c3d (3)']
    """
    yield name
    yield path
    k = 2
    while True:
        yield f"{path} ({k})"
        k += 1


def _run_tasks(tasks: list[_Task], jobs: int, progress) -> list[list[dict]]:
    """Every task's records, in the tasks' order: in this process (``jobs`` 1, or one
    task) or in a pool of ``jobs`` workers (0: one per core), with one BLAS thread
    either way; ``progress(done, total)`` (gaps) after each task."""
    from concurrent.futures import as_completed
    from concurrent.futures.process import BrokenProcessPool

    out: list = [None] * len(tasks)
    total, done = sum(t.hi - t.lo for t in tasks), 0

    def finished(i: int, recs: list[dict]) -> None:
        nonlocal done
        out[i] = recs
        done += tasks[i].hi - tasks[i].lo
        if progress is not None:
            progress(done, total)

    def here() -> None:  # the tasks not done yet, in this process
        with one_blas_thread():  # as in a worker: the same numbers whatever jobs
            for i, t in enumerate(tasks):
                if out[i] is None:
                    finished(i, _task(t))

    try:
        n = min(workers(jobs), len(tasks))
        if n <= 1:
            here()
            return out
        pool = _pool(n)
        try:
            futures = {pool.submit(_task, t): i for i, t in enumerate(tasks)}
            for fut in as_completed(futures):
                finished(futures[fut], fut.result())
        except BrokenProcessPool:  # a worker died (out of memory, killed): the rest here
            here()
        finally:
            pool.shutdown(cancel_futures=True)
        return out
    finally:
        _worker_trial.cache_clear()  # a file may change before the next evaluation


def _no_gap_note(trial: EvalTrial, missing: Sequence, *, out_unit: str, margin: int
                 ) -> str | None:
    """Why no artificial gap of the lengths ``missing`` could be hidden in ``trial`` (None
    when every length got its gaps).

    Examples
    --------
    >>> import numpy as np
    >>> t = EvalTrial("t.c3d", np.zeros((20, 0, 3)), 100.0, [], np.ones(0, bool),
    ...               extra={"computed": ["A", "B"]})
    >>> print(_no_gap_note(t, [0.05], out_unit="s", margin=3))  # doctest: +NORMALIZE_WHITESPACE
    t.c3d: no measured marker to hide a gap in (2 points left out: computed from others,
    virtual copies, or interpolated wherever seen)
    >>> t = EvalTrial("t.c3d", np.zeros((20, 1, 3)), 100.0, ["A"], np.ones(1, bool))
    >>> _no_gap_note(t, [0.5, 1.0], out_unit="s", margin=3)
    't.c3d: no 0.5 s or 1 s gap fits in measured data with 3 valid samples on each side'
    """
    if not missing:
        return None
    left = len(trial.extra.get("computed", []))
    why = (f" ({left} points left out: computed from others, virtual copies, or "
           "interpolated wherever seen)" if left else "")
    if trial.points.shape[1] == 0:
        return f"{trial.name}: no measured marker to hide a gap in{why}"
    if np.isnan(trial.points).any(axis=2).all():
        return f"{trial.name}: no measured marker is ever seen{why}"
    what = " or ".join(f"{k:g} {out_unit}" for k in missing)
    return (f"{trial.name}: no {what} gap fits in measured data with {margin} valid samples "
            "on each side")


# --------------------------------------------------------------------------------------
# command line


def _fmt(v: float, digits: int = 2) -> str:
    return "-" if not np.isfinite(v) else f"{v:.{digits}f}"


def _fmt_ci(ci, scale: float = 1.0, digits: int = 2) -> str:
    if ci is None or not np.isfinite(ci).all():
        return "-"
    return f"{scale * ci[0]:.{digits}f}-{scale * ci[1]:.{digits}f}"


def format_table(result: dict) -> str:
    """A plain-text table of the pooled results (one row per method, one block per length)."""
    unit = result.get("unit", "s")
    lines = []
    rows = sorted(result["pooled"], key=lambda r: (r["length"], r["median"]
                                                    if np.isfinite(r["median"]) else 1e99))
    in_s = unit == "s"
    lines.append(f"{'length':>8} " + (f"{'frames':>7} " if in_s else "")
                 + f"{'method':<10} {'n':>5} {'unfilled':>8} {'median':>8} "
                 f"{'95% CI':>11} {'mean':>8} {'p90':>8} {'med.max':>8} {'est<=2x':>8} "
                 f"{'95% CI':>8} {'in 80%':>7} {'95% CI':>8}")
    against = result.get("against")
    if against:
        lines[-1] += f" {'x ' + against:>8} {'95% CI':>11} {'better':>7}"
    for r in rows:
        est = r.get("estimate_within_2x")
        inr = r.get("estimate_in_range")
        frames = ",".join(str(n) for n in r.get("frames", ()))
        line = (
            f"{str(r['length']) + unit:>8} " + (f"{frames:>7} " if in_s else "")
            + f"{r['method']:<10} {r['n']:>5} {r['n_unfilled']:>8} "
            f"{_fmt(r['median']):>8} {_fmt_ci(r.get('median_ci')):>11} {_fmt(r['mean']):>8} "
            f"{_fmt(r['p90']):>8} {_fmt(r['median_max']):>8} "
            f"{('-' if est is None else f'{100 * est:.1f}%'):>8} "
            f"{_fmt_ci(r.get('estimate_within_2x_ci'), 100, 0):>8} "
            f"{('-' if inr is None else f'{100 * inr:.1f}%'):>7} "
            f"{_fmt_ci(r.get('estimate_in_range_ci'), 100, 0):>8}")
        if against:
            better = r.get("better", float("nan"))
            line += (f" {_fmt(r.get('ratio', float('nan')), 3):>8} "
                     f"{_fmt_ci(r.get('ratio_ci'), 1, 3):>11} "
                     f"{('-' if not np.isfinite(better) else f'{100 * better:.0f}%'):>7}")
        lines.append(line)
    lines.append("3-D RMSE per gap in mm; est<=2x: share of gaps whose own error estimate is "
                 "within a factor 2 of the actual RMSE; in 80%: share of gaps whose actual "
                 "RMSE is inside the 80 % range given with the estimate; 95% CI: where "
                 "another draw of gaps from the same files could put the figure "
                 "(bootstrap)")
    if in_s:
        lines.append("frames: the gap lengths in frames the row holds (each file's rate "
                     "turns the seconds into its own number of frames)")
    if against:
        lines.append(f"x {against}: geometric mean over the gaps of the RMSE / {against}'s "
                     f"RMSE on the same gap; better: share of gaps with the lower RMSE")
    return "\n".join(lines)


def _cell(v: object) -> object:
    """A CSV cell: empty for a missing value (None, NaN, infinite), frame counts joined
    by spaces."""
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return ""
    if isinstance(v, list | tuple):
        return " ".join(str(x) for x in v)
    return v


def _csv(result: dict) -> str:
    """The pooled and per-file rows as CSV (quoted where needed; missing values empty).

    Examples
    --------
    >>> row = dict(file="walk,1.c3d", method="linear", length=0.1, frames=[5], n=2,
    ...            n_unfilled=2, median=float("nan"), mean=float("nan"),
    ...            p90=float("nan"), median_max=float("nan"))
    >>> print(_csv({"pooled": [], "per_file": [row]}).splitlines()[1])
    file,"walk,1.c3d",linear,0.1,2,2,,,,,,,,,,,,,,,,,,,5
    """
    cols = ["scope", "file", "method", "length", "n", "n_unfilled", "median", "median_ci_low",
            "median_ci_high", "mean", "p90", "median_max", "estimate_within_2x",
            "estimate_within_2x_ci_low", "estimate_within_2x_ci_high", "estimate_in_range",
            "estimate_in_range_ci_low", "estimate_in_range_ci_high", "estimate_range_width",
            "against", "ratio", "ratio_ci_low", "ratio_ci_high", "better", "frames"]
    buf = io.StringIO()
    out = csv.writer(buf, lineterminator="\n")
    out.writerow(cols)
    for scope, rows in (("pooled", result["pooled"]), ("file", result["per_file"])):
        for r in rows:
            mci = r.get("median_ci", ("", ""))
            eci = r.get("estimate_within_2x_ci", ("", ""))
            rci = r.get("estimate_in_range_ci", ("", ""))
            vals = [scope, r.get("file", ""), r["method"], r["length"], r["n"], r["n_unfilled"],
                    r["median"], mci[0], mci[1], r["mean"], r["p90"], r["median_max"],
                    r.get("estimate_within_2x", ""), eci[0], eci[1],
                    r.get("estimate_in_range", ""), rci[0], rci[1],
                    r.get("estimate_range_width", ""), r.get("against", ""),
                    r.get("ratio", ""), *r.get("ratio_ci", ("", "")), r.get("better", ""),
                    r.get("frames", "")]
            out.writerow([_cell(v) for v in vals])
    return buf.getvalue().rstrip("\n")


def _atomic_write(path: Path, write, force: bool) -> None:
    """Write a file atomically through :func:`~mocapinterp.c3d.atomic_write_bytes` (which
    gives it the mode a plain ``open`` would, not ``mkstemp``'s 0600): ``write(buffer)``
    fills a bytes buffer first."""
    from .c3d import atomic_write_bytes

    if path.exists() and not force:
        raise ValueError(f"{path} exists; use --force to overwrite")
    buf = io.BytesIO()
    write(buf)
    atomic_write_bytes(buf.getvalue(), path, overwrite=force)


def _lines_with_intervals(ax, rows: list[dict], key: str, scale: float = 1.0) -> None:
    """One line per method of ``row[key]`` against the gap length, its 95 % bootstrap
    interval (``key + "_ci"``) shaded; all times ``scale``."""
    for mth in sorted({r["method"] for r in rows}):
        mine = sorted((r for r in rows if r["method"] == mth), key=lambda r: r["length"])
        x = [r["length"] for r in mine]
        line, = ax.plot(x, [scale * r[key] for r in mine], marker="o", label=mth)
        ci = scale * np.array([r.get(f"{key}_ci", (np.nan, np.nan)) for r in mine], float)
        if np.isfinite(ci).any():
            ax.fill_between(x, ci[:, 0], ci[:, 1], color=line.get_color(), alpha=0.12, lw=0)
    ax.set_xscale("log")
    ax.grid(True, which="both", alpha=0.3)


def plot(result: dict, path: str | os.PathLike, *, force: bool = False) -> None:
    """Median RMSE against gap length, one line per method (log-log) with its 95 %
    bootstrap interval shaded, and, for the methods that estimate their own error
    (``auto``), the share of estimates within a factor 2 beside it, with (dashed) the
    share of actual errors inside the estimates' 80 % ranges; written atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rated = [r for r in result["pooled"] if np.isfinite(r.get("estimate_within_2x", np.nan))]
    fig, axes = plt.subplots(1, 2 if rated else 1, figsize=(12 if rated else 7, 4.5),
                             squeeze=False)
    unit = f"gap length ({result.get('unit', 's')})"
    ax = axes[0, 0]
    _lines_with_intervals(ax, result["pooled"], "median")
    ax.set_yscale("log")
    ax.set(xlabel=unit, ylabel="median 3-D RMSE (mm)")
    if ax.get_lines():  # no rows, no legend (and no warning about it)
        ax.legend(fontsize=8, ncol=2)
    if rated:  # how often a method's own estimate was within a factor 2 of its error
        ax2 = axes[0, 1]
        _lines_with_intervals(ax2, rated, "estimate_within_2x", 100.0)
        ranged = [r for r in rated if np.isfinite(r.get("estimate_in_range", np.nan))]
        colour = {ln.get_label(): ln.get_color() for ln in ax2.get_lines()}
        for mth in sorted({r["method"] for r in ranged}):  # dashed: the 80 % ranges
            mine = sorted((r for r in ranged if r["method"] == mth),
                          key=lambda r: r["length"])
            ax2.plot([r["length"] for r in mine],
                     [100 * r["estimate_in_range"] for r in mine], ls="--", marker=".",
                     color=colour.get(mth), label=f"{mth}: actual inside its 80 % range")
        ax2.axhline(80, color="0.6", lw=0.8)
        ax2.set_ylim(0, 100)
        ax2.set(xlabel=unit, ylabel="estimates within x2 of the actual RMSE (%)"
                + (";\ndashed: actual RMSE inside the 80 % range (%)" if ranged else ""))
        ax2.legend(fontsize=8)
    fig.tight_layout()
    path = Path(path)
    try:
        _atomic_write(path, lambda buf: fig.savefig(buf, format=path.suffix.lstrip(".")
                                                    or "png"), force)
    finally:
        plt.close(fig)


def _handler(args: argparse.Namespace) -> int:
    from .cli import _Progress, check_side_output

    for f in args.files:
        if not Path(f).is_file():
            args.file = f
            raise ValueError("is a directory, not a C3D file" if Path(f).is_dir()
                             else "no such file")
    # before the evaluation's work: an input, an existing file, a missing folder or an
    # ending that is no picture format
    check_side_output(args.plot, args.files, args.force, figure=True)
    show = _Progress("evaluate") if sys.stderr.isatty() else None
    try:
        res = evaluate(args.files, lengths=args.lengths, frames=args.frames,
                       methods=args.methods, per_length=args.per_length, seed=args.seed,
                       margin=args.margin, against=args.against, jobs=args.jobs,
                       estimates=args.estimates, progress=show)
    finally:
        if show is not None:
            show.done()
    for note in res["notes"]:  # not an error: the other files' results stand
        print(f"note: {note}", file=sys.stderr)
    if args.plot:
        plot(res, args.plot, force=args.force)
    if args.json:
        res = {k: v for k, v in res.items() if k != "records" or args.records}
        json.dump(json_ready(res), sys.stdout, indent=1, allow_nan=False)
        sys.stdout.write("\n")
    elif args.csv:
        sys.stdout.write(_csv(res) + "\n")
    else:
        sys.stdout.write(format_table(res) + "\n")
    return 0


def add_commands(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``evaluate`` command to the CLI's subparsers."""
    p = subparsers.add_parser(
        "evaluate", help="measure gap-filling accuracy on artificial gaps in real trials",
        description="Hide artificial gaps at reproducible random positions in truly valid "
                    "data, fill them with each method and report the 3-D RMSE.")
    p.add_argument("files", nargs="+", metavar="FILE", help="C3D (or TRC) trials")
    p.add_argument("--lengths", nargs="+", type=float, default=None, metavar="S",
                   help="gap lengths in seconds (default: "
                        f"{' '.join(f'{x:g}' for x in DEFAULT_LENGTHS)})")
    p.add_argument("--frames", nargs="+", type=int, default=None, metavar="N",
                   help="gap lengths in frames instead of seconds")
    p.add_argument("--methods", nargs="+", default=None, metavar="NAME",
                   help="methods to evaluate (default: all)")
    p.add_argument("--per-length", type=int, default=30, metavar="N",
                   help="artificial gaps per file and length (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default: %(default)s)")
    p.add_argument("--against", metavar="NAME", default=None,
                   help="compare every other method with this one gap by gap (geometric "
                        "mean of the per-gap RMSE ratio, its 95%% interval, share better)")
    p.add_argument("--margin", type=int, default=3, metavar="N",
                   help="valid samples required on each side of a hidden gap "
                        "(default: %(default)s)")
    p.add_argument("--jobs", type=int, default=0, metavar="N",
                   help="worker processes (default: 0, one per core); the numbers do not "
                        "depend on it")
    p.add_argument("--estimates", action="store_true",
                   help="also estimate the fills of the methods other than auto, as fill "
                        "does, and score those estimates (slower)")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="JSON output")
    out.add_argument("--csv", action="store_true", help="CSV output (pooled and per file)")
    p.add_argument("--records", action="store_true", help="with --json: every gap's record too")
    p.add_argument("--plot", metavar="P.png", help="write a plot of median RMSE vs length")
    p.add_argument("--force", action="store_true", help="overwrite the plot file")
    p.set_defaults(func=_handler)
