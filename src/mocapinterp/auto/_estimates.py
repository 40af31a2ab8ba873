"""The estimate of steps 6 and 7 of ``auto``: a fill's RMSE from its validation errors,
with estimate-only siblings, and how it was made (``estimate_how``)."""

from __future__ import annotations

from statistics import NormalDist

import numpy as np

from ..gaps import GapSet
from ..multi import MULTI_METHODS
from . import _params as P
from ._cases import _sibling_window, _wide_case, sibling_markers
from ._choice import _mix
from ._common import _Cases, _echo, _Gap, _real_fill, _real_fills, _rmse, _Setting, _Validation


def estimate_range(estimate: float, errors: np.ndarray, *, level: float | None = None,
                   extra_sd: float = 0.0) -> tuple[float, float]:
    """A prediction range for a fill's RMSE from its validation ``errors``: log-normal
    around ``estimate``, as wide as the errors' scatter (their logarithm's standard
    deviation, shrunk toward ``RANGE_PRIOR_SD`` as if that were ``RANGE_PRIOR_N`` more
    cases) and the few cases allow, at ``level`` (default ``RANGE_LEVEL``, 80 %).

    The range is for one new gap like the cases (a prediction, not a confidence
    interval for the median): half-width ``z * sqrt(s**2 * (1 + 1/n) + extra_sd**2)`` in
    log scale, with ``z`` the normal quantile; ``extra_sd`` is what the real gap may
    differ by that the cases do not show (``RANGE_OWN_ONLY_SD``, where they are all
    at other moments). With no errors, or no finite estimate, it is (NaN, NaN);
    an estimate of 0 (exact validation fills) gives (0, the largest error).

    Examples
    --------
    >>> import numpy as np
    >>> lo, hi = estimate_range(2.0, np.array([1.0, 2.0, 4.0]))
    >>> round(lo, 3), round(hi, 3)  # the cases scatter by a factor of 2 each way
    (0.858, 4.661)
    >>> lo, hi = estimate_range(2.0, np.array([2.0]))  # one case: the prior's spread
    >>> round(hi / 2.0, 3) == round(2.0 / lo, 3)
    True
    >>> estimate_range(float("nan"), np.array([1.0, 2.0]))
    (nan, nan)
    >>> lo2, hi2 = estimate_range(2.0, np.array([1.0, 2.0, 4.0]), extra_sd=0.7)
    >>> bool(lo2 < 0.858 and hi2 > 4.661)  # wider by what the cases cannot show
    True
    """
    errors = np.asarray(errors, dtype=float)
    errors = errors[np.isfinite(errors)]
    if errors.size == 0 or not np.isfinite(estimate) or estimate < 0:
        return float("nan"), float("nan")
    if estimate == 0:
        return 0.0, float(errors.max())
    n = errors.size
    # an exact validation fill (error 0) says the method can be exact, not that the
    # errors spread over ten decades: a floor of a hundredth of the estimate keeps one
    # such case from widening the range to 1e-8 .. 1e5 mm
    le = np.log(np.maximum(errors, 0.01 * estimate))
    ss = float(np.sum((le - le.mean()) ** 2))  # (n - 1) x the sample variance
    s = np.sqrt((ss + P.RANGE_PRIOR_N * P.RANGE_PRIOR_SD**2) / (n - 1 + P.RANGE_PRIOR_N))
    z = NormalDist().inv_cdf(0.5 + (P.RANGE_LEVEL if level is None else level) / 2)
    half = z * np.sqrt(s**2 * (1.0 + 1.0 / n) + extra_sd**2)
    return float(estimate * np.exp(-half)), float(estimate * np.exp(half))


