"""Deterministic synthetic trials for benchmarks: gait-like marker clusters with realistic gaps.

* :func:`synthetic_points` — ``frames x markers x 3`` float64 in mm, NaN where
  missing. Markers come in rigid-ish clusters of four (a foot, a shank, a thigh,
  the pelvis ...): each cluster follows one periodic gait cycle (about 1 Hz,
  three harmonics) on top of a slow sway of the whole body, with its own
  amplitudes and phases; each marker adds a fixed offset, a small periodic
  wobble of its own (skin motion) and measurement noise (uniform, +- 0.5 mm). Gaps: short ones are
  common and long ones rare (log-normal lengths, median about 5 frames, clipped
  at 300), about 1.5 per marker per 1000 frames, plus a few leading and trailing
  gaps: a 100 x 20,000 trial has about 3,000 gaps.
* :func:`synthetic_analog` — ``channels x samples`` float64, force-plate-like:
  smooth periodic loading with noise.

Everything is a handful of matrix products and vectorised random draws (no
loop per frame, marker or gap); 200 x 100,000 takes well under 2 s.
"""

from __future__ import annotations

import numpy as np

__all__ = ["synthetic_analog", "synthetic_points"]

_STRIDE_HZ = 0.95
_SWAY_HZ = 0.05


def _basis(n_frames: int, rate: float, harmonics: int) -> np.ndarray:
    """Columns 1, sin/cos of the gait harmonics, sin/cos of the slow sway (float64)."""
    t = np.arange(n_frames) / rate
    cols = [np.ones(n_frames)]
    for k in range(1, harmonics + 1):
        w = 2 * np.pi * _STRIDE_HZ * k * t
        cols += [np.sin(w), np.cos(w)]
    w0 = 2 * np.pi * _SWAY_HZ * t
    cols += [np.sin(w0), np.cos(w0)]
    return np.stack(cols, axis=1)


