"""One place that checks public parameters, so every function fails the same way.

Every public function calls these first, before any work. Each raises
:class:`ValueError` (or :class:`KeyError` for unknown labels) with a message
that names the parameter, what it got, and what would be valid. The command
line turns these messages into ``error: FILE: message`` lines.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

__all__ = [
    "check_bool",
    "check_choice",
    "check_int",
    "check_labels",
    "check_positive_float",
]


def check_bool(name: str, value: object) -> bool:
    """``value`` must be True or False (numpy's too), not a truthy stand-in.

    >>> check_bool("extrapolate", False)
    False
    """
    if not isinstance(value, bool) and type(value).__name__ != "bool_":
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def check_choice(name: str, value: str, choices: Iterable[str]) -> str:
    """``value`` must be one of ``choices``.

    >>> check_choice("method", "cr", ["cr", "bp"])
    'cr'
    """
    choices = list(choices)
    if value not in choices:
        raise ValueError(f"unknown {name} {value!r}; choose one of: {', '.join(choices)}")
    return value


def check_int(name: str, value: object, *, minimum: int | None = None, allow_none: bool = False
              ) -> int | None:
    """``value`` must be an integer (not a bool) no smaller than ``minimum``.

    >>> check_int("max_gap", 10, minimum=1)
    10
    """
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or (
        isinstance(value, float) and not value.is_integer()
    ):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    value = int(value)
    if minimum is not None and value < minimum:
        raise ValueError(f"{name} must be at least {minimum}, got {value}")
    return value


def check_positive_float(name: str, value: object, *, allow_none: bool = False) -> float | None:
    """``value`` must be a finite number greater than 0.

    >>> check_positive_float("rate", 200)
    200.0
    """
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"{name} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a finite number greater than 0, got {value:g}")
    return value


def check_labels(name: str, wanted: Sequence[str] | None, labels: Sequence[str]) -> list[int]:
    """Indices of the ``wanted`` labels in ``labels`` (all markers when ``wanted`` is None).

    >>> check_labels("markers", ["B"], ["A", "B"])
    [1]
    """
    if wanted is None:
        return list(range(len(labels)))
    if isinstance(wanted, str):
        wanted = [wanted]
    out = []
    for w in wanted:
        if w not in labels:
            raise KeyError(
                f"no marker {w!r} ({name}); markers are: {', '.join(labels) or '(none)'}"
            )
        out.append(list(labels).index(w))
    return out


def check_max_gap(name: str, value: object) -> int | float | None:
    """A longest gap: frames (an integer, or its digits as text), or a duration as text
    with its unit, ``"0.2s"`` or ``"200ms"``, returned as seconds (a float). None stays
    None.

    >>> check_max_gap("max_gap", 20), check_max_gap("max_gap", "20")
    (20, 20)
    >>> check_max_gap("max_gap", "0.25s"), check_max_gap("max_gap", "200 ms")
    (0.25, 0.2)
    """
    if value is None:
        return None
    if isinstance(value, str):
        text = value.strip().lower().replace(" ", "")
        for unit, scale in (("ms", 1e-3), ("s", 1.0)):
            if text.endswith(unit):
                try:
                    seconds = float(text[:-len(unit)]) * scale
                except ValueError:
                    break
                if not math.isfinite(seconds) or seconds <= 0:
                    raise ValueError(f"{name} must be a positive duration, got {value!r}")
                return seconds
        else:
            if text.lstrip("+-").isdigit():
                return check_int(name, int(text), minimum=1)
        raise ValueError(f"{name} must be frames (20) or a duration (0.2s, 200ms), "
                         f"got {value!r}")
    return check_int(name, value, minimum=1)
