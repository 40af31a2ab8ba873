"""Reading C3D files: header, parameters, and the data section in one numpy pass."""

from __future__ import annotations

import mmap
import os
from pathlib import Path

import numpy as np

from ..trial import C3DFormat, Trial
from ._blocks import for_each_block
from ._errors import C3DError
from ._header import Header, parse_header
from ._numbers import PROCESSOR_CODES, decode_float_words, float_dtype, int_dtype, uint_dtype
from ._params import ParameterSectionError, ParameterTree, parse_parameters

__all__ = ["read", "read_info"]

_U16_MAX = 65535
_MMAP_MIN = 1 << 22  # files from 4 MiB on are mapped, not copied


def _open_bytes(path: str | os.PathLike) -> bytes | mmap.mmap:
    """The file's bytes, read-only: a memory map for large files (no copy), else bytes."""
    p = Path(path)
    if not p.exists():
        raise C3DError(path, "no such file")
    if p.is_dir():
        raise C3DError(path, "is a directory, not a C3D file")
    if not p.is_file():  # a pipe would block the read, a device could never end
        raise C3DError(path, "is not a regular file (a pipe, device or socket)")
    try:
        with open(p, "rb") as fh:  # read-only, always
            size = os.fstat(fh.fileno()).st_size
            if size >= _MMAP_MIN:
                try:
                    return mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
                except (OSError, ValueError):
                    pass
            return fh.read()
    except OSError as exc:
        raise C3DError(path, f"cannot read: {exc.strerror or exc}") from None


def _detect_processor(buf: bytes, path: object, warn: list[str]) -> tuple[str, int]:
    """Processor code from the parameter section header, and the section's byte offset."""
    if len(buf) < 512:
        raise C3DError(path, f"too short for a C3D file ({len(buf)} bytes; "
                             "the header alone is 512)")
    if buf[1] != 0x50:
        raise C3DError(path, f"not a C3D file (byte 2 is 0x{buf[1]:02x}, expected 0x50)")
    block = buf[0]
    candidates = [block] if block >= 2 else []
    if 2 not in candidates:
        candidates.append(2)
    for k, b in enumerate(candidates):
        start = (b - 1) * 512
        if start + 4 > len(buf):
            continue
        code = buf[start + 3]
        if code in PROCESSOR_CODES:
            if k > 0:
                warn.append(f"header points to parameter block {block}, which is not one; "
                            f"used block {b}")
            return PROCESSOR_CODES[code], start
    if block < 2 or (block - 1) * 512 + 4 > len(buf):
        raise C3DError(path, f"parameter section pointer (block {block}) is outside the file")
    code = buf[(block - 1) * 512 + 3]
    raise C3DError(path, f"unknown processor type {code} in the parameter section "
                         "(expected 84 Intel, 85 DEC or 86 MIPS)")


def _int_param(tree: ParameterTree, group: str, name: str, *, unsigned: bool = False
               ) -> int | None:
    p = tree.get(group, name)
    if p is None or p.type == -1:
        return None
    v = p.scalar()
    if v is None or not np.isfinite(v):
        return None
    v = int(round(v))
    if unsigned and v < 0:
        # a count or block number is never negative: a signed integer record that reads
        # so holds it unsigned (16-bit, or 8-bit in a byte record); a negative float is
        # no count at all, and the header's is used
        if p.type not in (1, 2):
            return None
        v += 256 if p.type == 1 else 65536
    return v


def _float_param(tree: ParameterTree, group: str, name: str) -> float | None:
    p = tree.get(group, name)
    if p is None or p.type == -1:
        return None
    v = p.scalar()
    return None if v is None or not np.isfinite(v) else float(v)


def _padded_labels(found: list[str] | None, n: int, prefix: str, what: str,
                   warn: list[str]) -> list[str]:
    labels = list(found or [])
    if len(labels) < n:
        if n:
            kind = {"M": "markers", "A": "analog channels"}.get(prefix, "entries")
            warn.append(f"{what} has {len(labels)} labels for {n} {kind}; "
                        f"named the rest {prefix}{len(labels) + 1}...")
        labels += [f"{prefix}{k + 1}" for k in range(len(labels), n)]
    return labels[:n]


def _count(n: int) -> str:
    """An exact count, or its order of magnitude when it is absurdly large."""
    return str(n) if n < 10**15 else f"about 10^{len(str(n)) - 1}"


class _Layout:
    """What the reader decided about the data section, with why."""

    def __init__(self, **kw: object) -> None:
        self.__dict__.update(kw)


