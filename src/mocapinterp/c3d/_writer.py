"""Writing C3D files: every parameter kept, only what the data requires updated, atomically."""

from __future__ import annotations

import os
import tempfile
import threading
from collections import deque
from collections.abc import Iterable, Iterator
from itertools import islice
from pathlib import Path

import numpy as np

from .._validate import check_bool, check_choice, check_trial
from ..trial import Trial
from ._blocks import for_each_block, frame_blocks
from ._errors import C3DError
from ._header import Header, build_header
from ._numbers import PROCESSOR_NAMES, encode_floats, int_dtype
from ._params import Parameter, ParameterTree, serialize_parameters, text_bytes
from ._reader import _analog_scaling as _reader_scaling
from ._reader import _is_unsigned

__all__ = ["write", "encode", "atomic_write_bytes"]

_PROCESSORS = ("intel", "dec", "mips")
_ONES3 = np.ones(3)
_STORAGES = ("int", "float")
_BLOCK_SAMPLES = 1 << 14  # samples per block of the data section (see _encode_data)
_STREAM_BYTES = 1 << 21  # bytes per piece of a streamed data section (see _stream_data)
_FLUSH_BYTES = 1 << 24  # a durable write starts flushing every this many bytes (_EarlyFlush)

#: what :func:`atomic_write_bytes` writes as it is (a numpy array: its buffer)
_BytesLike = bytes | bytearray | memoryview | np.ndarray


