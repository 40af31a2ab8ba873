"""What the steps of ``auto`` share: the settings of one call, one gap, its validation
cases and their results (small frozen records), and the real gap's fills and errors."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..gaps import Gap, GapSet
from . import _params as P


@dataclass(frozen=True)
class _Setting:
    """What every gap of one ``fill_auto`` call shares."""

    points: np.ndarray
    valid: np.ndarray  # frames x markers: seen
    truth_ok: np.ndarray  # where a hidden truth may lie: seen and measured
    funcs: dict
    cands: tuple[str, ...]
    explicit: bool  # the caller chose the candidates: LENGTHS does not apply
    rate: float
    labels: list[str] | None
    n_validation: int
    tolerance: float
    wins: float
    siblings: int


@dataclass(frozen=True)
class _Gap(Gap):
    """One real gap (:class:`~mocapinterp.gaps.Gap`), with ``one``: it as a GapSet, as
    the fillers take it."""

    one: GapSet


@dataclass(frozen=True)
class _Cases:
    """A gap's validation cases, each (marker, start, window, gap start in the window):
    the first ``n_own`` are the marker's own ``vlen``-frame gaps at ``starts``, the
    rest its siblings ``sib``, hidden over the real gap's own frames."""

    miss_real: np.ndarray  # the gap's frames x markers: which are missing there too
    starts: np.ndarray
    vlen: int
    sib: np.ndarray
    cases: list
    n_own: int


@dataclass
class _Validation:
    """Every candidate's validation: ``errs`` and ``echo`` are cases x candidates,
    ``fills`` and ``truths`` per case; ``real`` caches the real gap's fills by method
    (made when first needed) and ``fails`` collects why some could not be made."""

    cset: list[str]
    errs: np.ndarray
    echo: np.ndarray
    fills: list
    truths: list
    grow: np.ndarray
    real: dict = field(default_factory=dict)
    fails: list = field(default_factory=list)


#: one gap's outcome: (fill or None, reason or None, estimate, its range (low, high),
#: how it was estimated, the method used)
_Outcome = tuple


def _unfilled(reason: str) -> _Outcome:
    return None, reason, np.nan, (np.nan, np.nan), None, None


def _real_fill(func, points, one, rate, labels):
    r = func(points, one, rate=rate, labels=labels)
    v = np.asarray(r.values)
    if r.reasons[0] is None and np.isfinite(v).all():
        return v, None
    return None, r.reasons[0] or "not finite"


def _real_fills(parts, cache, funcs, points, one, rate, labels, fails):
    """The real gap filled by each method in ``parts`` (kept in ``cache``); None if any
    of them cannot fill it (its reason appended to ``fails``)."""
    for p_ in parts:
        if p_ not in cache:
            cache[p_], why = _real_fill(funcs[p_], points, one, rate, labels)
            if why is not None:
                fails.append(f"{p_}: {why}")
    vals = [cache[p_] for p_ in parts]
    return None if any(v is None for v in vals) else vals


def _echo(err: float, truth: np.ndarray) -> bool:
    """Whether a sibling case's error ``err`` is an echo of its hidden ``truth`` (see
    ``ECHO_REL``): at most ECHO_REL of the truth's own RMS deviation from its mean.

    Examples
    --------
    >>> import numpy as np
    >>> truth = np.stack([np.linspace(0, 100, 50)] * 3, 1)
    >>> _echo(0.0, truth), _echo(1e-3, truth)
    (True, False)
    """
    return bool(P.ECHO_REL) and err <= P.ECHO_REL * _rmse(truth, truth.mean(axis=0))


def _rmse(x: np.ndarray, y: np.ndarray) -> float:
    # (the mean as numpy takes it, sum / count, without np.mean's overhead: bitwise the
    # same, in half the time; it is called for every candidate on every case)
    d = x - y
    return math.sqrt(float((d * d).sum(axis=1).sum()) / d.shape[0])
