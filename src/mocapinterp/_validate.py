"""One place that checks public parameters, so every function fails the same way.

Every public function calls these first, before any work. Each raises
:class:`ValueError` (or :class:`KeyError` for unknown labels, :class:`TypeError` for
an argument of the wrong kind: not a trial, markers that are not labels, a progress
that cannot be called) with a message that names the parameter, what it got, and what
would be valid. Numbers may be Python's or numpy's (``np.int64(20)``,
``np.float32(5)``), never a bool. The command line turns these messages into
``error: FILE: message`` lines.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Sequence

import numpy as np

#: The largest float32: what a C3D or TRC file can hold of a coordinate.
_FLOAT32_MAX = float(np.finfo(np.float32).max)

__all__ = [
    "MAX_DURATION_S",
    "check_bool",
    "check_callable",
    "check_choice",
    "check_int",
    "check_labels",
    "check_positive_float",
    "check_trial",
]

#: the longest duration ``max_gap`` takes, in seconds (about 32 years: longer is no gap
#: length, and at a trial's rate it may not even be a number of frames)
MAX_DURATION_S = 1e9


def _is_bool(value: object) -> bool:
    return isinstance(value, bool | np.bool_)  # (numpy 2 names np.True_'s type "bool")


def check_trial(name: str, value: object) -> None:
    """``value`` must be a :class:`~mocapinterp.Trial` (TypeError otherwise).

    >>> check_trial("trial", "walk.c3d")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    TypeError: trial must be a mocapinterp.Trial (mocapinterp.read(path) gives one), got ...
    """
    from .trial import Trial

    if not isinstance(value, Trial):
        what = ("None" if value is None else f"{type(value).__name__} {value!r}"
                if isinstance(value, str | int | float) else type(value).__name__)
        raise TypeError(f"{name} must be a mocapinterp.Trial (mocapinterp.read(path) gives "
                        f"one), got {what}")


def check_coordinates(name: str, points: np.ndarray, labels: list[str]) -> None:
    """``points`` (frames x markers x 3) must hold positions or NaN: an infinite
    coordinate, or one beyond what a C3D or TRC file holds (float32, about 3.4e38),
    is no position a fill could start from (ValueError naming the first).

    >>> p = np.zeros((3, 1, 3)); p[1, 0, 2] = np.inf
    >>> check_coordinates("trial.points", p, ["HEEL"])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: trial.points: 1 sample has a coordinate that is infinite or ... (first: HEEL ...
    """
    with np.errstate(invalid="ignore"):
        bad = np.abs(points) > _FLOAT32_MAX  # NaN compares False: missing is fine
    if bad.any():
        where = bad.any(axis=2)
        f, m = (int(v[0]) for v in np.nonzero(where))
        n = int(where.sum())
        raise ValueError(f"{name}: {n} sample{'s' if n != 1 else ''} "
                         f"{'have' if n != 1 else 'has'} a coordinate that is infinite or "
                         f"beyond {_FLOAT32_MAX:.2g} (first: {labels[m]} at frame {f}); a "
                         "missing sample is NaN")


def check_callable(name: str, value: object, *, allow_none: bool = False,
                   signature: str = "(done, total)") -> None:
    """``value`` must be callable (or None with ``allow_none``; TypeError otherwise, which
    shows it called with ``signature``).

    >>> check_callable("progress", print, allow_none=True)
    >>> check_callable("progress", 5, allow_none=True)
    Traceback (most recent call last):
    ...
    TypeError: progress must be a function progress(done, total) or None, got 5
    """
    if value is None and allow_none:
        return
    if not callable(value):
        raise TypeError(f"{name} must be a function {name}{signature}"
                        f"{' or None' if allow_none else ''}, got {value!r}")


def check_bool(name: str, value: object) -> bool:
    """``value`` must be True or False (numpy's too), not a truthy stand-in.

    >>> check_bool("extrapolate", False)
    False
    """
    if not _is_bool(value):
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

    >>> import numpy as np
    >>> check_int("max_gap", 10, minimum=1), check_int("jobs", np.int64(2))
    (10, 2)
    """
    if value is None and allow_none:
        return None
    if _is_bool(value) or not isinstance(value, numbers.Real) or (
        not isinstance(value, numbers.Integral) and not float(value).is_integer()
    ):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    value = int(value)
    if minimum is not None and value < minimum:
        raise ValueError(f"{name} must be at least {minimum}, got {value}")
    return value


def check_positive_float(name: str, value: object, *, allow_none: bool = False) -> float | None:
    """``value`` must be a finite number greater than 0.

    >>> import numpy as np
    >>> check_positive_float("rate", 200), check_positive_float("max_error", np.float32(5))
    (200.0, 5.0)
    """
    if value is None and allow_none:
        return None
    if _is_bool(value) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a finite number greater than 0, got {value:g}")
    return value


def check_labels(name: str, wanted: Sequence[str] | None, labels: Sequence[str]) -> list[int]:
    """Indices of the ``wanted`` labels in ``labels`` (all markers when ``wanted`` is None),
    in the order wanted: a label that several markers share selects every one of them.

    >>> check_labels("markers", ["B"], ["A", "B"])
    [1]
    >>> check_labels("markers", ["B", "A"], ["A", "B", "A"])
    [1, 0, 2]
    >>> check_labels("markers", ["B", "B"], ["A", "B"])  # a label named twice: once
    [1]

    An empty selection is almost surely a mistake (None means every marker):

    >>> check_labels("markers", [], ["A"])
    Traceback (most recent call last):
    ...
    ValueError: markers is empty: name at least one marker (or None for every marker)
    """
    if wanted is None:
        return list(range(len(labels)))
    if isinstance(wanted, str):
        wanted = [wanted]
    elif not isinstance(wanted, Iterable):
        raise TypeError(f"{name} must be a list of marker labels (str), got {wanted!r}")
    wanted = list(wanted)
    if not wanted:
        raise ValueError(f"{name} is empty: name at least one marker (or None for every "
                         "marker)")
    labels = list(labels)
    out: list[int] = []
    seen: set[int] = set()
    for w in wanted:
        if not isinstance(w, str):
            raise TypeError(f"{name} must be marker labels (str), got {w!r} among them")
        found = [i for i, lab in enumerate(labels) if lab == w]
        if not found:
            raise KeyError(
                f"no marker {w!r} ({name}); markers are: {', '.join(labels) or '(none)'}"
            )
        out.extend(i for i in found if i not in seen)
        seen.update(found)
    return out


def check_max_gap(name: str, value: object) -> int | float | None:
    """A longest gap: frames (an integer, or its digits as text), or a duration as text
    with its unit, ``"0.2s"`` or ``"200ms"``, returned as seconds (a float). None stays
    None.

    >>> check_max_gap("max_gap", 20), check_max_gap("max_gap", "20")
    (20, 20)
    >>> check_max_gap("max_gap", "0.25s"), check_max_gap("max_gap", "200 ms")
    (0.25, 0.2)
    >>> check_max_gap("max_gap", "1e307s")
    Traceback (most recent call last):
    ...
    ValueError: max_gap must be a duration of at most 1e+09 s, got '1e307s'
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
                if seconds > MAX_DURATION_S:
                    raise ValueError(f"{name} must be a duration of at most "
                                     f"{MAX_DURATION_S:g} s, got {value!r}")
                return seconds
        else:
            if text.lstrip("+-").isdigit():
                return check_int(name, int(text), minimum=1)
        raise ValueError(f"{name} must be frames (20) or a duration (0.2s, 200ms), "
                         f"got {value!r}")
    return check_int(name, value, minimum=1)
