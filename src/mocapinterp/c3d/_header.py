"""The 512-byte C3D header (block 1).

Word numbers below are 1-based 16-bit words, as in the C3D documentation:
1 parameter block (low byte) and key 0x50; 2 points; 3 analog samples per
frame (all channels); 4 first frame; 5 last frame; 6 max interpolation gap;
7-8 scale (float); 9 data start block; 10 analog samples per frame per channel;
11-12 frame rate (float); 148 label/range key 12345; 149 label/range block;
150 event label key 12345; 151 number of events; 153-188 event times; 189-197
event display flags; 199-234 event labels (4 characters each).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._numbers import decode_floats, encode_floats, int_dtype, uint_dtype

__all__ = ["Header", "parse_header", "build_header"]


@dataclass
class Header:
    """Decoded header fields."""

    param_block: int
    key: int
    n_points: int
    analog_per_frame: int
    first_frame: int
    last_frame: int
    max_gap: int
    scale: float
    data_start: int
    analog_ratio: int
    rate: float
    events: dict = field(default_factory=dict)


def parse_header(buf: bytes, processor: str) -> Header:
    """Decode the header of ``buf`` (the whole file or its first 512 bytes)."""
    u16 = np.frombuffer(buf, uint_dtype(processor), 256, 0).astype(np.int64)
    i16 = np.frombuffer(buf, int_dtype(processor), 256, 0).astype(np.int64)
    f = decode_floats(bytes(buf[:512]), processor)  # float view of all 128 pairs
    scale = float(f[3])   # words 7-8 = bytes 12..15 = float index 3
    rate = float(f[5])    # words 11-12 = bytes 20..23
    events: dict = {}
    if u16[149] == 12345:
        n_ev = int(u16[150])
        if 0 < n_ev <= 18:
            times = decode_floats(bytes(buf[304:304 + 72]), processor)[:n_ev]
            flags = bytes(buf[376:376 + 18])[:n_ev]
            labels = [bytes(buf[396 + 4 * k:400 + 4 * k]).decode("latin-1").rstrip(" \x00")
                      for k in range(n_ev)]
            events = {"times": [float(t) for t in times], "flags": list(flags), "labels": labels,
                      "key": int(u16[149])}
    return Header(
        param_block=int(buf[0]), key=int(buf[1]), n_points=int(u16[1]),
        analog_per_frame=int(u16[2]), first_frame=int(u16[3]), last_frame=int(u16[4]),
        max_gap=int(i16[5]), scale=scale, data_start=int(u16[8]), analog_ratio=int(u16[9]),
        rate=rate, events=events,
    )


def build_header(h: Header, processor: str) -> bytes:
    """Encode a header (512 bytes)."""
    words = np.zeros(256, dtype=np.int64)
    words[1] = h.n_points
    words[2] = h.analog_per_frame
    words[3] = h.first_frame
    words[4] = h.last_frame
    words[5] = h.max_gap
    words[8] = h.data_start
    words[9] = h.analog_ratio
    words[149] = 12345 if h.events else 0
    words[150] = len(h.events.get("times", [])) if h.events else 0
    out = bytearray(np.clip(words, 0, 65535).astype(uint_dtype(processor)).tobytes())
    out[0] = h.param_block
    out[1] = 0x50
    out[12:16] = encode_floats(np.array([h.scale]), processor)
    out[20:24] = encode_floats(np.array([h.rate]), processor)
    if h.events:
        n = len(h.events["times"])
        times = np.zeros(18, dtype=np.float32)
        times[:n] = h.events["times"]
        out[304:376] = encode_floats(times, processor)
        flags = bytes(h.events.get("flags", [0] * n))[:18].ljust(18, b"\x00")
        out[376:394] = flags
        labels = b"".join(s.encode("latin-1", "replace")[:4].ljust(4, b" ")
                          for s in h.events.get("labels", []))
        out[396:396 + len(labels)] = labels
    return bytes(out)
