"""The C3D parameter section: groups of typed, multi-dimensional parameters.

Layout of one record (after the 4-byte section header)::

    int8   name length (negative: locked)
    int8   id (negative: a group; positive: a parameter of group -id)
    char   name[length]
    int16  offset from this field to the next record (0: last record)
    group:      uint8 description length, description
    parameter:  int8 type (-1 char, 1 byte, 2 int16, 4 float),
                uint8 number of dimensions, uint8 dims[n], data,
                uint8 description length, description

Values are kept in file order (the first dimension varies fastest, as in
Fortran). Character parameters are kept as lists of strings, one per column
of the first dimension, right-stripped of blanks and NULs.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from ._numbers import decode_floats, encode_floats, int_dtype

__all__ = ["Group", "Parameter", "ParameterTree", "parse_parameters", "serialize_parameters"]

TYPE_SIZE = {-1: 1, 1: 1, 2: 2, 4: 4}
# A character parameter whose first dimension is 0 holds no bytes, but its other
# dimensions still count strings: more than this many is taken as corruption.
_MAX_EMPTY_STRINGS = 65535
_MAX_BLOCKS = 255
_MAX_REPEATED = 10  # warnings about repeated parameters, then one summary line


def _s8(b: int) -> int:
    """A byte as a signed 8-bit integer."""
    return b - 256 if b > 127 else b


def text_bytes(s: str, limit: int | None = None, latin1: bool = False) -> bytes:
    """A string's bytes in a parameter section: UTF-8 (what ezc3d reads), or, for a
    file whose text was Latin-1 (``latin1``: :attr:`ParameterTree.latin1`), Latin-1
    where it can be, so that such a file's bytes come back as they were; never a
    ``?`` in place of a character. ``limit`` cuts it to that many bytes, on a
    character.

    Examples
    --------
    >>> text_bytes("LASI"), text_bytes("Größe"), text_bytes("Größe", latin1=True)
    (b'LASI', b'Gr\\xc3\\xb6\\xc3\\x9fe', b'Gr\\xf6\\xdfe')
    >>> text_bytes("标记", latin1=True), text_bytes("标记", limit=4)
    (b'\\xe6\\xa0\\x87\\xe8\\xae\\xb0', b'\\xe6\\xa0\\x87')
    """
    if latin1:
        try:
            b = s.encode("latin-1")
            return b if limit is None else b[:limit]
        except UnicodeEncodeError:
            pass
    b = s.encode("utf-8")
    if limit is not None and len(b) > limit:
        return b[:limit].decode("utf-8", "ignore").encode("utf-8")
    return b


def bytes_text(b: bytes) -> str:
    """The string of a parameter's bytes: UTF-8 when they are valid UTF-8 with some
    non-ASCII byte (as :func:`text_bytes` and ezc3d write them), else Latin-1, which
    decodes any byte.

    Examples
    --------
    >>> bytes_text(b"LASI"), bytes_text(b"Gr\\xf6\\xdfe"), bytes_text("标记".encode())
    ('LASI', 'Größe', '标记')
    """
    if b.isascii():
        return b.decode("ascii")
    try:
        return b.decode("utf-8")
    except UnicodeDecodeError:
        return b.decode("latin-1")


@dataclass
class Parameter:
    """One parameter.

    Attributes
    ----------
    name : str
    type : int
        -1 char, 1 byte, 2 16-bit integer, 4 float.
    dims : tuple of int
        Dimensions as stored (for char: the first is the string length).
    value : ndarray or list of str
        Numeric: flat array in file order (int8, int16 or float32 values).
        Char: a list of strings (one per string of length ``dims[0]``).
    description : str
    locked : bool

    Examples
    --------
    >>> rate = Parameter.from_numbers("RATE", [50.0])
    >>> rate.type, rate.dims, rate.scalar()
    (4, (1,), 50.0)
    >>> labels = Parameter.from_strings("LABELS", ["PV1", "PV2", "LFT1"])
    >>> labels.type, labels.dims, labels.strings
    (-1, (4, 3), ['PV1', 'PV2', 'LFT1'])
    """

    name: str
    type: int
    dims: tuple[int, ...]
    value: object
    description: str = ""
    locked: bool = False

    # ---------------------------------------------------------------- access
    @property
    def strings(self) -> list[str]:
        """The value as a list of strings (numeric values are formatted)."""
        if self.type == -1:
            return list(self.value)
        return [str(v) for v in np.asarray(self.value).ravel()]

    @property
    def array(self) -> np.ndarray:
        """Numeric value as an array shaped like ``dims`` (Fortran order)."""
        if self.type == -1:
            raise TypeError(f"{self.name} is a character parameter")
        a = np.asarray(self.value)
        if len(self.dims) == 0:
            return a.reshape(())
        return a.reshape(self.dims, order="F")

    def scalar(self, default: float | None = None) -> float | None:
        """First numeric element (or ``default`` when empty or char)."""
        if self.type == -1:
            return default
        a = np.asarray(self.value).ravel()
        return float(a[0]) if a.size else default

    def equals(self, other: Parameter) -> bool:
        """Same type, dims, value, description and lock."""
        if (self.type, tuple(self.dims), self.description, self.locked) != (
            other.type, tuple(other.dims), other.description, other.locked):
            return False
        if self.type == -1:
            return list(self.value) == list(other.value)
        a, b = np.asarray(self.value), np.asarray(other.value)
        return a.shape == b.shape and bool(np.array_equal(a, b, equal_nan=True))

    # ------------------------------------------------------------ factories
    @classmethod
    def from_strings(cls, name: str, strings: list[str], description: str = "") -> Parameter:
        """A character parameter holding ``strings`` (padded to the longest)."""
        strings = [str(s) for s in strings]
        width = max([len(text_bytes(s)) for s in strings] + [1])
        if len(strings) == 1:
            dims: tuple[int, ...] = (width,)
        else:
            dims = (width, len(strings))
        return cls(name, -1, dims, strings, description)

    @classmethod
    def from_numbers(cls, name: str, values: object, type: int = 4, description: str = ""
                     ) -> Parameter:
        """A numeric parameter (``type`` 2 for int16, 4 for float, 1 for byte)."""
        dt = {1: np.int8, 2: np.int16, 4: np.float32}[type]
        a = np.asarray(values)
        dims = a.shape if a.ndim else ()
        flat = a.ravel(order="F").astype(dt)
        return cls(name, type, tuple(int(d) for d in dims), flat, description)


@dataclass
class Group:
    """A parameter group: a name, an id, a description and its parameters.

    Parameter names are looked up case-insensitively.

    Examples
    --------
    >>> import mocapinterp
    >>> point = mocapinterp.read(mocapinterp.sample_path()).parameters["POINT"]
    >>> point.id, point.description, point["used"].scalar(), point.get("NOPE")
    (1, '3-D point parameters', 26.0, None)
    """

    name: str
    id: int
    description: str = ""
    locked: bool = False
    params: dict[str, Parameter] = field(default_factory=dict)

    def __getitem__(self, name: str) -> Parameter:
        return self.params[name.upper()]

    def __contains__(self, name: str) -> bool:
        return name.upper() in self.params

    def get(self, name: str) -> Parameter | None:
        return self.params.get(name.upper())

    def set(self, param: Parameter) -> None:
        """Add or replace a parameter (keeps its place when replacing)."""
        key = param.name.upper()
        old = self.params.get(key)
        if old is not None:
            param.locked = param.locked or old.locked
            if not param.description:
                param.description = old.description
        self.params[key] = param

    def remove(self, name: str) -> None:
        self.params.pop(name.upper(), None)


class ParameterTree:
    """All groups of a file, by upper-case name, in file order.

    Examples
    --------
    >>> tree = ParameterTree()
    >>> tree.set("POINT", Parameter.from_numbers("RATE", [50.0]))
    >>> tree["POINT"]["RATE"].scalar()
    50.0
    """

    def __init__(self) -> None:
        self.groups: dict[str, Group] = {}
        #: True when read from a file whose text is Latin-1 (bytes that are not UTF-8):
        #: its text is written back as Latin-1 (see :func:`text_bytes`)
        self.latin1 = False

    def __getitem__(self, name: str) -> Group:
        return self.groups[name.upper()]

    def __contains__(self, name: str) -> bool:
        return name.upper() in self.groups

    def __iter__(self) -> Iterator[Group]:
        return iter(self.groups.values())

    def __len__(self) -> int:
        return len(self.groups)

    def group(self, name: str, description: str = "") -> Group:
        """The group called ``name``, created (with a fresh id) when absent."""
        key = name.upper()
        if key not in self.groups:
            used = {g.id for g in self.groups.values()}
            gid = next((i for i in range(1, 128) if i not in used), None)
            if gid is None:
                raise ValueError(f"cannot add group {key}: all 127 group ids are taken")
            self.groups[key] = Group(key, gid, description)
        return self.groups[key]

    def get(self, group: str, name: str) -> Parameter | None:
        """``tree[group][name]`` or None."""
        g = self.groups.get(group.upper())
        return None if g is None else g.get(name)

    def set(self, group: str, param: Parameter) -> None:
        """Add or replace ``param`` in ``group`` (created if needed)."""
        self.group(group).set(param)

    def copy(self) -> ParameterTree:
        """A deep copy."""
        new = ParameterTree()
        new.latin1 = self.latin1
        for g in self.groups.values():
            ng = Group(g.name, g.id, g.description, g.locked)
            for p in g.params.values():
                v = list(p.value) if p.type == -1 else np.array(p.value, copy=True)
                ng.params[p.name.upper()] = Parameter(p.name, p.type, tuple(p.dims), v,
                                                      p.description, p.locked)
            new.groups[g.name.upper()] = ng
        return new

    def strings(self, group: str, name: str, continuations: bool = True) -> list[str] | None:
        """A character parameter's strings, with its ``NAME2``, ``NAME3``...

        continuations appended (the C3D way to hold more than 255 labels).
        """
        p = self.get(group, name)
        if p is None:
            return None
        out = p.strings
        k = 2
        while continuations and (q := self.get(group, f"{name}{k}")) is not None:
            out = out + q.strings
            k += 1
        return out

    def entries(self, group: str, name: str) -> list[str] | np.ndarray | None:
        """A parameter's values with its ``NAME2``, ``NAME3`` ... continuations (the
        C3D way past 255 entries): strings for a character parameter, else one flat
        array of the stored type; None when it is absent.

        Examples
        --------
        >>> tree = ParameterTree()
        >>> tree.set("ANALOG", Parameter.from_numbers("SCALE", [1.0, 2.0]))
        >>> tree.set("ANALOG", Parameter.from_numbers("SCALE2", [3.0]))
        >>> tree.entries("ANALOG", "SCALE").tolist(), tree.entries("ANALOG", "OFFSET")
        ([1.0, 2.0, 3.0], None)
        """
        p = self.get(group, name)
        if p is None:
            return None
        if p.type == -1:
            return self.strings(group, name)
        vals = [np.asarray(p.value).ravel()]
        k = 2
        while (q := self.get(group, f"{name}{k}")) is not None and q.type != -1:
            vals.append(np.asarray(q.value).ravel())
            k += 1
        return np.concatenate(vals)

    def equals(self, other: ParameterTree) -> bool:
        """Same groups and parameters (names, types, values)."""
        return not self.differences(other)

    def differences(self, other: ParameterTree) -> list[str]:
        """Human-readable list of what differs."""
        out = []
        for key in sorted(set(self.groups) | set(other.groups)):
            a, b = self.groups.get(key), other.groups.get(key)
            if a is None or b is None:
                out.append(f"group {key} only in {'second' if a is None else 'first'}")
                continue
            for pk in sorted(set(a.params) | set(b.params)):
                pa, pb = a.params.get(pk), b.params.get(pk)
                if pa is None or pb is None:
                    out.append(f"{key}:{pk} only in {'second' if pa is None else 'first'}")
                elif not pa.equals(pb):
                    out.append(f"{key}:{pk} differs")
        return out


# --------------------------------------------------------------------- parsing
class ParameterSectionError(ValueError):
    """Raised (with a reason) when the section cannot be parsed at all."""


def parse_parameters(buf: bytes, start: int, processor: str, *, limit: int | None = None,
                     warnings: list[str] | None = None) -> ParameterTree:
    """Parse the parameter section starting at byte ``start`` of ``buf``.

    Parameters
    ----------
    buf : bytes
        The whole file.
    start : int
        Byte offset of the section (its 4-byte header).
    processor : str
        Number encoding.
    limit : int, optional
        Byte offset the section should end at (its declared size); records that
        run past it are read (with a warning) as long as they stay in the file.
    warnings : list, optional
        Receives what had to be assumed.

    Raises
    ------
    ParameterSectionError
        When no consistent record can be read.
    """
    warn = warnings if warnings is not None else []
    end_file = len(buf)
    limit = end_file if limit is None else min(limit, end_file)
    # The section's size is a byte in its header: at most 255 blocks. Records are
    # followed past the declared count (some writers get it wrong) but not past
    # that, which bounds the work to ~130 kB of records whatever the file claims.
    cap = start + _MAX_BLOCKS * 512
    capped = limit > cap
    limit = min(limit, cap)
    i16 = int_dtype(processor)
    tree = ParameterTree()
    pending: list[tuple[int, Parameter]] = []
    by_id: dict[int, Group] = {}
    pos = start + 4
    overflow_noted = False
    seen: set[int] = set()
    impossible: list[Group] = []
    while True:
        if pos + 2 > end_file:
            if pos < limit:
                raise ParameterSectionError("parameter section is truncated")
            break
        nlen = _s8(buf[pos])
        if nlen == 0:
            break
        locked = nlen < 0
        nlen = abs(nlen)
        gid = _s8(buf[pos + 1])
        if gid == 0:
            raise ParameterSectionError(f"record at byte {pos} has id 0")
        name_end = pos + 2 + nlen
        if name_end + 2 > end_file:
            raise ParameterSectionError(f"record at byte {pos} runs past the end of the file")
        raw_name = bytes(buf[pos + 2:name_end])
        name = raw_name.decode("latin-1").strip().upper()
        if not name or any(c < 0x20 or c > 0x7E for c in raw_name):
            raise ParameterSectionError(f"record at byte {pos} has an unreadable name {raw_name!r}")
        off_pos = name_end
        offset = int(np.frombuffer(buf, i16, 1, off_pos)[0])
        nxt = off_pos + offset if offset > 0 else None
        if offset < 0:
            raise ParameterSectionError(f"record {name} points backwards (offset {offset})")
        # The record's own end: the next record when the pointer says so, else the file.
        bound = min(nxt, end_file) if nxt is not None else end_file
        body = off_pos + 2
        if gid < 0:
            if body + 1 > bound:
                raise ParameterSectionError(f"group {name} runs past its record")
            desc = _description(buf, body, bound, f"group {name}", warn, tree)
            g = Group(name, -gid, desc, locked)
            if name in tree.groups:
                warn.append(f"group {name} appears twice; kept the first")
            elif -gid in by_id:
                warn.append(f"groups {by_id[-gid].name} and {name} share id {-gid}; kept the first")
            elif gid == -128:
                # No parameter can belong to id 128 (ids are signed bytes): a corrupt id.
                impossible.append(g)
            else:
                tree.groups[name] = g
                by_id[-gid] = g
            rec_end = body
        else:
            if body + 2 > bound:
                raise ParameterSectionError(f"parameter {name} runs past its record")
            ptype = _s8(buf[body])
            if ptype not in TYPE_SIZE:
                raise ParameterSectionError(f"parameter {name} has unknown type {ptype}")
            ndim = buf[body + 1]
            if body + 2 + ndim > bound:
                raise ParameterSectionError(f"parameter {name} runs past its record")
            dims = tuple(int(d) for d in buf[body + 2:body + 2 + ndim])
            count = math.prod(dims)  # exact: numpy's product would wrap at 2**63
            dstart = body + 2 + ndim
            dend = dstart + count * TYPE_SIZE[ptype]
            if dend > bound:
                where = "the next record" if nxt is not None and nxt <= end_file else "the file"
                raise ParameterSectionError(
                    f"parameter {name} claims {_count_text(count * TYPE_SIZE[ptype])} bytes of "
                    f"data (dimensions {_dims_text(dims)}), past {where}")
            if ptype == -1 and count == 0 and math.prod(dims[1:]) > _MAX_EMPTY_STRINGS:
                raise ParameterSectionError(
                    f"parameter {name} has dimensions {_dims_text(dims)}: "
                    f"{_count_text(math.prod(dims[1:]))} strings of length 0")
            value = _decode_value(buf[dstart:dend], ptype, dims, processor)
            if ptype == -1 and not tree.latin1:
                tree.latin1 = _latin1(bytes(buf[dstart:dend]))
            desc = _description(buf, dend, bound, f"parameter {name}", warn, tree)
            rec_end = dend
            pending.append((gid, Parameter(name, ptype, dims, value, desc, locked)))
        if rec_end > limit and not overflow_noted:
            warn.append(f"parameter record {name} extends past the declared parameter section")
            overflow_noted = True
        if nxt is None:
            break
        if nxt in seen:
            raise ParameterSectionError(f"parameter records loop back to byte {nxt}")
        seen.add(pos)
        pos = nxt
        if pos >= limit:
            # Records start inside the declared section; what follows is data.
            if capped and pos + 2 <= end_file and buf[pos] != 0:
                warn.append(f"parameter records continue past {_MAX_BLOCKS} blocks, the most "
                            "a parameter section can hold; read no further")
            break
    orphans = sorted({gid for gid, _ in pending if gid not in by_id})
    for g in impossible:
        if g.name in tree.groups:
            continue
        # One corrupt group id and one set of parameters without a group: they belong.
        free = orphans[0] if len(impossible) == 1 and len(orphans) == 1 else \
            next((i for i in range(1, 128) if i not in by_id), None)
        if free is None:
            warn.append(f"group {g.name} has the impossible id -128; dropped it")
            continue
        warn.append(f"group {g.name} has the impossible id -128; gave it id {free}")
        g.id = free
        tree.groups[g.name] = g
        by_id[free] = g
    twice: list[str] = []
    for gid, p in pending:
        g = by_id.get(gid)
        if g is None:
            gname = f"GROUP{gid}"
            warn.append(f"parameter {p.name} belongs to undeclared group id {gid}; kept as {gname}")
            g = Group(gname, gid)
            tree.groups[gname] = g
            by_id[gid] = g
        if p.name in g.params:
            twice.append(f"{g.name}:{p.name}")
            continue
        g.params[p.name] = p
    for name in twice[:_MAX_REPEATED]:
        warn.append(f"parameter {name} appears twice; kept the first")
    if len(twice) > _MAX_REPEATED:
        warn.append(f"... and {len(twice) - _MAX_REPEATED} more parameters appear twice; "
                    "kept the first of each")
    return tree


def _dims_text(dims: tuple[int, ...]) -> str:
    """``[4, 32]``; a long list (a corrupt dimension count) is cut to its start."""
    if len(dims) <= 8:
        return str(list(dims))
    return f"[{', '.join(str(d) for d in dims[:6])}, ... {len(dims)} dimensions]"


def _count_text(n: int) -> str:
    """An exact count, or its order of magnitude when it is absurdly large."""
    return str(n) if n < 10**15 else f"about 10^{len(str(n)) - 1}"


def _description(buf: bytes, at: int, bound: int, what: str, warn: list[str],
                 tree: ParameterTree | None = None) -> str:
    """The description (length byte, then text) at ``at``, cut at ``bound``."""
    if at >= bound:
        warn.append(f"{what} has no description byte; read it as empty")
        return ""
    dlen = buf[at]
    end = at + 1 + dlen
    if end > bound:
        warn.append(f"{what}: description runs into the next record; cut it short")
        end = bound
    raw = bytes(buf[at + 1:end])
    if tree is not None and not tree.latin1:
        tree.latin1 = _latin1(raw)
    return bytes_text(raw).rstrip(" \x00")


def _latin1(b: bytes) -> bool:
    """Whether text bytes are Latin-1: not ASCII, and not UTF-8."""
    if b.isascii():
        return False
    try:
        b.decode("utf-8")
    except UnicodeDecodeError:
        return True
    return False


def _decode_value(data: bytes, ptype: int, dims: tuple[int, ...], processor: str) -> object:
    if ptype == -1:
        if not dims:
            return [bytes_text(bytes(data)).rstrip(" \x00")]
        width = dims[0]
        n = math.prod(dims[1:])
        raw = bytes(data)
        if width == 0:
            return [""] * n
        return [bytes_text(raw[k * width:(k + 1) * width]).rstrip(" \x00")
                for k in range(n)]
    if ptype == 1:
        return np.frombuffer(data, np.int8).copy()
    if ptype == 2:
        return np.frombuffer(data, int_dtype(processor)).astype(np.int16)
    return decode_floats(bytes(data), processor).copy()


# ----------------------------------------------------------------- serialising
def _encode_value(p: Parameter, processor: str, latin1: bool = False
                  ) -> tuple[tuple[int, ...], bytes]:
    if p.type == -1:
        strings = list(p.value)
        dims = tuple(p.dims)
        width = dims[0] if dims else max([len(s) for s in strings] + [0])
        enc = [text_bytes(s, latin1=latin1) for s in strings]
        if any(len(e) > width for e in enc):
            width = max(len(e) for e in enc)
        n = len(strings)
        if len(dims) <= 1:
            if n > 1:
                dims = (width, n)
            else:
                dims = (width,) if dims else ()
        else:
            rest = tuple(dims[1:])
            dims = (width,) + (rest if int(np.prod(rest)) == n else (n,))
        if any(d > 255 for d in dims):
            raise ValueError(f"parameter {p.name}: a dimension exceeds 255 ({dims})")
        data = b"".join(e.ljust(width, b" ") for e in enc) if dims else (enc[0] if enc else b"")
        return dims, data
    a = np.asarray(p.value).ravel()
    dims = tuple(p.dims)
    expected = int(np.prod(dims)) if dims else 1
    if a.size != expected:
        dims = (a.size,) if a.size != 1 or dims else ()
    if any(d > 255 for d in dims):
        raise ValueError(f"parameter {p.name}: a dimension exceeds 255 ({dims})")
    if p.type == 1:
        return dims, a.astype(np.int8).tobytes()
    if p.type == 2:
        return dims, a.astype(np.int16).astype(int_dtype(processor)).tobytes()
    return dims, encode_floats(a.astype(np.float32), processor)


def serialize_parameters(tree: ParameterTree, processor: str, processor_code: int) -> bytes:
    """The parameter section, padded to whole 512-byte blocks.

    The 4-byte header carries the block count and the processor code.
    """
    i16 = int_dtype(processor)
    records: list[bytes] = []
    for g in tree:
        name = g.name.encode("ascii", "replace")[:127]
        desc = text_bytes(g.description, 255, tree.latin1)
        nl = -len(name) if g.locked else len(name)
        body = bytes([len(desc)]) + desc
        records.append(np.int8(nl).tobytes() + np.int8(-g.id).tobytes() + name
                       + np.array([2 + len(body)], i16).tobytes() + body)
        for p in g.params.values():
            pname = p.name.encode("ascii", "replace")[:127]
            pdesc = text_bytes(p.description, 255, tree.latin1)
            dims, data = _encode_value(p, processor, tree.latin1)
            body = (np.int8(p.type).tobytes() + bytes([len(dims)]) + bytes(dims) + data
                    + bytes([len(pdesc)]) + pdesc)
            if 2 + len(body) > 32767:
                raise ValueError(f"parameter {g.name}:{p.name} is too large for one record")
            nl = -len(pname) if p.locked else len(pname)
            records.append(np.int8(nl).tobytes() + np.int8(g.id).tobytes() + pname
                           + np.array([2 + len(body)], i16).tobytes() + body)
    if records:
        # The last record's offset is 0: nothing follows.
        last = bytearray(records[-1])
        nlen = abs(_s8(last[0]))
        last[2 + nlen:4 + nlen] = np.array([0], i16).tobytes()
        records[-1] = bytes(last)
    payload = b"".join(records)
    total = 4 + len(payload)
    n_blocks = max(1, -(-total // 512))
    if n_blocks > 255:
        raise ValueError("parameter section exceeds 255 blocks")
    head = bytes([1, 0x50, n_blocks, processor_code])
    return (head + payload).ljust(n_blocks * 512, b"\x00")
