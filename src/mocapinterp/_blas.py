"""One BLAS thread for the fills, in every process alike."""

from __future__ import annotations


def one_blas_thread():
    """A context in which numpy's and scipy's OpenBLAS run one thread each.

    The fills' matrices are small, so more threads do not make them faster, and with
    more threads OpenBLAS sums a product in another order: the same fill made in a
    two-thread process and in a one-thread worker differed by up to 5e-5 mm. ``auto``
    and ``batch`` run every fill inside this context, so their numbers do not depend on
    how many processes (``jobs``) or cores there are. scipy's own OpenBLAS is loaded
    first, so that the limit reaches it too (threadpoolctl limits what is loaded).

    Examples
    --------
    >>> import numpy as np
    >>> with one_blas_thread():
    ...     g = np.ones((200, 30)).T @ np.ones((200, 30))
    >>> float(g[0, 0])
    200.0
    """
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_limits

    return threadpool_limits(1)
