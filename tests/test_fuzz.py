"""Seeded mutation fuzzing of the C3D reader.

Every corpus file (``MOCAPINTERP_CORPUS``, default ``../shared/data/c3d``) and
the bundled sample are mutated: truncations at random offsets, byte flips in
the header, the parameter section and the data, altered header pointers and
counts, altered parameter values (counts, scales, rates), altered record
offsets, dimensions and types, and a swapped processor byte. For every mutant
:func:`mocapinterp.read` must either return a consistent :class:`Trial` or
raise :class:`mocapinterp.C3DError` (any other exception is a bug), within
these bounds, measured around the single call:

- time (``time.perf_counter``): at most ``TIME_LIMIT_S`` = 2 s;
- memory (``tracemalloc`` peak above the memory in use before the call, which
  counts numpy's buffers): at most ``MEM_LIMIT_BYTES`` = 200 MB beyond the
  size of the file itself.

The bundled sample alone gives ``SAMPLE_MUTANTS`` mutants, so the suite means
something without the corpus; with the corpus, ``CORPUS_MUTANTS`` more are
spread over its files. The generator lives here and is reused by
``benchmarks/fuzz_long.py`` for long runs (``--count``, ``--seed``).
"""

from __future__ import annotations

import math
import struct
import time
import tracemalloc
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import mocapinterp
from mocapinterp import C3DError

try:  # the corpus helper of the test suite (absent when imported by the long run)
    from conftest import corpus_dir
except ImportError:  # pragma: no cover - benchmarks/fuzz_long.py imports this module directly
    import os

    def corpus_dir() -> Path:
        return Path(os.environ.get("MOCAPINTERP_CORPUS",
                                   Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
                                   / "c3d"))

TIME_LIMIT_S = 2.0
MEM_LIMIT_BYTES = 200 * 2**20
SAMPLE_MUTANTS = 600
CORPUS_MUTANTS = 1800
SEED = 20141105

_U16_INTERESTING = (0, 1, 2, 3, 0x7F, 0x80, 0xFF, 0x100, 0x1FF, 0x7FFE, 0x7FFF, 0x8000, 0x8001,
                    0xFFFE, 0xFFFF)
_FLOAT_INTERESTING = (0.0, -0.0, 1.0, -1.0, 1e-30, -1e-30, 1e30, -1e30, 3.4e38, float("nan"),
                      float("inf"), float("-inf"), 65535.0, 1e9, -0.1)


# ----------------------------------------------------------------- the layout
@dataclass
class Record:
    """Where one parameter-section record sits (byte offsets into the file)."""

    pos: int          # name-length byte
    name: str
    group: bool
    offset_pos: int   # the 16-bit pointer to the next record
    type_pos: int = -1
    ndim_pos: int = -1
    data_pos: int = -1
    data_len: int = 0
    ptype: int = 0
    owner: str = ""   # the group's name (parameters), or the group's own name


@dataclass
class Layout:
    """What a mutator needs to know about a seed file."""

    size: int
    processor: str          # "intel", "dec" or "mips" ("intel" when unknown)
    pstart: int             # byte offset of the parameter section header
    data_start: int         # byte offset of the data section
    records: list[Record]


def _s8(b: int) -> int:
    return b - 256 if b > 127 else b


def _u16(buf: bytes | bytearray, at: int, processor: str) -> int:
    return struct.unpack_from(">H" if processor == "mips" else "<H", buf, at)[0]


