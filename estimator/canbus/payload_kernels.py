"""Payload arithmetic of the compiled CAN edge: bit fields and checksums on uint8 arrays.

A payload is a ``uint8`` array of ``size`` bytes.  A field is ``(big, shift, length)``: its
least significant bit is bit ``shift`` of ``int.from_bytes(payload, "big" if big else
"little")`` and it is ``length`` (1..64) bits long, so every byte order and start bit of a DBC
signal is one of them (:func:`field_of`).  :func:`get_bits` / :func:`put_bits` read and write
it as an unsigned ``uint64``.

A checksum is one record of :data:`estimator.canbus.checksum_plan.ROW` (the data of
a :class:`~estimator.canbus.crc_checksum.CrcChecksum` or ``Xor8Checksum``, the frame ID already
in its head or tail bytes); :func:`checksum_value` computes it with the table of
:class:`~estimator.canbus.crc.Crc` (one lookup per byte, any width 1..64).  Every function here
is a :func:`estimator.jit.scalar`, inlined into the decode and encode kernels.
"""

from __future__ import annotations

import numpy as np

from estimator.jit import DISABLED, kernel, scalar

_BYTE = np.uint64(0xFF)


def kernel_array(a: np.ndarray) -> np.ndarray:
    """A structured array as the kernels take it: plain when compiled, a ``np.recarray``
    under ``NUMBA_DISABLE_JIT=1``, where they run as Python and read ``row.field``
    (estimator.observers.block.record does the same)."""
    return a.view(np.recarray) if DISABLED else a


def field_of(byte_order: str, start: int, length: int, size: int) -> tuple[bool, int, int]:
    """(big, shift, length) of a DBC field (cantools' ``start``: LSB for little endian, MSB in
    the DBC's sawtooth numbering for big endian) in a ``size``-byte payload."""
    if byte_order == "little_endian":
        return False, start, length
    msb = (size - 1 - start // 8) * 8 + start % 8
    return True, msb - length + 1, length


@scalar
def _byte_at(size, big, index):
    """Payload index of byte ``index`` of the little- or big-endian word (0 = lowest)."""
    return size - 1 - index if big else index


@scalar
def get_bits(data, size, big, shift, length):
    """The unsigned field ``(big, shift, length)`` of ``data`` (uint64)."""
    value = np.uint64(0)
    off = shift % 8
    first = shift // 8
    j = 0
    while 8 * j - off < length:
        b = np.uint64(data[_byte_at(size, big, first + j)])
        s = 8 * j - off
        if s >= 0:
            value |= b << np.uint64(s)
        else:
            value |= b >> np.uint64(-s)
        j += 1
    if length < 64:
        value &= (np.uint64(1) << np.uint64(length)) - np.uint64(1)
    return value


@scalar
def put_bits(data, size, big, shift, length, value):
    """Write ``value`` (uint64, taken modulo 2**length) into field ``(big, shift, length)``."""
    full = ~np.uint64(0)
    if length < 64:
        full = (np.uint64(1) << np.uint64(length)) - np.uint64(1)
    value = np.uint64(value) & full
    off = shift % 8
    first = shift // 8
    j = 0
    while 8 * j - off < length:
        s = 8 * j - off
        if s >= 0:
            part, mask = value >> np.uint64(s), full >> np.uint64(s)
        else:
            part, mask = value << np.uint64(-s), full << np.uint64(-s)
        mask &= _BYTE
        i = _byte_at(size, big, first + j)
        data[i] = np.uint8((np.uint64(data[i]) & ~mask & _BYTE) | (part & mask))
        j += 1


@scalar
def _crc_byte(c, reg, b):
    """The CRC register after byte ``b`` (the three register forms of estimator.canbus.crc)."""
    table = c.table
    if c.reflected:
        return (reg >> np.uint64(8)) ^ table[(reg ^ b) & _BYTE]
    if c.wide:
        return ((reg << np.uint64(8)) & c.mask) ^ table[((reg >> np.uint64(c.top)) ^ b) & _BYTE]
    return table[(reg ^ b) & _BYTE]


@scalar
def _crc_final(c, reg):
    value = reg >> np.uint64(c.shift)
    if c.flip:
        out = np.uint64(0)
        for _ in range(c.width):
            out = (out << np.uint64(1)) | (value & np.uint64(1))
            value >>= np.uint64(1)
        value = out
    return value ^ c.xorout


@scalar
def _data_id(c, data, size, at_end, reg):
    """The register after the counter-chosen data ID byte, when the checksum has one there."""
    if c.by_counter > 0 and c.at_end == at_end:
        k = get_bits(data, size, c.ct_big, c.ct_shift, c.ct_length) & np.uint64(c.by_counter_mask)
        reg = _crc_byte(c, reg, np.uint64(c.id_by_counter[k]))
    return reg


@scalar
def checksum_value(c, data, size):
    """The value checksum ``c`` (a checksum_plan.ROW record) gives payload ``data`` (uint64)."""
    idx, masks = c.covered, c.covered_mask
    if c.kind == 2:                                 # xor8
        acc = np.uint64(0)
        for k in range(c.n_covered):
            acc ^= np.uint64(data[idx[k]] & masks[k])
        return acc
    reg = c.init
    for k in range(c.n_head):
        reg = _crc_byte(c, reg, np.uint64(c.head[k]))
    reg = _data_id(c, data, size, False, reg)
    for k in range(c.n_covered):
        i = idx[k]
        b = data[i]
        if i == c.patch_at:
            b = (b & 0x0F) | c.patch_nibble
        reg = _crc_byte(c, reg, np.uint64(b & masks[k]))
    reg = _data_id(c, data, size, True, reg)
    for k in range(c.n_tail):
        reg = _crc_byte(c, reg, np.uint64(c.tail[k]))
    return _crc_final(c, reg)


@scalar
def checksum_ok(c, data, size):
    """True when the checksum field of ``data`` holds checksum ``c``'s value."""
    return checksum_value(c, data, size) == get_bits(data, size, c.cs_big, c.cs_shift,
                                                      c.cs_length)


@scalar
def checksum_apply(c, data, size):
    """Write checksum ``c``'s value into the checksum field of ``data``."""
    put_bits(data, size, c.cs_big, c.cs_shift, c.cs_length, checksum_value(c, data, size))


@kernel
def checksum_values(rows, data, size, out):
    """``out[i]`` = checksum ``rows[i]`` of ``data`` (tools and tests; kind 0 rows: 0)."""
    for i in range(rows.shape[0]):
        out[i] = checksum_value(rows[i], data, size) if rows[i].kind else 0
