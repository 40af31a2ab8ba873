"""The package's ``read``, ``write`` and ``read_info``: C3D, or TRC for a name ending in .trc.

:mod:`mocapinterp.c3d` and :mod:`mocapinterp.trc` each know one format; these choose
between them by the file's name, so that ``mocapinterp.write(trial, "x.trc")`` writes a
TRC file rather than C3D bytes under a TRC name.
"""

from __future__ import annotations

import os

from . import c3d, trc
from ._validate import check_trial
from .c3d._writer import first_frame_written as c3d_first_frame
from .trial import Trial

__all__ = ["read", "read_info", "write"]


def is_trc(path: str | os.PathLike) -> bool:
    """Whether ``path`` names a TRC file (by its name: ``.trc``, any case)."""
    return os.fspath(path).lower().endswith(".trc")


def read(path: str | os.PathLike) -> Trial:
    """Read a C3D file (:func:`mocapinterp.c3d.read`), or a TRC file for a name ending
    in ``.trc`` (:func:`mocapinterp.trc.read_trc`).

    Raises
    ------
    C3DError
        (a ``ValueError``) for a file that cannot be read, saying what is wrong.

    Examples
    --------
    >>> import mocapinterp
    >>> t = mocapinterp.read(mocapinterp.sample_path())
    >>> t.points.shape, t.rate, t.labels[:3]
    ((450, 26, 3), 50.0, ['RFT1', 'RFT2', 'RFT3'])
    """
    return trc.read_trc(path) if is_trc(path) else c3d.read(path)


def read_info(path: str | os.PathLike) -> dict:
    """Summary of a C3D or TRC file (what ``mocapinterp info`` prints).

    Examples
    --------
    >>> import mocapinterp
    >>> info = mocapinterp.read_info(mocapinterp.sample_path())
    >>> info["markers"], info["frames"], info["gaps"]
    (26, 450, 12)
    """
    return trc.read_trc_info(path) if is_trc(path) else c3d.read_info(path)


def first_frame_written(trial: Trial, path: str | os.PathLike) -> int:
    """The first frame number of the file :func:`write` makes of ``trial`` at ``path``,
    as it reads back (without reading it): a TRC file keeps the trial's; a C3D file
    numbers from 1 (:func:`mocapinterp.c3d._writer.first_frame_written`).

    Examples
    --------
    >>> import numpy as np
    >>> t = Trial(np.zeros((3, 1, 3)), np.ones((3, 1)), ["M"], 100.0, first_frame=0)
    >>> first_frame_written(t, "x.trc"), first_frame_written(t, "x.c3d")
    (0, 1)
    """
    if is_trc(path):
        return int(trial.first_frame) if trial.n_frames else 1
    return c3d_first_frame(trial)


def write(trial: Trial, path: str | os.PathLike, *, processor: str | None = None,
          storage: str | None = None, overwrite: bool = False, durable: bool = True) -> None:
    """Write ``trial`` atomically: as C3D (:func:`mocapinterp.c3d.write`, in
    ``processor`` and ``storage``, by default the source file's), or as TRC for a name
    ending in ``.trc`` (:func:`mocapinterp.trc.write_trc`: the markers only, no
    residuals).

    An existing file is replaced only with ``overwrite=True``; the trial's own source
    file is never overwritten without it.

    Raises
    ------
    ValueError
        ``processor`` or ``storage`` with a ``.trc`` name (a TRC file is text).

    Examples
    --------
    >>> import mocapinterp, os, tempfile
    >>> t = mocapinterp.read(mocapinterp.sample_path())
    >>> with tempfile.TemporaryDirectory() as d:
    ...     mocapinterp.write(t, os.path.join(d, "t.c3d"), processor="dec")
    ...     mocapinterp.write(t, os.path.join(d, "t.trc"))
    ...     (mocapinterp.read(os.path.join(d, "t.c3d")).format.processor,
    ...      mocapinterp.read(os.path.join(d, "t.trc")).n_markers)
    ('dec', 26)
    """
    check_trial("trial", trial)  # the same first check for both formats
    if is_trc(path):
        if processor is not None or storage is not None:
            raise ValueError(f"{os.fspath(path)}: processor and storage are for C3D files; "
                             "a TRC file is text")
        trc.write_trc(trial, path, overwrite=overwrite, durable=durable)
        return
    c3d.write(trial, path, processor=processor, storage=storage, overwrite=overwrite,
              durable=durable)