def _layout(buf: bytes, path: object, h: Header, tree: ParameterTree, processor: str,
            param_start: int, warn: list[str]) -> _Layout:
    size = len(buf)
    # --- storage and scale
    scale_p = _float_param(tree, "POINT", "SCALE")
    header_ok = bool(np.isfinite(h.scale) and h.scale != 0)
    scale = h.scale if header_ok else (scale_p if scale_p is not None else h.scale)
    if header_ok and scale_p is not None and scale_p != 0 and \
            abs(scale_p - h.scale) > 1e-6 * abs(h.scale):
        warn.append(f"header scale {h.scale:g} and POINT:SCALE {scale_p:g} disagree; "
                    "used the header's")
    if not np.isfinite(scale) or scale == 0 and scale_p is None:
        raise C3DError(path, f"point scale is unusable ({scale}) in the header and POINT:SCALE")
    storage = "float" if scale < 0 else "int"
    word = 4 if storage == "float" else 2
    # --- points
    used = _int_param(tree, "POINT", "USED", unsigned=True)
    n_points = used if used is not None else h.n_points
    used_warning = None
    if used is not None and used != h.n_points:
        used_warning = len(warn)  # reworded below if the header's count is the one
        warn.append(f"header says {h.n_points} points, POINT:USED says {used}; used POINT:USED")
    # --- analog
    a_used = _int_param(tree, "ANALOG", "USED", unsigned=True)
    rate_p = _float_param(tree, "POINT", "RATE")
    rate = h.rate if np.isfinite(h.rate) and h.rate > 0 else (rate_p or 0.0)
    if rate <= 0:
        raise C3DError(path, "point rate is missing or not positive (header and POINT:RATE)")
    if rate_p is not None and rate_p > 0 and abs(rate_p - rate) > 1e-3 * rate:
        warn.append(f"header rate {h.rate:g} Hz and POINT:RATE {rate_p:g} Hz disagree; "
                    "used the header's")
    per_frame = h.analog_per_frame
    if a_used is not None and a_used > 0:
        ratio = per_frame // a_used if per_frame % a_used == 0 else 0
        if ratio == 0 and per_frame:
            # The header's count is wrong; ANALOG:RATE / point rate may give the layout.
            a_rate = _float_param(tree, "ANALOG", "RATE")
            alt_ratio = int(round(a_rate / rate)) if a_rate and a_rate > 0 else 0
            if alt_ratio < 1 or abs(alt_ratio * rate - a_rate) > 1e-6 * a_rate or \
                    a_used * alt_ratio > _U16_MAX:
                raise C3DError(path, f"header says {per_frame} analog samples per frame, "
                                     f"which {a_used} channels (ANALOG:USED) cannot share")
            warn.append(f"header says {per_frame} analog samples per frame, which {a_used} "
                        f"channels (ANALOG:USED) cannot share; used ANALOG:USED x "
                        f"ANALOG:RATE/POINT rate = {a_used * alt_ratio}")
            per_frame, ratio = a_used * alt_ratio, alt_ratio
        n_analog = a_used if per_frame else 0
        if a_used and not per_frame:
            warn.append(f"ANALOG:USED is {a_used} but the header holds no analog samples; "
                        "read no analog data")
    else:
        ratio = h.analog_ratio if h.analog_ratio else (1 if per_frame else 0)
        n_analog = per_frame // ratio if ratio and per_frame % ratio == 0 else 0
        if per_frame and n_analog == 0:
            raise C3DError(path, f"cannot tell the analog channels from {per_frame} samples "
                                 f"per frame and ratio {h.analog_ratio}")
    # --- data start
    ds_header = h.data_start
    ds_param = _int_param(tree, "POINT", "DATA_START", unsigned=True)
    data_block = ds_header
    if ds_header < 2 or (ds_header - 1) * 512 > size:
        if ds_param and 2 <= ds_param and (ds_param - 1) * 512 <= size:
            warn.append(f"header data start block {ds_header} is impossible; "
                        f"used POINT:DATA_START {ds_param}")
            data_block = ds_param
        else:
            raise C3DError(path, f"data section start (block {ds_header}) is outside the file")
    elif ds_param and ds_param != ds_header:
        warn.append(f"header data start block {ds_header} and POINT:DATA_START {ds_param} "
                    "disagree; used the header's")
    data_start = (data_block - 1) * 512
    if data_start <= param_start:
        raise C3DError(path, f"data section (block {data_block}) starts before the parameters")
    # --- frames
    per_frame_words = 4 * n_points + per_frame
    bpf = per_frame_words * word
    fits = (size - data_start) // bpf if bpf else 0
    n_header = h.last_frame - h.first_frame + 1 if h.last_frame >= h.first_frame else 0
    n_param = _int_param(tree, "POINT", "FRAMES", unsigned=True)
    n_long = None
    how = "header"
    first_frame = h.first_frame
    s_lo = tree.get("TRIAL", "ACTUAL_START_FIELD")
    e_lo = tree.get("TRIAL", "ACTUAL_END_FIELD")
    if s_lo is not None and e_lo is not None and s_lo.type == 2 and e_lo.type == 2 and \
            np.size(s_lo.value) >= 2 and np.size(e_lo.value) >= 2:
        sv = np.asarray(s_lo.value, np.int64) & 0xFFFF
        ev = np.asarray(e_lo.value, np.int64) & 0xFFFF
        first = int(sv[0] + (sv[1] << 16))
        last = int(ev[0] + (ev[1] << 16))
        if last >= first >= 0 and last - first + 1 > _U16_MAX:
            n_long, how = last - first + 1, "TRIAL:ACTUAL_START_FIELD/ACTUAL_END_FIELD"
        if h.first_frame == _U16_MAX and first > _U16_MAX:
            first_frame = first  # the header's 16-bit field saturates; this one does not
    lf = _float_param(tree, "POINT", "LONG_FRAMES")
    if n_long is None and lf is not None and lf > _U16_MAX:
        n_long, how = int(lf), "POINT:LONG_FRAMES"
    if n_long is not None:
        n_frames = n_long
    elif n_param is not None and n_param != n_header:
        # The header's last frame saturates at 65535 when the trial starts late
        # (first frame + frames - 1 > 65535): then POINT:FRAMES holds the count.
        clamped = h.last_frame == _U16_MAX and n_param > n_header
        if n_param <= fits and (n_header > fits or n_param == _U16_MAX or n_header == 0
                                or clamped):
            n_frames, how = n_param, "POINT:FRAMES"
            if n_param != _U16_MAX and not clamped:
                warn.append(f"header frames {h.first_frame}..{h.last_frame} ({n_header}) "
                            f"disagree with POINT:FRAMES ({n_param}); used POINT:FRAMES")
        else:
            n_frames = n_header
            warn.append(f"POINT:FRAMES ({n_param}) disagrees with the header's {n_header} "
                        "frames; used the header's")
        if n_frames >= _U16_MAX and fits > n_frames:
            n_frames, how = fits, "the size of the data section"
    else:
        n_frames = n_header
        if n_frames >= _U16_MAX - 1 and fits > n_frames:
            n_frames, how = fits, "the size of the data section"
            warn.append(f"frame count beyond the 16-bit header field with no long-frame "
                        f"parameter; took {fits} frames from the size of the data section")
    if not bpf and n_frames > _U16_MAX:
        # Nothing is stored per frame, so no data section can confirm a long count.
        raise C3DError(path, f"{how} declares {_count(n_frames)} frames, but a frame holds no "
                             "data (0 points, 0 analog samples), so the count cannot be "
                             "checked against the file")
    if n_frames > fits and bpf and a_used:
        # The declared frames do not fit. If the header's analog layout is the odd one
        # out, ANALOG:USED x (ANALOG:RATE / point rate) may describe frames that do.
        a_rate = _float_param(tree, "ANALOG", "RATE")
        alt_ratio = int(round(a_rate / rate)) if a_rate and a_rate > 0 else 0
        alt = a_used * alt_ratio
        if alt_ratio >= 1 and abs(alt_ratio * rate - a_rate) <= 1e-6 * a_rate and \
                alt != per_frame and alt <= _U16_MAX:
            alt_bpf = (4 * n_points + alt) * word
            if (size - data_start) // alt_bpf >= n_frames:
                warn.append(f"header says {per_frame} analog samples per frame, but then the "
                            f"data section holds only {fits} of the {n_frames} frames; "
                            f"ANALOG:USED {a_used} x ANALOG:RATE/POINT rate {alt_ratio} = "
                            f"{alt} fits them all; used that")
                per_frame, ratio, n_analog, bpf = alt, alt_ratio, a_used, alt_bpf
                fits = (size - data_start) // bpf
    if n_frames > fits and bpf and used_warning is not None:
        # The declared frames do not fit. If POINT:USED is the odd one out, the header's
        # point count may describe frames that do (kyowadengyo.c3d: 11 points fill the
        # data section with its 152 frames; with POINT:USED's 12 the frames would hold
        # 145 frames of noise).
        alt_bpf = (4 * h.n_points + per_frame) * word
        if alt_bpf and (size - data_start) // alt_bpf >= n_frames:
            warn[used_warning] = (
                f"header says {h.n_points} points, POINT:USED says {used}; with {used} the "
                f"data section holds only {fits} of the {n_frames} frames, with the "
                f"header's {h.n_points} all of them: used the header's")
            n_points, bpf = h.n_points, alt_bpf
            fits = (size - data_start) // bpf
    if n_frames > fits and bpf:
        have = max(size - data_start, 0)
        if fits == 0:
            raise C3DError(path, f"file is truncated: {_count(n_frames)} frames of {bpf} bytes "
                                 f"need {_count(n_frames * bpf)} bytes of data, the file has "
                                 f"{have}")
        warn.append(f"data section holds only {fits} complete frames of the "
                    f"{_count(n_frames)} declared ({have} bytes for {_count(n_frames * bpf)}); "
                    f"read {fits}")
        n_frames, how = fits, "the size of the data section"
    return _Layout(storage=storage, scale=float(scale), word=word, n_points=int(n_points),
                   n_analog=int(n_analog), ratio=int(ratio), per_frame=int(per_frame),
                   data_start=data_start, n_frames=int(n_frames), frames_from=how, rate=rate,
                   bpf=bpf, first_frame=int(first_frame))


