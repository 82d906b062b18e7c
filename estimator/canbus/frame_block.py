"""CAN frames as arrays (:class:`FrameBlock`): what the bulk replay holds of a block of
:class:`can.Message` objects, one numpy array per attribute the decoder and the frame clock
use."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from estimator.canbus.decode_plan import MAX_PAYLOAD

EXTENDED, REMOTE, ERROR = 1, 2, 4
"""Bits of :attr:`FrameBlock.flags`."""


class FrameBlock(NamedTuple):
    """``t`` (s), ``can_id`` (arbitration ID), ``flags`` (EXTENDED | REMOTE | ERROR),
    ``size`` (payload bytes) and ``data`` (a row per frame: the payload, then zeros; at most
    MAX_PAYLOAD bytes, a longer payload cut with its ``size`` kept)."""

    t: np.ndarray           # (n,) float64, s
    can_id: np.ndarray      # (n,) int64
    flags: np.ndarray       # (n,) uint8
    size: np.ndarray        # (n,) int64
    data: np.ndarray        # (n, width) uint8

    def __len__(self) -> int:
        return self.t.shape[0]


def messages_block(msgs) -> FrameBlock:
    """The arrays of python-can messages (a list)."""
    n = len(msgs)
    sizes = [len(m.data) for m in msgs]
    width = min(max(sizes, default=0), MAX_PAYLOAD)
    raw = b"".join(bytes(m.data[:width]).ljust(width, b"\0") for m in msgs)
    flags = [EXTENDED * m.is_extended_id | REMOTE * m.is_remote_frame | ERROR * m.is_error_frame
             for m in msgs]
    return FrameBlock(np.array([m.timestamp for m in msgs], np.float64).reshape(n),
                      np.array([m.arbitration_id for m in msgs], np.int64).reshape(n),
                      np.array(flags, np.uint8).reshape(n), np.array(sizes, np.int64).reshape(n),
                      np.frombuffer(raw, np.uint8).reshape(n, width).copy())


__all__ = ["ERROR", "EXTENDED", "REMOTE", "FrameBlock", "messages_block"]
