"""Step 4 of ``auto``: every candidate on every validation case, with racing, and the
scores of the candidates and of the averages of the best two at a time."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..gaps import GapSet
from ..interp import PAPER_METHODS
from ..interp._single import SINGLE_METHODS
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


def _column_only(method: str) -> bool:
    """Whether ``method`` fills a gap from the gap's own marker alone, on the case's own
    window (the package's single-marker methods and the paper's, but not those validated
    on a wide case, ``WIDE``): then its validation cases can be filled in one call, their
    marker's columns side by side (``_column_fills``)."""
    return (method in SINGLE_METHODS or method in PAPER_METHODS) and method not in P.WIDE


def _column_fills(st: _Setting, cs: _Cases, func, js: list[int],
                  lengths: list[int]) -> dict[int, np.ndarray | None]:
    """A column-only method's fills (``_column_only``) of the validation cases ``js``
    (each ``lengths[i]`` frames), in one call: each case's marker column of its window,
    side by side, NaN below a shorter window's end. A gap's fill by such a method reads
    its own marker's samples near it and nothing else, so it is the per-case fill,
    bitwise (tested). Cases whose gap ends its window (trailing there) are left to the
    per-case path."""
    inner = [(j, n) for j, n in zip(js, lengths, strict=True)
             if cs.cases[j][3] + n < cs.cases[j][2].shape[0]]
    if not inner:
        return {}
    rows = max(cs.cases[j][2].shape[0] for j, _ in inner)
    cols = np.full((rows, len(inner), 3), np.nan)
    for i, (j, _) in enumerate(inner):
        mk, _, w, _ = cs.cases[j]
        cols[:w.shape[0], i] = w[:, mk]
    g0 = np.array([cs.cases[j][3] for j, _ in inner], dtype=np.int64)
    n_v = np.array([n for _, n in inner], dtype=np.int64)
    r = func(cols, GapSet(np.arange(len(inner), dtype=np.int64), g0, g0 + n_v, rows),
             rate=st.rate, labels=None)
    v = np.asarray(r.values)
    offsets = np.concatenate([[0], np.cumsum(n_v)])
    out: dict[int, np.ndarray | None] = {}
    for i, (j, _) in enumerate(inner):
        vi = v[offsets[i]:offsets[i + 1]]
        out[j] = vi if r.reasons[i] is None and np.isfinite(vi).all() else None
    return out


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
    n_cases = len(cs.cases)
    columns = [c_i for c_i, c in enumerate(cset) if _column_only(c)]
    batched: dict[tuple[int, int], np.ndarray | None] = {}
    # the cases up to the race, then the rest: the column-only candidates still in it
    # fill each stretch in one call (a lone candidate, estimate_fills', is never raced
    # out: all its cases at once)
    stretches = [0, P.RACE_AFTER] if n_cases > P.RACE_AFTER and len(cset) > 1 else [0]
    for j, (mk, sv, w, g0) in enumerate(cs.cases):
        if j == P.RACE_AFTER and len(cs.cases) > P.RACE_AFTER:
            # a candidate outside the RACE_KEEP best on the first cases is not tried on
            # the rest (its score becomes inf: it can no longer be chosen)
            alive &= _race(val.errs[:j], grow, n_own, length < round(P.LONG_S * st.rate),
                           P.BLEND_RACE if _blended(length, st.rate) else 0.0)
        if columns and j in stretches:
            js = list(range(j, n_cases if j == stretches[-1] else stretches[1]))
            lens = [vlen if jj < n_own else length for jj in js]
            for c_i in columns:
                if alive[c_i]:
                    got = _column_fills(st, cs, st.funcs[cset[c_i]], js, lens)
                    batched.update({(jj, c_i): v for jj, v in got.items()})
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
            if (j, c_i) in batched:  # filled with the other cases (its column alone)
                v = batched[j, c_i]
                if v is None:
                    row.append(None)
                    continue
                val.errs[j, c_i] = _rmse(v, truth)
                # (the marker's own column, filled as SIB_WITH_FILL has it, is not read)
                val.echo[j, c_i] = (with_fill and j >= n_own and val.real.get(c) is not None
                                    and _echo(val.errs[j, c_i], truth))
                row.append(v)
                continue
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
    score = (np.where(np.isfinite(errs).all(axis=0), errs.mean(axis=0), np.inf)
             if errs.shape[0] else np.full(errs.shape[1], np.inf))  # (no case: no score)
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
