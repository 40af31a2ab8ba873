"""mocapinterp: gap filling and resampling of motion-capture marker trajectories.

The public API, in one list. Code lives in small private modules; see the
README for the architecture.
"""

from importlib import resources as _resources
from pathlib import Path as _Path

from ._files import read, read_info, write
from .c3d import C3DError, Parameter, ParameterTree
from .fill import (
    FillerResult,
    FillRecord,
    available_methods,
    fill,
    register_filler,
    report_text,
)
from .gaps import Gap, GapSet, find_gaps, missing_mask
from .trc import read_trc, write_trc
from .trial import C3DFormat, Trial

__version__ = "0.1.0"


def sample_path() -> _Path:
    """Path of the bundled sample trial, ``Eb015pi.c3d`` (C3D.ORG sample 1; the paper's trial).

    Examples
    --------
    >>> sample_path().name
    'Eb015pi.c3d'
    """
    return _Path(str(_resources.files(__package__) / "data" / "Eb015pi.c3d"))


__all__ = [
    "C3DError",
    "C3DFormat",
    "FillRecord",
    "FillerResult",
    "Gap",
    "GapSet",
    "Parameter",
    "ParameterTree",
    "Trial",
    "available_methods",
    "fill",
    "find_gaps",
    "missing_mask",
    "read",
    "read_info",
    "read_trc",
    "register_filler",
    "report_text",
    "sample_path",
    "write",
    "write_trc",
    "__version__",
]
