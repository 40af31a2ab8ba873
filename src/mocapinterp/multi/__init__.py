"""Multi-marker gap fillers: the other markers tell where the hidden one went.

All five methods work per gap on a time window around it and use, as *donors*, the
other markers that are visible throughout the gap (and its two boundary samples) and
over most of the window. They are therefore correct when other markers have gaps too:
a marker missing during the gap is simply not a donor. Each reconstruction is
*pinned* to the gap's ends: the difference between the observed boundary samples and
the reconstruction there is interpolated linearly across the gap (one-sided gaps keep
the difference at the one observed end constant), so the fill joins the data without
a jump (``lpca``'s long gaps instead let the two end differences fade across the gap as
an AR(1) process, :func:`_bridge_pin`).

``rigid``
    Donors chosen automatically by how constant their distances to the gap's marker
    stay (at least three); for each gap frame a Kabsch/SVD fit maps the donors at each
    boundary frame onto the donors at that frame and carries the marker along; the two
    estimates are blended linearly across the gap.
``pattern``
    The donor whose offset to the gap's marker varies least gives its shape across the
    gap; the offset is interpolated between the two ends.
``pca``
    Low-rank reconstruction across markers (in the spirit of Gløersen & Federolf 2016):
    coordinates relative to the donors' centroid per frame, standardised, weighted
    towards markers near the gap's marker, reduced to their principal components over
    the window, and the gap's marker regressed (ridge) on the component scores.
``lpca``
    ``pca`` in the moving frame (Kabsch per frame) of the marker's 3-5 most rigid
    donors; averaged over cluster sizes and donor counts for long gaps, and a rigid fill
    from the cluster when there is too little to learn from.
``lpred``
    ``linpred`` (the linear predictor learned from the marker's own trajectory) on the
    marker's coordinates in the moving frame of its 4 most rigid donors, carried back:
    the cluster gives the motion the gap's own neighbours cannot, the learned predictor
    the slow local drift. Not pinned: ``linpred`` joins the ends itself.
``xpred``
    ``linpred`` with the 3 nearest visible markers' samples inside the gap as further
    inputs: the weights, learned from the window, carry over whatever motion the
    neighbours share (a segment's, the whole body's) and leave their own noise out.
    Without usable donors it is ``linpred``. Not pinned either.

The modules: ``_kabsch`` (the rigid fit), ``_donors`` (windows and donor choice),
``_common`` (the per-gap driver, pinning), and the methods: ``_rigid`` (``rigid``,
``pattern``), ``_pca`` (``pca``, ``lpca``), ``_pred`` (``lpred``, ``xpred``).
"""

from ._common import INTERIOR_ONLY
from ._kabsch import kabsch
from ._pca import fill_lpca, fill_pca
from ._pred import fill_lpred, fill_xpred
from ._rigid import fill_pattern, fill_rigid

__all__ = ["INTERIOR_ONLY", "MULTI_METHODS", "fill_lpca", "fill_lpred", "fill_pattern",
           "fill_pca", "fill_rigid", "fill_xpred", "kabsch"]

MULTI_METHODS = {
    "rigid": (fill_rigid, "rigid-body fill from the donors with the most constant distances"),
    "pattern": (fill_pattern, "shape of the most similar donor marker, pinned to the ends"),
    "pca": (fill_pca, "low-rank (PCA) reconstruction from nearby markers, pinned to the ends"),
    "lpca": (fill_lpca, "pca in the moving frame of the marker's most rigid donors, pinned"),
    "lpred": (fill_lpred, "linpred in the moving frame of the marker's most rigid donors"),
    "xpred": (fill_xpred, "linpred that also reads the nearest markers inside the gap"),
}


def _register() -> None:
    try:
        from ..fill import register_filler
    except ImportError:  # pragma: no cover - fill.py not there
        return
    for name, (func, desc) in MULTI_METHODS.items():
        register_filler(name, func, multi_marker=True, description=desc,
                        extrapolates=name not in INTERIOR_ONLY, replace=True)


_register()
