"""The checksums of a set of messages as arrays for the compiled CAN edge.

:func:`checksum_plan` turns each message's :class:`~estimator.canbus.protection.Protection`
(and frame ID) into one row of a :class:`ChecksumPlan`, which
:func:`estimator.canbus.payload_kernels.checksum_value` computes from: kind 1 for a
:class:`~estimator.canbus.crc_checksum.CrcChecksum` (its CRC's table and register form, head,
tail, counter-chosen byte, nibble patch, with the frame ID written into the head or tail), kind 2
for an ``Xor8Checksum``, kind 0 for no checksum or one the plan cannot hold (a third-party
algorithm): :attr:`ChecksumPlan.python` says which rows Python must check or apply.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from estimator.canbus.crc_checksum import CrcChecksum, Xor8Checksum
from estimator.canbus.payload_kernels import field_of, kernel_array

ROW = np.dtype([
    ("kind", np.int64), ("reflected", np.bool_), ("wide", np.bool_), ("flip", np.bool_),
    ("init", np.uint64), ("mask", np.uint64), ("xorout", np.uint64), ("top", np.int64),
    ("shift", np.int64), ("width", np.int64), ("n_head", np.int64), ("n_tail", np.int64),
    ("by_counter", np.int64), ("by_counter_mask", np.int64), ("at_end", np.bool_),
    ("patch_at", np.int64), ("patch_nibble", np.uint8), ("n_covered", np.int64),
    ("cs_big", np.bool_), ("cs_shift", np.int64), ("cs_length", np.int64),
    ("ct_big", np.bool_), ("ct_shift", np.int64), ("ct_length", np.int64),
    ("table", np.uint64, (256,)), ("head", np.uint8, (8,)), ("tail", np.uint8, (8,)),
    ("id_by_counter", np.uint8, (16,)), ("covered", np.int64, (64,)),
    ("covered_mask", np.uint8, (64,)),
])
"""One message's checksum (names as in crc.Crc and crc_checksum.CrcChecksum; cs_*: the
checksum field, ct_*: the counter field, as payload_kernels fields; table: the CRC's byte
table; head, tail: the fixed data ID bytes; id_by_counter: the data ID byte per counter value;
covered, covered_mask: the covered byte indices in order and their covered bits)."""

MAX_ID_BYTES = 8
"""Longest head or tail (a data ID is at most 4 bytes)."""


class ChecksumPlan(NamedTuple):
    """Checksum rows, one per message (module docstring); kernels take ``rows``."""

    rows: np.ndarray            # (m,) ROW
    python: np.ndarray          # (m,) bool: Python checks or applies this row's checksum


def _field(f, size: int) -> tuple[bool, int, int]:
    return field_of(f.byte_order, f.start, f.length, size)


def _crc_row(r, fn: CrcChecksum, frame_id: int) -> None:
    crc = fn.crc
    r["kind"] = 1
    r["reflected"] = crc._reflected
    r["wide"] = not crc._reflected and max(crc.params.width, 8) > 8
    r["flip"] = crc._flip
    r["init"], r["mask"], r["xorout"] = crc._init, crc._mask, crc._xorout
    r["top"], r["shift"], r["width"] = crc._top, crc._shift, crc.params.width
    ident = b""
    if fn.frame_id_bytes:
        ident = (frame_id & ((1 << 8 * fn.frame_id_bytes) - 1)).to_bytes(
            fn.frame_id_bytes, fn.frame_id_order)
    before = fn.head if fn.at_end else fn.head + ident
    after = ident + fn.tail if fn.at_end else fn.tail
    if len(before) > MAX_ID_BYTES or len(after) > MAX_ID_BYTES or len(fn.by_counter) > 16:
        raise ValueError("data ID too long for the compiled plan")
    r["head"][:len(before)] = np.frombuffer(before, np.uint8)
    r["tail"][:len(after)] = np.frombuffer(after, np.uint8)
    r["n_head"], r["n_tail"] = len(before), len(after)
    r["id_by_counter"][:len(fn.by_counter)] = np.frombuffer(fn.by_counter, np.uint8)
    r["by_counter"], r["by_counter_mask"] = len(fn.by_counter), fn.by_counter_mask
    r["at_end"], r["patch_at"], r["patch_nibble"] = fn.at_end, fn.patch_at, fn.patch_nibble
    r["table"] = np.array(crc._table, dtype=np.uint64)


def checksum_plan(protections, frame_ids) -> ChecksumPlan:
    """The plan of ``protections`` (a Protection or None per message) of ``frame_ids``."""
    m = max(len(protections), 1)
    plan = ChecksumPlan(np.zeros(m, ROW), np.zeros(m, np.bool_))
    for i, (prot, frame_id) in enumerate(zip(protections, frame_ids, strict=True)):
        r = plan.rows[i]
        fn = None if prot is None else prot.checksum
        compiled = isinstance(fn, (CrcChecksum, Xor8Checksum))
        plan.python[i] = prot is not None and not compiled
        if not compiled:
            continue
        lay = prot.layout
        r["cs_big"], r["cs_shift"], r["cs_length"] = _field(lay.checksum, lay.length)
        if lay.counter is not None:
            r["ct_big"], r["ct_shift"], r["ct_length"] = _field(lay.counter, lay.length)
        r["n_covered"] = len(lay.covered)
        for k, (byte, bits) in enumerate(lay.covered):
            r["covered"][k], r["covered_mask"][k] = byte, bits
        if isinstance(fn, Xor8Checksum):
            r["kind"] = 2
            continue
        _crc_row(r, fn, frame_id)
    return plan._replace(rows=kernel_array(plan.rows))