def _sibling_estimates(st: _Setting, gap: _Gap, cs: _Cases, choice: str,
                       fill: np.ndarray, weights: np.ndarray | None = None
                       ) -> tuple[list[float], int]:
    """Estimate-only sibling cases (``EST_SIBLINGS``): up to that many siblings hidden
    over the real gap's frames, filled by the choice alone (its parts averaged, or
    blended with ``weights``); their errors, and how many were echoes of the sibling's
    own truth (left out)."""
    extra, n_echo = [], 0
    s, e, m, length = gap.start, gap.stop, gap.marker, gap.length
    for k in sibling_markers(st.points, st.valid, m, s, e, P.EST_SIBLINGS, truth=st.truth_ok):
        k = int(k)
        w, g0 = _sibling_window(st.points, m, k, s, e, gap.kind, st.rate)
        if P.EST_WITH_FILL:  # the marker as the real fill has it (see SIB_WITH_FILL)
            w[g0:g0 + length, m] = fill
        one_k = GapSet(np.array([k]), np.array([g0]), np.array([g0 + length]), w.shape[0])
        wide: dict = {}  # this sibling's wide copies, with and without donors (shared)
        fk = []
        for p_ in choice.split("+"):
            case = (w, one_k)
            if p_ in P.WIDE:
                with_donors = p_ in P._WIDE_DONORS
                if with_donors not in wide:
                    wide[with_donors] = _wide_case(
                        st.points, np.zeros_like(cs.miss_real), k, s, length, st.rate,
                        with_donors, (m, fill) if P.EST_WITH_FILL else None)
                case = wide[with_donors]
            fk.append(_real_fill(st.funcs[p_], *case, st.rate, st.labels)[0])
        if all(f_ is not None for f_ in fk):
            err_k = _rmse(np.mean(fk, axis=0) if weights is None else
                          _mix(weights, fk),
                          st.points[s:e, k])
            if P.EST_WITH_FILL and _echo(err_k, st.points[s:e, k]):
                n_echo += 1
            else:
                extra.append(err_k)
    return extra, n_echo