def _decode_data(buf: bytes, L: _Layout, processor: str) -> tuple[np.ndarray, np.ndarray]:
    """Return (point words F x M x 4, analog words F x per_frame), decoded numbers."""
    F, W = L.n_frames, 4 * L.n_points + L.per_frame
    if L.storage == "int":
        raw = np.frombuffer(buf, int_dtype(processor), F * W, L.data_start).reshape(F, W)
        return raw[:, :4 * L.n_points].reshape(F, L.n_points, 4), raw[:, 4 * L.n_points:]
    if processor == "dec":
        words = np.frombuffer(buf, "<u2", 2 * F * W, L.data_start).reshape(F, 2 * W)
        vals = decode_float_words(words)
    else:
        vals = np.frombuffer(buf, float_dtype(processor), F * W, L.data_start).reshape(F, W)
    return vals[:, :4 * L.n_points].reshape(F, L.n_points, 4), vals[:, 4 * L.n_points:]


def _decode_block(pw: np.ndarray, storage: str, scale: float, points: np.ndarray,
                  missing: np.ndarray, residuals: np.ndarray, cams: np.ndarray) -> None:
    """Decode one block of frames of stored point words into the output slices."""
    f4 = pw[..., 3]
    if storage == "int":
        np.multiply(pw[..., :3], scale, out=points, dtype=np.float64, casting="unsafe")
        np.less(f4, 0, out=missing)
        word = f4
    else:
        points[...] = pw[..., :3]
        with np.errstate(invalid="ignore"):
            np.greater_equal(f4, 0, out=missing)
            np.logical_not(missing, out=missing)  # negative or NaN
            word = f4.astype(np.int32)  # garbage where missing; masked below
    # x = y = z = 0 gives 0, a NaN gives NaN, an infinity inf: only finite, non-zero pass
    with np.errstate(over="ignore", invalid="ignore"):
        n2 = np.einsum("fmk,fmk->fm", points, points)
        missing |= ~((n2 > 0) & (n2 < np.inf))
    points[missing] = np.nan
    # the residual is the low byte of the fourth word, the camera mask the next one
    le = word.astype("<i4").view(np.uint8).reshape(word.shape + (4,))
    np.multiply(le[..., 0], abs(scale) if scale != 0 else 1.0, out=residuals)
    residuals[missing] = -1.0
    cams[...] = le[..., 1]
    cams[missing] = 0


