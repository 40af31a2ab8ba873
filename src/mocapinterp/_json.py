"""Strict JSON for what the command line prints and writes."""

from __future__ import annotations

import numpy as np

__all__ = ["json_ready"]


def json_ready(obj):
    """``obj`` with numpy numbers as Python ones and NaN or infinite values as None, for
    strict JSON (``null``; NaN is not JSON, and tools such as ``jq`` refuse it).

    Examples
    --------
    >>> json_ready({"median": float("nan"), "ci": (np.float64(1.5), np.inf), "n": np.int64(3)})
    {'median': None, 'ci': [1.5, None], 'n': 3}
    """
    if isinstance(obj, dict):
        return {k: json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, (np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, (float, np.floating)):
        return float(obj) if np.isfinite(obj) else None
    return obj