def describe(buf: bytes) -> Layout:
    """Locate header, parameter records and data of a (valid) seed file, best effort."""
    size = len(buf)
    if size < 512:
        return Layout(size, "intel", 512, 512, [])
    pstart = max(buf[0] - 1, 1) * 512
    code = buf[pstart + 3] if pstart + 3 < size else 84
    processor = {84: "intel", 85: "dec", 86: "mips"}.get(code, "intel")
    data_start = (max(_u16(buf, 16, processor), 2) - 1) * 512
    records: list[Record] = []
    pos = pstart + 4
    seen = set()
    groups: dict[int, str] = {}
    while pos + 4 < size and len(records) < 5000 and pos not in seen:
        seen.add(pos)
        nlen = abs(_s8(buf[pos]))
        if nlen == 0:
            break
        gid = _s8(buf[pos + 1])
        off_pos = pos + 2 + nlen
        if off_pos + 2 > size:
            break
        name = bytes(buf[pos + 2:off_pos]).decode("latin-1")
        offset = struct.unpack_from(">h" if processor == "mips" else "<h", buf, off_pos)[0]
        if gid < 0:
            groups[-gid] = name
        rec = Record(pos, name, gid < 0, off_pos)
        body = off_pos + 2
        if gid > 0 and body + 2 <= size:
            rec.type_pos, rec.ndim_pos = body, body + 1
            rec.ptype = _s8(buf[body])
            ndim = buf[body + 1]
            dims = list(buf[body + 2:body + 2 + ndim])
            rec.data_pos = body + 2 + ndim
            rec.data_len = math.prod(dims) * {-1: 1, 1: 1, 2: 2, 4: 4}.get(rec.ptype, 1)
        records.append(rec)
        if offset <= 0:
            break
        pos = off_pos + offset
    gid_of = {r.pos: _s8(buf[r.pos + 1]) for r in records}
    for r in records:
        r.owner = groups.get(abs(gid_of[r.pos]), "")
    return Layout(size, processor, pstart, data_start, records)


# ------------------------------------------------------------------ mutators
def _put_u16(buf: bytearray, at: int, value: int, processor: str) -> None:
    if 0 <= at and at + 2 <= len(buf):
        struct.pack_into(">H" if processor == "mips" else "<H", buf, at, value & 0xFFFF)


def _put_float(buf: bytearray, at: int, value: float, processor: str) -> None:
    if not (0 <= at and at + 4 <= len(buf)):
        return
    if processor == "intel":
        struct.pack_into("<f", buf, at, value)
    elif processor == "mips":
        struct.pack_into(">f", buf, at, value)
    else:  # DEC: the IEEE bits of 4x the value, words swapped (any bits will do for fuzzing)
        with np.errstate(over="ignore", invalid="ignore"):
            bits = int(np.array([value * 4.0], np.float32).view(np.uint32)[0])
        struct.pack_into("<HH", buf, at, bits >> 16, bits & 0xFFFF)


def _interesting_u16(rng: np.random.Generator, old: int) -> int:
    r = rng.random()
    if r < 0.5:
        return int(rng.choice(_U16_INTERESTING))
    if r < 0.8:
        return (old + int(rng.integers(-3, 4))) & 0xFFFF
    if r < 0.9:
        return (old * int(rng.choice([2, 16, 256]))) & 0xFFFF
    return int(rng.integers(0, 65536))


def _flip(buf: bytearray, lo: int, hi: int, rng: np.random.Generator) -> str:
    hi = min(hi, len(buf))
    if hi <= lo:
        return "flip(empty range)"
    n = int(rng.integers(1, 9))
    where = rng.integers(lo, hi, n)
    for at in where:
        if rng.random() < 0.5:
            buf[at] ^= 1 << int(rng.integers(0, 8))
        else:
            buf[at] = int(rng.integers(0, 256))
    return f"flip {n} bytes in [{lo},{hi})"


def mut_truncate(buf: bytearray, lay: Layout, rng: np.random.Generator) -> tuple[bytearray, str]:
    size = len(buf)
    marks = [0, 4, 511, 512, 513, lay.pstart, lay.pstart + 4, lay.data_start,
             lay.data_start + 1, size - 1, size - 511, size - 512]
    marks += [r.pos for r in lay.records[:50]] + [r.data_pos for r in lay.records[:50]]
    if rng.random() < 0.4:
        cut = int(rng.choice(marks)) + int(rng.integers(-2, 3))
    else:
        cut = int(rng.integers(0, max(size, 1)))
    cut = min(max(cut, 0), size)
    return buf[:cut], f"truncate at {cut} of {size}"


def mut_flip_header(buf, lay, rng):
    return buf, _flip(buf, 0, 512, rng) + " (header)"


def mut_flip_params(buf, lay, rng):
    return buf, _flip(buf, lay.pstart, lay.data_start, rng) + " (parameters)"