def _gap_mask(rng: np.random.Generator, n_frames: int, n_markers: int, per_1000: float
              ) -> np.ndarray:
    """Boolean ``frames x markers`` mask (True = missing) with a realistic mix of gaps."""
    counts = rng.poisson(per_1000 * n_frames / 1000.0, size=n_markers)
    total = int(counts.sum())
    marker = np.repeat(np.arange(n_markers), counts)
    start = rng.integers(0, n_frames, size=total)
    length = np.clip(np.round(rng.lognormal(mean=np.log(5.0), sigma=1.1, size=total)),
                     1, 300).astype(np.int64)
    # A few leading and trailing gaps (markers not yet / no longer visible).
    k = max(1, n_markers // 20)
    lead = rng.choice(n_markers, size=min(k, n_markers), replace=False)
    trail = rng.choice(n_markers, size=min(k, n_markers), replace=False)
    edge_len = rng.integers(1, max(2, min(60, n_frames // 10)), size=2 * lead.size)
    marker = np.concatenate([marker, lead, trail])
    start = np.concatenate([start, np.zeros(lead.size, np.int64),
                            n_frames - edge_len[lead.size:]])
    length = np.concatenate([length, edge_len])
    stop = np.minimum(start + length, n_frames)
    edges = np.zeros((n_markers, n_frames + 1), dtype=np.int32)
    np.add.at(edges, (marker, start), 1)
    np.add.at(edges, (marker, stop), -1)
    return (np.cumsum(edges[:, :-1], axis=1) > 0).T


def synthetic_points(n_markers: int, n_frames: int, *, rate: float = 100.0, seed: int = 0,
                     gaps: bool = True) -> np.ndarray:
    """Gait-like marker trajectories in mm, NaN where missing.

    Parameters
    ----------
    n_markers, n_frames : int
    rate : float
        Frame rate in Hz (sets the gait period in frames).
    seed : int
        Same seed, same trial.
    gaps : bool
        Remove samples in gaps (NaN); False returns the complete trajectories.

    Returns
    -------
    ndarray, shape (n_frames, n_markers, 3), float64

    Examples
    --------
    >>> p = synthetic_points(8, 2000, seed=1)
    >>> full = synthetic_points(8, 50, gaps=False)
    >>> p.shape, bool(np.isnan(p).any()), bool(np.isfinite(full).all())
    ((2000, 8, 3), True, True)
    """
    if n_markers < 1 or n_frames < 1:
        raise ValueError(f"need at least one marker and one frame, got {n_markers} x {n_frames}")
    rng = np.random.default_rng(seed)
    harmonics = 3
    basis = _basis(n_frames, rate, harmonics)  # frames x (1 + 2h + 2)
    n_cols = basis.shape[1]
    n_clusters = (n_markers + 3) // 4
    cluster = np.arange(n_markers) // 4
    # Cluster motion: position in the lab, gait harmonics decaying with order, sway.
    coef = np.zeros((n_clusters, n_cols, 3))
    height = rng.uniform(50, 1000, size=n_clusters)  # feet to pelvis
    coef[:, 0] = np.stack([rng.uniform(-300, 300, n_clusters), rng.uniform(-200, 200, n_clusters),
                           height], axis=1)
    swing = 160.0 * (1.2 - height / 1000.0)  # distal segments move more
    for k in range(1, harmonics + 1):
        amp = swing[:, None] * np.array([1.0, 0.25, 0.15]) / k ** 1.5
        coef[:, 2 * k - 1] = amp * rng.normal(size=(n_clusters, 3))
        coef[:, 2 * k] = amp * rng.normal(size=(n_clusters, 3))
    coef[:, -2:] = rng.normal(0, 60.0, size=(n_clusters, 2, 3)) * np.array([1.0, 1.0, 0.05])
    # Markers: cluster motion + fixed offset + small skin wobble of their own.
    mcoef = coef[cluster].copy()
    mcoef[:, 0] += rng.normal(0, 60.0, size=(n_markers, 3))
    mcoef[:, 1:-2] += rng.normal(0, 3.0, size=(n_markers, n_cols - 3, 3))
    cmat = mcoef.transpose(1, 0, 2).reshape(n_cols, n_markers * 3)
    # +- 0.5 mm uniform measurement noise from one block of 8191 frames (a prime,
    # so it does not line up with the gait period), added chunk by chunk while the
    # trajectories are formed: one pass over the output.
    block = min(n_frames, 8191)
    noise = rng.random(size=(block, n_markers * 3), dtype=np.float32) - np.float32(0.5)
    pts = np.empty((n_frames, n_markers * 3))
    for a in range(0, n_frames, block):  # ~12 chunks for 100,000 frames
        b = min(a + block, n_frames)
        np.matmul(basis[a:b], cmat, out=pts[a:b])
        pts[a:b] += noise[: b - a]
    pts = pts.reshape(n_frames, n_markers, 3)
    if gaps:
        np.copyto(pts, np.nan, where=_gap_mask(rng, n_frames, n_markers, per_1000=1.5)[..., None])
    return pts


def synthetic_analog(n_channels: int, n_samples: int, *, seed: int = 0,
                     rate: float = 1000.0) -> np.ndarray:
    """Force-plate-like analog channels (channels x samples, float64).

    Examples
    --------
    >>> synthetic_analog(6, 1000).shape
    (6, 1000)
    """
    if n_channels < 0 or n_samples < 0:
        raise ValueError(f"need non-negative sizes, got {n_channels} x {n_samples}")
    rng = np.random.default_rng(seed)
    t = np.arange(n_samples) / rate
    phase = 2 * np.pi * _STRIDE_HZ * t
    basis = np.stack([np.ones(n_samples), np.sin(phase), np.cos(phase), np.sin(2 * phase),
                      np.cos(2 * phase), np.sin(4 * phase), np.cos(4 * phase)], axis=1)
    coef = rng.normal(0, 1, size=(basis.shape[1], n_channels)) * np.array(
        [[50.0], [200.0], [200.0], [80.0], [80.0], [20.0], [20.0]])
    out = coef.T @ basis.T
    out += rng.standard_normal(size=out.shape, dtype=np.float32)
    return out