def atomic_write_bytes(data_chunks: _BytesLike | Iterable[_BytesLike | Iterator[_BytesLike]],
                       path: str | os.PathLike, *, overwrite: bool = False,
                       durable: bool = True) -> None:
    """Write ``data_chunks`` to ``path`` atomically.

    ``data_chunks`` is bytes-like, or an iterable of chunks, each bytes-like (a
    numpy array is written as its buffer) or an iterator of bytes-like pieces.

    A temporary file in the target folder receives the data and is renamed over
    ``path`` only when complete: nothing is left under ``path`` if writing fails
    or the process is killed. With ``durable`` (the default) the data are also
    flushed to the disk (``fdatasync``) before the rename, so that a power cut
    cannot leave an empty file under the new name either; a large file starts
    flushing in the background while the rest is written (see `_EarlyFlush`).

    Examples
    --------
    >>> import os, tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as d:
    ...     out = Path(d) / "out.txt"
    ...     atomic_write_bytes([b"hello ", iter([b"wor", b"ld"])], out, durable=False)
    ...     out.read_bytes(), os.listdir(d)
    (b'hello world', ['out.txt'])
    """
    target = Path(path)
    if target.is_symlink():  # the file the link names is replaced; the link stays
        target = Path(os.path.realpath(target))
    if target.exists():
        if not overwrite:
            raise FileExistsError(f"{path}: exists (use --force / overwrite=True to replace "
                                  "it)")
        if not target.is_file():  # a rename would put a file in place of a device or pipe
            raise _Unwritable(path, f"is not a regular file ({_kind(target)}); refusing to "
                                    "replace it")
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise _NoFolder(target, f"folder {folder} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=folder)
    try:
        # mkstemp makes the file private (0600); give it the mode a plain open() would
        # (or the replaced file's own mode).
        try:
            mode = target.stat().st_mode & 0o777
        except OSError:
            umask = os.umask(0)
            os.umask(umask)
            mode = 0o666 & ~umask
        os.fchmod(fd, mode)
        with os.fdopen(fd, "wb") as fh:
            flusher = _EarlyFlush(fh.fileno()) if durable else None
            try:
                if isinstance(data_chunks, bytes | bytearray | memoryview):
                    fh.write(data_chunks)
                else:
                    for chunk in data_chunks:
                        if isinstance(chunk, Iterator):
                            try:
                                for piece in chunk:
                                    fh.write(piece)
                                    if flusher is not None:
                                        flusher.wrote(memoryview(piece).nbytes)
                            finally:
                                close = getattr(chunk, "close", None)
                                if close is not None:
                                    close()  # stops a generator's work at once on a failure
                        else:
                            fh.write(chunk)
                fh.flush()
            finally:
                if flusher is not None:
                    flusher.finish()
            if durable:
                getattr(os, "fdatasync", os.fsync)(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


class _Unwritable(OSError):
    """A target :func:`atomic_write_bytes` refuses before writing: ``what`` says why,
    without the path (``str`` has it first, as the command line prints it)."""

    def __init__(self, path: str | os.PathLike, what: str) -> None:
        super().__init__(f"{os.fspath(path)}: {what}")
        self.what = what


class _NoFolder(_Unwritable, FileNotFoundError):
    """The target's folder does not exist (a :class:`FileNotFoundError`, as before)."""


def _kind(path: Path) -> str:
    """What a path that is not a regular file is, in a word or two."""
    if path.is_dir():
        return "a folder"
    if path.is_fifo():
        return "a named pipe"
    if path.is_block_device() or path.is_char_device():
        return "a device"
    if path.is_socket():
        return "a socket"
    return "not a plain file"


class _EarlyFlush:
    """Flush what is already written of a file to the disk while more is written.

    For a durable write of a large file: every ``_FLUSH_BYTES`` written, one
    background ``fdatasync`` starts (when none is running), so that the disk
    works while the rest is encoded; the final ``fdatasync`` then has only the
    tail to wait for. Durability rests on that final flush alone.
    """

    def __init__(self, fd: int) -> None:
        self._fd = fd
        self._pending = 0
        self._thread: threading.Thread | None = None

    def wrote(self, n: int) -> None:
        """Count ``n`` more bytes written; start a flush when enough are."""
        self._pending += n
        if self._pending < _FLUSH_BYTES or (self._thread is not None
                                            and self._thread.is_alive()):
            return
        self._pending = 0
        self._thread = threading.Thread(target=self._flush, daemon=True)
        self._thread.start()

    def _flush(self) -> None:
        try:
            getattr(os, "fdatasync", os.fsync)(self._fd)
        except OSError:
            pass  # the final flush reports it

    def finish(self) -> None:
        """Wait for a running flush (before the file is closed)."""
        if self._thread is not None:
            self._thread.join()


def _set_entries(tree: ParameterTree, group: str, name: str, values: list | np.ndarray,
                 ptype: int = -1) -> None:
    """Set a parameter with one entry per point or channel: ``NAME``, then ``NAME2``,
    ``NAME3`` ... as needed (the C3D way to hold more than 255 entries, or strings
    longer than one record holds), stale continuations removed."""
    k = 2
    while tree.get(group, f"{name}{k}") is not None:
        tree[group].remove(f"{name}{k}")
        k += 1
    n = len(values)
    if ptype == -1:
        width = max([len(text_bytes(str(v))) for v in values] + [1])
        per = max(1, min(255, 32000 // width))  # a record holds 32,767 bytes
    else:
        per = 255
    for j, i in enumerate(range(0, max(n, 1), per)):
        chunk = values[i:i + per]
        pname = name if j == 0 else f"{name}{j + 1}"
        if ptype != -1:
            p = Parameter.from_numbers(pname, np.asarray(chunk), ptype)
        elif len(chunk):
            p = Parameter.from_strings(pname, list(chunk))
        else:
            p = Parameter(pname, -1, (0, 0), [])
        tree.set(group, p)


def _labels_param(tree: ParameterTree, group: str, name: str, labels: list[str],
                  same_entries: bool = False) -> np.ndarray | None:
    """Keep the stored labels when the trial's labels are their first entries; else
    replace them.

    Returns None when kept, else for each new label the index of the stored entry it
    names (-1 for a new one), for the other per-entry parameters to follow: by label
    when every label is found or their number changed (entries dropped, reordered or
    added), by position otherwise (entries renamed), and by position whenever
    ``same_entries`` says the entries are those read.
    """
    stored = tree.strings(group, name) or []
    if stored[:len(labels)] == labels and (labels or not stored) and \
            tree.get(group, name) is not None:
        return None
    _set_entries(tree, group, name, labels)
    used = tree.get(group, "USED")
    n_old = min(len(stored), int(used.scalar() or 0)) if used is not None and \
        used.type != -1 else len(stored)
    if same_entries or len(labels) == n_old and not set(labels) <= set(stored):
        return np.arange(len(labels))
    where: dict[str, list[int]] = {}
    for i, lab in enumerate(stored[:max(n_old, len(stored))]):
        where.setdefault(lab.strip(), []).append(i)
    return np.array([where[lab.strip()].pop(0) if where.get(lab.strip()) else -1
                     for lab in labels], dtype=np.int64)


def _remap_entries(tree: ParameterTree, group: str, names: Iterable[str], idx: np.ndarray,
                   fills: dict[str, object]) -> None:
    """Make the per-entry parameters ``names`` follow relabelled entries: entry ``i``
    takes the stored entry ``idx[i]`` (``fills[name]`` where that is -1 or absent)."""
    for name in names:
        vals = tree.entries(group, name)
        if vals is None:
            continue
        fill = fills.get(name, "")
        p = tree.get(group, name)
        if p.type == -1:
            new = [vals[i] if 0 <= i < len(vals) else fill for i in idx]
        else:
            new = np.array([vals[i] if 0 <= i < len(vals) else fill for i in idx],
                           dtype=np.asarray(vals).dtype)
        _set_entries(tree, group, name, new, p.type)


def _remap_force_plates(tree: ParameterTree, idx: np.ndarray) -> None:
    """Renumber ``FORCE_PLATFORM:CHANNEL`` (1-based analog channels) after the channels
    were dropped or reordered; a channel no longer there becomes 0."""
    p = tree.get("FORCE_PLATFORM", "CHANNEL")
    if p is None or p.type == -1:
        return
    old = np.asarray(p.value).astype(np.int64)
    new_of = np.zeros(max(int(old.max(initial=0)), int(idx.max(initial=-1)) + 1) + 1,
                      dtype=np.int64)
    found = idx >= 0
    new_of[idx[found] + 1] = np.flatnonzero(found) + 1
    renum = np.where((old >= 1) & (old < new_of.size), new_of[np.clip(old, 0, None)], 0)
    tree.set("FORCE_PLATFORM", Parameter(p.name, p.type, p.dims, renum.astype(np.int16),
                                         p.description, p.locked))


def _analog_rate32(rate32: np.float32, ratio: int) -> np.float32:
    """The float32 ``ANALOG:RATE`` for ``ratio`` analog samples per point frame at the
    float32 point rate: its quotient by the point rate is never below ``ratio``, since
    readers (ezc3d) take the samples per frame as that quotient rounded down, and one
    sample short shifts every frame after the first.

    Examples
    --------
    >>> r = np.float32(30.010006)
    >>> float(np.float32(float(r) * 6)) / float(r) < 6, float(_analog_rate32(r, 6)) / float(r) >= 6
    (True, True)
    """
    with np.errstate(over="ignore"):
        a32 = np.float32(float(rate32) * ratio)
    if not np.isfinite(a32):
        raise ValueError(f"analog rate {float(rate32) * ratio:g} Hz: not a rate a C3D file "
                         "(float32) can hold")
    while float(a32) / float(rate32) < ratio:
        a32 = np.nextafter(a32, np.float32(np.inf))
    return a32


def first_frame_written(trial: Trial) -> int:
    """The number a C3D file written from ``trial`` gives its first frame, as it reads
    back: 1 or more (frame 0 of a TRC file becomes 1; past 65,535 the 32-bit
    ``TRIAL`` fields keep it), and 1 for a trial without frames."""
    return max(int(trial.first_frame), 1) if trial.n_frames else 1


def _set_int(tree: ParameterTree, group: str, name: str, value: int) -> None:
    old = tree.get(group, name)
    if old is not None and old.type == 4:
        tree.set(group, Parameter.from_numbers(name, np.float32(value), 4))
    else:
        v = value if value < 32768 else value - 65536  # stored as unsigned 16-bit
        tree.set(group, Parameter.from_numbers(name, np.int16(v), 2))


def _set_float(tree: ParameterTree, group: str, name: str, value: float) -> None:
    tree.set(group, Parameter.from_numbers(name, np.float32(value), 4))


def encode(trial: Trial, *, processor: str | None = None, storage: str | None = None,
           _stream: bool = False) -> list:
    """The bytes of a C3D file for ``trial`` (header, parameters, data), as chunks.

    Parameters
    ----------
    trial : Trial
    processor : {"intel", "dec", "mips"}, optional
    storage : {"int", "float"}, optional
        Default: the trial's source format.
    _stream : bool
        Private (for `write`): the data section of an Intel or MIPS float file
        comes as one iterator of pieces, encoded as they are consumed, instead
        of one array. Other files are encoded at once either way.

    Returns
    -------
    list
        Bytes-like chunks (bytes, arrays) to write in order; with ``_stream``,
        one of them may be an iterator of arrays.

    Raises
    ------
    ValueError
        When the trial cannot be written in this format.
    """
    processor = processor or trial.format.processor
    storage = storage or trial.format.storage
    check_choice("processor", processor, _PROCESSORS)
    check_choice("storage", storage, _STORAGES)
    F, M = trial.n_frames, trial.n_markers
    with np.errstate(over="ignore"):
        rate32 = np.float32(trial.rate) if np.isfinite(trial.rate) else np.float32(0)
    if not (np.isfinite(rate32) and rate32 > 0):
        raise ValueError(f"point rate {trial.rate:g} Hz: not a positive rate a C3D file "
                         "(float32) can hold")
    n_a = trial.n_analog
    if n_a:
        ratio_f = trial.analog_rate / trial.rate
        ratio = int(round(ratio_f))
        if ratio < 1 or abs(ratio - ratio_f) > 1e-6 * ratio_f:
            raise ValueError(f"analog rate {trial.analog_rate:g} Hz is not a whole multiple of "
                             f"the point rate {trial.rate:g} Hz, which C3D requires")
        if trial.analog.shape[1] != F * ratio:
            raise ValueError(f"{trial.analog.shape[1]} analog samples per channel, but "
                             f"{F} frames x {ratio} need {F * ratio}")
    else:
        ratio = int(round(trial.analog_rate / trial.rate)) if trial.analog_rate else 0
        ratio = max(ratio, 0)
    if M > 65535 or n_a * max(ratio, 1) > 65535:
        raise ValueError("too many markers or analog samples per frame for a C3D file")
    tree = trial.parameters.copy() if isinstance(trial.parameters, ParameterTree) \
        else ParameterTree()

    # --- labels (before USED changes: it says how many entries were the file's), and
    # the per-entry parameters that must follow them
    p_idx = _labels_param(tree, "POINT", "LABELS", trial.labels)
    if p_idx is not None:
        _remap_entries(tree, "POINT", ("DESCRIPTIONS",), p_idx, {})
    a_idx = None
    used_a = tree.get("ANALOG", "USED")  # the file's channel count, before it is set
    a_moved = n_a != (int(used_a.scalar() or 0) if used_a is not None and used_a.type != -1
                      else n_a)  # channels dropped or added: by position, scales may not fit
    if n_a:
        same_rows = isinstance(trial._raw_analog, tuple) and trial._raw_analog[1] is trial.analog
        a_idx = _labels_param(tree, "ANALOG", "LABELS", trial.analog_labels, same_rows)
        if a_idx is not None and not same_rows:
            _remap_entries(tree, "ANALOG", ("DESCRIPTIONS", "UNITS", "SCALE", "OFFSET"), a_idx,
                           {"SCALE": 1.0, "OFFSET": 0})
            _remap_force_plates(tree, a_idx)

    # --- scale: keep the file's, choose one for a new integer file
    scale = float(trial.format.scale) if trial.format.scale else 1.0
    peak = float(np.nanmax(np.abs(trial.points), initial=0.0)) if storage == "int" else 0.0
    if storage == "int" and trial.format.storage != "int" and peak > 0:
        # float (or TRC, or in-memory) data to integers: a float file's POINT:SCALE
        # only scales its residuals, and as a step it can be a whole unit (0.5 m lost
        # in a trial in metres). It is kept only where it holds the data exactly (an
        # integer file written as float and back); else the finest step that fits
        steps = trial.points / scale  # on the grid: to float32 rounding of both
        off = np.abs(steps - np.rint(steps)) - (1e-6 + 4e-7 * np.abs(steps))
        if np.nanmax(off, initial=0.0) > 0:
            scale = peak / 32000.0
    if storage == "int" and peak / scale > 32767:
        if trial.format.storage == "int" and trial._raw_fourth is not None:
            raise ValueError(f"a coordinate ({peak:g}) exceeds what 16-bit integers hold at "
                             f"scale {scale:g}; write as float (storage='float'; on the "
                             "command line --storage float)")
        scale = peak / 32000.0
    scale = float(np.float32(scale))  # the step readers decode with: POINT:SCALE is float32
    stored_scale = -scale if storage == "float" else scale

    # --- parameters the data requires
    _set_int(tree, "POINT", "USED", M)
    _set_float(tree, "POINT", "SCALE", stored_scale)
    _set_float(tree, "POINT", "RATE", trial.rate)
    _set_int(tree, "POINT", "FRAMES", min(F, 65535))
    if F > 65535 or tree.get("POINT", "LONG_FRAMES") is not None:
        _set_float(tree, "POINT", "LONG_FRAMES", F)
    first = first_frame_written(trial)
    last = first + max(F, 1) - 1
    if F > 65535 or last > 65535 or tree.get("TRIAL", "ACTUAL_START_FIELD") is not None or \
            tree.get("TRIAL", "ACTUAL_END_FIELD") is not None:
        # the 32-bit frame range (two 16-bit words each): kept in step with the data,
        # since a stale range (a cut or resampled long trial) makes readers count the
        # data section's padding as frames
        for name, value in (("ACTUAL_START_FIELD", first), ("ACTUAL_END_FIELD", last)):
            tree.set("TRIAL", Parameter.from_numbers(
                name, np.array([value & 0xFFFF, value >> 16]).astype(np.uint16)
                .view(np.int16), 2))
    if tree.get("POINT", "UNITS") is None or (tree.strings("POINT", "UNITS") or [""])[0].strip() \
            != trial.units:
        tree.set("POINT", Parameter.from_strings("UNITS", [trial.units]))
    if n_a:
        _set_int(tree, "ANALOG", "USED", n_a)
        _set_float(tree, "ANALOG", "RATE", _analog_rate32(rate32, ratio))
    elif tree.get("ANALOG", "USED") is not None and (tree.get("ANALOG", "USED").scalar() or 0):
        _set_int(tree, "ANALOG", "USED", 0)

    # --- analog words
    unsigned = False
    if n_a:
        unsigned = storage == "int" and _is_unsigned(tree)
        raw = trial._raw_analog
        frame_major = None
        if isinstance(raw, tuple) and raw[1] is trial.analog and \
                raw[0].shape == (F, n_a * ratio) and (
                storage == trial.format.storage or storage == "float" or
                _integral(raw[0], unsigned)):
            # Unchanged since it was read (the array is read-only): the stored words
            # carry over within a storage type, and from int to float (16-bit
            # integers are exact in float32); float to int needs new scales, unless
            # the float words are whole numbers the integer format holds.
            frame_major = raw[0]
            analog_words = None
        elif storage == "int":
            analog_words = _int_analog_words(tree, trial, unsigned, a_idx, a_moved)
        else:
            analog_words = _float_analog_words(tree, trial, a_idx)
    else:
        analog_words = np.zeros((0, 0))
        frame_major = None

    # --- data-start and the parameter section (two passes: the size sets the pointer)
    proc_code = PROCESSOR_NAMES[processor]
    _set_int(tree, "POINT", "DATA_START", 2)
    params = serialize_parameters(tree, processor, proc_code)
    data_block = 2 + len(params) // 512
    _set_int(tree, "POINT", "DATA_START", data_block)
    params = serialize_parameters(tree, processor, proc_code)
    if 2 + len(params) // 512 != data_block:
        raise ValueError("parameter section size changed while writing")

    old = trial._header if isinstance(trial._header, Header) else None
    h = Header(param_block=2, key=0x50, n_points=M, analog_per_frame=n_a * ratio,
               first_frame=min(max(trial.first_frame, 1), 65535),
               last_frame=min(max(trial.first_frame, 1) + F - 1, 65535),
               max_gap=old.max_gap if old else 0, scale=stored_scale, data_start=data_block,
               analog_ratio=ratio if n_a else (old.analog_ratio if old and not n_a else 0),
               rate=trial.rate, events=old.events if old else {})
    if not n_a:
        h.analog_ratio = 0
    header = build_header(h, processor)

    # --- the data section, encoded in cache-sized blocks of frames
    raw4 = trial._raw_fourth
    keep4 = raw4 is not None and raw4.shape == (F, M) and storage == trial.format.storage
    fm = frame_major if frame_major is not None else _frame_major(analog_words, F, ratio)
    if _stream and storage == "float" and processor != "dec":
        body = _stream_data(trial, raw4 if keep4 else None, fm, processor, scale)
        size = F * (4 * M + fm.shape[1]) * 4
    else:
        body = _encode_data(trial, raw4 if keep4 else None, fm, storage, processor, scale)
        size = body.nbytes if isinstance(body, np.ndarray) else len(body)
    return [header, params, body, b"\x00" * (-size % 512)]


def _integral(words: np.ndarray, unsigned: bool) -> bool:
    """True when stored analog words are whole numbers that 16-bit words of the
    format (signed, or unsigned) hold."""
    w = np.asarray(words, dtype=np.float64)
    lo, hi = (0, 65535) if unsigned else (-32768, 32767)
    return bool(np.isfinite(w).all() and (np.rint(w) == w).all()
                and w.min(initial=0) >= lo and w.max(initial=0) <= hi)


def _float_analog_words(tree: ParameterTree, trial: Trial, new: np.ndarray | None
                        ) -> np.ndarray:
    """Float analog words (channels x samples), each channel with its ``SCALE`` and
    ``OFFSET`` set in ``tree``: the stored ones where they are usable (a channel left as
    it was then gets its own float32 words back exactly), else scale 1 and offset 0 (the
    word is the value); a new channel (``new`` -1) gets those too."""
    analog = trial.analog
    n = analog.shape[0]
    have = "SCALE" in tree.group("ANALOG")
    scale, offset, gen = _reader_scaling(tree, n, [])
    gen = _usable_gen(tree, gen if have else 1.0)
    scale = scale.astype(np.float64)
    offset = offset.astype(np.float64)
    bad = ~(np.isfinite(scale) & (scale != 0) & np.isfinite(offset))
    if new is not None:
        bad |= new < 0
    if not have:
        bad[:] = True
    scale[bad], offset[bad] = 1.0, 0.0
    if bad.any():
        _set_per_channel(tree, n, scale, offset)
    if tree.get("ANALOG", "UNITS") is None:
        _set_entries(tree, "ANALOG", "UNITS", ["V"] * n)
    with np.errstate(all="ignore"):
        return analog / (scale * gen)[:, None] + offset[:, None]


def _usable_gen(tree: ParameterTree, gen: float) -> float:
    """``GEN_SCALE`` as the words are made with: ``gen`` (the magnitude the reader takes),
    or 1 where that is 0 or not finite; stored so where the file says otherwise (ezc3d
    flips the signs of a negative one)."""
    gen = gen if gen and np.isfinite(gen) else 1.0
    stored = tree.get("ANALOG", "GEN_SCALE")
    if stored is None or stored.scalar() != gen:
        tree.set("ANALOG", Parameter.from_numbers("GEN_SCALE", np.float32(gen), 4))
    return gen


def _set_per_channel(tree: ParameterTree, n: int, scale: np.ndarray,
                     offset: np.ndarray) -> None:
    """Store ``SCALE`` and ``OFFSET`` for the first ``n`` channels; stored entries past
    them (channels beyond ``ANALOG:USED``) stay."""
    for name, vals, ptype in (("SCALE", scale.astype(np.float32), 4),
                              # (an UNSIGNED file's offsets are read as unsigned too)
                              ("OFFSET", np.where(offset > 32767, offset - 65536, offset)
                               .astype(np.int16), 2)):
        stored = tree.entries("ANALOG", name)
        if stored is not None and len(stored) > n:
            vals = np.concatenate([vals, np.asarray(stored[n:]).astype(vals.dtype)])
        _set_entries(tree, "ANALOG", name, vals, ptype)


def _int_analog_words(tree: ParameterTree, trial: Trial, unsigned: bool,
                      new: np.ndarray | None, moved: bool = False) -> np.ndarray:
    """Integer analog words (channels x samples, whole numbers as floats), each
    channel with its ``SCALE`` and ``OFFSET``, set in ``tree``.

    A channel keeps the stored scale and offset where they hold its values within
    the 16-bit range (and, from a float or in-memory source, exactly: whole words);
    otherwise it gets its own step, its peak / 32,000 with offset 0, so no value is
    clipped and a channel added in volts is not rounded to a whole volt. ``new``
    (the stored entry of each channel, -1 for a new one) says which channels have no
    stored scale at all; with it, or ``moved`` (channels dropped or added), a stored
    scale is kept only where the words come out whole (it is then the channel's own:
    two channels of one label cannot be told apart by it). Since every word is made
    anew, an ``UNSIGNED`` file becomes ``SIGNED`` (each offset less 32,768: the same
    word - offset), which every reader
    takes the same way, and ``GEN_SCALE`` is stored as the magnitude it is read as
    (ezc3d flips the signs of a negative one, as in Dance.c3d).
    """
    analog = trial.analog
    n = analog.shape[0]
    scale, offset, gen = _reader_scaling(tree, n, [])
    gen = _usable_gen(tree, gen)
    scale = scale.astype(np.float64)
    offset = offset.astype(np.float64) - (32768.0 if unsigned else 0.0)
    with np.errstate(all="ignore"):
        words = analog / (scale * gen)[:, None] + offset[:, None]
        rounded = np.rint(words)
        ok = np.isfinite(words).all(axis=1) & (scale != 0)
        ok &= (rounded.min(axis=1, initial=0) >= -32768) & \
            (rounded.max(axis=1, initial=0) <= 32767)
        if trial.format.storage != "int" or "SCALE" not in tree.group("ANALOG") or \
                new is not None or moved:
            ok &= (np.abs(words - rounded) <= 1e-6 * np.maximum(1.0, np.abs(rounded))).all(
                axis=1)
    if new is not None:
        ok &= new >= 0
    bad = ~ok
    if bad.any():
        peak = np.nanmax(np.abs(analog[bad]), axis=1, initial=0.0)
        scale[bad] = np.float32(np.where(peak > 0, peak / 32000.0, 1.0) / gen)
        offset[bad] = 0.0
        with np.errstate(all="ignore"):
            rounded[bad] = np.rint(analog[bad] / (scale[bad] * gen)[:, None])
    if bad.any() or unsigned:
        _set_per_channel(tree, n, scale, offset)
    if unsigned or tree.get("ANALOG", "FORMAT") is None:
        tree.set("ANALOG", Parameter.from_strings("FORMAT", ["SIGNED"]))
    if tree.get("ANALOG", "UNITS") is None:
        _set_entries(tree, "ANALOG", "UNITS", ["V"] * n)
    return rounded


def _frame_major(analog_words: np.ndarray, F: int, ratio: int) -> np.ndarray:
    """Channels x samples -> frames x (ratio x channels), the order of the data section."""
    n_a = analog_words.shape[0]
    if n_a == 0:
        return np.zeros((F, 0))
    return analog_words.reshape(n_a, F, ratio).transpose(1, 2, 0).reshape(F, ratio * n_a)


def _fourth_words(trial: Trial, raw4: np.ndarray | None, b: slice, missing: np.ndarray,
                  miss_at: tuple[np.ndarray, np.ndarray], scale: float, dest: np.ndarray
                  ) -> None:
    """Store the fourth word of each sample of frames ``b`` into ``dest``.

    Valid samples keep their stored word (camera mask and residual) when there is
    one; samples made valid since they were read, or without a stored word, are
    encoded from ``residuals`` and ``camera_masks``; filled samples get 0 and
    missing ones -1.

    Parameters
    ----------
    trial : Trial
    raw4 : ndarray or None
        The stored fourth words (frames x markers), or None.
    b : slice
        The frames.
    missing : ndarray of bool, shape (frames in ``b``, markers)
    miss_at : tuple of two ndarray
        The frames (within ``b``) and markers of the missing samples.
    scale : float
        The point scale (residuals are stored in its units).
    dest : ndarray
        The output's fourth words of frames ``b`` (frames x markers, a view).
    """
    if raw4 is not None:
        r = raw4[b]
        if r.dtype.kind != dest.dtype.kind or r.dtype.itemsize != dest.dtype.itemsize:
            r = r.astype(np.float64)  # the words as numbers, converted once below
        dest[...] = r  # a float32 or 16-bit word to the same type: exact
        with np.errstate(invalid="ignore"):
            redo = ~(r >= 0)  # negative or NaN: no word to keep
            # a kept word must still say what the trial says: not if its residuals or
            # camera masks were edited, or its markers reordered, since it was read
            # (as the reader takes the bytes: floats truncated; 16-bit words as they are)
            w = r if r.dtype.kind == "i" else r.astype(np.int32)
        redo |= (w & 0xFF) * scale != trial.residuals[b]
        redo |= ((w >> 8) & 0xFF) != trial.camera_masks[b]
        redo &= ~missing
    else:
        dest[...] = 0
        redo = ~missing
    if redo.any():
        res = np.clip(np.rint(np.nan_to_num(trial.residuals[b][redo], nan=0.0) / scale), 0, 255)
        cams = trial.camera_masks[b][redo].astype(np.int64) & 0x7F
        dest[redo] = (cams << 8) + res
    filled = trial.filled[b]
    if filled.any():
        dest[filled & ~missing] = 0
    dest[miss_at] = -1


def _store_coordinates(dest: np.ndarray, values: np.ndarray) -> None:
    """``dest[..., :3] = values``, one coordinate at a time.

    The same conversion, several times faster: numpy's inner loop then runs
    over the markers of a frame rather than over the three coordinates.
    """
    for k in range(3):
        np.copyto(dest[..., k], values[..., k], casting="unsafe")


def _data_dtype(storage: str, processor: str) -> np.dtype:
    """The type of the data section's words (DEC floats are encoded from ``<f4``)."""
    if storage == "int":
        return np.dtype(int_dtype(processor))
    return np.dtype(">f4" if processor == "mips" else "<f4")


def _check_analog_words(frame_major: np.ndarray, storage: str) -> None:
    """Raise ValueError when an integer file cannot hold the analog words."""
    if storage == "int" and frame_major.shape[1]:
        words = np.asarray(frame_major)
        if words.dtype.kind == "f" and words.size and (
                not np.isfinite(words).all() or words.min() < -32768 or words.max() > 65535):
            raise ValueError("an analog value is beyond the 16-bit range")


def _encode_frames(trial: Trial, raw4: np.ndarray | None, frame_major: np.ndarray,
                   storage: str, scale: float, b: slice, dest: np.ndarray) -> None:
    """Encode the frames ``b`` of the data section into ``dest``.

    Parameters
    ----------
    trial : Trial
    raw4 : ndarray or None
        Stored fourth words to keep (see `_fourth_words`).
    frame_major : ndarray
        The analog words, frames x (ratio x channels).
    storage : {"int", "float"}
    scale : float
        The point scale.
    b : slice
        The frames.
    dest : ndarray
        Frames in ``b`` x words per frame, of the file's word type.

    Raises
    ------
    ValueError
        When an integer file cannot hold a coordinate.
    """
    M = trial.points.shape[1]
    p = trial.points[b]
    pts = dest[:, :4 * M].reshape(b.stop - b.start, M, 4)
    with np.errstate(invalid="ignore", over="ignore"):
        if storage == "float":
            _store_coordinates(pts, p)  # first: the pass that reads p from memory
        total = p @ _ONES3  # x + y + z: NaN or inf when any is
        missing = ~np.isfinite(total)
        frame, marker = np.divmod(np.flatnonzero(missing), max(M, 1))  # few, usually
        if storage == "int":
            coords = np.rint(p / scale)
            coords[frame, marker] = 0.0
            _off_origin(coords, p, total, 1.5 * scale * (1 + 1e-9))
            if coords.size and np.abs(coords).max() > 32767:
                raise ValueError("a coordinate exceeds the 16-bit range at this scale; "
                                 "write as float")
            _store_coordinates(pts, coords)
        else:
            pts[frame, marker, :3] = 0
        _fourth_words(trial, raw4, b, missing, (frame, marker), scale, pts[..., 3])
        if dest.shape[1] > 4 * M:
            if storage == "int":
                w = frame_major[b].astype(np.int64)
                w[w > 32767] -= 65536  # unsigned words keep their bits
                dest[:, 4 * M:] = w
            else:
                dest[:, 4 * M:] = frame_major[b]


def _off_origin(coords: np.ndarray, p: np.ndarray, total: np.ndarray, near: float) -> None:
    """Move valid samples that round to (0, 0, 0) one step off it, in place.

    Readers take x = y = z = 0 as a missing sample, so a valid sample within half a
    step of the origin (a small model output: a power, an angle near zero) would be
    lost. Its largest coordinate becomes one step, with its sign: an error of at
    most one step instead of half, and the sample stays valid. ``total`` is x + y + z
    per sample: only where it is within ``near`` (1.5 steps) can all three round to 0.
    """
    close = np.abs(total) <= near  # NaN (missing) is never near
    if close.any():  # rarely: only then the (slower) search for them
        f, m = np.nonzero(close)
        at0 = (coords[f, m] == 0).all(axis=1)
        f, m = f[at0], m[at0]
        k = np.argmax(np.abs(p[f, m]), axis=1)
        coords[f, m, k] = np.copysign(1.0, p[f, m, k])


def _encode_data(trial: Trial, raw4: np.ndarray | None, frame_major: np.ndarray,
                 storage: str, processor: str, scale: float):
    """The data section as one array (or bytes, for DEC), in the file's encoding.

    Samples with a non-finite coordinate are written as missing (coordinates 0,
    fourth word -1). The frames are encoded straight into the output array, in
    blocks of about ``_BLOCK_SAMPLES`` samples: small enough that a block's
    coordinates, read once from memory, are still in the core's cache for the
    passes that follow (two threads for a large trial; numpy releases the GIL).
    """
    F, M = trial.points.shape[:2]
    out = np.empty((F, 4 * M + frame_major.shape[1]), dtype=_data_dtype(storage, processor))
    _check_analog_words(frame_major, storage)
    for_each_block(F, M, lambda b: _encode_frames(trial, raw4, frame_major, storage, scale, b,
                                                  out[b]), _BLOCK_SAMPLES)
    if processor != "dec" or storage == "int":
        return out
    try:
        return encode_floats(out, processor)
    except OverflowError:
        raise ValueError("a value is too large for a DEC float file") from None


def _stream_data(trial: Trial, raw4: np.ndarray | None, frame_major: np.ndarray,
                 processor: str, scale: float) -> Iterator[np.ndarray]:
    """The data section of an Intel or MIPS float file, as consecutive pieces.

    The same bytes as `_encode_data`, but never all in memory: each piece (about
    ``_STREAM_BYTES``) is encoded while the previous ones are being written, on
    two threads, so that encoding and the copy into the file overlap, and no
    buffer the size of the file is allocated (and zeroed by the system). Cannot
    fail on the data: float files hold every coordinate.
    """
    F, M = trial.points.shape[:2]
    W = 4 * M + frame_major.shape[1]
    dtype = _data_dtype("float", processor)
    step = max(1, _STREAM_BYTES // (4 * max(W, 1)))
    spans = [slice(i, min(i + step, F)) for i in range(0, F, step)]

    def piece(span: slice) -> np.ndarray:
        buf = np.empty((span.stop - span.start, W), dtype=dtype)
        for b in frame_blocks(span.stop - span.start, M, _BLOCK_SAMPLES):
            _encode_frames(trial, raw4, frame_major, "float", scale,
                           slice(span.start + b.start, span.start + b.stop), buf[b])
        return buf

    if len(spans) < 3:
        for span in spans:
            yield piece(span)
        return
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=2) as pool:
        todo = iter(spans)
        pending = deque(pool.submit(piece, span) for span in islice(todo, 3))
        while pending:
            buf = pending.popleft().result()
            span = next(todo, None)
            if span is not None:
                pending.append(pool.submit(piece, span))
            yield buf


def write(trial: Trial, path: str | os.PathLike, *, processor: str | None = None,
          storage: str | None = None, overwrite: bool = False, durable: bool = True) -> None:
    """Write ``trial`` as a C3D file, atomically.

    Parameters
    ----------
    trial : Trial
    path : str or path-like
        Output file. An existing file is replaced only with ``overwrite=True``;
        the trial's own source file is never overwritten unless
        ``overwrite=True``.
    processor : {"intel", "dec", "mips"}, optional
        Default: the source file's.
    storage : {"int", "float"}, optional
        Default: the source file's.
    durable : bool
        Flush the data to the disk before the file appears under its name
        (default). ``False`` skips that flush (faster for batches of scratch
        files); the write is atomic either way.

    Notes
    -----
    Every parameter is kept as read, except those the data requires
    (``POINT:USED/FRAMES/SCALE/RATE/DATA_START``, labels when they changed,
    ``ANALOG:USED/RATE``, long-frame fields). Valid samples keep their stored
    fourth word (camera mask and residual) bit for bit; filled samples get
    residual 0; missing samples are written as the standard invalid sample
    (residual -1, coordinates 0).

    Examples
    --------
    >>> import mocapinterp, tempfile, os
    >>> t = mocapinterp.read(mocapinterp.sample_path())
    >>> with tempfile.TemporaryDirectory() as d:
    ...     mocapinterp.write(t, os.path.join(d, "copy.c3d"))
    ...     mocapinterp.read(os.path.join(d, "copy.c3d")).points.shape
    (450, 26, 3)
    """
    check_trial("trial", trial)
    overwrite = check_bool("overwrite", overwrite)
    durable = check_bool("durable", durable)
    for name, value, choices in (("processor", processor, _PROCESSORS),
                                 ("storage", storage, _STORAGES)):
        if value is not None:  # ("" is no choice: None means the source file's)
            check_choice(name, value, choices)
    try:
        chunks = encode(trial, processor=processor, storage=storage, _stream=True)
    except ValueError as exc:
        raise C3DError(path, f"cannot write: {exc}") from None
    try:
        write_trial_file(trial, path, chunks, overwrite=overwrite, durable=durable)
    except C3DError:
        raise
    except ValueError as exc:  # from data encoded while it is written
        raise C3DError(path, f"cannot write: {exc}") from None


def write_trial_file(trial: Trial, path: str | os.PathLike,
                     chunks: _BytesLike | Iterable[_BytesLike | Iterator[_BytesLike]], *,
                     overwrite: bool, durable: bool = True) -> None:
    """Write a file made from ``trial`` (C3D or TRC: ``chunks`` as for
    :func:`atomic_write_bytes`) atomically: never onto the trial's own source file
    unless ``overwrite``, and an existing file only with it, each refusal (and any
    failure of the file system) a :class:`C3DError` naming ``path``."""
    target = Path(path)
    if trial.source and target.exists() and not overwrite:
        try:
            if os.path.samefile(trial.source, target):
                raise C3DError(path, "refusing to write onto the input file "
                                     "(use --force / overwrite=True)")
        except OSError:
            pass
    try:
        atomic_write_bytes(chunks, target, overwrite=overwrite, durable=durable)
    except FileExistsError:
        raise C3DError(path, "exists (use --force / overwrite=True to replace it)") from None
    except _Unwritable as exc:  # said once, with the path
        raise C3DError(path, f"cannot write: folder {target.parent} does not exist"
                       if isinstance(exc, _NoFolder) else exc.what) from None
    except OSError as exc:
        raise C3DError(path, f"cannot write: {exc.strerror or exc}") from None
