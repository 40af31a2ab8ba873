"""Step 4 of ``auto``: every candidate on every validation case, with racing, and the
scores of the candidates and of the averages of the best two at a time."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..gaps import GapSet
from ..multi import MULTI_METHODS
from . import _params as P
from ._cases import _wide_case
from ._choice import _blended
from ._common import _Cases, _echo, _Gap, _real_fills, _rmse, _Setting, _Validation


def _race(errs: np.ndarray, grow: np.ndarray, n_own: int, short: bool,
          blend_race: float = 0.0) -> np.ndarray:
    """Racing after the first cases ``errs`` (cases so far x candidates): the RACE_KEEP
    candidates with the lowest mean error go on, and the incumbent (the first in order
    of preference) unless it is hopeless on a ``short`` gap: RACE_DROP times the
    leader's mean error and worse than it on every case. With ``blend_race`` (a gap
    that will be blended), none whose mean error is more than that many times the
    leader's goes on. Returns the mask of those that go on (all, when no candidate has
    filled every case)."""
    part = errs.copy()
    part[:n_own] *= grow[None, :]
    mean = np.where(np.isfinite(part).all(axis=0), part.mean(axis=0), np.inf)
    if not np.isfinite(mean).any():
        return np.ones(errs.shape[1], bool)
    rank = np.argsort(np.argsort(mean, kind="stable"), kind="stable")
    keep = (rank < P.RACE_KEEP) & np.isfinite(mean)
    inc = np.flatnonzero(np.isfinite(mean))[0]
    lead = int(np.argmin(mean))
    if not (P.RACE_DROP and short and mean[inc] > P.RACE_DROP * mean[lead]
            and (part[:, inc] > part[:, lead]).all()):
        keep[inc] = True
    if blend_race:
        keep &= mean <= blend_race * mean[lead]
    return keep


def _validate(st: _Setting, gap: _Gap, cset: list[str], cs: _Cases,
              real: dict | None = None) -> _Validation:
    """Every candidate on every validation case, with racing (step 4). ``real``: fills
    of the real gap already made, by method (``estimate_fills``' given fill)."""
    multi = set(MULTI_METHODS)
    length, vlen, n_own = gap.length, cs.vlen, cs.n_own
    # shorter validation gaps than the real one: each candidate's errors are scaled by
    # how its error typically grows with gap length (single-marker ~ L^2, multi-marker ~
    # L^MULTI_GROWTH), so short validations do not favour splines
    grow = np.array([(length / vlen) ** (P.MULTI_GROWTH if c in multi else 2.0)
                     if vlen < length else 1.0 for c in cset])
    val = _Validation(cset, np.full((len(cs.cases), len(cset)), np.inf),
                      np.zeros((len(cs.cases), len(cset)), bool), [], [], grow)
    if real:
        val.real.update(real)
    with_fill = bool(P.SIB_WITH_FILL and len(cs.sib)
                     and length >= round(P.PLAUSIBLE_S * st.rate))
    if with_fill:
        # a sibling's case lacks the marker itself, which the real gap's fill has (the
        # sibling is its nearest neighbour): each candidate's sibling cases get the
        # marker filled by that candidate's own fill of the real gap
        for c in cset:
            _real_fills([c], val.real, st.funcs, st.points, gap.one, st.rate, st.labels,
                        val.fails)
    alive = np.ones(len(cset), bool)
    for j, (mk, sv, w, g0) in enumerate(cs.cases):
        if j == P.RACE_AFTER and len(cs.cases) > P.RACE_AFTER:
            # a candidate outside the RACE_KEEP best on the first cases is not tried on
            # the rest (its score becomes inf: it can no longer be chosen)
            alive &= _race(val.errs[:j], grow, n_own, length < round(P.LONG_S * st.rate),
                           P.BLEND_RACE if _blended(length, st.rate) else 0.0)
        n_v = vlen if j < n_own else length  # own cases, then siblings
        truth = st.points[sv:sv + n_v, mk]
        val.truths.append(truth)
        case_gap = GapSet(np.array([mk]), np.array([g0]), np.array([g0 + n_v]), w.shape[0])
        row = []
        wide: dict = {}  # this case's wide copies, with and without donors
        for c_i, c in enumerate(cset):
            if not alive[c_i]:
                row.append(None)
                continue
            w_c, gap_c, filled = w, case_gap, False
            if c in P.WIDE:
                with_donors = c in P._WIDE_DONORS
                if with_donors not in wide:
                    wide[with_donors] = _wide_case(
                        st.points, cs.miss_real if j < n_own else np.zeros_like(cs.miss_real),
                        mk, sv, n_v, st.rate, with_donors)
                w_c, gap_c = wide[with_donors]
            elif with_fill and j >= n_own and val.real.get(c) is not None:
                w_c, filled = w.copy(), True
                w_c[g0:g0 + n_v, gap.marker] = val.real[c]
            r = st.funcs[c](w_c, gap_c, rate=st.rate, labels=st.labels)
            v = np.asarray(r.values)
            if r.reasons[0] is None and np.isfinite(v).all():
                val.errs[j, c_i] = _rmse(v, truth)
                val.echo[j, c_i] = filled and _echo(val.errs[j, c_i], truth)
                row.append(v)
            else:
                row.append(None)
        val.fills.append(row)
    val.errs[:n_own] = val.errs[:n_own] * grow[None, :]
    return val


def _without_unfilled_siblings(val: _Validation, cs: _Cases) -> tuple[_Validation, _Cases]:
    """The validation without the sibling cases that no candidate still in the race could
    fill (a sibling whose rigid cluster has the gap's marker in it, say, for the
    multi-marker candidates that racing kept): they tell nothing of which candidate is
    better, and would leave every candidate without a score."""
    gone = ~np.isfinite(val.errs).any(axis=1)
    gone[:cs.n_own] = False
    return _keep_cases(val, cs, ~gone)


def _keep_cases(val: _Validation, cs: _Cases, keep: np.ndarray) -> tuple[_Validation, _Cases]:
    """The validation and its cases with only the cases where ``keep`` (a mask over
    them, own cases first) is true."""
    if keep.all():
        return val, cs
    idx = np.flatnonzero(keep)
    own = keep[:cs.n_own]
    return (replace(val, errs=val.errs[idx], echo=val.echo[idx],
                    fills=[val.fills[j] for j in idx], truths=[val.truths[j] for j in idx]),
            replace(cs, cases=[cs.cases[j] for j in idx], starts=cs.starts[own],
                    sib=cs.sib[keep[cs.n_own:]], n_own=int(own.sum())))


def _scores(val: _Validation, cs: _Cases, length: int):
    """The choices' names, per-case errors and scores (mean validation error): every
    candidate, and averages of the best three two at a time (and always of the two
    leading multi-marker methods), scored on the same validation fills."""
    multi = set(MULTI_METHODS)
    cset, errs = val.cset, val.errs
    score = np.where(np.isfinite(errs).all(axis=0), errs.mean(axis=0), np.inf)
    names = list(cset)
    per_gap = [errs[:, c] for c in range(len(cset))]
    top = [int(c) for c in np.argsort(score)[:3] if np.isfinite(score[c])]
    pairs = [(top[x], top[y]) for x in range(len(top)) for y in range(x + 1, len(top))]
    lead = [c for c in range(len(cset)) if cset[c] in multi and np.isfinite(score[c])][:2]
    if len(lead) == 2 and tuple(lead) not in pairs and tuple(lead[::-1]) not in pairs:
        pairs.append(tuple(lead))
    for a_, b_ in pairs:
        e2 = np.array([_rmse((val.fills[j][a_] + val.fills[j][b_]) / 2, val.truths[j])
                       for j in range(len(cs.cases))])
        if cs.vlen < length:
            e2[:cs.n_own] = e2[:cs.n_own] * max(val.grow[a_], val.grow[b_])
        names.append(f"{cset[a_]}+{cset[b_]}")
        per_gap.append(e2)
        score = np.append(score, e2.mean())
    return names, per_gap, score
