"""Gap filling: choose the gaps, hand them to a method, record what was invented.

Every method is a *filler*: a function that receives the whole point array and a
batch of gaps and returns the filled samples of each gap (see
:class:`FillerResult`). This module owns everything around it: which gaps are
eligible (``max_gap``, ``markers``, leading/trailing gaps), writing the values
into a new :class:`~mocapinterp.Trial`, flagging every filled sample (stored
with residual 0 in a C3D file), and the per-gap report.
"""

from __future__ import annotations

import csv
import inspect
import io
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field

import numpy as np

from ._json import json_ready
from ._validate import (
    check_bool,
    check_callable,
    check_choice,
    check_coordinates,
    check_int,
    check_labels,
    check_max_gap,
    check_positive_float,
    check_trial,
)
from .gaps import GapSet, find_gaps
from .trial import Trial, mm_per_unit

__all__ = [
    "FillRecord",
    "FillerResult",
    "available_methods",
    "estimating",
    "fill",
    "register_filler",
    "report_text",
]


@dataclass
class FillerResult:
    """What a filler returns for a batch of gaps.

    Attributes
    ----------
    values : ndarray, shape (total gap samples, 3)
        The filled samples of every gap, concatenated in gap order (the order of
        :meth:`GapSet.sample_index`); NaN rows for gaps that were not filled.
    reasons : list of (str or None)
        Per gap: None when filled, else a short reason why not.
    estimate : ndarray or None
        Per gap: estimated RMSE of the fill in the trial's units (NaN if unknown).
    estimate_how : list of (str or None) or None
        Per gap: how ``estimate`` was obtained.
    used : list of (str or None) or None
        Per gap: the method actually used (for methods that choose, like ``auto``).
    estimate_range : ndarray, shape (n gaps, 2), or None
        Per gap: the low and high ends of a range that should hold the fill's actual
        RMSE four times in five (``auto``: measured 78-95 % on real trials), in the
        trial's units (NaN if unknown).

    Examples
    --------
    A filler that repeats the sample before each gap:

    >>> import numpy as np
    >>> from mocapinterp.gaps import find_gaps
    >>> def hold(points, gaps, *, rate, labels=None):
    ...     frames, markers, g = gaps.sample_index()
    ...     return FillerResult(points[gaps.start[g] - 1, markers], [None] * len(gaps))
    >>> p = np.arange(12.0).reshape(4, 1, 3); p[1:3] = np.nan
    >>> hold(p, find_gaps(p), rate=100.0).values.tolist()
    [[0.0, 1.0, 2.0], [0.0, 1.0, 2.0]]
    """

    values: np.ndarray
    reasons: list
    estimate: np.ndarray | None = None
    estimate_how: list | None = None
    used: list | None = None
    estimate_range: np.ndarray | None = None


Filler = Callable[..., FillerResult]


@dataclass(frozen=True)
class _Method:
    func: Filler
    multi_marker: bool
    description: str
    extrapolates: bool


_REGISTRY: dict[str, _Method] = {}

#: why a computed point's gap is left (``Trial.computed``)
COMPUTED_REASON = ("computed point (a model output the file lists under POINT): "
                   "recompute it from the filled markers")


