"""CRCs: the parameters of a named CRC from the ``crccheck`` catalogue (:func:`crc_params`)
and a table-driven CRC of any width 1..64 bits built from them (:class:`Crc`)."""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from functools import cache

from crccheck import crc as _catalogue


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
