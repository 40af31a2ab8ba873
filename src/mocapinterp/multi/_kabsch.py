"""The rigid fit every multi-marker method stands on: ``kabsch``, the best rotation and
translation between two point sets for many frames at once (Horn's quaternion, its
largest eigenvalue by Newton's method on the characteristic quartic; an SVD where the
rotation is not unique), and ``norm3``.
"""

from __future__ import annotations

import numpy as np


def kabsch(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Best rotations mapping point set ``a`` onto each point set in ``b`` (least squares).

    Parameters
    ----------
    a : (n, 3) reference points. b : (..., n, 3) target point sets.

    Returns
    -------
    rot : (..., 3, 3), ca : (3,), cb : (..., 3)
        ``b ≈ (a - ca) @ rot.T + cb``.

    Notes
    -----
    The rotation is the unit quaternion that is the eigenvector of the largest
    eigenvalue of Horn's 4 x 4 matrix of the cross-covariance: that eigenvalue is the
    largest root of the matrix's characteristic quartic, found by Newton's method from
    an upper bound (as in Theobald's QCP), and the eigenvector is a column of the
    adjugate of the matrix minus that root. All frames are done at once, in a few
    dozen array operations. It is always a proper rotation (a reflected set gets the
    best rotation, not the mirror), also for three points. Frames where the largest
    eigenvalue is not well separated (collinear points: the rotation is not unique)
    take the SVD with the determinant correction.

    Examples
    --------
    >>> import numpy as np
    >>> a = np.eye(3); r = np.array([[0., -1, 0], [1, 0, 0], [0, 0, 1]])
    >>> rot, ca, cb = kabsch(a, a @ r.T)
    >>> bool(np.allclose(rot, r))
    True
    """
    ca = a.mean(axis=0)
    cb = b.mean(axis=-2)
    a0, b0 = a - ca, b - cb[..., None, :]
    h = np.matmul(a0.T, b0)  # (..., 3, 3) cross-covariance: batched, not einsum
    shape = h.shape[:-2]
    s9 = h.reshape(-1, 9).T  # its 9 entries (row-major) x frames
    rot, ok = _quaternion_rotations(s9, float((a0 * a0).sum())
                                    + np.einsum("...ij,...ij->...", b0, b0).reshape(-1))
    if not ok.all():
        u, _s, vt = np.linalg.svd(h.reshape(-1, 3, 3)[~ok])
        d = np.sign(_det3(np.matmul(u, vt)))
        d = np.where(d == 0, 1.0, d)
        vt[..., 2, :] *= d[..., None]
        rot[~ok] = np.swapaxes(np.matmul(u, vt), -1, -2)
    return rot.reshape(*shape, 3, 3), ca, cb


def norm3(v: np.ndarray) -> np.ndarray:
    """Euclidean lengths of 3-vectors along the last axis (as ``numpy.linalg.norm(v,
    axis=-1)``, in half the time for the small arrays of one gap's window).

    Examples
    --------
    >>> norm3(np.array([[3.0, 4.0, 0.0], [1.0, 2.0, 2.0]])).tolist()
    [5.0, 3.0]
    """
    return np.sqrt(np.einsum("...k,...k->...", v, v))


def _quaternion_tables() -> dict[str, np.ndarray]:
    """Index and sign tables for :func:`_quaternion_rotations`, so that each step is one
    gather-and-multiply over all frames (4 x 4 matrices flattened row-major to 16 rows,
    3 x 3 ones to 9)."""
    xx, xy, xz, yx, yy, yz, zx, zy, zz = range(9)
    horn = np.zeros((16, 9))  # Horn's matrix from the cross-covariance S (a linear map)
    for (r, c), terms in {(0, 0): [(1, xx), (1, yy), (1, zz)],
                          (1, 1): [(1, xx), (-1, yy), (-1, zz)],
                          (2, 2): [(-1, xx), (1, yy), (-1, zz)],
                          (3, 3): [(-1, xx), (-1, yy), (1, zz)],
                          (0, 1): [(1, yz), (-1, zy)], (0, 2): [(1, zx), (-1, xz)],
                          (0, 3): [(1, xy), (-1, yx)], (1, 2): [(1, xy), (1, yx)],
                          (1, 3): [(1, zx), (1, xz)], (2, 3): [(1, yz), (1, zy)]}.items():
        for sign, k in terms:
            horn[4 * r + c, k] += sign
            if r != c:
                horn[4 * c + r, k] += sign
    pairs = [(p, q) for p in range(4) for q in range(p + 1, 4)]
    at = {p: i for i, p in enumerate(pairs)}
    # the 2 x 2 minors of rows (0, 1) (minors 0-5) and rows (2, 3) (6-11), columns p < q
    minor = np.array([(4 * r0 + p, 4 * (r0 + 1) + q, 4 * r0 + q, 4 * (r0 + 1) + p)
                      for r0 in (0, 2) for p, q in pairs]).T
    # det = sum over column pairs of sign x minor(rows 0, 1) x complementary minor(rows 2, 3)
    det_lo = np.arange(6)
    det_hi = 6 + np.array([at[tuple(sorted({0, 1, 2, 3} - {p, q}))] for p, q in pairs])
    det_sign = np.array([1.0, -1, 1, 1, -1, 1])[:, None]
    # cofactor (i, j): the 3 x 3 minor without row i and column j, expanded along the row
    # that is not in the pair of rows whose 2 x 2 minors are used
    cof_row, cof_minor, cof_sign = (np.zeros((3, 16), np.int64), np.zeros((3, 16), np.int64),
                                    np.zeros((3, 16)))
    for i in range(4):
        single, offset = {0: (1, 6), 1: (0, 6), 2: (3, 0), 3: (2, 0)}[i]
        for j in range(4):
            c0, c1, c2 = [c for c in range(4) if c != j]
            for s, (c, rest) in enumerate([(c0, (c1, c2)), (c1, (c0, c2)), (c2, (c0, c1))]):
                cof_row[s, 4 * i + j] = 4 * single + c
                cof_minor[s, 4 * i + j] = offset + at[rest]
                cof_sign[s, 4 * i + j] = (-1) ** (i + j + s)
    # the rotation matrix (9) from the 10 products of the quaternion's (w, x, y, z)
    qi, qj = np.triu_indices(4)
    prod = {(int(i), int(j)): k for k, (i, j) in enumerate(zip(qi, qj, strict=True))}
    w, x, y, z = range(4)
    quat = np.zeros((9, 10))
    for e, terms in enumerate([
            [(1, w, w), (1, x, x), (-1, y, y), (-1, z, z)], [(2, x, y), (-2, w, z)],
            [(2, x, z), (2, w, y)], [(2, x, y), (2, w, z)],
            [(1, w, w), (-1, x, x), (1, y, y), (-1, z, z)], [(2, y, z), (-2, w, x)],
            [(2, x, z), (-2, w, y)], [(2, y, z), (2, w, x)],
            [(1, w, w), (-1, x, x), (-1, y, y), (1, z, z)]]):
        for sign, i, j in terms:
            quat[e, prod[(i, j)]] += sign
    return dict(horn=horn, minor=minor, det_lo=det_lo, det_hi=det_hi, det_sign=det_sign,
                cof_row=cof_row, cof_minor=cof_minor, cof_sign=cof_sign[..., None],
                qi=qi, qj=qj, quat=quat)


_QT = _quaternion_tables()
_DIAG4 = np.array([0, 5, 10, 15])
#: the largest eigenvalue must stand this far (relative) from the next for the
#: quaternion from the adjugate to be accurate; closer (collinear points) -> SVD
_QUAT_GAP = 1e-4


def _quaternion_rotations(s9: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotations (frames x 3 x 3) from cross-covariances ``s9`` (9 x frames), and which
    frames are reliable. ``g`` is the sum of both point sets' squared distances to their
    centroids, per frame: half of it bounds the largest eigenvalue from above."""
    t = _QT
    k = t["horn"] @ s9  # Horn's symmetric 4 x 4 matrix, 16 x frames

    def minors(m):
        i = t["minor"]
        return m[i[0]] * m[i[1]] - m[i[2]] * m[i[3]]

    mk = minors(k)
    # its characteristic polynomial: l^4 + c2 l^2 + c1 l + c0 (the trace is 0)
    c0 = (t["det_sign"] * mk[t["det_lo"]] * mk[t["det_hi"]]).sum(axis=0)
    c1 = -8.0 * (s9[0] * (s9[4] * s9[8] - s9[5] * s9[7]) - s9[1] * (s9[3] * s9[8] - s9[5] * s9[6])
                 + s9[2] * (s9[3] * s9[7] - s9[4] * s9[6]))
    c2 = -2.0 * (s9 * s9).sum(axis=0)
    lam = 0.5 * g  # >= the largest root: Newton's method comes down onto it
    for _ in range(50):
        l2 = lam * lam
        slope = (4.0 * l2 + 2.0 * c2) * lam + c1
        step = ((l2 + c2) * l2 + c1 * lam + c0) / np.where(slope == 0.0, 1.0, slope)
        lam = lam - step
        if not np.abs(step).max(initial=0.0) > 1e-15 * lam.max(initial=0.0):
            break
    k[_DIAG4] -= lam
    cof = (t["cof_sign"] * k[t["cof_row"]] * minors(k)[t["cof_minor"]]).sum(axis=0)
    diag = np.abs(cof[_DIAG4])
    best = diag.argmax(axis=0)
    frames = np.arange(cof.shape[1])
    q = cof[4 * best + np.arange(4)[:, None], frames]  # that column of the adjugate
    norm = np.sqrt((q * q).sum(axis=0))
    ok = np.isfinite(norm) & (diag[best, frames] > _QUAT_GAP * np.maximum(lam, 0.0) ** 3)
    q = q / np.where(ok, norm, 1.0)
    rot = (t["quat"] @ (q[t["qi"]] * q[t["qj"]])).T.reshape(-1, 3, 3)
    return rot, ok


def _det3(x: np.ndarray) -> np.ndarray:
    """Determinants of (..., 3, 3) matrices by the rule of Sarrus (several times faster
    than ``numpy.linalg.det``'s LU for many small matrices)."""
    return (x[..., 0, 0] * (x[..., 1, 1] * x[..., 2, 2] - x[..., 1, 2] * x[..., 2, 1])
            - x[..., 0, 1] * (x[..., 1, 0] * x[..., 2, 2] - x[..., 1, 2] * x[..., 2, 0])
            + x[..., 0, 2] * (x[..., 1, 0] * x[..., 2, 1] - x[..., 1, 1] * x[..., 2, 0]))