def register_filler(name: str, func: Filler, *, multi_marker: bool, description: str,
                    extrapolates: bool | None = None, replace: bool = False) -> None:
    """Make ``func`` available as ``fill(..., method=name)`` and ``fill --method name``.

    Parameters
    ----------
    name : str
        Method name, e.g. ``"cr"``.
    func : callable
        ``func(points, gaps, *, rate, labels) -> FillerResult``.
    multi_marker : bool
        True when the method uses other markers (only those may extrapolate
        leading/trailing gaps).
    description : str
        One line for ``--help`` and the docs.
    extrapolates : bool, optional
        Whether it fills leading/trailing gaps (``extrapolate=True``); default: as
        ``multi_marker``. False for a multi-marker method that fills interior gaps only.
    replace : bool
        A name already registered (``"cr"``, or one of yours) is refused unless True.

    Raises
    ------
    ValueError, TypeError
        A name that is empty, not a string or taken (without ``replace``), a ``func``
        that cannot be called, flags that are not True or False.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapinterp import Trial
    >>> def hold(points, gaps, *, rate, labels=None):  # repeat the sample before the gap
    ...     frames, markers, g = gaps.sample_index()
    ...     return FillerResult(points[gaps.start[g] - 1, markers], [None] * len(gaps))
    >>> register_filler("hold", hold, multi_marker=False, description="repeat the last sample")
    >>> p = np.arange(12.0).reshape(4, 1, 3); p[1:3] = np.nan
    >>> out, report = fill(Trial(p, np.ones((4, 1)), ["M"], rate=100.0), "hold", estimate=False)
    >>> out.points[:, 0, 0].tolist(), report[0].method
    ([0.0, 0.0, 0.0, 9.0], 'hold')
    >>> del _REGISTRY["hold"]  # (this example's method is not kept)
    """
    if not isinstance(name, str) or not name.strip():
        raise TypeError(f"name must be a method name (a non-empty string), got {name!r}")
    check_callable("func", func, signature="(points, gaps, *, rate, labels)")
    multi_marker = check_bool("multi_marker", multi_marker)
    if extrapolates is not None:
        extrapolates = check_bool("extrapolates", extrapolates)
    replace = check_bool("replace", replace)
    if not isinstance(description, str):
        raise TypeError(f"description must be a string, got {type(description).__name__}")
    if name in _REGISTRY and not replace:
        raise ValueError(f"method {name!r} is already registered (replace=True to replace "
                         "it)")
    _REGISTRY[name] = _Method(func, multi_marker, description,
                              multi_marker if extrapolates is None else extrapolates)


def _load_methods() -> None:
    # Methods live in their own modules and register themselves on import.
    # Imported lazily so that importing mocapinterp stays cheap.
    import importlib

    for mod in ("interp._paper", "interp._single", "multi", "auto"):
        try:
            importlib.import_module(f"{__package__}.{mod}")
        except ModuleNotFoundError as exc:  # a method family not built yet
            if exc.name is None or not exc.name.startswith(__package__):
                raise


def available_methods() -> dict[str, str]:
    """Names of the fill methods with a one-line description each.

    Examples
    --------
    >>> "cr" in available_methods()
    True
    """
    _load_methods()
    return {k: v.description for k, v in sorted(_REGISTRY.items())}


def fillers() -> dict[str, Filler]:
    """Name -> filler of every fill method, in the order they were registered (the
    paper's first, ``auto`` last): what ``evaluate`` runs.

    Examples
    --------
    >>> list(fillers())[:3]
    ['cr', 'bp', 'cmp']
    """
    _load_methods()
    return {k: v.func for k, v in _REGISTRY.items()}


def default_method() -> str:
    """``"auto"`` when it is available, else ``"cr"``."""
    _load_methods()
    return "auto" if "auto" in _REGISTRY else "cr"