def mut_flip_data(buf, lay, rng):
    return buf, _flip(buf, lay.data_start, len(buf), rng) + " (data)"


# header words (0-based 16-bit word index) that are pointers and counts
_HEADER_WORDS = {1: "points", 2: "analog per frame", 3: "first frame", 4: "last frame",
                 5: "max gap", 8: "data start", 9: "analog ratio", 149: "label key",
                 150: "events"}


def mut_header_field(buf, lay, rng):
    r = rng.random()
    if r < 0.15:
        buf[0] = int(rng.choice([0, 1, 2, 3, 4, 255, buf[0] + 1, buf[0] - 1, rng.integers(0, 256)])
                     ) & 0xFF
        return buf, f"parameter block byte = {buf[0]}"
    if r < 0.35:
        at, what = (12, "scale") if rng.random() < 0.5 else (20, "rate")
        v = float(rng.choice(_FLOAT_INTERESTING))
        _put_float(buf, at, v, lay.processor)
        return buf, f"header {what} = {v}"
    w = int(rng.choice(list(_HEADER_WORDS)))
    old = _u16(buf, 2 * w, lay.processor)
    v = _interesting_u16(rng, old)
    _put_u16(buf, 2 * w, v, lay.processor)
    return buf, f"header {_HEADER_WORDS[w]} {old} -> {v}"


_COUNT_PARAMS = ("USED", "FRAMES", "DATA_START", "SCALE", "RATE", "LONG_FRAMES",
                 "ACTUAL_START_FIELD", "ACTUAL_END_FIELD", "OFFSET", "GEN_SCALE", "FORMAT",
                 "LABELS", "UNITS")


