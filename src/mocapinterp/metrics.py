"""Error measures: the paper's nearest-point error, and RMSE against known samples.

The paper's resampling error (its Tables 1 and 2) is a sum of squared
distances between two point sets that do not correspond sample for sample (the
resampled trajectory has a different number of samples). The published numbers
are reproduced when the sum runs over the *original* samples, each contributing
the squared distance to its nearest *resampled* sample (see ``docs/paper.md``);
the text describes the opposite direction, which is available as
``direction="resampled-to-original"``.
"""

from __future__ import annotations

import numpy as np

from ._validate import check_choice

__all__ = ["DIRECTIONS", "nearest_point_error", "nearest_sq_distances", "rmse"]

#: ``"original-to-resampled"``: for every original sample, the nearest resampled one
#: (reproduces the published tables); ``"resampled-to-original"``: as the text words it.
DIRECTIONS = ("original-to-resampled", "resampled-to-original")


def _as_points(a: np.ndarray, name: str) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name} must be n x 3, got shape {a.shape}")
    return a


def nearest_sq_distances(queries: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Squared distance from each query point to its nearest target point.

    Rows with NaN are skipped: a NaN query gets NaN; NaN targets are never
    nearest. With no valid target every distance is NaN.

    Examples
    --------
    >>> q = np.array([[0.0, 0, 0], [3, 0, 0]])
    >>> t = np.array([[1.0, 0, 0], [np.nan, 0, 0]])
    >>> nearest_sq_distances(q, t).tolist()
    [1.0, 4.0]
    """
    q = _as_points(queries, "queries")
    t = _as_points(targets, "targets")
    t = t[~np.isnan(t).any(axis=1)]
    out = np.full(q.shape[0], np.nan)
    ok = ~np.isnan(q).any(axis=1)
    if t.shape[0] == 0 or not ok.any():
        return out
    from scipy.spatial import cKDTree

    d, _ = cKDTree(t).query(q[ok], k=1)
    out[ok] = d * d
    return out


def nearest_point_error(original: np.ndarray, resampled: np.ndarray, *,
                        direction: str = "original-to-resampled") -> float:
    """The paper's resampling error: a sum of squared nearest-point distances.

    Parameters
    ----------
    original, resampled : ndarray, shape (n, 3) and (m, 3)
        The trajectory before and after resampling. Rows with NaN are left out
        (an undefined resampled sample is never anyone's nearest point).
    direction : {"original-to-resampled", "resampled-to-original"}
        Which set is walked. The default reproduces the published tables.

    Returns
    -------
    float
        Sum of squared distances (units², e.g. mm²); NaN when no sample has a nearest
        sample to be measured against (one of the two sets has no defined sample).

    Examples
    --------
    >>> o = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]])
    >>> r = np.array([[0.0, 0, 0], [2, 0, 0]])
    >>> nearest_point_error(o, r), nearest_point_error(o, r, direction="resampled-to-original")
    (1.0, 0.0)
    >>> nearest_point_error(o, np.full((2, 3), np.nan))  # no sample to compare with
    nan
    """
    check_choice("direction", direction, DIRECTIONS)
    if direction == "original-to-resampled":
        d = nearest_sq_distances(original, resampled)
    else:
        d = nearest_sq_distances(resampled, original)
    if not np.isfinite(d).any():  # nothing to compare: no error, not a perfect one
        return float("nan")
    return float(np.nansum(d))


def rmse(estimate: np.ndarray, truth: np.ndarray) -> float:
    """Root mean square 3-D distance between corresponding samples.

    Samples where either array has NaN are left out; NaN when none remain.

    Examples
    --------
    >>> rmse(np.array([[0.0, 0, 0], [0, 3, 4]]), np.zeros((2, 3)))
    3.5355339059327378
    """
    a = np.asarray(estimate, dtype=np.float64)
    b = np.asarray(truth, dtype=np.float64)
    if a.shape != b.shape or a.shape[-1] != 3:
        raise ValueError(f"estimate and truth must have the same ... x 3 shape, got "
                         f"{a.shape} and {b.shape}")
    d2 = np.sum((a - b) ** 2, axis=-1)
    d2 = d2[~np.isnan(d2)]
    if d2.size == 0:
        return float("nan")
    return float(np.sqrt(d2.mean()))