@dataclass
class FillRecord:
    """One row of the fill report: what happened to one gap.

    Attributes
    ----------
    marker : str
        The marker's label (labels may repeat in a file: ``marker_index`` tells such
        markers apart).
    start, stop, length : int
        The gap's 0-based samples, ``stop`` exclusive, and its number of frames.
    kind : str
        ``"interior"``, ``"leading"``, ``"trailing"`` or ``"never"``.
    method : str or None
        The method that filled the gap, or that was tried on it and left it (its error
        estimate over ``max_error``, or it could not fill it: ``filled`` is False and
        ``reason`` says why); for ``auto``, the method it chose (``blend:...`` for a
        blend). None for a gap no method was tried on (longer than ``max_gap``, at an
        end without ``extrapolate``, never visible, a computed point). Select fills by
        ``filled``, not by ``method``.
    filled : bool
    reason : str or None
        Why the gap was left (None when filled).
    estimated_rmse, estimated_rmse_low, estimated_rmse_high : float or None
        The fill's estimated RMSE and its 80 % range (which should hold the actual RMSE
        four times in five), in millimetres whatever the trial's units.
    estimate_how : str or None
        How the estimate was made, or why there is none.
    marker_index : int or None
        The marker's 0-based column in the trial (None for a record made by hand).
    first_frame : int
        The file's number of sample 0: the report's ``start_frame``/``stop_frame`` are
        ``start``/``stop`` plus it (the command line sets it to the written file's).

    Examples
    --------
    >>> import mocapinterp
    >>> trial = mocapinterp.read(mocapinterp.sample_path())
    >>> _, report = fill(trial, "cr", estimate=False)
    >>> r = next(r for r in report if r.kind == "interior")
    >>> r.marker, r.start, r.stop, r.filled, r.method, r.as_dict()["start_frame"]
    ('PV2', 343, 355, True, 'cr', 344)
    >>> report[0].filled, report[0].method, report[0].marker_index
    (False, None, 3)
    >>> import textwrap  # a method that cannot extrapolate names those that can
    >>> print(textwrap.fill(report[0].reason, 80))
    leading gap: not extrapolated (method 'cr' cannot; auto, lpca, pattern, pca,
    rigid can, with extrapolate=True or --extrapolate)
    """

    marker: str
    start: int
    stop: int
    length: int
    kind: str
    method: str | None
    filled: bool
    reason: str | None = None
    estimated_rmse: float | None = None
    estimate_how: str | None = None
    estimated_rmse_low: float | None = None
    estimated_rmse_high: float | None = None
    marker_index: int | None = None
    first_frame: int = field(default=1, repr=False)

    @property
    def estimate_mm(self) -> float | None:
        """The estimated RMSE in mm where there is one (None for a method that does not
        estimate, and where one that does could not: ``estimated_rmse`` NaN)."""
        est = self.estimated_rmse
        return None if est is None or not np.isfinite(est) else float(est)

    def as_dict(self) -> dict:
        """The record as a JSON-ready dict (the keys of ``REPORT_FIELDS``, in order);
        frame numbers in the file's own numbering too."""
        d = asdict(self)
        ff = d.pop("first_frame")
        d["start_frame"] = self.start + ff
        d["stop_frame"] = self.stop + ff  # exclusive, like stop
        return {k: d[k] for k in REPORT_FIELDS}


#: the columns of a CSV report, in order (:func:`report_text`; ``stop`` and
#: ``stop_frame`` exclusive)
REPORT_FIELDS = ["marker", "marker_index", "start", "stop", "start_frame", "stop_frame",
                 "length", "kind", "filled", "method", "estimated_rmse", "estimated_rmse_low",
                 "estimated_rmse_high", "estimate_how", "reason"]


