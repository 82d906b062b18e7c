"""Where a message's end-to-end fields lie, the check that uses them, and alive counters.

* a :class:`Field`: an unsigned bit field (the checksum's or the counter's): any start bit,
  length (1..64 bits) and byte order, taken from its DBC signal;
* a :class:`Layout`: the payload bytes the checksum covers (all of them by default, or a range),
  less the checksum's own bits (a byte wholly inside the checksum is left out, a byte it shares
  with other signals is covered with the checksum's bits read as 0), and the counter's field;
* a :class:`Protection`: a layout and a :data:`Checksum` (an algorithm of
  :mod:`estimator.canbus.e2e`) that check a received payload or protect one to send.

Alive counters wrap modulo ``counter_modulo`` (default ``2**bits``); a receiver accepts a step
of 1..``max_delta`` (a window that lets ``max_delta - 1`` lost frames in a row pass) and rejects
a repeat or any other step (backwards, or a longer jump): :func:`counter_ok`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from estimator.yamlfile import Section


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
