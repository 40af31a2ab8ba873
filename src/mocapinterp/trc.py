"""TRC files (Motion Analysis' track row column text, OpenSim's marker format): out and in.

A TRC file is tab-separated text: a line ``PathFileType 4 (X/Y/Z) NAME``, a line of
header keys (``DataRate CameraRate NumFrames NumMarkers Units OrigDataRate
OrigDataStartFrame OrigNumFrames``) and one of their values, a line ``Frame# Time``
followed by each marker's name over its three columns, a line ``X1 Y1 Z1 X2 ...``, then
one line per frame: its number, its time in seconds, and x, y, z of every marker, an
empty cell where the marker was not seen.

What a TRC file cannot hold, and how this module deals with it:

- *Which samples were filled.* TRC has no residuals: a filled sample looks measured.
  The fill report (``fill --report``) is then the only record of what was invented;
  the command line says so when it writes a TRC file.
- *Analog data, the parameters, computed points.* Only markers are written: by
  default every point that is not a model output the file lists under ``POINT``
  (:attr:`~mocapinterp.trial.Trial.computed`).
- Read back, every sample present counts as measured (residual 1, unknown), and
  missing ones get residual -1, as in a C3D trial.

Numbers are written with ``decimals`` digits after the point (default: to the nearest
nanometre, 6 decimals for a trial in mm, 9 in m); the text is formatted a block of
frames at a time by one string operation, not a loop per frame.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator, Sequence
from pathlib import Path
from warnings import warn

import numpy as np

from ._validate import check_bool, check_int, check_labels, check_trial
from .c3d import C3DError
from .c3d._writer import write_trial_file
from .trial import Trial, mm_per_unit

__all__ = ["read_trc", "read_trc_info", "write_trc"]

#: frames formatted per block (bounds the memory of the text being built)
_BLOCK_FRAMES = 4096

_KEYS = ["DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units", "OrigDataRate",
         "OrigDataStartFrame", "OrigNumFrames"]


def _marker_columns(trial: Trial, markers: Sequence[str] | None) -> list[int]:
    if markers is None:
        return [i for i in range(trial.n_markers) if not trial.computed[i]]
    return check_labels("markers", markers, trial.labels)


def _clean_label(label: str, i: int) -> str:
    text = " ".join(str(label).split())  # no tab or line break inside a cell
    return text or f"M{i + 1}"


def _trc_labels(labels: Sequence[str]) -> tuple[list[str], list[tuple[str, str]]]:
    """The names written for ``labels`` (runs of blanks made one space, an empty one
    ``M<position>``), and the ``(label, name)`` of those renamed to stay distinct.

    A label written as it is keeps its name (twice if the trial has it twice); one the
    writing changes takes, when that name is another label's, the first free
    ``NAME_2``, ``NAME_3`` ...

    Examples
    --------
    >>> names, renamed = _trc_labels(["L ASI", "L  ASI", "L\\tASI", "", "M4", "A", "A"])
    >>> names
    ['L ASI', 'L ASI_2', 'L ASI_3', 'M4_2', 'M4', 'A', 'A']
    >>> renamed
    [('L  ASI', 'L ASI_2'), ('L\\tASI', 'L ASI_3'), ('', 'M4_2')]
    """
    clean = [_clean_label(s, i) for i, s in enumerate(labels)]
    used = {c for c, s in zip(clean, labels, strict=True) if c == str(s)}
    given: dict[tuple[str, str], str] = {}
    names, renamed = [], []
    for c, s in zip(clean, map(str, labels), strict=True):
        if c != s and (s, c) not in given:
            name, k = c, 1
            while name in used:
                k += 1
                name = f"{c}_{k}"
            used.add(name)
            given[(s, c)] = name
            if name != c:
                renamed.append((s, name))
        names.append(given.get((s, c), c))
    return names, renamed


def _trc_blocks(trial: Trial, columns: Sequence[int], name: str, decimals: int = 6,
                labels: Sequence[str] | None = None) -> Iterator[bytes]:
    """The TRC file of ``trial``'s markers ``columns``, as pieces of bytes (``labels``:
    the names written, :func:`_trc_labels`' when not given).

    Examples
    --------
    >>> import numpy as np
    >>> p = np.arange(12.0).reshape(2, 2, 3); p[1, 1] = np.nan
    >>> t = Trial(p, np.where(np.isnan(p[..., 0]), -1.0, 1.0), ["A", "B"], rate=50.0)
    >>> text = b"".join(_trc_blocks(t, [0, 1], "t.trc", decimals=1)).decode()
    >>> print(text.replace("\\t", "|"), end="")
    PathFileType|4|(X/Y/Z)|t.trc
    DataRate|CameraRate|NumFrames|NumMarkers|Units|OrigDataRate|OrigDataStartFrame|OrigNumFrames
    50|50|2|2|mm|50|1|2
    Frame#|Time|A|||B|||
    ||X1|Y1|Z1|X2|Y2|Z2|
    <BLANKLINE>
    1|0.000000|0.0|1.0|2.0|3.0|4.0|5.0|
    2|0.020000|6.0|7.0|8.0||||
    """
    n, m = trial.n_frames, len(columns)
    if labels is None:
        labels = _trc_labels([trial.labels[c] for c in columns])[0]
    rate = np.format_float_positional(float(trial.rate), trim="-")  # exact, shortest
    values = [rate, rate, str(n), str(m), " ".join(str(trial.units).split()) or "mm", rate,
              str(trial.first_frame), str(n)]
    # the marker lines and every frame end with a tab, as OpenSim writes them: its
    # reader does not count a last empty cell, so a frame ending in a missing marker
    # would otherwise be one column short for it
    head = ["PathFileType\t4\t(X/Y/Z)\t" + _clean_label(name, 0),
            "\t".join(_KEYS), "\t".join(values),
            "Frame#\tTime\t" + "".join(f"{s}\t\t\t" for s in labels),
            "\t\t" + "".join(f"X{i}\tY{i}\tZ{i}\t" for i in range(1, m + 1)), "", ""]
    yield "\n".join(head).encode()
    pts = trial.points[:, list(columns)].reshape(n, 3 * m)
    row = "%d\t%.6f" + f"\t%.{decimals}f" * (3 * m) + "\t\n"
    for s in range(0, n, _BLOCK_FRAMES):
        e = min(n, s + _BLOCK_FRAMES)
        block = np.empty((e - s, 2 + 3 * m))
        block[:, 0] = trial.first_frame + np.arange(s, e)
        block[:, 1] = np.arange(s, e) / trial.rate
        block[:, 2:] = pts[s:e]
        text = (row * (e - s)) % tuple(block.ravel().tolist())
        # a missing sample is an empty cell ("nan" is only ever a whole cell here)
        yield text.replace("\tnan", "\t").encode()


def write_trc(trial: Trial, path: str | os.PathLike, *, markers: Sequence[str] | None = None,
              overwrite: bool = False, decimals: int | None = None,
              durable: bool = True) -> Path:
    """Write ``trial``'s markers to a TRC file (OpenSim's marker format), atomically.

    Parameters
    ----------
    trial : Trial
    path : str or path-like
        The output; an existing file, the trial's own source file too, is replaced
        only with ``overwrite=True`` (as :func:`mocapinterp.c3d.write`).
    markers : sequence of str, optional
        The markers to write, in this order. Default: every point that is not a model
        output (:attr:`~mocapinterp.trial.Trial.computed`).
    overwrite : bool
    decimals : int, optional
        Digits after the decimal point of the coordinates (0-17). Default: a nanometre's
        worth, 6 for a trial in mm, 9 in m (float32 C3D coordinates hold about 7
        significant digits).
    durable : bool
        Flush the file to the disk before it appears under its name (default), as
        :func:`mocapinterp.c3d.write`.

    Returns
    -------
    Path
        ``path``.

    Notes
    -----
    TRC holds no residuals, so which samples a fill invented is not in the file: keep
    the fill's report with it. Frame numbers are the trial's own (``first_frame``
    on); times start at 0 s at the first frame, as :attr:`Trial.times`.

    A label is written with its runs of blanks (tabs, line breaks) made one space, an
    empty one as ``M<position>``; where that makes it another label's name (``"L  ASI"``
    beside ``"L ASI"``), it is written ``NAME_2`` (``_3`` ...) with a ``UserWarning``
    naming each, so that distinct labels stay distinct (a label the trial itself has
    twice is written twice, as it is).

    Examples
    --------
    >>> import mocapinterp, tempfile, os
    >>> trial = mocapinterp.read(mocapinterp.sample_path())
    >>> with tempfile.TemporaryDirectory() as d:
    ...     out = write_trc(trial, os.path.join(d, "trial.trc"))
    ...     back = read_trc(out)
    >>> back.points.shape, back.rate, back.labels[:2], back.units
    ((450, 26, 3), 50.0, ['RFT1', 'RFT2'], 'mm')
    >>> bool(np.allclose(back.points, trial.points, atol=5e-7, equal_nan=True))
    True
    """
    check_trial("trial", trial)
    check_bool("overwrite", overwrite)
    if not _holds_rate(float(trial.rate)):  # read_trc would refuse the file
        raise C3DError(path, f"cannot write: point rate {float(trial.rate):g} Hz: not a "
                             "positive rate a TRC file can hold")
    if decimals is None:
        decimals = max(0, round(6 + np.log10(mm_per_unit(trial.units))))
    decimals = check_int("decimals", decimals, minimum=0)
    if decimals > 17:
        raise ValueError(f"decimals must be 17 or fewer, got {decimals}")
    columns = _marker_columns(trial, markers)
    if np.isinf(trial.points[:, columns]).any():
        raise ValueError("the points hold infinite coordinates, which a TRC file cannot")
    target = Path(path)
    names, renamed = _trc_labels([trial.labels[c] for c in columns])
    if renamed:
        shown = ", ".join(f"{s!r} as {n!r}" for s, n in renamed[:10])
        more = f" and {len(renamed) - 10} more" if len(renamed) > 10 else ""
        warn(f"{target}: renamed {len(renamed)} label{'s' if len(renamed) != 1 else ''} "
             "that would be written as another's (a run of blanks is written as one space, "
             f"an empty label as M<position>): {shown}{more}", UserWarning, stacklevel=2)
    durable = check_bool("durable", durable)
    write_trial_file(trial, target, _trc_blocks(trial, columns, target.name, decimals, names),
                     overwrite=overwrite, durable=durable)
    return target


def _holds_rate(rate: float) -> bool:
    """Whether a TRC file's DataRate can be ``rate``: finite, positive, and so as a
    float32 too (what a C3D file made from it holds)."""
    if not (np.isfinite(rate) and 0 < rate < 3e38):
        return False
    return bool(np.float32(rate) > 0)


def _number(text: str, what: str, path: str | os.PathLike) -> float:
    try:
        return float(text)
    except ValueError:
        raise C3DError(path, f"not a TRC file: {what} is {text!r}, not a number") from None


def _decimals(values: np.ndarray) -> np.ndarray:
    """The fewest decimals (0-12) that write each of ``values`` (12 when none does),
    found a number of decimals at a time for all values, not one value at a time.

    Examples
    --------
    >>> _decimals(np.array([0.0, 0.02, 16.6667, 0.0166667, 1 / 3])).tolist()
    [0, 2, 4, 7, 12]
    """
    out = np.full(values.shape, 12)
    left = np.arange(values.size)
    for d in range(12):
        scaled = values[left] * 10.0**d
        fits = np.abs(scaled - np.rint(scaled)) <= 1e-9 + 8 * np.finfo(float).eps * np.abs(scaled)
        out[left[fits]] = d
        left = left[~fits]
        if not left.size:
            break
    return out


def _time_warning(times: np.ndarray, rate: float) -> str | None:
    """What to say when the Time column contradicts ``rate`` by more than the rounding
    of its written digits (``None`` when it does not); all frames at once.

    The digits are each time's fewest decimals, taken as a fixed number of decimals or
    of significant digits, whichever is coarser at that time (``%.6f`` and ``%g``
    writers both; a round time such as 1.0 says nothing of the others).

    Examples
    --------
    >>> _time_warning(np.array([0.0, 0.02, 0.03, 0.05]), 60.0) is None  # 1/60 s, rounded
    True
    >>> _time_warning(np.array([0.0, 0.01, 0.02, 0.03]), 60.0)[:65]
    'its Time column does not follow DataRate 60 Hz: from frame line 3'
    """
    ok = np.flatnonzero(np.isfinite(times))  # (a missing time says nothing)
    if ok.size < 2:
        return None
    i0 = int(ok[0])
    expect = times[i0] + (np.arange(times.size) - i0) / rate
    off = np.abs(times - expect)
    slack = 1e-9 + 8 * np.finfo(float).eps * np.abs(expect)
    if not (off > slack).any():  # (NaN compares False)
        return None
    written = times[ok]
    d = _decimals(written)
    nonzero = written != 0
    e = np.floor(np.log10(np.abs(written), where=nonzero, out=np.zeros(written.size)))
    fixed = d.max()
    significant = (d + e + 1)[nonzero].max() if nonzero.any() else fixed
    unit = np.full(times.size, np.nan)
    unit[ok] = np.where(nonzero, np.maximum(10.0**-fixed, 10.0 ** (e + 1 - significant)),
                        10.0**-fixed)
    bad = np.flatnonzero(off > 0.5 * unit + 0.5 * unit[i0] + slack)
    if not bad.size:
        return None
    k = int(bad[0])
    step = np.nanmedian(np.diff(times))
    return (f"its Time column does not follow DataRate {rate:g} Hz: from frame line {k + 1} "
            f"on, its times are up to {np.nanmax(off[bad]):.3g} s from those of DataRate "
            f"(its median step is {step:.6g} s, DataRate's {1 / rate:.6g} s); read at "
            f"DataRate (the Time column is not used)")


def _is_frame(line: str) -> bool:
    """Whether ``line`` is a frame (numbers only, from its frame number on), not the
    ``X1 Y1 Z1`` line.

    Examples
    --------
    >>> _is_frame("1\t0.00\t1\t\t\t"), _is_frame("\t\tX1\tY1\tZ1"), _is_frame("")
    (True, False, False)
    """
    if "\t" in line and not line.split("\t", 1)[0].strip():  # a frame's first cell is
        return False  # its number; the coordinate line's is empty
    cells = line.split()
    try:
        return bool(cells) and all(isinstance(float(c), float) for c in cells)
    except ValueError:
        return False


def _without_blank_tail(body: str) -> str:
    """``body`` without its trailing lines of nothing but blanks (the last frame keeps
    its own trailing tabs: they may be a missing last marker's cells)."""
    end = body.find("\n", len(body.rstrip(" \t\n")))
    return body if end < 0 else body[:end]


def _first_line(body: str) -> str:
    """The first line of ``body`` that is not blank (found without splitting it)."""
    found = re.search(r"\S", body)
    if found is None:
        return ""
    start = body.rfind("\n", 0, found.start()) + 1
    end = body.find("\n", found.start())
    return body[start:end if end >= 0 else len(body)].rstrip()


def _frames(body: str, sep: str | None, width: int | None = None) -> np.ndarray:
    """The frame lines as numbers (frames x ``width``, or as many columns as they
    have), read by numpy in C."""
    if sep == "\t":
        # empty cells (missing samples) become "nan" (two passes: the first leaves every
        # other cell of a run of empty ones)
        body = "\n" + body + "\n"
        for _ in range(2):
            body = body.replace("\t\t", "\tnan\t")
        body = body.replace("\t\n", "\tnan\n").replace("\n\t", "\nnan\t")
    # (loadtxt skips the blank lines)
    return np.loadtxt(body.split("\n"), delimiter=sep, ndmin=2,
                      usecols=None if width is None else range(width))


def _lines(body: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``body``'s bytes, and where each line starts and ends (its line break, or the
    end of the text for a last line without one), found for all lines at once."""
    raw = np.frombuffer(body.encode(), dtype=np.uint8)
    ends = np.flatnonzero(raw == 10)
    if ends.size == 0 or ends[-1] != raw.size - 1:
        ends = np.append(ends, raw.size)  # the last line, without its line break
    return raw, np.concatenate([[0], ends[:-1] + 1]).astype(ends.dtype), ends


def _cells(body: str, sep: str | None) -> np.ndarray:
    r"""How many cells each line of ``body`` has up to its last one that is not blank
    (0 for a blank line), counted for all lines at once with numpy.

    Examples
    --------
    >>> _cells("1\t2\t\t\n\t\n\n1\t\t3\t \t", "\t").tolist()
    [2, 0, 0, 3]
    >>> _cells(" 1  2 3 \n\n4", None).tolist()
    [3, 0, 1]
    """
    raw, starts, ends = _lines(body)
    tab = raw == 9
    blanks = np.flatnonzero(tab | (raw == 32))
    new_run = np.concatenate([[True], np.diff(blanks) != 1])
    # each line's text ends where the run of blanks that ends the line starts
    last = np.maximum(np.searchsorted(blanks, ends) - 1, 0)
    end = ends
    if blanks.size:
        run_start = blanks[np.maximum.accumulate(np.where(new_run, np.arange(blanks.size), 0))]
        end = np.maximum(np.where(blanks[last] == ends - 1, run_start[last], ends), starts)
    if sep == "\t":
        tabs = np.flatnonzero(tab)
        cells = np.searchsorted(tabs, end) - np.searchsorted(tabs, starts) + 1
    else:  # cells are split by runs of blanks: those inside the text
        runs = blanks[new_run]
        cells = np.searchsorted(runs, end) - np.searchsorted(runs, starts, side="right") + 1
    return np.where(end > starts, cells, 0)


def _past_width(path: str | os.PathLike, where: str, column: int, text: str, m: int,
                width: int) -> C3DError:
    return C3DError(path, f"frame line {where} has {text} in column {column}, past the "
                          f"{width} columns of its {m} named marker"
                          f"{'s' if m != 1 else ''}: data the header does not name")


def _check_width(path: str | os.PathLike, body: str, sep: str | None, width: int) -> None:
    """Refuse frames with a cell past ``width`` that holds more than blanks or NaN
    (numpy finds the lines; only those are looked at one by one)."""
    cells = _cells(body, sep)
    wide = np.flatnonzero(cells > width)
    if not wide.size:
        return
    lines = body.split("\n")
    for i in wide:
        extra = lines[i].split(sep)[width:]
        for j, cell in enumerate(extra):
            text = cell.strip()
            try:
                if not text or np.isnan(float(text)):
                    continue
            except ValueError:
                text = repr(text)
            frame = int(np.count_nonzero(cells[:i])) + 1
            raise _past_width(path, str(frame), width + j + 1, text, (width - 2) // 3, width)


def _read_frames(path: str | os.PathLike, body: str, sep: str | None,
                 width: int) -> np.ndarray:
    """:func:`_frames`, and once more with short rows padded (:func:`_pad_rows`) for
    tab-separated frames; one :class:`C3DError` when neither reads, or when a frame
    holds numbers past ``width`` (in any frame, not only the first)."""
    m = (width - 2) // 3
    try:
        pts = _frames(body, sep)  # every column: all rows as wide as each other
    except ValueError:
        pts = None
    if pts is not None and pts.shape[1] >= width:
        extra = ~np.isnan(pts[:, width:])
        if extra.any():
            row, col = (int(i[0]) for i in np.nonzero(extra))
            raise _past_width(path, str(row + 1), width + col + 1,
                              f"{pts[row, width + col]:.10g}", m, width)
        return pts[:, :width]
    _check_width(path, body, sep, width)  # rows of different widths: look at the text
    try:
        return _frames(body, sep, width)
    except ValueError as exc:
        error = exc
    if sep == "\t":  # rows that leave out a missing last marker's empty cells
        try:
            return _frames(_pad_rows(body, width), sep, width)
        except ValueError as exc:
            error = exc
    first = str(error).splitlines()[0] if str(error) else "unreadable numbers"
    raise C3DError(path, f"its frames are not {width} numbers each: {first}") from None


def _pad_rows(body: str, width: int) -> str:
    r"""``body`` with tabs added at the end of each frame line that stops after a whole
    marker with fewer than ``width`` cells, counted for all lines at once with numpy.

    Examples
    --------
    >>> _pad_rows("1\t0\t1\t2\t3\t4\t5\t6\n2\t0.1\t1\t2\t3\n\n3\t0.2\t1\t2", 8).replace("\t", "|")
    '1|0|1|2|3|4|5|6\n2|0.1|1|2|3|||\n\n3|0.2|1|2'
    """
    raw, starts, ends = _lines(body)
    tabs = np.concatenate([[0], np.cumsum(raw == 9)])
    text = np.concatenate([[0], np.cumsum(~np.isin(raw, (9, 10, 13, 32)))])
    blank = text[ends] == text[starts]
    cells = tabs[ends] - tabs[starts] + 1
    # only rows that stop after a whole marker (and, maybe, one tab more): a row cut
    # inside a marker stays as it is, and is refused
    last_tab = raw[np.maximum(ends - 1, 0)] == 9
    whole = ((cells - 2) % 3 == 0) | (last_tab & ((cells - 3) % 3 == 0))
    add = np.where(blank | ~whole, 0, np.maximum(width - cells, 0))
    return np.insert(raw, np.repeat(ends, add), 9).tobytes().decode()


def read_trc(path: str | os.PathLike) -> Trial:
    """Read a TRC file's markers into a :class:`~mocapinterp.trial.Trial`.

    Tab-separated files as Motion Analysis, OpenSim, Vicon and ``write_trc`` write
    them; an empty cell (or ``NaN``) is a missing sample. Present samples get residual
    1 (TRC holds none), missing ones -1. The point rate is ``DataRate``, the first
    frame number the first row's ``Frame#``; no analog data, no parameters.

    Raises
    ------
    C3DError
        (a ``ValueError``) for a file that is not a TRC file, saying what is wrong; also
        for a frame (any one, not only the first) with numbers past the columns of the
        markers the header names: data it does not describe.

    Examples
    --------
    >>> import tempfile, os
    >>> text = ("PathFileType\\t4\\t(X/Y/Z)\\tx.trc\\n"
    ...         "DataRate\\tCameraRate\\tNumFrames\\tNumMarkers\\tUnits\\n"
    ...         "100\\t100\\t3\\t1\\tm\\n"
    ...         "Frame#\\tTime\\tHEEL\\t\\t\\n\\t\\tX1\\tY1\\tZ1\\n\\n"
    ...         "5\\t0.00\\t1.0\\t2.0\\t3.0\\n6\\t0.01\\t\\t\\t\\n7\\t0.02\\t1.2\\t2.2\\t3.2\\n")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = os.path.join(d, "x.trc")
    ...     _ = open(p, "w").write(text)
    ...     t = read_trc(p)
    >>> t.labels, t.rate, t.first_frame, t.units, t.missing[:, 0].tolist()
    (['HEEL'], 100.0, 5, 'm', [False, True, False])
    """
    if Path(path).exists() and not Path(path).is_dir() and not Path(path).is_file():
        raise C3DError(path, "is not a regular file (a pipe, device or socket)")
    try:
        raw = Path(path).read_bytes()
    except IsADirectoryError:
        raise C3DError(path, "is a folder, not a file") from None
    except FileNotFoundError:
        raise C3DError(path, "no such file") from None
    except OSError as exc:
        raise C3DError(path, f"cannot read: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8-sig")  # (a byte-order mark, as Windows editors save)
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    del raw
    # the five header lines, and the frames as one string (split once, in C)
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n", 5)
    del text
    if not lines[0].startswith("PathFileType"):
        raise C3DError(path, "not a TRC file: the first line does not start with "
                             "PathFileType")
    if len(lines) < 5:
        raise C3DError(path, f"not a TRC file: {len(lines)} lines, the header alone has 5")
    sep = "\t" if "\t" in lines[1] else None
    keys = lines[1].strip().split(sep)
    vals = lines[2].strip().split(sep)
    header = dict(zip(keys, vals, strict=False))
    if "DataRate" not in header or "NumMarkers" not in header:
        raise C3DError(path, "not a TRC file: no DataRate or NumMarkers in its header")
    rate = _number(header["DataRate"], "DataRate", path)
    if not _holds_rate(rate):
        raise C3DError(path, f"DataRate is {header['DataRate'].strip()}: not a positive rate "
                             "a file can hold")
    n_markers = _number(header["NumMarkers"], "NumMarkers", path)
    if not np.isfinite(n_markers) or n_markers != int(n_markers) or n_markers < 0:
        raise C3DError(path, f"NumMarkers is {header['NumMarkers'].strip()}: not a count")
    n_markers = int(n_markers)
    names = [s.strip() for s in lines[3].split("\t" if "\t" in lines[3] else None)[2:]]
    labels = [s for s in names if s]
    warnings = []
    body = lines[5] if len(lines) > 5 else ""
    if _is_frame(lines[4]):  # no "X1 Y1 Z1" line: the frames start on line 5
        body = lines[4] + "\n" + body
        warnings.append("no X1 Y1 Z1 line under the marker names: its line 5 is a frame, "
                        "read as the first")
    body = _without_blank_tail(body)
    first_line = _first_line(body)
    dsep = "\t" if "\t" in first_line or (sep == "\t" and not first_line) else None
    if not labels and n_markers:  # no names: as many as the widest frame holds
        cells = int(_cells(body, dsep).max()) if first_line else 2 + 3 * n_markers
        m = max(0, (cells - 2) // 3)
        labels = [f"M{i + 1}" for i in range(m)]
        warnings.append(f"no marker names; named them M1 to M{m}"
                        + (f" (the header says NumMarkers {n_markers})"
                           if m != n_markers else ""))
    elif len(labels) != n_markers:  # the names (and then the frames' width) decide
        warnings.append(f"the header says NumMarkers {n_markers} but names {len(labels)} "
                        f"markers; read {len(labels)}")
    if len(set(labels)) < len(labels):
        twice = sorted({s for s in labels if labels.count(s) > 1})
        more = f" and {len(twice) - 10} more" if len(twice) > 10 else ""
        warnings.append(f"marker names used twice: {', '.join(twice[:10])}{more}")
    m = len(labels)
    width = 2 + 3 * m
    if not first_line:  # no frames, only blank lines
        pts = np.zeros((0, width))
    else:
        pts = _read_frames(path, body, dsep, width)
    n = pts.shape[0]
    if np.isinf(pts[:, 2:]).any():
        row = int(np.flatnonzero(np.isinf(pts[:, 2:]).any(axis=1))[0])
        raise C3DError(path, f"frame line {row + 1} has a coordinate out of range "
                             f"({pts[row, 2:][np.isinf(pts[row, 2:])][0]})")
    xyz = pts[:, 2:].reshape(n, m, 3)
    missing = np.isnan(xyz).any(axis=2)
    xyz[missing] = np.nan
    frames = pts[:, 0]
    ok = np.isfinite(frames).all() and (np.abs(frames) < 2**31).all()
    first = int(frames[0]) if n and ok else 1
    if n > 1 and not (ok and (np.diff(frames) == 1).all()):
        warnings.append("its frame numbers do not count up by one; read as consecutive "
                        f"frames at {rate:g} Hz")
    said_time = _time_warning(pts[:, 1], rate) if n > 1 else None
    if said_time:
        warnings.append(said_time)
    units = header.get("Units", "mm").strip() or "mm"
    said = header.get("NumFrames", "").strip()
    if said and said != str(n):
        warnings.append(f"the header says NumFrames {said}; read the {n} frames the file holds")
    return Trial(xyz, np.where(missing, -1.0, 1.0), labels, rate=rate, first_frame=first,
                 units=units, source=str(path), warnings=warnings)


def read_trc_info(path: str | os.PathLike) -> dict:
    """:func:`mocapinterp.read_info`'s summary of a TRC file (``processor`` ``"trc"``,
    ``storage`` ``"text"``).

    Examples
    --------
    >>> import mocapinterp, tempfile, os
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = write_trc(mocapinterp.read(mocapinterp.sample_path()), os.path.join(d, "t.trc"))
    ...     info = read_trc_info(p)
    >>> info["markers"], info["frames"], info["gaps"], info["processor"], info["analog_channels"]
    (26, 450, 12, 'trc', 0)
    """
    from .c3d._reader import trial_info

    info = trial_info(read_trc(path), path)
    info.update(processor="trc", storage="text", scale=0.0)
    return info