def report_text(report: Sequence[FillRecord], kind: str = "json") -> str:
    """A fill report as text: a JSON list of records, or CSV (one row per gap, the
    columns of ``REPORT_FIELDS``). A record without an estimate (None or NaN) has
    ``null`` in JSON and an empty cell in CSV.

    Examples
    --------
    >>> r = [FillRecord("PV2", 343, 355, 12, "interior", "xpred", True, None, 0.84,
    ...                 "validation", marker_index=9)]
    >>> print(report_text(r, "csv"), end="")
    marker,marker_index,start,stop,start_frame,stop_frame,length,kind,filled,method,estimated_rmse,estimated_rmse_low,estimated_rmse_high,estimate_how,reason
    PV2,9,343,355,344,356,12,interior,True,xpred,0.84,,,validation,
    """
    check_choice("kind", kind, ("json", "csv"))
    rows = json_ready([r.as_dict() for r in report])  # no estimate (NaN): null, empty
    if kind == "json":
        return json.dumps(rows, indent=2, allow_nan=False) + "\n"
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=REPORT_FIELDS, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def fill(
    trial: Trial,
    method: str | None = None,
    *,
    max_gap: int | str | None = None,
    markers: Sequence[str] | None = None,
    max_error: float | None = None,
    max_error_on: str = "estimate",
    extrapolate: bool = False,
    estimate: bool = True,
    progress: Callable[[int, int], None] | None = None,
    jobs: int | None = None,
) -> tuple[Trial, list[FillRecord]]:
    """Fill the gaps of a trial.

    Parameters
    ----------
    trial : Trial
        The trial; it is not modified.
    method : str, optional
        A name from :func:`available_methods`; default ``"auto"`` when built,
        else ``"cr"``.
    max_gap : int or str, optional
        Longest gap to fill, in frames, or as a duration (``"0.2s"``, ``"200ms"``: the
        whole frames within it at the trial's rate); longer gaps stay missing.
    markers : list of str, optional
        Only fill these markers (default: all); a label that several markers share
        selects every one of them. An empty list is refused.
    max_error : float, optional
        Leave a gap unfilled when the method's own error estimate is larger, in
        millimetres whatever the trial's units. Gaps without an estimate are left
        unfilled too: the option asks for evidence.
    max_error_on : {"estimate", "high"}
        What ``max_error`` is compared with: the estimate itself (default), or the high
        end of its 80 % range (``estimated_rmse_high``: fill only where the error is
        unlikely to be over ``max_error``); a gap without a range then counts as one
        without an estimate.
    extrapolate : bool
        Also fill leading and trailing gaps. Only multi-marker methods can do
        this; the filled samples are flagged like any other.
    estimate : bool
        Give every fill an error estimate (default). ``auto`` makes its own; for any
        other method its fills are estimated the same way
        (:func:`mocapinterp.auto.estimate_fills`: the method refills gaps of the same
        length hidden in the marker's own data and in its nearest markers, and the
        median error there is the estimate, with an 80 % range). False skips that for
        the other methods (faster; no estimates, so no ``max_error``).
    progress : callable, optional
        ``progress(done, total)``, called as the gaps are filled by a method that
        reports it (``auto``), or estimated; the command line shows it on a terminal.
    jobs : int, optional
        Processes for a method that can share its work (``auto``, and the estimates
        of the others; 0: one per core).
        Default: the method's own choice (``auto``: one per core for 200 gaps or more,
        else this process, and always this process inside a pool worker of
        ``multiprocessing`` or ``concurrent.futures``). The numbers do not depend on it.

    Returns
    -------
    filled : Trial
        A new trial; every filled sample has ``filled`` True and residual 0.
    report : list of FillRecord
        One record per gap of the selected markers, filled or not, with why.

    Notes
    -----
    Computed points (:attr:`Trial.computed`: model outputs a file lists under
    ``POINT:ANGLES``, ``POINT:MODELED_MARKERS`` ...) are neither filled nor used as
    donors: they are functions of the markers, to be recomputed once these are filled.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapinterp import Trial
    >>> t = np.arange(10.0)
    >>> p = np.stack([t, 2 * t, t * 0], axis=1)[:, None, :].copy()
    >>> p[4:6] = np.nan
    >>> trial = Trial(p, np.where(np.isnan(p[..., 0]), -1.0, 1.0), ["M"], rate=100.0)
    >>> out, report = fill(trial, "cr")
    >>> bool(np.isnan(out.points).any()), report[0].filled
    (False, True)
    """
    check_trial("trial", trial)
    check_coordinates("trial.points", trial.points, trial.labels)
    _load_methods()
    if method is None:
        method = default_method()
    check_choice("method", method, _REGISTRY)
    max_gap = check_max_gap("max_gap", max_gap)
    gap_text = "frames"
    if isinstance(max_gap, float):  # a duration: the whole frames within it
        seconds = max_gap
        frames = seconds * trial.rate
        if not math.isfinite(frames):
            raise ValueError(f"max_gap {seconds:g} s at {trial.rate:g} Hz is more frames "
                             "than a number holds")
        max_gap = int(np.floor(frames + 1e-9))
        if max_gap < 1:
            raise ValueError(f"max_gap {seconds:g} s is shorter than one frame at "
                             f"{trial.rate:g} Hz")
        gap_text = f"frames, {seconds:g} s at {trial.rate:g} Hz"
    max_error, extrapolate, estimate = check_estimate_options(max_error, max_error_on,
                                                              extrapolate, estimate)
    jobs = check_int("jobs", jobs, minimum=0, allow_none=True)
    check_callable("progress", progress, allow_none=True)
    chosen = set(check_labels("markers", markers, trial.labels))
    spec = _REGISTRY[method]
    if extrapolate and not spec.extrapolates:
        can = [k for k, v in sorted(_REGISTRY.items()) if v.extrapolates]
        what = ("fills interior gaps only" if spec.multi_marker else "uses one marker")
        raise ValueError(
            f"method {method!r} {what} and cannot extrapolate leading or trailing gaps; "
            f"methods that can: {', '.join(can) or '(none built)'}"
        )

    gaps = find_gaps(trial.points)
    gaps = gaps.select(np.isin(gaps.marker, sorted(chosen)))
    kinds = gaps.kind
    n = len(gaps)
    lengths = gaps.length
    edge = (kinds == "leading") | (kinds == "trailing")
    never = kinds == "never"
    too_long = lengths > max_gap if max_gap is not None else np.zeros(n, dtype=bool)
    is_marker = ~trial.computed  # measured markers, not model outputs
    model = ~is_marker[gaps.marker]
    eligible = ~never & ~(edge & (not extrapolate)) & ~too_long & ~model
    reasons = np.full(n, None, dtype=object)
    if spec.extrapolates:
        edge_how = "ask with extrapolate=True, or --extrapolate"
    else:  # said for the Python user and the command line's alike
        can = [k for k, v in sorted(_REGISTRY.items()) if v.extrapolates]
        edge_how = (f"method {method!r} cannot; {', '.join(can) or '(none built)'} can, with "
                    "extrapolate=True or --extrapolate")
    # the first reason that applies, in this order of precedence
    for mask, text in ((model, "model"),
                       (too_long & ~never & ~(edge & (not extrapolate)) & ~model, None),
                       (edge & (not extrapolate) & ~never & ~model, "edge"),
                       (never & ~model, "marker is never visible")):
        for i in np.flatnonzero(mask):
            if text is None:
                reasons[i] = f"longer than max_gap ({int(lengths[i])} > {max_gap} {gap_text})"
            elif text == "edge":
                reasons[i] = f"{kinds[i]} gap: not extrapolated ({edge_how})"
            elif text == "model":
                reasons[i] = COMPUTED_REASON
            else:
                reasons[i] = text

    points = trial.points.copy()
    filled_mask = trial.filled.copy()
    residuals = trial.residuals.copy()
    estimates = np.full(n, np.nan)
    est_range = np.full((n, 2), np.nan)
    how = np.full(n, None, dtype=object)
    used = np.full(n, None, dtype=object)
    idx = np.flatnonzero(eligible)
    if idx.size:
        batch = gaps.select(idx)
        # the filler sees the measured markers only: computed points are no donors
        cols = np.flatnonzero(is_marker)
        renum = np.cumsum(is_marker) - 1
        func = estimating(method, spec.func) if estimate else spec.func
        extra = {}
        if accepts_measured(func):  # where the data is a measured truth (the estimates)
            extra["measured"] = measured_samples(trial)[:, cols]
        if progress is not None and _accepts(func, "progress"):
            extra["progress"] = progress
        if jobs is not None and _accepts(func, "jobs"):
            extra["jobs"] = jobs
        # (np.take: a contiguous copy, where points[:, cols] lays its copy out strided,
        # which every window a filler copies from it pays for)
        pts = np.take(trial.points, cols, axis=1)
        res = func(pts, GapSet(renum[batch.marker], batch.start, batch.stop, batch.n_frames),
                   rate=trial.rate, labels=[trial.labels[c] for c in cols], **extra)
        values = np.asarray(res.values, dtype=np.float64)
        if values.shape != (int(batch.length.sum()), 3):
            raise RuntimeError(f"method {method!r} returned {values.shape} values")
        frames, mk, g = batch.sample_index()
        why = np.array(res.reasons, dtype=object)
        ok = np.equal(why, None)
        # A filler must not claim a gap it left with NaN in it.
        bad = np.zeros(len(batch), dtype=bool)
        np.logical_or.at(bad, g, np.isnan(values).any(axis=1))
        for j in np.flatnonzero(ok & bad):
            why[j] = f"method {method!r} produced no value for some samples"
        ok &= ~bad
        # the estimates in millimetres (the report's and max_error's unit), whatever the
        # trial's units
        est = (np.asarray(res.estimate, dtype=np.float64) * mm_per_unit(trial.units)
               if res.estimate is not None else np.full(len(batch), np.nan))
        rng = (np.asarray(res.estimate_range, dtype=np.float64) * mm_per_unit(trial.units)
               if res.estimate_range is not None else np.full((len(batch), 2), np.nan))
        if max_error is not None:
            bar = est if max_error_on == "estimate" else rng[:, 1]
            worse = ok & ~(bar <= max_error)
            for j in np.flatnonzero(worse):
                if not np.isfinite(est[j]):
                    why[j] = "no error estimate (max_error asks for one)"
                elif not np.isfinite(bar[j]):
                    why[j] = ("no range for the error estimate (max_error_on='high' asks "
                              "for one)")
                elif max_error_on == "estimate":
                    why[j] = (f"estimated error {est[j]:.3g} mm exceeds max_error "
                              f"{max_error:g} mm")
                else:
                    why[j] = (f"estimated error {est[j]:.3g} mm, up to {bar[j]:.3g} mm (80 % "
                              f"range), exceeds max_error {max_error:g} mm")
            ok &= ~worse
        take = ok[g]
        points[frames[take], mk[take]] = values[take]
        filled_mask[frames[take], mk[take]] = True
        residuals[frames[take], mk[take]] = 0.0
        reasons[idx] = why
        estimates[idx] = est
        est_range[idx] = rng
        if res.estimate_how is not None:
            how[idx] = np.array(res.estimate_how, dtype=object)
        used[idx] = np.array(res.used, dtype=object) if res.used is not None else method

    done = eligible & np.equal(reasons, None)
    labels = trial.labels
    report = [
        FillRecord(marker=labels[m], start=a, stop=b, length=b - a, kind=k,
                   method=u if e else None, filled=d, reason=r,
                   estimated_rmse=x if x == x else None, estimate_how=h,
                   estimated_rmse_low=lo if lo == lo else None,
                   estimated_rmse_high=hi if hi == hi else None, marker_index=m,
                   first_frame=trial.first_frame)
        for m, a, b, k, u, e, d, r, x, h, (lo, hi) in zip(
            gaps.marker.tolist(), gaps.start.tolist(), gaps.stop.tolist(), kinds.tolist(),
            used.tolist(), eligible.tolist(), done.tolist(), reasons.tolist(),
            estimates.tolist(), how.tolist(), est_range.tolist(), strict=True)
    ]
    out = trial.replace(points=points, filled=filled_mask, residuals=residuals)
    return out, report


