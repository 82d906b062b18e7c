"""End-to-end protection of CAN payloads as data: checksum algorithms, where their fields lie,
and alive counters.

A message's protection is three things (docs/integration.md, "Counters and checksums"):

* a :class:`Field` for the checksum: any start bit, length (1..64 bits) and byte order, taken
  from its DBC signal;
* a :class:`Layout`: the payload bytes the checksum covers (all of them by default, or a range),
  less the checksum's own bits (a byte wholly inside the checksum is left out, a byte it shares
  with other signals is covered with the checksum's bits read as 0), and the counter's field;
* an algorithm, chosen by name from :func:`algorithms` with its options: a *factory*
  ``make(options, layout) -> checksum or None`` where ``options`` is the algorithm's
  :class:`~estimator.yamlfile.Section` (its keys other than ``name`` and ``bytes``) and
  ``checksum(frame_id, payload, layout) -> int`` gives the value the checksum field must hold.

Built-in algorithms (options in brackets):

``crc``  [``crc``, ``data_id``, ``data_id_bytes``, ``data_id_order``, ``data_id_position``]
    A CRC over the data ID (when there is one) and the covered bytes.  ``crc`` is a name from the
    CRC catalogue of the ``crccheck`` library (e.g. ``CRC-16/ARC``, ``CRC-8/SAE-J1850``; see
    :func:`crc_params`) or a mapping ``{width, poly, init, reflect_in, reflect_out, xorout}``.
    ``data_id`` is ``none`` (default), ``frame_id`` or an integer; it is ``data_id_bytes``
    (1, 2 or 4, default 2) bytes in ``data_id_order`` (``little``, the default, or ``big``),
    put at the ``start`` (default) or the ``end`` of the data.  A list of 16 integers instead is
    AUTOSAR profile 2's data ID list: one byte, chosen by the counter's value, at the end.
``crc8_j1850_id``
    ``crc`` with CRC-8/SAE-J1850 (poly 0x1D, init 0xFF, xorout 0xFF, check 0x4B) and the frame ID
    as a two-byte little-endian data ID at the start: the reference car's algorithm.
``e2e_p01``, ``e2e_p11``  [``data_id``, ``data_id_mode``]
    AUTOSAR E2E profiles 1 and 11 (classic CAN and CAN FD): CRC-8 with the SAE-J1850 polynomial
    0x1D, init 0x00, xorout 0x00, over the data ID then the covered bytes.  ``data_id_mode`` is
    ``both`` (default: low byte, high byte), ``low`` (low byte only), ``alt`` (profile 1 only:
    the low byte when the counter is even, the high byte when it is odd) or ``nibble`` (the low
    byte and a 0 byte; the data ID's bits 8..11 are sent in the high nibble of the byte after
    the checksum, and the CRC is computed with the expected nibble there, so a frame with
    another nibble fails).  Their counter counts 0..14 (``counter_modulo: 15``).
``e2e_p02``  [``data_id_list``]
    AUTOSAR E2E profile 2: CRC-8/AUTOSAR (poly 0x2F, init 0xFF, xorout 0xFF) over the covered
    bytes then ``data_id_list[counter]`` (16 bytes).
``e2e_p05``  [``data_id``]
    AUTOSAR E2E profile 5: CRC-16/AUTOSAR (CRC-16/IBM-3740: poly 0x1021, init 0xFFFF, xorout 0)
    over the covered bytes then the data ID, low byte first; the checksum is 16 bits, little
    endian, usually bytes 0-1 with an 8-bit counter in byte 2.
``xor8``
    XOR of the covered bytes (simple legacy ECUs).
``none``
    No check (any checksum signal).

Third parties add an algorithm without editing this package: a distribution declares an entry
point in the group :data:`ENTRY_POINT_GROUP` whose name is the algorithm's name and whose object
is such a factory; :func:`algorithms` finds it (a built-in name cannot be replaced).

Alive counters wrap modulo ``counter_modulo`` (default ``2**bits``); a receiver accepts a step
of 1..``max_delta`` (a window that lets ``max_delta - 1`` lost frames in a row pass) and rejects
a repeat or any other step (backwards, or a longer jump): :func:`counter_ok`.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from importlib.metadata import EntryPoint, entry_points

from crccheck import crc as _catalogue

from estimator.errors import ConfigError
from estimator.yamlfile import Section

ENTRY_POINT_GROUP = "vse4wid.checksums"
"""Entry point group of third-party checksum algorithms (module docstring)."""


# ---------------------------------------------------------------------------- CRC

@dataclass(frozen=True)
class CrcParams:
    """A CRC in the Rocksoft/Williams model (width in bits, polynomial without its top bit)."""

    name: str
    width: int
    poly: int
    init: int
    reflect_in: bool
    reflect_out: bool
    xorout: int
    check: int | None = None    # the CRC of ASCII "123456789", where the catalogue gives it


@cache
def _catalogue_names() -> dict[str, type]:
    out: dict[str, type] = {}
    for cls in _catalogue.ALLCRCCLASSES:
        for name in cls._names:
            out.setdefault(name.upper(), cls)
    return out


def crc_params(name: str) -> CrcParams:
    """The parameters of the CRC called ``name`` (any case) in crccheck's catalogue, which
    follows the CRC RevEng catalogue's names and aliases; KeyError naming close ones."""
    cls = _catalogue_names().get(str(name).upper())
    if cls is None:
        close = difflib.get_close_matches(str(name).upper(), list(_catalogue_names()), n=3)
        raise KeyError(f"no CRC {name!r} in the catalogue"
                       + (f"; did you mean {', '.join(close)}?" if close else ""))
    return CrcParams(cls._names[0], cls._width, cls._poly, cls._initvalue, cls._reflect_input,
                     cls._reflect_output, cls._xor_output, cls._check_result)


