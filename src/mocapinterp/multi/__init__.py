"""Multi-marker gap fillers (``rigid``, ``pattern``, ``pca``, ``lpca``, ``lpred``, ``xpred``): see
:mod:`._core`."""

from ._core import (
    INTERIOR_ONLY,
    MULTI_METHODS,
    fill_lpca,
    fill_lpred,
    fill_pattern,
    fill_pca,
    fill_rigid,
    fill_xpred,
    kabsch,
)

__all__ = ["MULTI_METHODS", "fill_lpca", "fill_lpred", "fill_pattern", "fill_pca", "fill_rigid",
           "fill_xpred", "kabsch"]


def _register() -> None:
    try:
        from ..fill import register_filler
    except ImportError:  # pragma: no cover - fill.py not there
        return
    for name, (func, desc) in MULTI_METHODS.items():
        register_filler(name, func, multi_marker=True, description=desc,
                        extrapolates=name not in INTERIOR_ONLY)


_register()
