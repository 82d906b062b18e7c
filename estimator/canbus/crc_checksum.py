"""The built-in checksums as data: what a CRC or XOR covers, in the order it covers it.

Every built-in algorithm of :mod:`estimator.canbus.e2e` is one of two shapes, so that the
compiled CAN edge (:mod:`estimator.canbus.checksum_plan`) can run it from a table instead of
calling Python:

* :class:`CrcChecksum`: a CRC over ``head``, the frame ID (``frame_id_bytes`` bytes, when
  the data ID is the frame ID) or one byte of ``by_counter`` chosen by the counter's value, the
  covered bytes of the payload (:class:`~estimator.canbus.protection.Layout`; the high nibble of
  byte ``patch_at`` replaced by ``patch_nibble`` first, profile 1's nibble mode), and ``tail``
  (the frame ID or the counter's byte at the end instead when ``at_end``);
* :class:`Xor8Checksum`: the XOR of the covered bytes.

Both are ``checksum(frame_id, payload, layout) -> value`` (:data:`~estimator.canbus.protection.
Checksum`), the reference the compiled edge is tested against.  A third-party algorithm is any
other callable and is run in Python.
"""

from __future__ import annotations

from dataclasses import dataclass

from estimator.canbus.crc import Crc


@dataclass(frozen=True)
class CrcChecksum:
    """A CRC over [head | frame ID | counter's byte] covered bytes [frame ID | counter's byte |
    tail] (module docstring)."""

    crc: Crc
    head: bytes = b""
    tail: bytes = b""
    frame_id_bytes: int = 0         # the frame ID as a data ID of this many bytes (0: none)
    frame_id_order: str = "little"
    by_counter: bytes = b""         # a data ID byte per counter value (& by_counter_mask)
    by_counter_mask: int = 0
    at_end: bool = False            # the frame ID or the counter's byte after the payload
    patch_at: int = -1              # byte whose high nibble is patch_nibble (-1: none)
    patch_nibble: int = 0

    def data_id(self, frame_id: int, data, layout) -> bytes:
        """The bytes the frame ID or the counter contributes to this frame ("" if neither)."""
        if self.frame_id_bytes:
            n = self.frame_id_bytes
            return (frame_id & ((1 << 8 * n) - 1)).to_bytes(n, self.frame_id_order)
        if self.by_counter:
            return self.by_counter[layout.counter.get(data) & self.by_counter_mask:][:1]
        return b""

    def __call__(self, frame_id: int, data, layout) -> int:
        crc = self.crc
        ident = self.data_id(frame_id, data, layout)
        if self.patch_at >= 0:
            data = bytearray(data)
            data[self.patch_at] = (data[self.patch_at] & 0x0F) | self.patch_nibble
        reg = crc.register(self.head if self.at_end else self.head + ident)
        reg = crc.register(layout.data(data), reg)
        return crc.final(crc.register(ident + self.tail if self.at_end else self.tail, reg))


@dataclass(frozen=True)
class Xor8Checksum:
    """The XOR of the covered bytes (``xor8``)."""

    def __call__(self, frame_id: int, data, layout) -> int:
        acc = 0
        for b in layout.data(data):
            acc ^= b
        return acc
