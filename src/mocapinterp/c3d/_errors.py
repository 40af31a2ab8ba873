"""The one exception the C3D layer raises for bad input."""

from __future__ import annotations

__all__ = ["C3DError"]


class C3DError(ValueError):
    """A file that is not a readable C3D file, or a trial that cannot be written as one.

    ``str(err)`` is ``"FILE: what is wrong"``; ``err.path`` and ``err.reason``
    hold the two parts.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from mocapinterp import read
    >>> with tempfile.TemporaryDirectory() as d:
    ...     bad = Path(d) / "bad.c3d"
    ...     _ = bad.write_bytes(b"not a C3D file")
    ...     try:
    ...         read(bad)
    ...     except C3DError as err:
    ...         print(err.reason, err.path == str(bad), isinstance(err, ValueError))
    too short for a C3D file (14 bytes; the header alone is 512) True True
    """

    def __init__(self, path: object, reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")
