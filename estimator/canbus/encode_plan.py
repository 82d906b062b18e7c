"""The arrays of the compiled output encoder (:mod:`estimator.canbus.encode_kernels`), built
once from the output spec and the facade's output and validity blocks, and the wire buffer
the frames are packed into: each frame a SocketCAN ``struct can_frame`` (16 bytes) or
``canfd_frame`` (72), its header written here once (:func:`wire_header`).

A frame is ``compiled`` when every signal is an integer field (Intel or Motorola, signed or
not) of a message that is not multiplexed; any other frame (a float or multiplexed signal) is
packed by Python with cantools, and so is a checksum the plan cannot hold.
"""

from __future__ import annotations

import struct
from typing import NamedTuple

import numpy as np

from estimator.canbus.checksum_plan import ChecksumPlan, checksum_plan
from estimator.canbus.encode_kernels import HEADER, STATUS_ORDER
from estimator.canbus.payload_kernels import field_of, kernel_array

ESTIMATE = np.dtype([("slot", np.int64), ("row", np.int64), ("scale", np.float64),
                     ("offset", np.float64), ("lo", np.int64), ("hi", np.int64),
                     ("invalid", np.int64), ("group", np.int64)])
FLAG = np.dtype([("valid_slot", np.int64), ("saturated_slot", np.int64), ("group", np.int64),
                 ("row", np.int64)])
STATUS = np.dtype([("slot", np.int64), ("index", np.int64), ("scale", np.float64),
                   ("offset", np.float64), ("hi", np.int64), ("clip", np.bool_)])
FRAME = np.dtype([("counter_slot", np.int64), ("counter_mod", np.int64), ("field0", np.int64),
                  ("n_fields", np.int64), ("offset", np.int64), ("length", np.int64),
                  ("compiled", np.bool_), ("checksum", np.bool_), ("every", np.int64)])
FIELD = np.dtype([("slot", np.int64), ("big", np.bool_), ("shift", np.int64),
                  ("length", np.int64)])

CAN_EFF_FLAG, CANFD_BRS, CANFD_FDF = 0x80000000, 0x01, 0x04
_HEADER = struct.Struct("=IBB1xB")
_FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)


class EncodePlan(NamedTuple):
    estimates: np.ndarray       # ESTIMATE per estimate signal
    flags: np.ndarray           # FLAG per estimate group with a Valid_ or Saturated_ bit
    status: np.ndarray          # STATUS per status signal
    stale: np.ndarray           # (k, 2) int64: slot, input bit
    calibration: np.ndarray     # ESTIMATE per self-calibration value signal (group unused)
    calibration_flags: np.ndarray   # (k, 2) int64: slot, row in the calibration's validity
    frames: np.ndarray          # FRAME per output frame
    fields: np.ndarray          # FIELD, each frame's n_fields from field0
    checksums: ChecksumPlan     # kernels take checksums.rows


def state_dtype(slots: int, frames: int, groups: int, wire: int) -> np.dtype:
    """The encoder's state as one record: the raw value per signal slot, the alive counter
    per frame (the next one to send), per estimate group whether a value was not finite (bad)
    or clipped (sat), the totals of clipped and non-finite values, the cycles encoded, the
    status (STATUS_ORDER) and the wire buffer of the frames."""
    return np.dtype([("vals", np.int64, (slots,)), ("alive", np.int64, (frames,)),
                     ("bad", np.uint8, (groups,)), ("sat", np.uint8, (groups,)),
                     ("clipped", np.int64), ("nonfinite", np.int64), ("cycle", np.int64),
                     ("status", np.float64, (len(STATUS_ORDER),)), ("wire", np.uint8, (wire,))])


def wire_header(frame_id: int, extended: bool, fd: bool, length: int) -> bytes:
    """The 8 header bytes of a data frame as python-can's SocketCAN bus writes them (can_id
    with CAN_EFF_FLAG, len rounded up to a CAN FD length, flags: FDF and BRS for an FD
    frame, len8_dlc; tests/test_canbus_compiled.py compares them with
    estimator.service.socketcan.frame_bytes)."""
    padded = min(n for n in _FD_LENGTHS if n >= length) if fd else length
    return _HEADER.pack(frame_id | (CAN_EFF_FLAG if extended else 0), padded,
                        CANFD_FDF | CANFD_BRS if fd else 0, length)


def compilable(msg) -> bool:
    """True when every signal of cantools message ``msg`` packs as an integer field here."""
    return not msg.is_multiplexed() and all(not s.is_float and not s.multiplexer_ids
                                            and 1 <= s.length <= 64 for s in msg.signals)


def frame_rows(frames, slot: dict, protections) -> tuple[list, list, bytearray]:
    """FRAME and FIELD rows of the encoder's frames, and the wire buffer with its headers."""
    rows, fields, wire = [], [], bytearray()
    for f, prot in zip(frames, protections, strict=True):
        msg = f.spec
        compiled = compilable(msg)
        first = len(fields)
        if compiled:
            fields += [(slot[s.name], *field_of(s.byte_order, s.start, s.length, msg.length))
                       for s in msg.signals]
        rows.append((slot[f.counter], f.counter_mod, first, len(fields) - first, len(wire),
                     msg.length, compiled, prot is not None, f.every))
        size = HEADER + (64 if f.fd else 8)
        wire += wire_header(f.frame_id, f.extended, f.fd, msg.length)
        wire += bytes(size - HEADER)
    return rows, fields, wire


def encode_state(plan: EncodePlan, slots: int, groups: int, wire: bytearray) -> np.ndarray:
    """A fresh (1,) state record: counters at 0, the wire buffer with its headers."""
    state = np.zeros(1, state_dtype(slots, len(plan.frames), groups, len(wire)))
    state["wire"] = np.frombuffer(bytes(wire), np.uint8)
    return kernel_array(state)


def encode_plan(estimates, flags, status, stale, calibration, calibration_flags, frames,
                fields, protections, frame_ids) -> EncodePlan:
    """The plan from rows of each kind (tuples in the dtypes' order)."""
    return EncodePlan(
        kernel_array(np.array(estimates, ESTIMATE)), kernel_array(np.array(flags, FLAG)),
        kernel_array(np.array(status, STATUS)), np.array(stale, np.int64).reshape(-1, 2),
        kernel_array(np.array(calibration, ESTIMATE)),
        np.array(calibration_flags, np.int64).reshape(-1, 2),
        kernel_array(np.array(frames, FRAME)), kernel_array(np.array(fields, FIELD)),
        checksum_plan(protections, frame_ids))
