"""One BLAS thread for the fills, in every process alike, and the pool workers' set-up."""

from __future__ import annotations

import os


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


def workers(jobs: int) -> int:
    """How many processes ``jobs`` asks for: 0 means one per core.

    >>> workers(3)
    3
    """
    return jobs or os.cpu_count() or 1


_LIMITS: list = []


def init_worker() -> None:
    """A pool worker (``batch``, ``evaluate``) takes one core: one BLAS thread for its
    life, and ``auto`` stays in this process (``auto._run.IN_WORKER``).

    Measured on six synthetic 40 x 3,000 trials, ``batch fill --method auto --jobs 2``
    took 33.0 s with OpenBLAS's default threads (small eigen-problems in ``gcv``,
    thread pools fighting for the cores) and 16.1 s with one thread per worker.
    """
    from .auto import _run

    _LIMITS.append(one_blas_thread())  # in force from here, for the worker's life
    _run.IN_WORKER = True
