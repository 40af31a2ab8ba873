"""``fill_auto``: the steps of ``auto`` on each gap (``_fill_one``), in this process or
shared between processes."""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

import numpy as np

from .._blas import one_blas_thread, workers
from .._validate import check_choice, check_int
from ..gaps import GapSet, missing3
from ..interp._single import SINGLE_METHODS, FillerResult
from ..multi import MULTI_METHODS
from . import _params as P
from ._cases import _candidate_set, _validation_cases
from ._choice import _blend, _blend_case_errors, _blended, _choose, _mix, _plausibility, _weak
from ._common import _Gap, _Outcome, _real_fills, _Setting, _unfilled
from ._estimates import _estimate
from ._validation import _keep_cases, _scores, _validate, _without_unfilled_siblings


def _funcs() -> dict:
    out = {k: v[0] for k, v in SINGLE_METHODS.items()}
    out.update({k: v[0] for k, v in MULTI_METHODS.items()})
    return out


_SHARED: dict = {}


#: set in a pool worker process (``_blas.init_worker``: batch, evaluate): ``fill_auto``
#: then stays in it by default
IN_WORKER = False


def _serial_one_thread(points, gaps, kw, progress=None) -> FillerResult:
    """``_fill_auto_serial`` with one BLAS thread (``_blas.one_blas_thread``), in a worker
    or in this process alike: one thread is no slower here (484 of the benchmark's gaps
    took 14.8 / 15.5 s with one against 15.8 / 16.2 s with two), and ``jobs=1`` and
    ``jobs=2`` give the same numbers."""
    with one_blas_thread():
        return _fill_auto_serial(points, gaps, progress=progress, **kw)


def _chunk(args):
    lo, hi = args
    d = _SHARED
    kw = d["kw"]
    if kw.get("given") is not None:  # estimate_fills: this chunk's share of the fills
        off = d["offsets"]
        kw = dict(kw, given=kw["given"][off[lo]:off[hi]])
    return _serial_one_thread(d["points"], d["gaps"].select(np.arange(lo, hi)), kw)


def fill_auto(points: np.ndarray, gaps: GapSet, *, rate: float = 100.0,
              labels: list[str] | None = None, candidates: tuple[str, ...] | None = None,
              n_validation: int = 5, tolerance: float = 0.1, wins: float = 0.6,
              siblings: int = 3, jobs: int | None = None,
              measured: np.ndarray | None = None,
              progress: Callable[[int, int], None] | None = None) -> FillerResult:
    """Fill each gap with the candidate that did best on same-length gaps hidden nearby.

    Returns a :class:`~mocapinterp.fill.FillerResult` whose ``used`` names the method
    chosen per gap (``"a+b"`` for the average of two), ``estimate`` its estimated RMSE,
    ``estimate_range`` an 80 % range for it (:func:`estimate_range`) and
    ``estimate_how`` how that was measured.

    ``measured`` (frames x markers, optional) marks the samples that were measured, not
    interpolated by another tool (residual above 0 in a C3D file): validation gaps and
    sibling cases are hidden only where the truth was measured, since refilling an
    earlier interpolation is easier than filling a real gap. Default: every valid sample.

    ``progress``, if given, is called as ``progress(done, total)`` (gaps) as the work goes
    on, in this process: after each gap, or each share of them done by a worker.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapinterp.gaps import find_gaps
    >>> t = np.linspace(0, 4, 200)[:, None]
    >>> p = np.stack([np.hstack([t, 0 * t, 0 * t]) + [i, 0, 0] for i in range(4)], 1)
    >>> p[100:110, 0] = np.nan
    >>> r = fill_auto(p, find_gaps(p), rate=50)
    >>> bool(np.allclose(r.values[:, 0], t[100:110, 0]))
    True
    >>> from mocapinterp.auto import CANDIDATES, used_parts
    >>> set(used_parts(r.used[0])) <= set(CANDIDATES)  # one method, or a blend of several
    True
    """
    kw = dict(rate=rate, labels=labels, candidates=candidates, n_validation=n_validation,
              tolerance=tolerance, wins=wins, siblings=siblings, measured=measured)
    return _run_gaps(points, gaps, kw, jobs, progress)


