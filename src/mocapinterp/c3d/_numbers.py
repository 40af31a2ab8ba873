"""Number encodings of the three C3D processor types, vectorised.

- ``intel``: little-endian 16-bit integers, IEEE-754 little-endian floats.
- ``dec``: little-endian 16-bit integers, VAX F-floats: two little-endian 16-bit
  words, the first holding sign, exponent and the top of the mantissa. With the
  words swapped, the bit layout is IEEE's, with an exponent bias of 129 instead
  of 127, so the value is the IEEE reading divided by 4 (exact, both ways, for
  every value a VAX float can hold except the tiny ones that IEEE keeps as
  subnormals).
- ``mips``: big-endian 16-bit integers and IEEE-754 floats (SGI/MIPS).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "PROCESSOR_CODES",
    "PROCESSOR_NAMES",
    "decode_floats",
    "encode_floats",
    "int_dtype",
    "uint_dtype",
]

PROCESSOR_CODES = {84: "intel", 85: "dec", 86: "mips"}
PROCESSOR_NAMES = {v: k for k, v in PROCESSOR_CODES.items()}


class FloatRangeError(OverflowError, ValueError):
    """A value that a processor's 4-byte float cannot hold (a ValueError too)."""


def int_dtype(processor: str) -> np.dtype:
    """16-bit signed integer dtype of a processor."""
    return np.dtype(">i2" if processor == "mips" else "<i2")


def uint_dtype(processor: str) -> np.dtype:
    """16-bit unsigned integer dtype of a processor."""
    return np.dtype(">u2" if processor == "mips" else "<u2")


def float_dtype(processor: str) -> np.dtype:
    """The dtype to read 4-byte floats with before :func:`decode_floats`."""
    if processor == "mips":
        return np.dtype(">f4")
    if processor == "dec":
        return np.dtype("<u2")  # read as words, decoded below
    return np.dtype("<f4")


def decode_floats(raw: np.ndarray | bytes, processor: str) -> np.ndarray:
    """Decode 4-byte floats stored by ``processor`` into native float32.

    Parameters
    ----------
    raw : ndarray or bytes
        The stored bytes (any shape of uint8/bytes; length a multiple of 4).

    Examples
    --------
    >>> import numpy as np
    >>> x = np.array([1.5, -0.083333336, 0.0], dtype=np.float32)
    >>> bool(np.array_equal(decode_floats(encode_floats(x, "dec"), "dec"), x))
    True
    """
    buf = np.frombuffer(raw, dtype=np.uint8) if isinstance(raw, bytes | bytearray) else raw
    if processor == "intel":
        return buf.view("<f4").astype(np.float32, copy=False)
    if processor == "mips":
        return buf.view(">f4").astype(np.float32)
    words = buf.view("<u2").reshape(-1, 2).astype(np.uint32)
    bits = (words[:, 0] << 16) | words[:, 1]
    with np.errstate(invalid="ignore", over="ignore"):  # garbage bits may be signalling NaNs
        out = bits.view(np.float32) * np.float32(0.25)
    # VAX exponent 0 means 0 (sign 0) or a reserved operand (sign 1).
    exp0 = (bits & 0x7F800000) == 0
    if exp0.any():
        out[exp0] = np.where(bits[exp0] & 0x80000000, np.float32(np.nan), np.float32(0.0))
    return out


def decode_float_words(words: np.ndarray) -> np.ndarray:
    """Decode DEC floats already read as ``<u2`` words (last axis: 2 per float)."""
    w = words.astype(np.uint32)
    bits = (w[..., 0::2] << 16) | w[..., 1::2]
    with np.errstate(invalid="ignore", over="ignore"):
        out = bits.view(np.float32) * np.float32(0.25)
    exp0 = (bits & 0x7F800000) == 0
    if exp0.any():
        out[exp0] = np.where(bits[exp0] & 0x80000000, np.float32(np.nan), np.float32(0.0))
    return out


def encode_floats(values: np.ndarray, processor: str) -> bytes:
    """Encode values as 4-byte floats of ``processor``.

    Raises
    ------
    FloatRangeError
        (an ``OverflowError`` and a ``ValueError``) for a DEC file, when a value is
        beyond what a VAX float holds (about 1.7e38), or is NaN or infinite.
    """
    x = np.ascontiguousarray(values, dtype=np.float32)
    if processor == "intel":
        return x.astype("<f4", copy=False).tobytes()
    if processor == "mips":
        return x.astype(">f4").tobytes()
    with np.errstate(over="ignore", invalid="ignore"):
        y = x * np.float32(4.0)
    if not np.isfinite(y).all():
        raise FloatRangeError("a value is not representable as a DEC (VAX) float "
                              "(NaN, infinite, or beyond about 1.7e38)")
    bits = y.view(np.uint32)
    # a zero exponent is zero for a VAX only with the sign bit clear: -0.0 (and what
    # is still subnormal after the scaling) would be the reserved operand, which VAX
    # hardware traps on and readers decode as NaN or 1.7e38, so it is stored as +0.0
    bits = np.where(bits & np.uint32(0x7F800000), bits, np.uint32(0))
    words = np.empty(x.shape + (2,), dtype="<u2")
    words[..., 0] = bits >> 16
    words[..., 1] = bits & 0xFFFF
    return words.tobytes()