def _reflect(value: int, width: int) -> int:
    return int(f"{value:0{width}b}"[::-1], 2)


class Crc:
    """A table-driven CRC of any width 1..64 from its :class:`CrcParams` (one table lookup per
    byte; the catalogue library computes bit by bit, 8x slower, and is the tests' reference)."""

    __slots__ = ("params", "_table", "_reflected", "_init", "_shift", "_mask", "_flip",
                 "_xorout", "_top", "register", "final")

    def __init__(self, p: CrcParams) -> None:
        if not 1 <= p.width <= 64:
            raise ValueError(f"CRC width must be 1..64 bits, got {p.width}")
        self.params = p
        w = p.width
        self._reflected = p.reflect_in
        if p.reflect_in:
            rpoly = _reflect(p.poly, w)
            table = []
            for i in range(256):
                r = i
                for _ in range(8):
                    r = (r >> 1) ^ rpoly if r & 1 else r >> 1
                table.append(r)
            self._init = _reflect(p.init, w)
            self._shift = 0
            self._mask = (1 << w) - 1
        else:
            # widths below 8 run left-aligned in an 8-bit register
            aw = max(w, 8)
            self._shift = aw - w
            poly = p.poly << self._shift
            top = 1 << (aw - 1)
            mask = (1 << aw) - 1
            table = []
            for i in range(256):
                r = i << (aw - 8)
                for _ in range(8):
                    r = ((r << 1) ^ poly) & mask if r & top else (r << 1) & mask
                table.append(r)
            self._init = p.init << self._shift
            self._mask = mask
        self._top = max(w, 8) - 8
        self._table = tuple(table)
        # the register holds the CRC reflected when the input is; the output wants reflect_out
        self._flip = p.reflect_in != p.reflect_out
        self._xorout = p.xorout
        self.register = (self._register_reflected if p.reflect_in else
                         self._register8 if max(w, 8) == 8 else self._register_wide)
        """``register(data, reg=None)``: the raw register after ``data``, from ``reg`` or the
        CRC's init."""
        xorout = p.xorout
        self.final = (self._final if self._flip or self._shift else
                      lambda reg: reg ^ xorout)
        """``final(reg)``: the CRC value of a register."""

    def _register8(self, data, reg: int | None = None) -> int:
        t = self._table
        reg = self._init if reg is None else reg
        for b in data:
            reg = t[reg ^ b]
        return reg

    def _register_wide(self, data, reg: int | None = None) -> int:
        t, top, mask = self._table, self._top, self._mask
        reg = self._init if reg is None else reg
        for b in data:
            reg = ((reg << 8) & mask) ^ t[((reg >> top) ^ b) & 0xFF]
        return reg

    def _register_reflected(self, data, reg: int | None = None) -> int:
        t = self._table
        reg = self._init if reg is None else reg
        for b in data:
            reg = (reg >> 8) ^ t[(reg ^ b) & 0xFF]
        return reg

    def _final(self, reg: int) -> int:
        value = reg >> self._shift
        if self._flip:
            value = _reflect(value, self.params.width)
        return value ^ self._xorout

    def __call__(self, data) -> int:
        return self.final(self.register(data))