def estimate_fills(points: np.ndarray, gaps: GapSet, method: str, values: np.ndarray, *,
                   rate: float = 100.0, labels: list[str] | None = None,
                   n_validation: int = 5, siblings: int = 3, jobs: int | None = None,
                   measured: np.ndarray | None = None,
                   progress: Callable[[int, int], None] | None = None) -> FillerResult:
    """Error estimates for another method's fills, made as ``auto`` makes its own.

    ``values`` are ``method``'s fills of ``gaps`` (concatenated in gap order, as a
    :class:`~mocapinterp.fill.FillerResult` holds them). Each gap gets ``auto``'s
    validation cases (same-length gaps hidden in the marker's own data where it moves
    alike, and its nearest markers hidden over the gap's own frames), filled by
    ``method`` alone; the median of those errors is the estimate, with the 80 % range of
    :func:`estimate_range` and ``estimate_how``. The fills themselves are returned as
    given. A gap whose values are not all finite, or where ``method`` could fill none
    of its validation gaps, gets no estimate (NaN; ``estimate_how`` says why).

    Examples
    --------
    >>> import numpy as np
    >>> from mocapinterp.gaps import find_gaps
    >>> from mocapinterp.fill import fillers
    >>> t = np.arange(400.0)
    >>> p = np.stack([np.sin(t / 9), np.cos(t / 7), t / 50], 1)[:, None] * 100
    >>> truth = p[200:205, 0].copy(); p[200:205] = np.nan
    >>> g = find_gaps(p)
    >>> r = fillers()["cr"](p, g, rate=100)
    >>> actual = np.sqrt(np.mean(np.sum((r.values - truth) ** 2, axis=1)))
    >>> e = estimate_fills(p, g, "cr", r.values, rate=100)
    >>> round(float(actual), 2), round(float(e.estimate[0]), 2)  # Catmull-Rom is 6 off
    (6.11, 5.52)
    >>> e.estimate_how[0]
    'validation: 5 hidden 5-frame gaps of this marker within 180 frames, median x 1.0'
    """
    from ..fill import fillers

    check_choice("method", method, [k for k in fillers() if k != "auto"])
    values = np.asarray(values, dtype=float)
    if values.shape != (int(gaps.length.sum()), 3):
        raise ValueError(f"values must be (samples of the gaps, 3) = "
                         f"({int(gaps.length.sum())}, 3), got {values.shape}")
    kw = dict(rate=rate, labels=labels, candidates=(method,), n_validation=n_validation,
              tolerance=0.1, wins=0.6, siblings=siblings, measured=measured, given=values)
    return _run_gaps(points, gaps, kw, jobs, progress)


