"""One BLAS thread for the fills, in every process alike, and the pool workers' set-up."""

from __future__ import annotations

import math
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
    """How many processes ``jobs`` asks for: 0 means one per core (:func:`cores`).

    >>> workers(3)
    3
    """
    return jobs or cores()


def cores(root: str = "/sys/fs/cgroup") -> int:
    """The cores this process may use: the CPUs it is allowed to run on (its affinity),
    and no more than its container's CPU quota (cgroup v2 ``cpu.max``, v1
    ``cpu.cfs_quota_us`` / ``cpu.cfs_period_us``), rounded up. ``os.cpu_count()`` sees
    the host's CPUs: in a container limited to 2 cores on a 64-core host, one process per
    CPU would be 64 processes on 2 cores.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = (pathlib.Path(d) / "cpu.max").write_text("150000 100000")  # 1.5 cores a period
    ...     cores(d) <= 2
    True
    """
    n = (len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
         else os.cpu_count()) or 1
    quota = _cgroup_quota(root)  # whole cores, at least 1, or None
    return min(n, quota) if quota else n


def _cgroup_quota(root: str) -> int | None:
    """The container's CPU quota in whole cores (rounded up), or None without one."""
    for path, period_path in ((f"{root}/cpu.max", None),
                              (f"{root}/cpu/cpu.cfs_quota_us", f"{root}/cpu/cpu.cfs_period_us")):
        try:
            with open(path) as fh:
                fields = fh.read().split()
            if period_path is not None:
                with open(period_path) as fh:
                    fields = fields[:1] + fh.read().split()[:1]
            quota, period = fields[0], float(fields[1])
            if quota in ("max", "-1") or float(quota) <= 0 or period <= 0:
                return None
            return max(1, math.ceil(float(quota) / period))
        except (OSError, ValueError, IndexError):
            continue
    return None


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