def _decode_points(pw: np.ndarray, storage: str, scale: float, analog_job=None
                   ) -> tuple[np.ndarray, ...]:
    """Points (NaN where missing), missing mask, residuals, camera masks, stored fourth words.

    Missing: fourth word < 0, x = y = z = 0, or a coordinate that is not finite.
    Whole-array numpy passes over blocks of frames small enough to stay in cache,
    on two threads for large trials (numpy releases the GIL).
    """
    F, M = pw.shape[:2]
    points = np.empty((F, M, 3), dtype=np.float64)
    missing = np.empty((F, M), dtype=bool)
    residuals = np.empty((F, M), dtype=np.float64)
    cams = np.empty((F, M), dtype=np.uint8)
    fourth = np.empty((F, M), dtype=pw.dtype.newbyteorder("="))  # a copy: pw may be a map

    def run(b: slice) -> None:
        # damaged files hold any bit pattern: overflow and NaN are data here, not errors
        with np.errstate(all="ignore"):
            block = pw[b]
            fourth[b] = block[..., 3]
            _decode_block(block, storage, scale, points[b], missing[b], residuals[b], cams[b])
            if analog_job is not None:
                analog_job(b)

    for_each_block(F, M, run)
    return points, missing, residuals, cams, fourth


def _analog_scaling(tree: ParameterTree, n: int, warn: list[str]) -> tuple[np.ndarray, ...]:
    def per_channel(name: str, default: float) -> np.ndarray:
        p = tree.get("ANALOG", name)
        vals = np.asarray(tree.entries("ANALOG", name), np.float64) \
            if p is not None and p.type != -1 else np.zeros(0)
        if vals.size < n:
            if n and p is not None:
                warn.append(f"ANALOG:{name} has {vals.size} values for {n} channels; "
                            f"used {default:g} for the rest")
            vals = np.concatenate([vals, np.full(n - vals.size, default)])
        return vals[:n]

    scale = per_channel("SCALE", 1.0)
    offset = per_channel("OFFSET", 0.0)
    if _is_unsigned(tree):  # an unsigned format's int16 offsets are unsigned too
        offset = np.where(offset < 0, offset + 65536, offset)
    gen = _float_param(tree, "ANALOG", "GEN_SCALE")
    # A negative GEN_SCALE is read as its magnitude, as python-c3d does: the one
    # file that has one (Dance.c3d, PhoeniX, GEN_SCALE = -1 in a float file) uses
    # the sign as POINT:SCALE does, to say "float" (see docs/c3d.md).
    return scale, offset, 1.0 if gen is None else abs(gen)


