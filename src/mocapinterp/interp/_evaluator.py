"""The one cubic-segment evaluator: P(u) = Uᵀ M B, for many segments and many u at once.

Every cubic method of the library is a 4x4 coefficient matrix ``M`` and a
geometry vector ``B`` of four entries (points, or points and tangents). With
``U = [u³, u², u, 1]`` a segment's value at ``u`` in [0, 1] is ``Uᵀ M B``. Here
``B`` is given as four arrays that broadcast against each other and against
``u``: a geometry entry may hold one segment or a million, for every marker and
axis at once, and ``u`` may hold one parameter per segment (shape ``(n, 1, 1)``
against ``(n, markers, 3)`` geometry) or several.

The product is computed as weights: ``w = Uᵀ M`` (four basis functions of
``u``), then ``P = w₀ B₀ + w₁ B₁ + w₂ B₂ + w₃ B₃``, which never builds a
``(..., 4, ...)`` stack of the geometry.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = [
    "HERMITE_M",
    "basis_weights",
    "evaluate",
    "hermite",
    "power_basis",
]

#: The Hermite matrix: geometry ``B = [P0, P1, T0, T1]`` (end points, end tangents).
HERMITE_M = np.array(
    [
        [2.0, -2.0, 1.0, 1.0],
        [-3.0, 3.0, -2.0, -1.0],
        [0.0, 0.0, 1.0, 0.0],
        [1.0, 0.0, 0.0, 0.0],
    ]
)
HERMITE_M.setflags(write=False)


def power_basis(u: np.ndarray) -> np.ndarray:
    """``U = [u³, u², u, 1]`` along a new last axis.

    Examples
    --------
    >>> power_basis(np.array([0.0, 0.5])).tolist()
    [[0.0, 0.0, 0.0, 1.0], [0.125, 0.25, 0.5, 1.0]]
    """
    u = np.asarray(u, dtype=np.float64)
    u2 = u * u
    return np.stack([u2 * u, u2, u, np.ones_like(u)], axis=-1)


def basis_weights(m: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The four weights ``Uᵀ M`` of the geometry entries, along a new last axis.

    Parameters
    ----------
    m : ndarray, shape (4, 4)
        Coefficient matrix (rows: powers u³, u², u, 1; columns: geometry entries).
    u : array_like
        Parameters in [0, 1], any shape.

    Returns
    -------
    ndarray, shape ``u.shape + (4,)``

    Examples
    --------
    >>> basis_weights(HERMITE_M, np.array([0.0, 1.0])).tolist()
    [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]]
    """
    m = np.asarray(m, dtype=np.float64)
    if m.shape != (4, 4):
        raise ValueError(f"M must be 4 x 4, got shape {m.shape}")
    return power_basis(u) @ m


def evaluate(m: np.ndarray, geometry: Sequence[np.ndarray] | np.ndarray, u: np.ndarray
             ) -> np.ndarray:
    """Evaluate cubic segments ``P(u) = Uᵀ M B``.

    Parameters
    ----------
    m : ndarray, shape (4, 4)
        Coefficient matrix of the method.
    geometry : sequence of four arrays, or array with a leading axis of 4
        ``B₀ … B₃``; they broadcast against each other and against ``u``.
    u : array_like
        Segment parameters in [0, 1]; broadcast against the geometry.

    Returns
    -------
    ndarray
        The broadcast shape of ``u`` and the geometry entries.

    Examples
    --------
    A Hermite segment from 0 to 1 with unit tangents is the identity line:

    >>> evaluate(HERMITE_M, [0.0, 1.0, 1.0, 1.0], np.array([0.25, 0.5])).tolist()
    [0.25, 0.5]

    Many segments with all markers and axes: geometry ``(n, markers, 3)`` and
    one ``u`` per segment as ``(n, 1, 1)``:

    >>> g = [np.zeros((2, 5, 3)), np.ones((2, 5, 3)), np.ones((2, 5, 3)), np.ones((2, 5, 3))]
    >>> evaluate(HERMITE_M, g, np.array([0.5, 0.75])[:, None, None])[:, 0, 0].tolist()
    [0.5, 0.75]
    """
    if len(geometry) != 4:
        raise ValueError(f"geometry must have 4 entries, got {len(geometry)}")
    u = np.asarray(u, dtype=np.float64)
    w = basis_weights(m, u)
    g = [np.asarray(b, dtype=np.float64) for b in geometry]
    out = w[..., 0] * g[0]
    for k in range(1, 4):
        out = out + w[..., k] * g[k]
    return out


def hermite(p0: np.ndarray, p1: np.ndarray, m0: np.ndarray, m1: np.ndarray, u: np.ndarray
            ) -> np.ndarray:
    """Cubic Hermite segments from end points ``p0, p1`` and end tangents ``m0, m1``.

    The tangents are in units per unit of ``u`` (a whole segment). All inputs
    broadcast against each other.

    Examples
    --------
    >>> hermite(np.array(0.0), np.array(1.0), np.array(1.0), np.array(1.0),
    ...         np.array([0.0, 0.5, 1.0])).tolist()
    [0.0, 0.5, 1.0]
    """
    return evaluate(HERMITE_M, (p0, p1, m0, m1), u)