def _estimate(st: _Setting, gap: _Gap, cs: _Cases, val: _Validation, choice: str,
              e_val: np.ndarray, fill: np.ndarray, prior: bool,
              only: np.ndarray | None = None,
              weights: np.ndarray | None = None) -> tuple[float, str, tuple[float, float]]:
    """Step 6's estimate of the chosen ``fill``'s RMSE from its validation errors
    ``e_val`` (on the cases ``only``, when the choice was made on those), how it was
    made, and its range (``estimate_range``) from the errors it was made of."""
    m, s, length = gap.marker, gap.start, gap.length
    fed_back = val.echo[:, [val.cset.index(p_) for p_ in choice.split("+")]].any(axis=1)
    n_echo = int(fed_back.sum()) if fed_back.any() and not fed_back.all() else 0
    drop = fed_back if n_echo else np.zeros_like(fed_back)
    all_echo = ""
    if fed_back.all():  # (never with ``only``: its clean cases echo nothing)
        # every case gave the choice its sibling's own truth back (its errors are ~0):
        # no evidence of its error. The cases' best fill that did not echo says how
        # hard they are; with none, there is no estimate (and max_error refuses it)
        other = np.where(~val.echo & np.isfinite(val.errs), val.errs, np.inf).min(axis=1)
        e_val = other[np.isfinite(other)]
        all_echo = ("; every case gave the choice its sibling's own truth back: the "
                    "estimate is the best other method's error on them, and may be far off"
                    if e_val.size else "; every case gave the choice its sibling's own "
                    "truth back: no estimate")
    # a blend's siblings count in its estimate with the marker filled (BLEND_EST_FILLED):
    # the estimate-only cases below take the place of the choice's sibling cases
    filled_est = bool(P.BLEND_EST_FILLED and weights is not None and len(cs.sib))
    e_all = e_val[~drop] if drop.any() else e_val  # (where those give nothing)
    if filled_est:
        drop = drop.copy()
        drop[cs.n_own:] = True
    n_foreign = 0
    if only is not None:
        n_foreign = int((~only & ~drop).sum())
        drop = drop | ~only
    if drop.any():
        e_val = e_val[~drop]
    n_est_sib = 0
    if (P.EST_SIBLINGS and (len(cs.sib) == 0 or filled_est) and st.siblings
            and length >= round(P.EST_SIBLINGS_S * st.rate)):
        # the choice was made on the marker's own cases (or is a blend); the estimate
        # also hears from siblings hidden over the real gap's frames, filled by the
        # choice only, with the marker as its fill has it
        extra, echoes = _sibling_estimates(st, gap, cs, choice, fill, weights)
        n_echo += echoes
        if extra:
            e_val = np.concatenate([e_val, extra])
            n_est_sib = len(extra)
        elif filled_est:  # none to hear: the choice's own sibling cases after all
            e_val, filled_est = e_all, False
    est = P.CALIBRATION * P._ESTIMATORS[P.ESTIMATOR](e_val) if e_val.size else float("nan")
    note = "" if cs.vlen == length else (f" (only {cs.vlen}-frame gaps fit; scaled to the "
                                         "gap's length: uncertain)")
    note += all_echo
    if prior:
        note += ("; long gap on weak or unrepresentative validation: the first "
                 "candidate kept" + (", estimate likely pessimistic" if e_val.size else ""))
    if n_echo:
        note += (f"; {n_echo} sibling case{'s' if n_echo > 1 else ''} left out: the "
                 "sibling's own truth came back through the marker's fill")
    if n_foreign:
        note += (f"; {n_foreign} sibling case{'s' if n_foreign > 1 else ''} left out: "
                 "another method refilled the sibling exactly from the marker, its one "
                 "donor (no rigid cluster), so the sibling says little of this marker")
    seen_out = int(st.valid[:, m].sum())
    if seen_out < length:
        # (measured: Walking_Hybrid_1_1's 2 s gaps, the marker seen 36-184 frames of 672
        # outside a 480-frame gap, had estimates mostly 3-8 x too low)
        note += (f"; the marker is seen in only {seen_out} frames outside this "
                 f"{length}-frame gap: what was learnt from them, and the estimate, "
                 "may be far off")
        if P.UNCERTAIN_SPREAD and length >= round(P.LONG_S * st.rate):
            spread = _fill_spread(fill, choice.split("+"),
                                  [c for c in val.cset if c in MULTI_METHODS], val.real,
                                  st.funcs, st.points, gap.one, st.rate, st.labels)
            if spread == 0 and P.SPREAD_SINGLES:
                spread = _fill_spread(fill, choice.split("+"),
                                      [c for c in val.cset if c not in MULTI_METHODS],
                                      val.real, st.funcs, st.points, gap.one, st.rate,
                                      st.labels)
            if spread > est:
                note += (f"; raised from {est:.3g} towards {spread:.3g}, the "
                         "distance to the nearest other method's fill")
                est = float(np.sqrt(est * spread))
    parts_how = []
    if cs.n_own:
        parts_how.append(f"{cs.n_own} hidden {cs.vlen}-frame gaps of this marker within "
                         f"{int(np.max(np.abs(cs.starts - s)))} frames")
    if len(cs.sib):
        parts_how.append(f"{len(cs.sib)} nearest markers hidden over the same frames"
                         + (f" ({n_est_sib} in the estimate with the marker as filled)"
                            if filled_est and n_est_sib else ""))
    elif n_est_sib:
        parts_how.append(f"{n_est_sib} nearest markers hidden over the same frames "
                         "(estimate only)")
    if weights is not None:
        note += ("; a blend weighted by validation error: " + ", ".join(
            f"{p_} {wt:.2f}" for p_, wt in zip(choice.split("+"), weights, strict=True)))
    # evidence from the marker's own cases alone: they are all at other moments
    own_only = not (len(cs.sib) or n_est_sib)
    rng = estimate_range(est, e_val, extra_sd=P.RANGE_OWN_ONLY_SD if own_only else 0.0)
    return est, (f"validation: {' and '.join(parts_how)}, {P.ESTIMATOR} x {P.CALIBRATION}"
                 f"{note}"), rng


def _fill_spread(fill, parts, others, cache, funcs, points, one, rate, labels) -> float:
    """RMS distance from ``fill`` to the nearest fill of the real gap by one of the
    ``others`` not in ``parts`` (fills kept in ``cache``) that is not the same fill
    (within SAME_FILL); 0 when there is none.

    Examples
    --------
    >>> import numpy as np
    >>> cache = {"a": np.zeros((4, 3)), "b": np.full((4, 3), 2.0), "c": None,
    ...          "d": np.ones((4, 3))}
    >>> round(_fill_spread(np.ones((4, 3)), ["a"], ["a", "b", "c", "d"], cache, {}, None,
    ...                    None, 100.0, None), 6)  # d is the same fill: not another
    1.732051
    """
    dist = []
    same = P.SAME_FILL * max(1.0, _rmse(fill, fill.mean(axis=0)))
    for c in others:
        if c in parts:
            continue
        vals = _real_fills([c], cache, funcs, points, one, rate, labels, [])
        if vals is not None:
            d = _rmse(vals[0], fill)
            if d > same:  # the same fill by another name (pattern and pca, one donor)
                dist.append(d)
    return min(dist, default=0.0)