def _is_unsigned(tree: ParameterTree) -> bool:
    p = tree.get("ANALOG", "FORMAT")
    return p is not None and p.type == -1 and "".join(p.strings).strip().upper().startswith("UNS")


def read(path: str | os.PathLike, *, _buf: bytes | None = None) -> Trial:
    """Read a C3D file.

    Parameters
    ----------
    path : str or path-like
        The file; it is opened read-only.

    Returns
    -------
    Trial
        Points in the file's units with NaN where missing (residual < 0,
        x = y = z = 0, or NaN), analog channels in physical units, and every
        parameter. ``trial.warnings`` lists what had to be assumed for a damaged
        but readable file.

    Raises
    ------
    C3DError
        ``"FILE: what is wrong"`` when the file cannot be read as C3D.

    Examples
    --------
    >>> import mocapinterp
    >>> t = mocapinterp.read(mocapinterp.sample_path())
    >>> t.points.shape, t.rate, t.labels[23]
    ((450, 26, 3), 50.0, 'PV2')
    """
    buf = _open_bytes(path) if _buf is None else _buf
    if len(buf) == 0:
        raise C3DError(path, "empty file (0 bytes)")
    warn: list[str] = []
    processor, pstart = _detect_processor(buf, path, warn)
    h = parse_header(buf, processor)
    n_blocks = buf[pstart + 2]
    # Records may run past the declared block count (Dance.c3d) but never into the data.
    limit = pstart + max(n_blocks, 1) * 512
    if h.data_start >= 2 and (h.data_start - 1) * 512 > pstart:
        limit = (h.data_start - 1) * 512
    try:
        tree = parse_parameters(buf, pstart, processor, limit=limit, warnings=warn)
    except ParameterSectionError as exc:
        raise C3DError(path, f"corrupt parameter section: {exc}") from None
    if len(tree) == 0:
        warn.append("the parameter section is empty; read the data from the header alone")
    L = _layout(buf, path, h, tree, processor, pstart, warn)
    pw, aw = _decode_data(buf, L, processor)
    F, M = L.n_frames, L.n_points
    # --- analog
    n_a, ratio = L.n_analog, L.ratio
    if n_a:
        unsigned = _is_unsigned(tree)
        raw_analog = aw.reshape(F, ratio, n_a).transpose(2, 0, 1)  # a view
        if L.storage == "int" and unsigned:
            raw_analog = raw_analog.view(uint_dtype(processor))
        scale, offset, gen = _analog_scaling(tree, n_a, warn)
        # computed frame-major (the file's order), returned as its channels x samples view
        a_in = raw_analog.transpose(1, 2, 0)  # frames x ratio x channels, a view
        frame_major = np.empty((F, ratio, n_a), dtype=np.float64)
        k = scale * gen

        stored = np.empty(aw.shape, dtype=aw.dtype.newbyteorder("="))  # a copy: aw may be a map

        def analog_job(b: slice) -> None:
            stored[b] = aw[b]
            np.subtract(a_in[b], offset, out=frame_major[b])
            frame_major[b] *= k

        analog = frame_major.reshape(F * ratio, n_a).T
        analog.flags.writeable = False  # the writer relies on it being unchanged
        analog_rate = _float_param(tree, "ANALOG", "RATE") or L.rate * ratio
        if abs(analog_rate - L.rate * ratio) > 1e-6 * analog_rate:
            warn.append(f"ANALOG:RATE {analog_rate:g} Hz is not {ratio} x the point rate "
                        f"{L.rate:g} Hz; used {L.rate * ratio:g} Hz")
            analog_rate = L.rate * ratio
        raw_analog = (stored, analog)  # the stored words, frame-major, and what they decode to
    else:
        analog = np.zeros((0, F * ratio if ratio else F))
        analog_rate = L.rate * ratio if ratio else 0.0
        raw_analog = None
    points, missing, residuals, cams, raw4 = _decode_points(
        pw, L.storage, L.scale, analog_job if n_a else None)
    labels = _padded_labels(tree.strings("POINT", "LABELS"), M, "M", "POINT:LABELS", warn)
    a_labels = _padded_labels(tree.strings("ANALOG", "LABELS"), n_a, "A", "ANALOG:LABELS", warn)
    units_p = tree.strings("POINT", "UNITS", continuations=False)
    units = (units_p[0].strip() if units_p else "") or "mm"
    fmt = C3DFormat(processor=processor, storage=L.storage,
                    scale=abs(L.scale) if L.scale != 0 else 1.0)
    if L.frames_from == "the size of the data section":  # the long-frame fields are the
        warn.append(f"frame count ({F}) taken from {L.frames_from}")  # standard's way: no warning
    return Trial(
        points=points, residuals=residuals, labels=labels, rate=float(L.rate),
        first_frame=L.first_frame if F else 1, analog=analog, analog_labels=a_labels,
        analog_rate=float(analog_rate), units=units, parameters=tree, format=fmt,
        camera_masks=cams, source=str(path), warnings=warn, _raw_fourth=raw4,
        _raw_analog=raw_analog, _header=h,
    )


