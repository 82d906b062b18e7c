"""End-to-end protection of CAN payloads: checksum algorithms and alive counters, chosen by name.

Algorithms (the name used in DBC comments and in the signal-mapping config):

``crc8_j1850_id``
    CRC-8/SAE-J1850 (polynomial 0x1D, initial value 0xFF, final XOR 0xFF, no reflection; check
    value 0x4B over ASCII "123456789"), computed over the two-byte data ID (the frame ID's low
    byte, then its next byte) followed by every payload byte except the checksum byte itself,
    in order.  The data ID makes a frame copied under another ID fail, as in AUTOSAR E2E
    profile 1 (variant with both ID bytes).
``xor8``
    XOR of every payload byte except the checksum byte (simple legacy ECUs).
``none``
    No checksum.

Alive counters wrap modulo ``2**bits``; a receiver accepts the next value (or, with
``max_delta > 1``, a jump of up to ``max_delta``) and rejects a repeat or a larger jump.
"""

from __future__ import annotations

from collections.abc import Callable


def _crc8_table(poly: int) -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ poly) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


_J1850 = _crc8_table(0x1D)


def crc8_sae_j1850(data: bytes | bytearray | memoryview) -> int:
    """CRC-8/SAE-J1850 of ``data``."""
    crc = 0xFF
    for b in data:
        crc = _J1850[crc ^ b]
    return crc ^ 0xFF


def crc8_j1850_id(frame_id: int, data: bytes | bytearray | memoryview, checksum_byte: int) -> int:
    """``crc8_j1850_id`` of a payload: data ID bytes, then the payload less the checksum byte."""
    crc = _J1850[0xFF ^ (frame_id & 0xFF)]
    crc = _J1850[crc ^ ((frame_id >> 8) & 0xFF)]
    for i, b in enumerate(data):
        if i != checksum_byte:
            crc = _J1850[crc ^ b]
    return crc ^ 0xFF


def xor8(frame_id: int, data: bytes | bytearray | memoryview, checksum_byte: int) -> int:
    """XOR of the payload bytes less the checksum byte."""
    acc = 0
    for i, b in enumerate(data):
        if i != checksum_byte:
            acc ^= b
    return acc


ChecksumFn = Callable[[int, "bytes | bytearray | memoryview", int], int]

CHECKSUMS: dict[str, ChecksumFn | None] = {
    "crc8_j1850_id": crc8_j1850_id,
    "xor8": xor8,
    "none": None,
}
"""Algorithms by name.  A new algorithm is one function and one line here."""


def counter_ok(previous: int | None, current: int, bits: int = 4, max_delta: int = 1) -> bool:
    """True when ``current`` follows ``previous`` by 1..max_delta modulo ``2**bits``.

    ``previous is None`` (first frame, or after a timeout) accepts any value.
    """
    if previous is None:
        return True
    delta = (current - previous) % (1 << bits)
    return 1 <= delta <= max_delta