def check_estimate_options(max_error: float | None, max_error_on: str, extrapolate: bool,
                           estimate: bool) -> tuple[float | None, bool, bool]:
    """:func:`fill`'s checks of ``max_error``, ``max_error_on``, ``extrapolate`` and
    ``estimate`` (also ``batch fill``'s, before any file is read): the checked
    ``max_error``, ``extrapolate`` and ``estimate``.

    Examples
    --------
    >>> check_estimate_options(2, "high", False, True)
    (2.0, False, True)
    >>> check_estimate_options(2.0, "estimate", False, False)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: max_error needs the error estimates: they cannot be turned off with it ...
    >>> check_estimate_options(None, "high", False, True)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: max_error_on='high' (--max-error-on high) compares max_error ...
    """
    max_error = check_positive_float("max_error", max_error, allow_none=True)
    check_choice("max_error_on", max_error_on, ("estimate", "high"))
    if max_error_on == "high" and max_error is None:
        raise ValueError("max_error_on='high' (--max-error-on high) compares max_error "
                         "(--max-error MM) with the estimates' range: it needs max_error")
    extrapolate = check_bool("extrapolate", extrapolate)
    estimate = check_bool("estimate", estimate)
    if max_error is not None and not estimate:
        raise ValueError("max_error needs the error estimates: they cannot be turned off "
                         "with it (estimate=False, --no-estimate)")
    return max_error, extrapolate, estimate


