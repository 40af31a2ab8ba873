"""mocapinterp: gap filling and resampling of motion-capture trajectories."""

from .gaps import Gap, GapSet, find_gaps, missing_mask
from .trial import C3DFormat, Trial

__version__ = "0.1.0"

__all__ = ["C3DFormat", "Gap", "GapSet", "Trial", "find_gaps", "missing_mask", "__version__"]