# ---------------------------------------------------------------------------- fields, layout

@dataclass(frozen=True)
class Field:
    """An unsigned bit field of a payload, in cantools' terms: ``start`` is the DBC start bit
    (the least significant bit for ``little_endian``, the most significant for ``big_endian``)."""

    start: int
    length: int
    byte_order: str = "little_endian"

    @classmethod
    def of(cls, signal) -> Field:
        """The field of a cantools signal."""
        return cls(signal.start, signal.length, signal.byte_order)

    def bits(self) -> list[tuple[int, int]]:
        """(byte index, bit index in that byte) of each bit, least significant first."""
        if self.byte_order == "little_endian":
            return [((self.start + k) // 8, (self.start + k) % 8) for k in range(self.length)]
        msb = (self.start // 8) * 8 + 7 - self.start % 8     # bit 0 = MSB of byte 0
        out = []
        for k in range(self.length):
            j = msb + self.length - 1 - k
            out.append((j // 8, 7 - j % 8))
        return out

    def byte_masks(self) -> dict[int, int]:
        """Byte index -> the bits of that byte the field takes."""
        masks: dict[int, int] = {}
        for byte, bit in self.bits():
            masks[byte] = masks.get(byte, 0) | (1 << bit)
        return masks

    def last_byte(self) -> int:
        return max(self.byte_masks())

    def _shift(self, size: int) -> int:
        if self.byte_order == "little_endian":
            return self.start
        msb = (self.start // 8) * 8 + 7 - self.start % 8
        return size * 8 - (msb + self.length)

    def get(self, data) -> int:
        """The field's value in ``data``."""
        order = "little" if self.byte_order == "little_endian" else "big"
        return (int.from_bytes(data, order) >> self._shift(len(data))) & ((1 << self.length) - 1)

    def put(self, data: bytearray, value: int) -> None:
        """Write ``value`` (taken modulo 2**length) into ``data`` in place."""
        order = "little" if self.byte_order == "little_endian" else "big"
        shift = self._shift(len(data))
        mask = ((1 << self.length) - 1) << shift
        word = (int.from_bytes(data, order) & ~mask) | ((value << shift) & mask)
        data[:] = word.to_bytes(len(data), order)


@dataclass(frozen=True)
class Layout:
    """Where a message's end-to-end fields lie and which bytes its checksum covers."""

    length: int                          # payload bytes
    checksum: Field
    counter: Field | None
    covered: tuple[tuple[int, int], ...]  # (byte index, bits of it covered) in order

    @classmethod
    def of(cls, length: int, checksum: Field, counter: Field | None = None,
           first: int = 0, last: int | None = None) -> Layout:
        """Cover bytes ``first..last`` (inclusive; default the whole payload) less the
        checksum's bits; ValueError when the range or a field lies outside the payload."""
        last = length - 1 if last is None else last
        if not 0 <= first <= last < length:
            raise ValueError(f"byte range [{first}, {last}] is not inside the {length}-byte "
                             "payload")
        own = checksum.byte_masks()
        for f in (checksum, counter):
            if f is not None and f.last_byte() >= length:
                raise ValueError(f"a field ends in byte {f.last_byte()}, beyond the "
                                 f"{length}-byte payload")
        covered = tuple((i, 0xFF & ~own.get(i, 0)) for i in range(first, last + 1)
                        if own.get(i, 0) != 0xFF)
        return cls(length, checksum, counter, covered)

    def __post_init__(self) -> None:
        # whole bytes only: the covered bytes as runs of slices (the usual case, and fast)
        runs: list[list[int]] = []
        for i, m in self.covered:
            if m != 0xFF:
                runs = []
                break
            if runs and runs[-1][1] == i:
                runs[-1][1] = i + 1
            else:
                runs.append([i, i + 1])
        object.__setattr__(self, "_runs", tuple(slice(a, b) for a, b in runs))

    def data(self, payload) -> bytes:
        """The covered bytes of ``payload``, the checksum's own bits read as 0."""
        runs = self._runs
        if len(runs) == 1:
            return payload[runs[0]]
        if runs:
            return b"".join(payload[r] for r in runs)
        return bytes(payload[i] & m for i, m in self.covered)


Checksum = Callable[[int, "bytes | bytearray | memoryview", Layout], int]
"""``checksum(frame_id, payload, layout) -> value`` of the checksum field."""
Factory = Callable[[Section, Layout], "Checksum | None"]
"""``make(options, layout) -> checksum`` (None: no check); raises the Section's ConfigError."""


class Protection:
    """One message's configured checksum: check a received payload, or protect one to send."""

    __slots__ = ("layout", "checksum", "_get", "_byte")

    def __init__(self, layout: Layout, checksum: Checksum) -> None:
        self.layout = layout
        self.checksum = checksum
        f = layout.checksum
        aligned = f.length == 8 and f.byte_masks() == {f.bits()[0][0]: 0xFF}
        self._byte = f.bits()[0][0] if aligned else None   # fast path: a plain checksum byte
        self._get = f.get

    def ok(self, frame_id: int, data) -> bool:
        """True when the checksum field holds the algorithm's value."""
        got = data[self._byte] if self._byte is not None else self._get(data)
        return self.checksum(frame_id, data, self.layout) == got

    def apply(self, frame_id: int, data: bytearray) -> None:
        """Write the checksum into ``data`` (its own bits are not covered, so any value there
        before is fine)."""
        value = self.checksum(frame_id, data, self.layout)
        if self._byte is not None:
            data[self._byte] = value
        else:
            self.layout.checksum.put(data, value)


# ---------------------------------------------------------------------------- algorithms

def _crc_option(opts: Section) -> CrcParams:
    raw = opts.raw("crc")
    if isinstance(raw, dict):
        s = opts.section("crc")
        width = s.integer("width", lo=1, hi=64)
        top = (1 << width) - 1
        p = CrcParams("explicit", width, s.integer("poly", lo=0, hi=top),
                      s.integer("init", 0, lo=0, hi=top), s.boolean("reflect_in", False),
                      s.boolean("reflect_out", False), s.integer("xorout", 0, lo=0, hi=top))
        s.done()
        return p
    try:
        return crc_params(opts.string("crc"))
    except KeyError as exc:
        raise opts.error("crc", exc.args[0]) from None


def _need_width(opts: Section, what: str, bits: int, layout: Layout,
                key: str | None = None) -> None:
    if layout.checksum.length != bits:
        raise ConfigError(opts.file, opts.prefix if key is None else opts.key(key),
                          f"{what} is {bits} bits; the checksum signal is "
                          f"{layout.checksum.length} bits")


def _make_crc(opts: Section, layout: Layout, params: CrcParams | None = None,
              data_id=..., id_key: str = "data_id", position: str | None = None) -> Checksum:
    """The ``crc`` algorithm (module docstring); a preset fixes ``params`` (the CRC),
    ``data_id`` (read from ``opts[id_key]`` when not given) and ``position``."""
    p = params if params is not None else _crc_option(opts)
    _need_width(opts, p.name, p.width, layout, "crc" if params is None else None)
    crc = Crc(p)
    raw = opts.raw(id_key, "none") if data_id is ... else data_id
    if isinstance(raw, list):
        if len(raw) != 16 or not all(isinstance(v, int) and not isinstance(v, bool)
                                     and 0 <= v <= 0xFF for v in raw):
            raise opts.error(id_key, "a data ID list must be 16 integers 0..255 "
                             "(AUTOSAR E2E profile 2)")
        if layout.counter is None:
            raise opts.error(id_key, "a data ID list is chosen by the counter: map a counter")
        table, counter = bytes(raw), layout.counter.get

        def by_counter(frame_id, data, lay):
            return crc.final(crc.register(table[counter(data) & 0x0F:][:1],
                                          crc.register(lay.data(data))))
        return by_counter
    if position is None:
        position = "start" if params is not None else opts.string(
            "data_id_position", "start", choices=("start", "end"))
    at_end = position == "end"
    if raw == "none":
        return lambda frame_id, data, lay: crc(lay.data(data))
    n, order = 2, "little"                  # a preset's data ID: two bytes, low byte first
    if params is None:
        n = opts.integer("data_id_bytes", 2, lo=1, hi=4)
        if n == 3:
            raise opts.error("data_id_bytes", "must be 1, 2 or 4")
        order = opts.string("data_id_order", "little", choices=("little", "big"))
    if raw == "frame_id":
        if at_end:
            def frame_id_at_end(frame_id, data, lay):
                ident = (frame_id & ((1 << 8 * n) - 1)).to_bytes(n, order)
                return crc.final(crc.register(ident, crc.register(lay.data(data))))
            return frame_id_at_end
        starts: dict[int, int] = {}         # register after each frame ID seen

        def frame_id_at_start(frame_id, data, lay):
            reg = starts.get(frame_id)
            if reg is None:
                reg = starts[frame_id] = crc.register(
                    (frame_id & ((1 << 8 * n) - 1)).to_bytes(n, order))
            return crc.final(crc.register(lay.data(data), reg))
        return frame_id_at_start
    if isinstance(raw, bool) or not isinstance(raw, int) or not 0 <= raw < 1 << 8 * n:
        raise opts.error(id_key, f"must be none, frame_id, an integer 0..{(1 << 8 * n) - 1} "
                         f"or a list of 16 bytes; got {raw!r}")
    ident = raw.to_bytes(n, order)
    if at_end:
        return lambda frame_id, data, lay: crc.final(crc.register(
            ident, crc.register(lay.data(data))))
    start = crc.register(ident)
    return lambda frame_id, data, lay: crc.final(crc.register(lay.data(data), start))


def _make_none(opts: Section, layout: Layout) -> None:
    return None


def _make_xor8(opts: Section, layout: Layout) -> Checksum:
    _need_width(opts, "xor8", 8, layout)

    def xor8(frame_id, data, lay):
        acc = 0
        for b in lay.data(data):
            acc ^= b
        return acc
    return xor8


def _make_j1850_id(opts: Section, layout: Layout) -> Checksum:
    return _make_crc(opts, layout, crc_params("CRC-8/SAE-J1850"), data_id="frame_id")


P01_CRC = CrcParams("E2E-P01/P11 (CRC-8/SAE-J1850 polynomial, init 0, xorout 0)", 8, 0x1D,
                    0x00, False, False, 0x00)
"""The CRC of AUTOSAR E2E profiles 1 and 11 (the catalogue's CRC-8/GSM-A has the same model)."""


def _make_p01(opts: Section, layout: Layout, profile: int = 1) -> Checksum:
    modes = ("both", "low", "alt", "nibble") if profile == 1 else ("both", "nibble")
    mode = opts.string("data_id_mode", "both", choices=modes)
    _need_width(opts, f"E2E profile {profile}'s CRC", 8, layout)
    data_id = opts.integer("data_id", lo=0, hi=0xFFFF if mode != "nibble" else 0x0FFF)
    crc = Crc(P01_CRC)
    lo, hi = data_id & 0xFF, data_id >> 8
    if mode == "both":
        start = crc.register(bytes((lo, hi)))
        return lambda frame_id, data, lay: crc.final(crc.register(lay.data(data), start))
    if mode == "low":
        start = crc.register(bytes((lo,)))
        return lambda frame_id, data, lay: crc.final(crc.register(lay.data(data), start))
    if mode == "alt":
        if layout.counter is None:
            raise opts.error("data_id_mode", "alt chooses the data ID byte by the counter: "
                             "map a counter")
        even, odd = crc.register(bytes((lo,))), crc.register(bytes((hi,)))
        counter = layout.counter.get

        def alt(frame_id, data, lay):
            return crc.final(crc.register(lay.data(data), odd if counter(data) & 1 else even))
        return alt
    # nibble: the expected nibble in the high half of the byte after the checksum byte
    where = layout.checksum.last_byte() + 1
    if where >= layout.length:
        raise opts.error("data_id_mode", "nibble needs a byte after the checksum byte")
    start = crc.register(bytes((lo, 0)))
    nibble = (hi & 0x0F) << 4

    def with_nibble(frame_id, data, lay):
        b = bytearray(data)
        b[where] = (b[where] & 0x0F) | nibble
        return crc.final(crc.register(lay.data(b), start))
    return with_nibble


def _make_p11(opts: Section, layout: Layout) -> Checksum:
    return _make_p01(opts, layout, profile=11)


def _make_p02(opts: Section, layout: Layout) -> Checksum:
    return _make_crc(opts, layout, crc_params("CRC-8/AUTOSAR"),
                     data_id=opts.items("data_id_list"), id_key="data_id_list")


def _make_p05(opts: Section, layout: Layout) -> Checksum:
    _need_width(opts, "E2E profile 5's CRC", 16, layout)
    if layout.checksum.byte_order != "little_endian":
        raise ConfigError(opts.file, opts.prefix, "E2E profile 5's CRC is sent little endian; "
                          "the checksum signal is big endian")
    return _make_crc(opts, layout, crc_params("CRC-16/AUTOSAR"),
                     data_id=opts.integer("data_id", lo=0, hi=0xFFFF), position="end")


BUILTIN: dict[str, Factory] = {
    "none": _make_none,
    "crc": _make_crc,
    "crc8_j1850_id": _make_j1850_id,
    "xor8": _make_xor8,
    "e2e_p01": _make_p01,
    "e2e_p02": _make_p02,
    "e2e_p05": _make_p05,
    "e2e_p11": _make_p11,
}
"""The built-in algorithms by name (module docstring)."""


def algorithms() -> dict[str, Factory | Callable[[], Factory]]:
    """Every algorithm by name: the built-ins, then the entry points of
    :data:`ENTRY_POINT_GROUP` (each an ``EntryPoint``, loaded by :func:`factory`)."""
    out: dict = dict(BUILTIN)
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        out.setdefault(ep.name, ep)
    return out


def factory(name: str, known: dict | None = None) -> Factory:
    """The factory of algorithm ``name``; KeyError when there is none, ImportError or
    TypeError when a third-party entry point does not load as a callable."""
    found = (algorithms() if known is None else known)[name]
    if not isinstance(found, EntryPoint):
        return found
    obj = found.load()
    if not callable(obj):
        raise TypeError(f"entry point {found.value} is not callable")
    return obj


def protection(name: str, options: Section, layout: Layout) -> Protection | None:
    """The configured check of algorithm ``name`` (None for ``none``)."""
    fn = factory(name)(options, layout)
    return None if fn is None else Protection(layout, fn)


# ---------------------------------------------------------------------------- one-byte forms

_J1850 = Crc(crc_params("CRC-8/SAE-J1850"))


def crc8_sae_j1850(data) -> int:
    """CRC-8/SAE-J1850 of ``data`` (check value 0x4B)."""
    return _J1850(data)


def crc8_j1850_id(frame_id: int, data, checksum_byte: int) -> int:
    """``crc8_j1850_id`` of a payload whose checksum is byte ``checksum_byte``: the frame ID's
    low byte, its next byte, then the payload less the checksum byte."""
    reg = _J1850.register(bytes((frame_id & 0xFF, (frame_id >> 8) & 0xFF)))
    reg = _J1850.register(data[:checksum_byte], reg)
    return _J1850.final(_J1850.register(data[checksum_byte + 1:], reg))


def xor8(frame_id: int, data, checksum_byte: int) -> int:
    """``xor8`` of a payload whose checksum is byte ``checksum_byte``."""
    acc = 0
    for i, b in enumerate(data):
        if i != checksum_byte:
            acc ^= b
    return acc


CHECKSUMS: dict[str, Callable[[int, bytes, int], int] | None] = {
    "crc8_j1850_id": crc8_j1850_id, "xor8": xor8, "none": None}
"""The one-byte algorithms as ``fn(frame_id, payload, checksum_byte)``, for tools and tests
that write or read a plain checksum byte; they equal the configured algorithms of those names
over a whole payload."""


# ---------------------------------------------------------------------------- counters

def counter_ok(previous: int | None, current: int, bits: int = 4, max_delta: int = 1,
               modulo: int | None = None) -> bool:
    """True when ``current`` follows ``previous`` by 1..max_delta modulo ``modulo`` (default
    ``2**bits``); a repeat, a step backwards or a longer jump is False, and so is a value of
    ``modulo`` or more (profile 1's 15).

    ``previous is None`` (first frame, or after a timeout) accepts any value below ``modulo``.
    """
    m = modulo or (1 << bits)
    if current >= m:
        return False
    if previous is None:
        return True
    delta = (current - previous) % m
    return 1 <= delta <= max_delta