def estimating(method: str, func: Filler | None = None) -> Filler:
    """``method``'s filler (or ``func``), giving an error estimate for each of its fills
    where it gives none itself: :func:`mocapinterp.auto.estimate_fills`, the estimate
    ``auto`` would make, with its 80 % range and how it was made. A method that
    estimates its own fills (``auto``) is left as it is; so is a gap it could not fill.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapinterp.gaps import find_gaps
    >>> t = np.arange(400.0)
    >>> p = np.stack([np.sin(t / 9), np.cos(t / 7), t / 50], 1)[:, None] * 100
    >>> p[200:205] = np.nan
    >>> r = estimating("pchip")(p, find_gaps(p), rate=100)
    >>> bool(r.estimate[0] > 0), r.estimate_how[0].startswith("validation:")
    (True, True)
    """
    _load_methods()
    func = _REGISTRY[method].func if func is None else func

    def run(points: np.ndarray, gaps: GapSet, *, rate: float, labels: list[str] | None = None,
            measured: np.ndarray | None = None, progress: Callable | None = None,
            jobs: int | None = None) -> FillerResult:
        kw: dict = {}
        for name, value in (("measured", measured), ("progress", progress), ("jobs", jobs)):
            if value is not None and _accepts(func, name):
                kw[name] = value
        res = func(points, gaps, rate=rate, labels=labels, **kw)
        if res.estimate is not None or len(gaps) == 0:
            return res
        from .auto import estimate_fills

        values = np.asarray(res.values, dtype=np.float64)
        g = gaps.sample_index()[2]
        ok = np.equal(np.array(res.reasons, dtype=object), None)
        np.logical_and.at(ok, g, np.isfinite(values).all(axis=1))
        est = np.full(len(gaps), np.nan)
        rng = np.full((len(gaps), 2), np.nan)
        how = np.full(len(gaps), None, dtype=object)
        idx = np.flatnonzero(ok)
        if idx.size:
            e = estimate_fills(points, gaps.select(idx), method, values[ok[g]], rate=rate,
                               labels=labels, measured=measured, jobs=jobs,
                               progress=progress)
            est[idx], rng[idx] = e.estimate, e.estimate_range
            how[idx] = np.array(e.estimate_how, dtype=object)
        return FillerResult(res.values, res.reasons, estimate=est, estimate_how=list(how),
                            used=res.used, estimate_range=rng)

    return run


