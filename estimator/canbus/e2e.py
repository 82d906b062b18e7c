"""End-to-end protection of CAN payloads as data: the checksum algorithms by name.

A message's protection is three things (docs/integration.md, "Counters and checksums"):

* a :class:`~estimator.canbus.protection.Field` for the checksum: any start bit, length
  (1..64 bits) and byte order, taken from its DBC signal;
* a :class:`~estimator.canbus.protection.Layout`: the payload bytes the checksum covers (all of
  them by default, or a range), less the checksum's own bits (a byte wholly inside the checksum
  is left out, a byte it shares with other signals is covered with the checksum's bits read as
  0), and the counter's field;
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

Every built-in algorithm's checksum is a :class:`~estimator.canbus.crc_checksum.CrcChecksum` or
:class:`~estimator.canbus.crc_checksum.Xor8Checksum` (data the compiled CAN edge runs).
Fields, layouts, the :class:`~estimator.canbus.protection.Protection` that applies a checksum,
and alive counters are :mod:`estimator.canbus.protection`; the CRC engine and catalogue are
:mod:`estimator.canbus.crc`.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib.metadata import EntryPoint, entry_points

from estimator.canbus.crc import Crc, CrcParams, crc_params
from estimator.canbus.crc_checksum import CrcChecksum, Xor8Checksum
from estimator.canbus.protection import Checksum, Factory, Layout, Protection
from estimator.errors import ConfigError
from estimator.yamlfile import Section

ENTRY_POINT_GROUP = "vse4wid.checksums"
"""Entry point group of third-party checksum algorithms (module docstring)."""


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
        return CrcChecksum(crc, by_counter=bytes(raw), by_counter_mask=0x0F, at_end=True)
    if position is None:
        position = "start" if params is not None else opts.string(
            "data_id_position", "start", choices=("start", "end"))
    at_end = position == "end"
    if raw == "none":
        return CrcChecksum(crc)
    n, order = 2, "little"                  # a preset's data ID: two bytes, low byte first
    if params is None:
        n = opts.integer("data_id_bytes", 2, lo=1, hi=4)
        if n == 3:
            raise opts.error("data_id_bytes", "must be 1, 2 or 4")
        order = opts.string("data_id_order", "little", choices=("little", "big"))
    if raw == "frame_id":
        return CrcChecksum(crc, frame_id_bytes=n, frame_id_order=order, at_end=at_end)
    if isinstance(raw, bool) or not isinstance(raw, int) or not 0 <= raw < 1 << 8 * n:
        raise opts.error(id_key, f"must be none, frame_id, an integer 0..{(1 << 8 * n) - 1} "
                         f"or a list of 16 bytes; got {raw!r}")
    ident = raw.to_bytes(n, order)
    return CrcChecksum(crc, tail=ident) if at_end else CrcChecksum(crc, head=ident)


def _make_none(opts: Section, layout: Layout) -> None:
    return None


def _make_xor8(opts: Section, layout: Layout) -> Checksum:
    _need_width(opts, "xor8", 8, layout)
    return Xor8Checksum()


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
        return CrcChecksum(crc, head=bytes((lo, hi)))
    if mode == "low":
        return CrcChecksum(crc, head=bytes((lo,)))
    if mode == "alt":
        if layout.counter is None:
            raise opts.error("data_id_mode", "alt chooses the data ID byte by the counter: "
                             "map a counter")
        return CrcChecksum(crc, by_counter=bytes((lo, hi)), by_counter_mask=1)
    # nibble: the expected nibble in the high half of the byte after the checksum byte
    where = layout.checksum.last_byte() + 1
    if where >= layout.length:
        raise opts.error("data_id_mode", "nibble needs a byte after the checksum byte")
    return CrcChecksum(crc, head=bytes((lo, 0)), patch_at=where, patch_nibble=(hi & 0x0F) << 4)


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
    # an entry point by what it does: once the importlib_metadata backport is imported (dask
    # does), importlib.metadata.entry_points() returns the backport's EntryPoint objects
    if not (isinstance(found, EntryPoint) or callable(getattr(found, "load", None))):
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
