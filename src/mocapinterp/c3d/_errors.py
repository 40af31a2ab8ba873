"""The one exception the C3D layer raises for bad input."""

from __future__ import annotations

__all__ = ["C3DError"]


class C3DError(ValueError):
    """A file that is not a readable C3D file, or a trial that cannot be written as one.

    ``str(err)`` is ``"FILE: what is wrong"``; ``err.path`` and ``err.reason``
    hold the two parts.
    """

    def __init__(self, path: object, reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")