def read_info(path: str | os.PathLike) -> dict:
    """Summary of a file (what ``mocapinterp info`` prints).

    Examples
    --------
    >>> import mocapinterp
    >>> info = read_info(mocapinterp.sample_path())
    >>> info["markers"], info["frames"], info["rate"], info["storage"]
    (26, 450, 50.0, 'int')
    >>> info["gaps"], info["interior_gaps"], info["longest_gap"]
    (12, 1, 47)
    """
    return trial_info(read(path), path)


def trial_info(t, path: str | os.PathLike) -> dict:
    """:func:`read_info`'s summary of a trial already read (from ``path``)."""
    from ..gaps import find_gaps

    g = find_gaps(t.points)
    kinds = g.kind
    return {
        "file": str(path),
        "markers": t.n_markers,
        "frames": t.n_frames,
        "first_frame": t.first_frame,
        "rate": t.rate,
        "duration_s": t.n_frames / t.rate if t.rate else 0.0,
        "analog_channels": t.n_analog,
        "analog_rate": t.analog_rate,
        "processor": t.format.processor,
        "storage": t.format.storage,
        "scale": t.format.scale,
        "units": t.units,
        "labels": t.labels,
        "analog_labels": t.analog_labels,
        "missing_samples": int(t.missing.sum()),
        "gaps": len(g),
        "interior_gaps": int((kinds == "interior").sum()),
        "leading_gaps": int((kinds == "leading").sum()),
        "trailing_gaps": int((kinds == "trailing").sum()),
        "never_visible": [t.labels[int(m)] for m in g.marker[kinds == "never"]],
        "longest_gap": int(g.length.max()) if len(g) else 0,
        "warnings": list(t.warnings),
    }
