"""What every multi-marker filler shares: the per-gap driver (``_per_gap``: a window,
the marker's nearest possible donors, one gap at a time), pinning a reconstruction to
the gap's observed ends (``_pin``, ``_bridge_pin``), and the reasons for refusing.
"""

from __future__ import annotations

import numpy as np

from ..gaps import GapSet
from ..interp._single import (
    FillerResult,
)
from ._donors import _nearest_subset, window_bounds


def _pin(pred: np.ndarray, w: np.ndarray, m: int, gs: int, ge: int) -> np.ndarray | None:
    """Pin a reconstruction of the gap ``pred[gs:ge]`` to the observed ends; None if impossible.

    ``pred`` holds the reconstruction for every frame of the window (NaN allowed away
    from the gap and its boundary frames).
    """
    n = w.shape[0]
    has0 = gs > 0 and np.isfinite(w[gs - 1, m]).all() and np.isfinite(pred[gs - 1]).all()
    has1 = ge < n and np.isfinite(w[ge, m]).all() and np.isfinite(pred[ge]).all()
    g = pred[gs:ge]
    if has0 and has1:
        r0 = w[gs - 1, m] - pred[gs - 1]
        r1 = w[ge, m] - pred[ge]
        u = (np.arange(gs, ge) - (gs - 1)) / float(ge - gs + 1)
        return g + r0 + (r1 - r0) * u[:, None]
    if has0:
        return g + (w[gs - 1, m] - pred[gs - 1])
    if has1:
        return g + (w[ge, m] - pred[ge])
    return None


def _bridge_pin(pred: np.ndarray, w: np.ndarray, m: int, gs: int, ge: int,
                lag: int) -> np.ndarray | None:
    """Pin like :func:`_pin`, but bridge the end differences as an AR(1) process.

    The difference between the marker and its reconstruction (the residual) is seen on
    the window's frames outside the gap; its autocorrelation at ``lag`` frames gives a
    per-frame coefficient ``phi``. Across the gap the residual takes the conditional
    mean of an AR(1) process about its mean, tied to the two observed ends: near the
    ends it is the end difference, in the middle of a gap much longer than the
    residual's memory it decays to the mean difference. With ``phi`` near 1 this is
    :func:`_pin`'s straight line; with one observed end, fewer than five residual pairs,
    a constant residual, or one that does not decorrelate, it falls back to
    :func:`_pin`.
    """
    n = w.shape[0]
    if not (0 < gs and ge < n):
        return _pin(pred, w, m, gs, ge)
    ok = np.isfinite(w[:, m]).all(axis=1) & np.isfinite(pred).all(axis=1)
    if not (ok[gs - 1] and ok[ge]):
        return _pin(pred, w, m, gs, ge)
    ok[gs:ge] = False
    res = np.where(ok[:, None], w[:, m] - pred, 0.0)
    pairs = ok[:-lag] & ok[lag:]
    if pairs.sum() < 5:
        return _pin(pred, w, m, gs, ge)
    mu = res[ok].mean(axis=0)
    x, y = (res[:-lag] - mu)[pairs], (res[lag:] - mu)[pairs]
    sxx, syy = float((x * x).sum()), float((y * y).sum())
    tiny = 1e-20 * max(float((res[ok] ** 2).sum()), 1e-300)
    if sxx <= tiny or syy <= tiny:
        return _pin(pred, w, m, gs, ge)  # a constant residual: a plain offset
    rho = float((x * y).sum() / np.sqrt(sxx * syy))
    if not rho < 1.0:
        return _pin(pred, w, m, gs, ge)
    phi = max(rho, 0.0) ** (1.0 / lag)  # no memory at all: the mean difference
    a, b = gs - 1, ge
    length = b - a
    den = 1.0 - phi ** (2 * length)
    if den < 1e-9:
        return _pin(pred, w, m, gs, ge)
    t = np.arange(gs, ge)
    c0 = (phi ** (t - a) - phi ** (2 * b - t - a)) / den
    c1 = (phi ** (b - t) - phi ** (b + t - 2 * a)) / den
    r0, r1 = w[a, m] - pred[a] - mu, w[b, m] - pred[b] - mu
    return pred[gs:ge] + mu + c0[:, None] * r0 + c1[:, None] * r1


def _per_gap(points: np.ndarray, gaps: GapSet, rate: float, one,
             bounds=window_bounds, subset: bool = True) -> FillerResult:
    """Call ``one(w, vis, m, gs, ge, rate) -> (values, reason)`` on each gap's window
    ``bounds``: with ``subset``, on the marker and its nearest possible donors
    (:func:`_nearest_subset`) and their visibility; without, on every marker, ``vis``
    None (for a method that looks at only a few)."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 3 or points.shape[2] != 3:
        raise ValueError(f"points must be frames x markers x 3, got shape {points.shape}")
    n_frames = points.shape[0]
    lengths = gaps.length
    offsets = np.concatenate([[0], np.cumsum(lengths)])
    out = np.full((int(lengths.sum()), 3), np.nan)
    reasons: list[str | None] = []
    for i in range(len(gaps)):
        m, s, e = int(gaps.marker[i]), int(gaps.start[i]), int(gaps.stop[i])
        if s == 0 and e == n_frames:
            reasons.append("the marker is never visible")
            continue
        a, b = bounds(n_frames, s, e, rate)
        w, vis, m_local = (_nearest_subset(points[a:b], m, s - a, e - a) if subset
                           else (points[a:b], None, m))
        vals, reason = one(w, vis, m_local, s - a, e - a, rate)
        if vals is not None:
            out[offsets[i]:offsets[i + 1]] = vals
        reasons.append(reason)
    return FillerResult(out, reasons)


#: multi-marker methods that fill interior gaps only (they learn from the marker's
#: samples on both sides of the gap)
INTERIOR_ONLY = ("lpred", "xpred")


def _interior_only(method: str, gs: int, ge: int, n: int) -> tuple[None, str] | None:
    """Why ``method`` (one of INTERIOR_ONLY) leaves the gap ``[gs, ge)`` of a window of
    ``n`` frames: a leading or trailing gap; None for an interior one."""
    if gs > 0 and ge < n:
        return None
    return None, f"{'leading' if gs == 0 else 'trailing'} gap: {method} fills interior gaps only"


def _no_cluster(method: str) -> tuple[None, str]:
    """Why ``method`` (rigid, lpca, lpred) cannot fill: fewer than 3 rigid donors."""
    return None, (f"{method} needs 3 donor markers visible throughout the gap and with "
                  "the marker elsewhere")