def mut_param_value(buf, lay, rng):
    recs = [r for r in lay.records if not r.group and r.data_pos > 0 and r.data_len > 0]
    if not recs:
        return mut_flip_params(buf, lay, rng)
    key = [r for r in recs if r.name.strip().upper() in _COUNT_PARAMS]
    rec = key[int(rng.integers(len(key)))] if key and rng.random() < 0.8 else \
        recs[int(rng.integers(len(recs)))]
    k = int(rng.integers(0, max(rec.data_len // max(abs(rec.ptype), 1), 1)))
    if rec.ptype == 4:
        v = float(rng.choice(_FLOAT_INTERESTING))
        _put_float(buf, rec.data_pos + 4 * k, v, lay.processor)
    elif rec.ptype == 2:
        v = _interesting_u16(rng, _u16(buf, rec.data_pos + 2 * k, lay.processor))
        _put_u16(buf, rec.data_pos + 2 * k, v, lay.processor)
    else:
        at = rec.data_pos + k
        v = int(rng.integers(0, 256))
        if at < len(buf):
            buf[at] = v
    return buf, f"parameter {rec.name}[{k}] = {v}"


def mut_record_structure(buf, lay, rng):
    if not lay.records:
        return mut_flip_params(buf, lay, rng)
    rec = lay.records[int(rng.integers(len(lay.records)))]
    r = rng.random()
    if r < 0.45:  # the pointer to the next record: 0, backwards, loops, far away
        choices = [0, 1, 2, 0x7FFF, 0x8000, 0xFFFF, 0xFFFE]
        earlier = [q.pos for q in lay.records if q.pos < rec.pos]
        if earlier:  # point back at an earlier record (a loop), or at itself
            target = int(rng.choice(earlier + [rec.pos]))
            choices.append((target - rec.offset_pos) & 0xFFFF)
        old = _u16(buf, rec.offset_pos, lay.processor)
        v = int(rng.choice(choices)) if rng.random() < 0.7 else _interesting_u16(rng, old)
        _put_u16(buf, rec.offset_pos, v, lay.processor)
        return buf, f"record {rec.name} next-offset -> {v}"
    if r < 0.6 and rec.type_pos >= 0:
        v = int(rng.choice([-1 & 0xFF, 1, 2, 4, 0, 3, 8, 0x80, 0xFC]))
        buf[rec.type_pos] = v
        return buf, f"record {rec.name} type -> {_s8(v)}"
    if r < 0.8 and rec.ndim_pos >= 0:
        at = rec.ndim_pos + int(rng.integers(0, 1 + min(buf[rec.ndim_pos], 3)))
        v = int(rng.choice([0, 1, 2, 7, 127, 128, 255, rng.integers(0, 256)]))
        buf[at] = v
        return buf, f"record {rec.name} dims byte at +{at - rec.ndim_pos} -> {v}"
    if r < 0.9:  # name length / group id
        at = rec.pos + int(rng.integers(0, 2))
        v = int(rng.choice([0, 1, 0x7F, 0x80, 0xFF, rng.integers(0, 256)]))
        buf[at] = v
        return buf, f"record {rec.name} {'name length' if at == rec.pos else 'id'} -> {_s8(v)}"
    # duplicate a record's bytes over the next one (overlapping / repeated records)
    n = int(rng.integers(4, 64))
    src = rec.pos
    dst = src + int(rng.integers(1, 64))
    buf[dst:dst + n] = buf[src:src + n]
    return buf, f"copy {n} bytes of record {rec.name} to +{dst - src}"


def mut_processor(buf, lay, rng):
    at = lay.pstart + 3
    if at >= len(buf):
        return buf, "processor byte out of the file"
    old = buf[at]
    others = [c for c in (84, 85, 86) if c != old]
    v = int(rng.choice(others)) if rng.random() < 0.85 else int(rng.integers(0, 256))
    buf[at] = v
    return buf, f"processor byte {old} -> {v}"


def mut_section_blocks(buf, lay, rng):
    at = lay.pstart + 2
    if at >= len(buf):
        return buf, "parameter block count out of the file"
    v = int(rng.choice([0, 1, 2, 255, buf[at] + 1, buf[at] - 1, rng.integers(0, 256)])) & 0xFF
    buf[at] = v
    return buf, f"parameter block count -> {v}"


MUTATORS = {
    "truncate": mut_truncate,
    "flip_header": mut_flip_header,
    "flip_params": mut_flip_params,
    "flip_data": mut_flip_data,
    "header_field": mut_header_field,
    "param_value": mut_param_value,
    "record_structure": mut_record_structure,
    "processor": mut_processor,
    "section_blocks": mut_section_blocks,
}
_NAMES = list(MUTATORS)
_WEIGHTS = np.array([3, 2, 3, 1, 3, 3, 3, 1, 1], float)
_WEIGHTS /= _WEIGHTS.sum()


def mutate(seed_bytes: bytes, lay: Layout, rng: np.random.Generator) -> tuple[bytes, str]:
    """One mutant of ``seed_bytes``: 1 to 3 mutations (a truncation, if any, comes last)."""
    buf = bytearray(seed_bytes)
    n = 1 if rng.random() < 0.6 else int(rng.integers(2, 4))
    names = list(rng.choice(_NAMES, size=n, p=_WEIGHTS))
    names.sort(key=lambda s: s == "truncate")
    what = []
    for name in names:
        buf, desc = MUTATORS[name](buf, lay, rng)
        what.append(f"{name}: {desc}")
    return bytes(buf), "; ".join(what)


# ------------------------------------------------------------------ checking
@dataclass
class Outcome:
    result: str           # "trial", "C3DError", or "BUG: <exception>"
    seconds: float
    peak_bytes: int
    detail: str = ""


def check_trial(t: mocapinterp.Trial) -> None:
    """The invariants of a trial the reader returned."""
    F, M = t.points.shape[:2]
    assert t.points.shape == (F, M, 3) and t.points.dtype == np.float64
    assert t.residuals.shape == (F, M)
    assert len(t.labels) == M and all(isinstance(s, str) for s in t.labels)
    assert t.analog.ndim == 2 and t.analog.shape[0] == t.n_analog == len(t.analog_labels)
    assert t.rate > 0 and math.isfinite(t.rate)
    missing = np.isnan(t.points).any(axis=2)
    assert np.array_equal(missing, t.residuals < 0), "missing samples must have residual -1"
    assert np.isnan(t.points[missing]).all()


def run_one(data: bytes, name: str = "mutant.c3d") -> Outcome:
    """Read ``data`` once under tracemalloc; classify the result."""
    tracing = tracemalloc.is_tracing()
    if not tracing:
        tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    tracemalloc.reset_peak()
    t0 = time.perf_counter()
    detail = ""
    try:
        trial = mocapinterp.c3d.read(name, _buf=data)
    except C3DError as exc:
        result, detail = "C3DError", exc.reason
        trial = None
    except Exception as exc:  # noqa: BLE001 - anything else is what we hunt for
        result, detail = f"BUG: {type(exc).__name__}: {exc}", ""
        trial = None
    else:
        result = "trial"
    seconds = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1] - before
    if not tracing:
        tracemalloc.stop()
    if trial is not None:
        try:
            check_trial(trial)
        except AssertionError as exc:
            result = f"BUG: inconsistent trial: {exc}"
    return Outcome(result, seconds, peak, detail)


def within_limits(o: Outcome, size: int) -> bool:
    return o.seconds <= TIME_LIMIT_S and o.peak_bytes <= MEM_LIMIT_BYTES + size


def seed_files() -> list[Path]:
    """The corpus files (possibly none) that are at least a header long."""
    d = corpus_dir()
    if not d.is_dir():
        return []
    return sorted(p for p in d.iterdir() if p.suffix.lower() == ".c3d" and p.stat().st_size >= 512)


def fuzz(seeds: list[tuple[str, bytes]], count: int, seed: int):
    """Yield ``(seed name, description, mutant bytes, Outcome)`` for ``count`` mutants."""
    rng = np.random.default_rng(seed)
    layouts = [(name, data, describe(data)) for name, data in seeds]
    for k in range(count):
        name, data, lay = layouts[k % len(layouts)]
        mutant, desc = mutate(data, lay, rng)
        yield name, desc, mutant, run_one(mutant, name)


def _assert_campaign(seeds: list[tuple[str, bytes]], count: int, seed: int) -> dict:
    failures = []
    tally: dict[str, int] = {}
    for name, desc, mutant, o in fuzz(seeds, count, seed):
        kind = "trial" if o.result == "trial" else "error" if o.result == "C3DError" else "bug"
        tally[kind] = tally.get(kind, 0) + 1
        if kind == "bug" or not within_limits(o, len(mutant)):
            failures.append(f"{name} [{desc}]: {o.result} in {o.seconds:.2f} s, "
                            f"peak {o.peak_bytes / 2**20:.1f} MB")
    assert not failures, f"{len(failures)} of {count} mutants failed:\n" + "\n".join(failures[:20])
    return tally


# --------------------------------------------------------------------- tests
def test_mutants_of_the_bundled_sample():
    data = mocapinterp.sample_path().read_bytes()
    tally = _assert_campaign([("Eb015pi.c3d", data)], SAMPLE_MUTANTS, SEED)
    # The mutations reach both outcomes: some mutants still read, many are refused.
    assert tally.get("trial", 0) > 50 and tally.get("error", 0) > 50, tally


@pytest.mark.corpus
def test_mutants_of_every_corpus_file():
    files = seed_files()
    if not files:
        pytest.skip(f"corpus not found in {corpus_dir()} (set MOCAPINTERP_CORPUS)")
    seeds = [(p.name, p.read_bytes()) for p in files]
    tally = _assert_campaign(seeds, CORPUS_MUTANTS, SEED + 1)
    assert tally.get("trial", 0) > 100 and tally.get("error", 0) > 100, tally


def test_the_seed_files_themselves_read():
    """Unmutated, the sample reads (the campaign starts from a good file)."""
    o = run_one(mocapinterp.sample_path().read_bytes())
    assert o.result == "trial" and within_limits(o, 156672)


@pytest.mark.parametrize("cut", [0, 1, 2, 100, 511, 512, 513, 515, 516, 1024, 1536, 10_000,
                                 156_671])
def test_truncations_of_the_sample(cut):
    data = mocapinterp.sample_path().read_bytes()[:cut]
    o = run_one(data)
    assert o.result in ("trial", "C3DError"), o.result
    assert within_limits(o, cut)


# ------------------------------------------- targeted: each inconsistency named
def _patched(edit) -> bytes:
    data = bytearray(mocapinterp.sample_path().read_bytes())
    lay = describe(bytes(data))
    edit(data, lay)
    return bytes(data)


def _param(lay: Layout, group: str, name: str) -> Record:
    """The record of parameter ``group:name``."""
    return next(r for r in lay.records if not r.group and r.name == name and r.owner == group)


def _w16(at, v):
    return lambda b, lay: struct.pack_into("<H", b, at, v)


def _rec16(pick, v, signed=False):
    return lambda b, lay: struct.pack_into("<h" if signed else "<H", b, pick(lay), v)


TARGETED = {
    # name: (edit, expected result, substring of the message or of a warning)
    "parameter pointer past the end": (lambda b, lay: b.__setitem__(0, 200), "trial",
                                       "header points to parameter block 200"),
    "data start past the end": (_w16(16, 60000), "trial",
                                "header data start block 60000 is impossible"),
    "data start past the end, no parameter": (
        lambda b, lay: (struct.pack_into("<H", b, 16, 60000),
                        struct.pack_into("<H", b, _param(lay, "POINT", "DATA_START").data_pos, 0)),
        "C3DError", "data section start (block 60000) is outside the file"),
    "data start inside the parameters": (
        lambda b, lay: (struct.pack_into("<H", b, 16, 2),
                        struct.pack_into("<H", b, _param(lay, "POINT", "DATA_START").data_pos, 0)),
        "C3DError", "starts before the parameters"),
    "header frames beyond the data": (_w16(8, 60000), "trial",
                                      "disagree with POINT:FRAMES (450); used POINT:FRAMES"),
    "frames beyond the data in both": (
        lambda b, lay: (struct.pack_into("<H", b, 8, 60000),
                        struct.pack_into("<H", b, _param(lay, "POINT", "FRAMES").data_pos, 60000)),
        "trial", "data section holds only 451 complete frames of the 60000 declared"),
    "POINT:USED the data cannot hold, the header's count it can": (
        _rec16(lambda lay: _param(lay, "POINT", "USED").data_pos, 30000), "trial",
        "header says 26 points, POINT:USED says 30000; with 30000 the data section holds "
        "only 0 of the 450 frames, with the header's 26 all of them: used the header's"),
    "point count the data cannot hold": (
        lambda b, lay: (struct.pack_into("<H", b, 2, 30000),
                        struct.pack_into("<H", b, _param(lay, "POINT", "USED").data_pos, 30000)),
        "C3DError", "file is truncated: 450 frames of 240128 bytes need 108057600 bytes"),
    "analog count that does not divide": (
        _w16(4, 65535), "trial", "header says 65535 analog samples per frame, which 16 "
        "channels (ANALOG:USED) cannot share; used ANALOG:USED x ANALOG:RATE/POINT rate = 64"),
    "analog count that does not divide, no analog rate": (
        lambda b, lay: (struct.pack_into("<H", b, 4, 65535),
                        struct.pack_into("<f", b, _param(lay, "ANALOG", "RATE").data_pos, 0.0)),
        "C3DError", "header says 65535 analog samples per frame, which 16 channels "
        "(ANALOG:USED) cannot share"),
    "analog channels the data cannot hold": (
        lambda b, lay: (struct.pack_into("<H", b, 4, 16 * 4000),
                        struct.pack_into("<H", b, 18, 4000)),
        "trial", "header says 64000 analog samples per frame, but then the data section "
        "holds only 1 of the 450 frames; ANALOG:USED 16 x ANALOG:RATE/POINT rate 4 = 64 fits "
        "them all; used that"),
    "POINT:FRAMES in a byte record": (  # 450 = 0x01c2: the byte reads -62 signed
        lambda b, lay: b.__setitem__(_param(lay, "POINT", "FRAMES").type_pos, 1), "trial",
        "POINT:FRAMES (194) disagrees with the header's 450 frames; used the header's"),
    "POINT:FRAMES a negative float": (
        lambda b, lay: (b.__setitem__(_param(lay, "POINT", "FRAMES").type_pos, 4),
                        struct.pack_into("<f", b, _param(lay, "POINT", "FRAMES").data_pos,
                                         -104.0)),
        "trial", None),
    "record pointing backwards": (
        _rec16(lambda lay: lay.records[5].offset_pos, -784, signed=True), "C3DError",
        "points backwards (offset -784)"),
    "record with 200 dimensions": (
        lambda b, lay: b.__setitem__(_param(lay, "POINT", "LABELS").ndim_pos, 200), "C3DError",
        "parameter LABELS claims about 10^347 bytes of data (dimensions [4, 48, 82, 70, 84, 49, "
        "... 200 dimensions]), past the next record"),
    "record with absurd dimensions": (
        lambda b, lay: b.__setitem__(_param(lay, "POINT", "LABELS").ndim_pos + 1, 255), "C3DError",
        "parameter LABELS claims 12240 bytes of data (dimensions [255, 48])"),
    "record of unknown type": (
        lambda b, lay: b.__setitem__(_param(lay, "POINT", "LABELS").type_pos, 3), "C3DError",
        "parameter LABELS has unknown type 3"),
    "unknown processor": (lambda b, lay: b.__setitem__(lay.pstart + 3, 99), "C3DError",
                          "unknown processor type 99"),
    "not a C3D key": (lambda b, lay: b.__setitem__(1, 0x51), "C3DError",
                      "not a C3D file (byte 2 is 0x51, expected 0x50)"),
}


@pytest.mark.parametrize("case", sorted(TARGETED))
def test_each_inconsistency_is_named(case):
    edit, expected, text = TARGETED[case]
    data = _patched(edit)
    o = run_one(data)
    assert o.result == expected, (o.result, o.detail)
    assert within_limits(o, len(data))
    if expected == "C3DError":
        assert text in o.detail, o.detail
    else:
        t = mocapinterp.c3d.read("x", _buf=data)
        if text is None:  # read as if the record were not there
            assert t.points.shape[0] == 450
        else:
            assert any(text in w for w in t.warnings), t.warnings
        if case.startswith("analog"):  # recovered exactly
            s = mocapinterp.read(mocapinterp.sample_path())
            assert np.array_equal(t.points, s.points, equal_nan=True)
            assert np.array_equal(t.analog, s.analog) and t.analog_rate == s.analog_rate


def _long_empty(n_frames: float) -> bytes:
    """A file with no points and no analog whose POINT:LONG_FRAMES is ``n_frames``."""
    import tempfile

    from mocapinterp.c3d._params import Parameter, serialize_parameters

    t = mocapinterp.Trial(np.zeros((10, 0, 3)), np.zeros((10, 0)), [], rate=100.0)
    with tempfile.TemporaryDirectory() as d:
        mocapinterp.write(t, Path(d) / "z.c3d")
        data = (Path(d) / "z.c3d").read_bytes()
    tree = mocapinterp.c3d.read("z", _buf=data).parameters.copy()
    tree.set("POINT", Parameter.from_numbers("LONG_FRAMES", np.float32(n_frames), 4))
    params = serialize_parameters(tree, "intel", 84)
    head = bytearray(data[:512])
    struct.pack_into("<H", head, 16, 2 + len(params) // 512)
    return bytes(head) + params


@pytest.mark.parametrize("n, outcome", [(70000.0, "C3DError"), (1e30, "C3DError"),
                                        (float("inf"), "trial"), (-5.0, "trial")])
def test_a_long_count_with_nothing_per_frame_is_not_believed(n, outcome):
    o = run_one(_long_empty(n))
    assert o.result == outcome, (o.result, o.detail)
    assert within_limits(o, 1024)
    if outcome == "C3DError":
        assert "POINT:LONG_FRAMES declares" in o.detail and "holds no data" in o.detail
    else:  # not a usable count: the header's 10 frames stand
        assert mocapinterp.c3d.read("x", _buf=_long_empty(n)).n_frames == 10


# ------------------------------------------ regressions: what the fuzzer found
def test_every_cut_inside_the_parameter_section():
    """Found: a record whose pointer ran past a cut file raised IndexError/ValueError."""
    data = mocapinterp.sample_path().read_bytes()
    outcomes = {run_one(data[:cut]).result for cut in range(512, 5121, 11)}
    assert outcomes <= {"trial", "C3DError"}, outcomes


def test_a_group_with_the_impossible_id_minus_128():
    """Found: group id -128 was accepted, and the writer then failed on int8 overflow."""
    def edit(b, lay):
        point = next(r for r in lay.records if r.group and r.name == "POINT")
        b[point.pos + 1] = 0x80

    data = _patched(edit)
    t = mocapinterp.c3d.read("x", _buf=data)
    assert "group POINT has the impossible id -128; gave it id 1" in t.warnings
    assert t.labels[23] == "PV2" and t.points.shape == (450, 26, 3)
    from mocapinterp.c3d._writer import encode

    back = mocapinterp.c3d.read("y", _buf=b"".join(bytes(c) for c in encode(t)))
    assert back.labels == t.labels and np.array_equal(back.missing, t.missing)


def test_a_dec_parameter_holding_the_reserved_operand(tmp_path):
    """Found: a DEC float parameter that decodes to NaN made the writer raise OverflowError
    (a traceback from ``mocapinterp fill``); now it is a one-line refusal."""
    from mocapinterp.cli import main

    src = tmp_path / "dec.c3d"
    mocapinterp.write(mocapinterp.read(mocapinterp.sample_path()), src, processor="dec")
    raw = bytearray(src.read_bytes())
    lay = describe(bytes(raw))
    gen = next(r for r in lay.records if r.name == "GEN_SCALE" and r.owner == "ANALOG")
    struct.pack_into("<HH", raw, gen.data_pos, 0x8000, 0)  # sign 1, exponent 0
    src.write_bytes(bytes(raw))
    t = mocapinterp.read(src)
    assert np.isnan(t.parameters.get("ANALOG", "GEN_SCALE").scalar())
    with pytest.raises(C3DError, match="not representable as a DEC"):
        mocapinterp.write(t, tmp_path / "out.c3d")
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(["fill", str(src), "-o", str(tmp_path / "out.c3d")])
    assert code == 2 and err.getvalue().count("\n") == 1
    assert err.getvalue().startswith(f"error: {tmp_path / 'out.c3d'}: cannot write: ")
    assert not (tmp_path / "out.c3d").exists()


def _tiny_records_file(n_records: int) -> bytes:
    """A valid-looking file whose parameter section is ``n_records`` tiny byte parameters."""
    recs = bytearray(bytes([5, 0xFF]) + b"POINT" + struct.pack("<h", 3) + b"\x00")
    for k in range(n_records):
        name = f"P{k:06d}".encode()
        body = bytes([1, 0, 7, 0])  # type 1 (byte), no dimensions, value 7, no description
        recs += bytes([len(name), 1]) + name + struct.pack("<h", 2 + len(body)) + body
    section = bytes([1, 0x50, 255, 84]) + bytes(recs)
    section += b"\x00" * (-len(section) % 512)
    head = bytearray(512)
    head[0], head[1] = 2, 0x50
    struct.pack_into("<HHHHH", head, 2, 0, 0, 1, 10, 0)
    struct.pack_into("<f", head, 12, -1.0)
    struct.pack_into("<H", head, 16, 2 + len(section) // 512)
    struct.pack_into("<f", head, 20, 100.0)
    return bytes(head) + section + b"\x00" * 512


def test_a_huge_parameter_section_of_tiny_records_is_bounded():
    """Found by a targeted probe: 300,000 nine-byte records (a 4.5 MB file) took 20 s and
    130 MB; records are now followed to at most 255 blocks, the most a section can hold."""
    data = _tiny_records_file(300_000)
    t0 = time.perf_counter()
    t = mocapinterp.c3d.read("x", _buf=data)
    assert time.perf_counter() - t0 < TIME_LIMIT_S  # measured without tracemalloc
    assert t.points.shape == (10, 0, 3)
    assert len(t.parameters["POINT"].params) == 8704  # what fits in 255 blocks
    assert any("continue past 255 blocks" in w for w in t.warnings)
    o = run_one(data)
    assert o.result == "trial" and o.peak_bytes <= MEM_LIMIT_BYTES + len(data)