def _run_gaps(points: np.ndarray, gaps: GapSet, kw: dict, jobs: int | None,
              progress: Callable[[int, int], None] | None) -> FillerResult:
    """``_fill_auto_serial`` over ``gaps``, in this process or shared between ``jobs``
    processes (None: one per core for 200 gaps or more, and not inside a pool worker)."""
    jobs = check_int("jobs", jobs, minimum=0, allow_none=True)
    if jobs is None:  # more processes pay off only for many gaps, and not inside a pool
        # worker, ours or the caller's (multiprocessing), whose core is already taken
        nested = IN_WORKER or mp.parent_process() is not None
        jobs = 0 if len(gaps) >= 200 and not nested else 1
    jobs = workers(jobs)
    if jobs <= 1 or len(gaps) < 2 or "fork" not in mp.get_all_start_methods():
        return _serial_one_thread(points, gaps, kw, progress)
    # split gaps into chunks of about equal work (sum of lengths + a constant per gap)
    # (measured: a gap costs about the same up to ~0.5 s; many small chunks keep both
    # processes busy to the end)
    work = np.cumsum(gaps.length + 50)
    n_chunks = 16 * jobs
    edges = np.searchsorted(work, np.linspace(0, work[-1], n_chunks + 1)[1:-1])
    bounds = np.unique(np.concatenate([[0], edges, [len(gaps)]]))
    _SHARED.update(points=np.ascontiguousarray(points, dtype=float), gaps=gaps, kw=kw,
                   offsets=np.concatenate([[0], np.cumsum(gaps.length)]))
    try:
        # a worker that dies raises BrokenProcessPool here instead of hanging the pool;
        # the gaps are then done in this process
        with ProcessPoolExecutor(jobs, mp_context=mp.get_context("fork")) as pool:
            parts, done = [], 0
            for part in pool.map(_chunk, list(zip(bounds[:-1], bounds[1:], strict=True))):
                parts.append(part)  # in order: what is done by now, or less
                done += len(part.reasons)
                if progress is not None:
                    progress(done, len(gaps))
    except BrokenProcessPool:
        parts = [_chunk((a, b)) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
    finally:
        _SHARED.clear()
    return FillerResult(
        np.concatenate([p.values for p in parts]) if parts else np.zeros((0, 3)),
        [r for p in parts for r in p.reasons],
        estimate=np.concatenate([p.estimate for p in parts]),
        estimate_how=[r for p in parts for r in p.estimate_how],
        used=[r for p in parts for r in p.used],
        estimate_range=np.concatenate([p.estimate_range for p in parts]))


def _no_candidate_reason(gap: _Gap, cs) -> str:
    """Why no candidate could fill a gap's validation gaps: where no other marker is
    visible throughout the gap (the methods that use other markers need one), that."""
    seen = ~np.asarray(cs.miss_real, dtype=bool)
    if seen.ndim == 2 and seen.shape[1] > gap.marker:
        seen[:, gap.marker] = False
        if not seen.all(axis=0).any():
            where = "during" if not seen.any() else "throughout"
            return (f"auto: no other marker is visible {where} the gap, and the methods "
                    "that use other markers need one (no candidate could fill the "
                    "validation gaps)")
    return "auto: no candidate could fill the validation gaps"


def _fill_one(st: _Setting, gap: _Gap) -> _Outcome:
    """``auto`` on one gap: the package's steps 1-7 (its docstring)."""
    if gap.kind == "never":
        return _unfilled("the marker is never visible")
    cset = _candidate_set(st, gap)
    if not cset:
        return _unfilled(f"{gap.kind} gap: no candidate that uses other markers")
    cs = _validation_cases(st, gap)
    if isinstance(cs, str):
        return _unfilled(cs)
    val, cs = _without_unfilled_siblings(_validate(st, gap, cset, cs), cs)
    names, per_gap, score = _scores(val, cs, gap.length)
    raw = per_gap
    if P.PLAUSIBLE and gap.length >= round(P.PLAUSIBLE_S * st.rate):
        # a fill that breaks the marker's rigid distances has at least that much error
        bound = _plausibility(st, gap, names, score, val)
        score = np.maximum(score, bound)
        per_gap = [np.maximum(pg, b_) for pg, b_ in zip(per_gap, bound, strict=True)]
    # without the first candidate (lpca: the marker has no rigid cluster of three), a
    # sibling case that gave a candidate its own truth back (``ECHO_REL``: pattern or
    # pca with the sibling as their one donor) is no evidence of how well it fills,
    # and the choice is made on the other cases, where there are any. (With a cluster
    # such echoes stay in the choice: measured there, leaving them out made 31 of the
    # seven gait trials' 180 fills at 2 s change, x 1.032 per gap, estimates within x2
    # 81 -> 77 %.)
    clean = ~val.echo.any(axis=1)
    only = None
    if (gap.kind == "interior" and not _weak(gap, cs) and clean.all()
            and _blended(gap.length, st.rate)):
        got = _blend(st, gap, cs, val, score)
        if got is not None:
            parts, weights, fills = got
            fill = _mix(weights, fills)
            choice = "+".join(parts)
            e_val = _blend_case_errors(val, cs, gap.length, parts, weights)
            est, how, rng = _estimate(st, gap, cs, val, choice, e_val, fill, False,
                                      weights=weights)
            return fill, None, est, rng, how, P.BLEND_PREFIX + choice
    if not np.isfinite(score[0]) and clean.any() and not clean.all():
        only = clean  # the estimate too is made on these cases
        pg_c = [pg[clean] for pg in per_gap]
        sc_c = np.array([pg.mean() if np.isfinite(sc) else np.inf
                         for pg, sc in zip(pg_c, score, strict=True)])
        best, prior = _choose(st, gap, cs, sc_c, pg_c)
        best = best if np.isfinite(score[best]) else int(np.argmin(score))
    else:
        best, prior = _choose(st, gap, cs, score, per_gap)
    if not np.isfinite(score[best]):
        return _unfilled(_no_candidate_reason(gap, cs))
    # the real gap can have poorer surroundings than its validation gaps (one valid
    # sample between two gaps): if the choice cannot fill it, take the next validated
    # candidate by validation score
    order = [best] + [int(c) for c in np.argsort(score, kind="stable")
                      if c != best and np.isfinite(score[c])]
    vals = None
    for cand in order:
        vals = _real_fills(names[cand].split("+"), val.real, st.funcs, st.points, gap.one,
                           st.rate, st.labels, val.fails)
        if vals is not None:
            best = cand
            break
    if vals is None:
        return _unfilled("auto: no validated candidate could fill this gap "
                         f"({val.fails[0] if val.fails else 'no reason given'})")
    fill = np.mean(vals, axis=0)
    prior = prior and best == int(np.flatnonzero(np.isfinite(score))[0])
    # the validation errors themselves (the plausibility bound is for choosing)
    est, how, rng = _estimate(st, gap, cs, val, names[best], raw[best], fill, prior, only)
    return fill, None, est, rng, how, names[best]


def _fill_auto_serial(points: np.ndarray, gaps: GapSet, *, rate: float, labels,
                      candidates, n_validation: int, tolerance: float, wins: float,
                      siblings: int = 0, measured: np.ndarray | None = None,
                      progress: Callable[[int, int], None] | None = None,
                      given: np.ndarray | None = None) -> FillerResult:
    """``auto`` on each gap, or (``given``: the fills of ``candidates[0]``) its estimate
    of those fills' errors."""
    # (contiguous: the caller's may be a view, fill's a fancy-indexed copy, and every
    # window copied from a strided array costs more: measured, estimate_fills on the
    # benchmark trial took 4.0-4.2 s on such points against 2.9-3.0 s)
    points = np.ascontiguousarray(points, dtype=float)
    if points.ndim != 3 or points.shape[2] != 3:
        raise ValueError(f"points must be frames x markers x 3, got shape {points.shape}")
    funcs = _funcs()
    if given is not None and candidates[0] not in funcs:
        # estimate_fills of a method that is no candidate of auto's (the paper's)
        from ..fill import fillers

        funcs[candidates[0]] = fillers()[candidates[0]]
    cands = tuple(P.CANDIDATES if candidates is None else candidates)
    for c in cands:
        if c not in funcs:
            raise ValueError(f"unknown candidate {c!r}; choose from: {', '.join(funcs)}")
    valid = ~missing3(points)
    # where a hidden truth may lie (validation gaps, siblings): measured samples only
    truth_ok = valid if measured is None else valid & np.asarray(measured, bool)
    st = _Setting(points, valid, truth_ok, funcs, cands, candidates is not None, rate,
                  labels, n_validation, tolerance, wins, siblings)
    offsets = np.concatenate([[0], np.cumsum(gaps.length)])
    out = np.full((int(offsets[-1]), 3), np.nan)
    est = np.full(len(gaps), np.nan)
    est_range = np.full((len(gaps), 2), np.nan)
    reasons: list[str | None] = []
    how: list[str | None] = []
    used: list[str | None] = []
    for i, kind in enumerate(gaps.kind):
        m = int(gaps.marker[i])
        gap = _Gap(m, labels[m] if labels else str(m), int(gaps.start[i]), int(gaps.stop[i]),
                   str(kind), gaps.select([i]))
        if given is not None:
            fill, reason, u = given[offsets[i]:offsets[i + 1]], None, cands[0]
            est[i], est_range[i], h = _estimate_given(st, gap, fill)
        else:
            fill, reason, est[i], est_range[i], h, u = _fill_one(st, gap)
        if fill is not None:
            out[offsets[i]:offsets[i + 1]] = fill
        reasons.append(reason)
        how.append(h)
        used.append(u)
        if progress is not None:
            progress(i + 1, len(gaps))
    return FillerResult(out, reasons, estimate=est, estimate_how=how, used=used,
                        estimate_range=est_range)


def _estimate_given(st: _Setting, gap: _Gap, fill: np.ndarray
                    ) -> tuple[float, tuple[float, float], str | None]:
    """The estimate of ``fill``, the given method's (``st.cands[0]``) fill of ``gap``:
    its errors on the gap's validation cases (those it could fill), as ``auto``
    estimates its own choice."""
    method = st.cands[0]
    none = (np.nan, (np.nan, np.nan))
    if not np.isfinite(fill).all():
        return *none, None
    cs = _validation_cases(st, gap)
    if isinstance(cs, str):
        return *none, "no estimate: " + cs.removeprefix("auto: ")
    # (from 0.5 s the sibling cases have the marker as this fill has it: SIB_WITH_FILL)
    val = _validate(st, gap, [method], cs, real={method: fill})
    done = np.isfinite(val.errs[:, 0])
    if not done.any():
        return *none, f"no estimate: {method} could fill none of its validation gaps"
    n_left = int((~done).sum())
    val, cs = _keep_cases(val, cs, done)
    est, how, rng = _estimate(st, gap, cs, val, method, val.errs[:, 0], fill, False)
    if n_left:
        how += (f"; {n_left} validation case{'s' if n_left > 1 else ''} that {method} "
                "could not fill left out")
    return est, rng, how
