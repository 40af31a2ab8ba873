"""``auto``: choose the fill method per gap by self-validation, and estimate the fill's error.

For each gap of length ``L`` of marker ``m``:

1. Up to ``K`` (default 5) *validation gaps* of the same length are placed in ``m``'s
   own valid data, as near the real gap as possible, not overlapping each other, each
   with as many valid samples on both sides as the real gap has (``matched_margin``:
   3 to 8), and only on samples that were measured (``measured``: residual above 0
   when the data come through ``fill``), not interpolated by another tool. Gaps under
   ``SIMILAR_BELOW_S`` (0.25 s) take, instead of the nearest, the candidates within
   ``SIMILAR_SPAN_S`` (2 s) whose neighbours move most as the real gap's do.
2. Each validation gap is reproduced honestly: ``m`` is hidden there, and so is every
   other marker that is missing during the real gap (frame by frame, the same
   pattern), so multi-marker methods cannot use donors the real gap lacks. A leading
   or trailing real gap is validated on a leading or trailing validation gap (the data
   is cut at its start or end).
3. *Siblings* (for gaps of ``SIBLINGS_S``, 0.05 s, or more since the twenty-first
   session, 0.5 s before, and whenever the marker's own validation gaps are fewer
   than three or shorter than ``L``): up to three other markers, the nearest to
   ``m`` at the gap's ends and visible over the gap, are hidden over the real gap's
   own frames. These cases have exactly the real gap's window, training frames and
   missing markers, and the same moment of the movement, which same-marker gaps
   elsewhere do not. For gaps of 0.5 s or more each candidate's sibling cases have
   the marker itself filled by that candidate's fill of the real gap, as the real
   fill has the sibling (its nearest neighbour) as a donor. A sibling case that no
   candidate still in the race could fill is left out. A measured marker is only
   validated on measured siblings: points that are exactly rigid with two or more
   others (segment axes, joint centres stored as points) are skipped.
4. Every candidate method fills every validation case (*racing*: after two cases only
   the four best so far, and the incumbent unless it is hopeless on a short gap, go
   on; on a gap to be blended, none over ``BLEND_RACE``, 2.5, times the leader's mean
   error); the errors against the hidden
   truth are known. Averages of the best three candidates, two at a time, are also
   scored (from the same validation fills, so nothing unvalidated is ever chosen).
5. For gaps of ``PLAUSIBLE_S`` (0.5 s) or more, every validated candidate also fills
   the real gap, and the fill is checked against the marker's distances to those of
   its (up to five) most rigid donors whose distance to it varies by at most 1 % near
   the gap: the RMS by which it moves those distances beyond their
   spread seen near the gap is a lower bound on its error (a distance cannot change by
   more than the point moves), so each validation error of that candidate is raised to
   at least this bound for the choice. A fill perfect on the validation cases but
   wrong on the real gap is caught here. The estimate stays the validation's.
6. Selection guards against noise: the first candidate in order of preference
   (``CANDIDATES``: lpca, pca, rigid, pattern, lpred, xpred, gcv, hermite, spline,
   linear; each over the gap lengths in ``LENGTHS``: below 0.25 s without pca, rigid
   and pattern, below 0.1 s without lpred, from 0.5 s without xpred and lpred, which
   are validated on cases as wide as they learn from; below ``LPCA_SHARED_BELOW_S``,
   0.05 s, lpca only where the marker's nearest markers share its frame-to-frame
   jitter, ``shared_jitter``) is kept unless
   another has a mean
   validation RMSE lower by more than ``tolerance`` (10 %) and is better on at least
   ``wins`` (60 %) of the cases; with weak evidence (fewer than three cases of the
   real length) it must be better by 30 % and on every one. A long gap (``LONG_S``,
   0.5 s, or more) on weak evidence, or, without siblings, on unrepresentative
   evidence (a validation gap has less than ``REPRESENTATIVE``, 80 %, of the real
   gap's training frames), keeps the first candidate outright, if that is the first
   in order of preference (lpca: the marker has a rigid cluster). Without one, a
   sibling case that gave some candidate its own truth back (``ECHO_REL``) is left
   out of the choice and the estimate.
   The chosen candidate fills the real gap; its estimated RMSE is the median of its
   validation RMSEs (times ``CALIBRATION``, 1.0), with an 80 % range for it from their
   scatter (``estimate_range``).
7. An interior gap from ``BLEND_FROM_S`` (0.1 s) to under ``BLEND_BELOW_S`` (0.5 s),
   validated on three or more cases of its length, is filled instead by a *blend* of
   the validated candidates, each weighted by (the best mean validation RMSE / its
   own) ** 4, those under 5 % of the weight left out (``blend_weights``): where the
   candidates' validation errors differ by little more than their noise, choosing one
   carries that noise into the fill. ``used`` names the parts, heaviest first
   (``"blend:xpred+lpca+gcv"``; see ``used_parts``), ``estimate_how`` their weights;
   the estimate is the median of the blend's own validation errors, each case's blend
   weighted by the other cases' errors, over the marker's own cases and its siblings
   filled again with the marker as the blend has it (``BLEND_EST_FILLED``).

When there is no room for a same-length validation gap, shorter ones are tried, and
their errors are scaled up to the real length by how each kind of method's error
typically grows (single-marker ~ L^2, multi-marker ~ L^0.25); the estimate says so.
Own validation gaps under half the real length are dropped when siblings exist. With
no room at all, and no sibling, the gap is left unfilled, with the reason. Leading
and trailing gaps only ever get multi-marker candidates.

With many gaps (200 or more) the work is split between processes, one per core by
default (``jobs``; one process when called inside a pool worker). Every fill runs with
one BLAS thread, so the numbers do not depend on ``jobs``.

The code follows the steps, one private module each: ``_cases`` (steps 1-3: the
candidates a gap gets, and its validation cases), ``_validation`` (step 4: every
candidate on every case, racing, the scores), ``_choice`` (steps 5-7's plausibility
bound, choice and blends), ``_estimates`` (the estimate and how it was made) and
``_run`` (``fill_auto``: the steps on each gap, in one process or several); ``_common``
holds the records they pass on, and ``_params`` every setting, each with what was
measured when it was set.
"""

from __future__ import annotations

from ._cases import matched_margin, shared_jitter, sibling_markers, validation_starts
from ._choice import blend_weights, used_parts
from ._estimates import estimate_range
from ._params import BLEND_PREFIX, CALIBRATION, CANDIDATES
from ._run import estimate_fills, fill_auto

__all__ = ["BLEND_PREFIX", "CANDIDATES", "CALIBRATION", "blend_weights", "estimate_fills",
           "estimate_range", "fill_auto", "matched_margin", "shared_jitter", "sibling_markers",
           "used_parts", "validation_starts"]


def _register() -> None:
    try:
        from ..fill import register_filler
    except ImportError:  # pragma: no cover
        return
    register_filler("auto", fill_auto, multi_marker=True,
                    description="per gap, the method that did best on same-length gaps "
                                "hidden nearby; with an error estimate", replace=True)


_register()
