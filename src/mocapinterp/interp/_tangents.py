"""Knot slopes of the local piecewise cubics: PCHIP (Fritsch-Carlson), the modified
Akima cubic ("makima") and the not-a-knot cubic spline, for many windows of knots at
once.

Each of these interpolants is a cubic Hermite segment between every two knots; what
tells them apart is only the slope each chooses at the knots. So ``pchip``, ``akima``
and ``spline`` are these functions plus the package's one cubic-segment evaluator
(:func:`~mocapinterp.interp.hermite`). The slopes are those of
``scipy.interpolate.PchipInterpolator``, ``Akima1DInterpolator(method="makima")`` and
``CubicSpline`` (the same formulas, the end rules included; tested against them),
batched: a leading axis of windows, each with its own knot spacing.
"""

from __future__ import annotations

import numpy as np

__all__ = ["makima_slopes", "not_a_knot_slopes", "pchip_slopes"]


def _diffs(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Knot spacings ``(w, n - 1, 1)`` and chord slopes ``(w, n - 1, c)`` of windows of
    knots ``t`` (``w x n``, increasing) and values ``y`` (``w x n x c``)."""
    t = np.asarray(t, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if t.ndim != 2 or y.ndim != 3 or y.shape[:2] != t.shape or t.shape[1] < 3:
        raise ValueError(f"t must be windows x knots (3 or more) and y windows x knots x "
                         f"columns, got {t.shape} and {y.shape}")
    h = np.diff(t, axis=1)[:, :, None]
    return h, np.diff(y, axis=1) / h


def pchip_slopes(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """PCHIP's slopes at the knots: the shape-preserving cubic of Fritsch and Carlson.

    At an interior knot, 0 where the chords on its two sides differ in sign or one is
    flat, else their harmonic mean weighted by the spacings (``w1 = 2 h_k + h_{k-1}``,
    ``w2 = h_k + 2 h_{k-1}``); at an end, the three-point estimate, set to 0 if it has
    the wrong sign and limited to three times the end chord where the chords change
    sign (Moler's ``pchiptx``).

    Parameters
    ----------
    t : ndarray, shape (windows, knots)
        Increasing knots of each window (3 or more).
    y : ndarray, shape (windows, knots, columns)

    Returns
    -------
    ndarray, shape (windows, knots, columns)

    Examples
    --------
    >>> import numpy as np
    >>> t = np.array([[0.0, 1.0, 3.0, 4.0]])
    >>> y = np.array([[[0.0], [1.0], [3.0], [4.0]]])   # a straight line: slope 1
    >>> pchip_slopes(t, y)[0, :, 0].tolist()
    [1.0, 1.0, 1.0, 1.0]
    >>> y = np.array([[[0.0], [1.0], [1.0], [0.0]]])   # a flat top: 0 at its knots
    >>> np.round(pchip_slopes(t, y)[0, :, 0], 4).tolist()
    [1.3333, 0.0, 0.0, -1.3333]
    """
    h, m = _diffs(t, y)
    sign = np.sign(m)
    flat = (sign[:, 1:] != sign[:, :-1]) | (m[:, 1:] == 0) | (m[:, :-1] == 0)
    w1 = 2 * h[:, 1:] + h[:, :-1]
    w2 = h[:, 1:] + 2 * h[:, :-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        mean = (w1 / m[:, :-1] + w2 / m[:, 1:]) / (w1 + w2)
        inner = np.where(flat, 0.0, 1.0 / np.where(flat, 1.0, mean))
    d = np.empty(np.shape(y), dtype=np.float64)
    d[:, 1:-1] = inner
    d[:, 0] = _pchip_end(h[:, 0], h[:, 1], m[:, 0], m[:, 1])
    d[:, -1] = _pchip_end(h[:, -1], h[:, -2], m[:, -1], m[:, -2])
    return d


def _pchip_end(h0, h1, m0, m1):
    d = ((2 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
    wrong = np.sign(d) != np.sign(m0)
    over = (np.sign(m0) != np.sign(m1)) & (np.abs(d) > 3.0 * np.abs(m0))
    return np.where(wrong, 0.0, np.where(over, 3.0 * m0, d))


#: a makima knot whose two weights sum to at most this share of the window's largest
#: sum has no defined slope (flat on both sides): it takes the mean of its neighbours'
#: outer chords, as scipy does
_MAKIMA_BREAK = 1e-9


def makima_slopes(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The modified Akima cubic's slopes at the knots (Moler and Ionita's "makima").

    Each knot's slope weighs the chords on its two sides by how much the chords beyond
    them differ (``|d_{k+1} - d_k| + |d_{k+1} + d_k| / 2`` and the same on the left), two
    chords being extrapolated linearly past each end. Where both weights vanish
    (against the window's largest, all columns) the slope is the mean of the two chords
    around the pair.

    Parameters
    ----------
    t : ndarray, shape (windows, knots)
        Increasing knots of each window (3 or more).
    y : ndarray, shape (windows, knots, columns)

    Returns
    -------
    ndarray, shape (windows, knots, columns)

    Examples
    --------
    >>> import numpy as np
    >>> t = np.array([[0.0, 1.0, 2.0, 4.0, 5.0]])
    >>> makima_slopes(t, (3 * t - 1)[:, :, None])[0, :, 0].tolist()   # a line: exact
    [3.0, 3.0, 3.0, 3.0, 3.0]
    >>> np.round(makima_slopes(t, (t ** 2)[:, :, None])[0, :, 0], 4).tolist()  # ~ 2 t
    [0.0, 1.4211, 3.8276, 7.0714, 10.1667]
    >>> y = np.array([[[0.0], [0.0], [0.0], [1.0], [1.0]]])  # flat before a step: 0
    >>> makima_slopes(t, y)[0, :3, 0].tolist()
    [0.0, 0.0, 0.0]
    """
    _, chords = _diffs(t, y)
    w, n1, c = chords.shape
    m = np.empty((w, n1 + 4, c))
    m[:, 2:-2] = chords
    m[:, 1] = 2.0 * m[:, 2] - m[:, 3]
    m[:, 0] = 2.0 * m[:, 1] - m[:, 2]
    m[:, -2] = 2.0 * m[:, -3] - m[:, -4]
    m[:, -1] = 2.0 * m[:, -2] - m[:, -3]
    dm = np.abs(np.diff(m, axis=1))
    pm = np.abs(m[:, 1:] + m[:, :-1])
    f1 = dm[:, 2:] + 0.5 * pm[:, 2:]
    f2 = dm[:, :-2] + 0.5 * pm[:, :-2]
    f12 = f1 + f2
    top = f12.reshape(w, -1).max(axis=1)[:, None, None]
    defined = f12 > _MAKIMA_BREAK * top
    with np.errstate(divide="ignore", invalid="ignore"):
        weighted = m[:, 1:-2] + f2 / np.where(defined, f12, 1.0) * (m[:, 2:-1] - m[:, 1:-2])
    return np.where(defined, weighted, 0.5 * (m[:, 3:] + m[:, :-3]))


def not_a_knot_slopes(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The not-a-knot cubic spline's slopes at the knots (4 or more per window).

    The interior rows are the usual continuity of the second derivative; the first and
    last rows ask for a continuous third derivative at the second and the last-but-one
    knot (de Boor's not-a-knot end conditions). One tridiagonal-plus-ends system per
    window, all solved in one call.

    Parameters
    ----------
    t : ndarray, shape (windows, knots)
        Increasing knots of each window (4 or more).
    y : ndarray, shape (windows, knots, columns)

    Returns
    -------
    ndarray, shape (windows, knots, columns)

    Examples
    --------
    >>> import numpy as np
    >>> t = np.array([[0.0, 1, 2, 5, 6]]); y = (t**3)[:, :, None]    # a cubic: exact
    >>> np.round(not_a_knot_slopes(t, y)[0, :, 0], 9).tolist()
    [0.0, 3.0, 12.0, 75.0, 108.0]
    """
    h3, d = _diffs(t, y)
    w, n = np.shape(t)
    if n < 4:
        raise ValueError(f"the not-a-knot spline needs 4 knots or more, got {n}")
    h = h3[:, :, 0]
    a = np.zeros((w, n, n))
    b = np.empty((w, n, d.shape[2]))
    i = np.arange(1, n - 1)
    a[:, i, i - 1] = h[:, 1:]
    a[:, i, i] = 2 * (h[:, :-1] + h[:, 1:])
    a[:, i, i + 1] = h[:, :-1]
    b[:, 1:-1] = 3 * (h3[:, 1:] * d[:, :-1] + h3[:, :-1] * d[:, 1:])
    s0, s1 = h[:, 0] + h[:, 1], h[:, -1] + h[:, -2]
    a[:, 0, 0], a[:, 0, 1] = h[:, 1], s0
    b[:, 0] = (((h[:, 0] + 2 * s0) * h[:, 1])[:, None] * d[:, 0]
               + (h[:, 0] ** 2)[:, None] * d[:, 1]) / s0[:, None]
    a[:, -1, -2], a[:, -1, -1] = s1, h[:, -2]
    b[:, -1] = ((h[:, -1] ** 2)[:, None] * d[:, -2]
                + ((2 * s1 + h[:, -1]) * h[:, -2])[:, None] * d[:, -1]) / s1[:, None]
    return np.linalg.solve(a, b)
