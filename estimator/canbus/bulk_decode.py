"""The input decoder over a block of frames at once (bulk replay): what
:meth:`InputDecoder.feed <estimator.canbus.decoder.InputDecoder.feed>` does per frame, split
into what comes before the kernel and what comes after it.

:meth:`BulkDecode.prepare` finds each frame's message handler (-1: unmapped or remote, -2:
an error frame, which the replay does not let tick the clock) and does what Python does
before the kernel (:meth:`InputDecoder.python_checks`: cantools values of a message whose
fields are not compiled, a third-party checksum), into a :data:`FRAME` record per frame and
the DBC values of those frames.  The kernel (:mod:`estimator.service.replay_kernel`) then runs
the decoder's own :func:`~estimator.canbus.decode_kernels.check_frame` on the decoder's own
state record frame by frame and writes each frame's reason code and where it was rejected;
:meth:`BulkDecode.count` adds them to the decoder's :class:`DecoderStats` as ``feed`` counts
them (rejections by signal in the order they were first met).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from estimator.canbus.decode_kernels import LATE, REASON_CODES
from estimator.canbus.decoder import EXTENDED, InputDecoder
from estimator.canbus.frame_block import ERROR, REMOTE, FrameBlock
from estimator.canbus.frame_block import EXTENDED as EXT_FLAG

FRAME = np.dtype([("t", np.float64), ("handler", np.int64), ("size", np.int64),
                  ("checksum", np.int64), ("values", np.int64), ("pre", np.int64),
                  ("reason", np.int64), ("where", np.int64)])
"""One frame for the kernel: its time (s), handler (-1 unmapped, -2 error frame), payload
size, the kernel's checksum_state and values_state, the row of its Python-decoded values
(-1: none); out: its reason code (-1: unmapped) and where it was rejected (a slot, -1: the
message)."""
UNMAPPED, ERROR_FRAME = -1, -2


class Prepared(NamedTuple):
    frames: np.ndarray      # (n,) FRAME
    data: np.ndarray        # (n, width) uint8, the block's payloads
    values: np.ndarray      # (k, values) float64: DBC values decoded in Python


class BulkDecode:
    """:meth:`prepare` and :meth:`count` for the decoder ``dec`` (module docstring)."""

    def __init__(self, dec: InputDecoder) -> None:
        self.dec = dec
        self.handlers = sorted(dec._handlers.values(), key=lambda h: h.index)
        self._index = {key: h.index for key, h in dec._handlers.items()}
        width = dec._values.shape[0]
        self._scratch = np.zeros(width)
        # per handler: the kernel's states of a frame Python does nothing for, and whether
        # Python has work for its frames
        self._defaults = np.array([dec.python_checks(h, b"", -1, True, self._scratch)
                                   for h in self.handlers], np.int64).reshape(-1, 2)
        self._python = np.array([not h.compiled or h.python_checksum for h in self.handlers],
                                np.bool_)
        self._labels = [h.where for h in self.handlers] + list(dec._slot_where)

    def prepare(self, block: FrameBlock) -> Prepared:
        """The FRAME records of ``block`` and the values Python decoded."""
        n = len(block)
        frames = np.zeros(n, FRAME)
        frames["t"] = block.t
        frames["size"] = block.size
        keys = block.can_id + np.where(block.flags & EXT_FLAG, EXTENDED, 0)
        uniq, inverse = np.unique(keys, return_inverse=True)
        table = np.array([self._index.get(int(k), UNMAPPED) for k in uniq.tolist()], np.int64)
        handler = table[inverse.reshape(n)] if n else np.zeros(0, np.int64)
        handler[block.flags & REMOTE != 0] = UNMAPPED
        handler[block.flags & ERROR != 0] = ERROR_FRAME
        frames["handler"] = handler
        frames["pre"] = -1
        mapped = handler >= 0
        states = self._defaults[np.where(mapped, handler, 0)]
        frames["checksum"], frames["values"] = states[:, 0], states[:, 1]
        slow = np.flatnonzero(mapped & self._python[np.where(mapped, handler, 0)]) if len(
            self.handlers) else np.zeros(0, np.int64)
        values = np.zeros((len(slow), self._scratch.shape[0]))
        for row, i in enumerate(slow.tolist()):
            h = self.handlers[int(handler[i])]
            size = int(block.size[i])
            data = bytearray(block.data[i, :size].tobytes())
            checksum, state = self.dec.python_checks(h, data, size, True, values[row])
            frames["checksum"][i], frames["values"][i], frames["pre"][i] = checksum, state, row
        return Prepared(frames, np.ascontiguousarray(block.data), values)

    def count(self, frames: np.ndarray) -> None:
        """Add the outcome of ``frames`` (FRAME records the kernel went through) to the
        decoder's stats."""
        stats = self.dec.stats
        stats.frames += len(frames)
        handler, reason = frames["handler"], frames["reason"]
        mapped = handler >= 0
        stats.unmapped += int(len(frames) - mapped.sum())
        codes = np.bincount(reason[mapped], minlength=len(REASON_CODES))
        stats.accepted += int(codes[0])
        for code in np.flatnonzero(codes[1:]).tolist():
            name = REASON_CODES[code + 1]
            setattr(stats, name, getattr(stats, name) + int(codes[code + 1]))
        bad = np.flatnonzero(mapped & (reason > 0) & (reason != LATE))
        if not len(bad):
            return
        where = frames["where"][bad]
        label = np.where(where < 0, handler[bad], len(self.handlers) + where)
        key = reason[bad] * len(self._labels) + label
        uniq, first, counts = np.unique(key, return_index=True, return_counts=True)
        by = stats.rejections_by_signal
        for j in np.argsort(first, kind="stable").tolist():
            code, lab = divmod(int(uniq[j]), len(self._labels))
            k = (REASON_CODES[code], self._labels[lab])
            by[k] = by.get(k, 0) + int(counts[j])


__all__ = ["FRAME", "BulkDecode", "Prepared"]