def measured_samples(trial: Trial) -> np.ndarray:
    """``frames x markers``: samples measured, not interpolated by a tool (residual > 0).

    A trial with no residual above 0 (processed output, or built in memory with residual
    0) cannot tell: every valid sample counts as measured.

    Examples
    --------
    >>> import numpy as np
    >>> p = np.zeros((3, 1, 3)); p[1] = np.nan
    >>> measured_samples(Trial(p, np.array([[1.0], [-1.0], [0.0]]), ["M"], 100.0)).ravel().tolist()
    [True, False, False]
    """
    valid = ~np.isnan(trial.points).any(axis=2)
    measured = valid & (trial.residuals > 0)
    return measured if measured.any() else valid


def accepts_measured(func: Callable) -> bool:
    """Whether a filler takes ``measured=`` (where a hidden truth may be drawn)."""
    return _accepts(func, "measured")


def _accepts(func: Callable, name: str) -> bool:
    try:
        return name in inspect.signature(func).parameters
    except (TypeError, ValueError):  # pragma: no cover - builtins
        return False


def _gapset(marker: Sequence[int], start: Sequence[int], stop: Sequence[int], n_frames: int
            ) -> GapSet:
    """Build a GapSet by hand (for tests and fillers that split batches)."""
    return GapSet(np.asarray(marker, np.int64), np.asarray(start, np.int64),
                  np.asarray(stop, np.int64), int(n_frames))
