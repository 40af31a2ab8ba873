"""Interpolation: one cubic-segment evaluator and the methods that feed it.

The evaluator (:func:`evaluate`, :func:`hermite`) computes ``P(u) = Uᵀ M B`` for
many segments, parameters, markers and axes at once. The paper's methods
(:func:`paper_segments`: ``cr``, ``bp``, ``cmp``, ``cmp-published``) build the
geometry ``B`` from the four samples around a segment; :func:`fill_paper` is the
paper's gap filler. PCHIP, the modified Akima cubic and the not-a-knot spline only
choose the slopes at the knots (:func:`pchip_slopes`, :func:`makima_slopes`,
:func:`not_a_knot_slopes`) and hand them to :func:`hermite`.
"""

from ._evaluator import HERMITE_M, basis_weights, evaluate, hermite, power_basis
from ._paper import (
    BP_M,
    CR_M,
    PAPER_METHODS,
    bp_matrix,
    cmp_tangents,
    fill_paper,
    paper_segments,
    zero_denominators,
)
from ._tangents import makima_slopes, not_a_knot_slopes, pchip_slopes

__all__ = [
    "BP_M",
    "CR_M",
    "HERMITE_M",
    "PAPER_METHODS",
    "basis_weights",
    "bp_matrix",
    "cmp_tangents",
    "evaluate",
    "fill_paper",
    "hermite",
    "makima_slopes",
    "not_a_knot_slopes",
    "paper_segments",
    "pchip_slopes",
    "power_basis",
    "zero_denominators",
]
