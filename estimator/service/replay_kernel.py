"""The bulk replay's kernel: a block of frames through the frame clock and the input decoder
in one call, the inputs of every cycle due on the way published into arrays.

:func:`play_frames` does for each frame what :meth:`Service.play
<estimator.service.loop.Service.play>` and the replay's loop do per frame, in the same order,
with the same arithmetic (:mod:`estimator.service.frame_clock`'s functions, compiled) and the
decoder's own kernels on its own state record
(:func:`~estimator.canbus.decode_kernels.check_frame`, :func:`~estimator.canbus.decode_kernels.
publish`):

* an error frame is decoded (counted unmapped) and ticks no clock;
* a frame stamped in ``[floor, due]``, or not finite, is decoded;
* else, when it starts a new segment (the first frame, a jump), the kernel returns before it
  with ``jump`` set: Python starts the segment (:meth:`Service._new_segment
  <estimator.service.loop.Service._new_segment>`: the log line, the decoder's and the start
  rule's restart) and calls again with ``resume``; otherwise every deadline earlier than its
  stamp is a cycle: the inputs are published for it into ``inputs[c]`` (``masks[c]``: the
  stale mask, ``deadlines[c]``: its time), then the frame is decoded;
* the span of the segment's stamps is kept as the replay's loop keeps it.

It returns the index of the first frame not done: the block's end, a jump, or a frame whose
cycles would not fit in the arrays (Python steps the cycles and calls again).  The state of
the clock between calls is one :data:`CLOCK` record.
"""

from __future__ import annotations

import math

import numpy as np

from estimator.canbus.decode_kernels import check_frame, publish
from estimator.canbus.decode_plan import MAX_PAYLOAD
from estimator.jit import kernel, scalar
from estimator.service import frame_clock

CLOCK = np.dtype([("period", np.float64), ("started", np.bool_), ("t_first", np.float64),
                  ("k", np.int64), ("due", np.float64), ("floor", np.float64),
                  ("segments", np.int64), ("seen", np.int64), ("has_first", np.bool_),
                  ("first", np.float64), ("last", np.float64), ("span", np.float64),
                  ("cycles", np.int64), ("jump", np.bool_), ("resume", np.bool_)])
"""The frame clock (:class:`~estimator.service.frame_clock.FrameClock`'s fields; ``started``:
a segment has started), the replay loop's span (``seen``: the segment it is of, ``first``,
``last`` stamps, ``span`` of the segments before), ``cycles`` in the arrays, ``jump`` (out:
the frame returned at starts a segment), ``resume`` (in: its segment was started)."""

_deadline = scalar(frame_clock.deadline)
_floor_of = scalar(frame_clock.floor_of)
_jumped = scalar(frame_clock.jumped)


@kernel
def play_frames(msgs, fields, slots, choices, checksums, states, targets, zeros, frames, data,
                values, clocks, inputs, masks, deadlines, start):
    """Frames ``frames[start:]`` (bulk_decode.FRAME records, payloads ``data``, Python-decoded
    ``values``) through the clock record ``clocks[0]`` and the decoder (the first six arrays
    a DecodePlan's and the decoder's state, ``targets`` and ``zeros`` the plan's); cycles into
    ``inputs`` (cycles, rows, 1), ``masks``, ``deadlines`` from ``clocks[0].cycles`` on.  The
    index of the first frame not done (module docstring)."""
    c = clocks[0]
    state = states[0]
    c.jump = False
    capacity = deadlines.shape[0]
    i = start
    while i < frames.shape[0]:
        f = frames[i]
        h = f.handler
        if h == -2:                             # an error frame: no clock tick
            f.reason = -1
            i += 1
            continue
        t = f.t
        if c.resume and i == start:
            c.resume = False                    # its segment was started by Python
        elif c.floor <= t <= c.due or not math.isfinite(t):
            pass
        elif not c.started or _jumped(t, c.due, c.floor):
            c.jump = True
            return i
        else:
            n = 0
            while _deadline(c.t_first, c.k + n, c.period) < t:
                n += 1
            if c.cycles + n > capacity:
                return i
            for _ in range(n):
                now = _deadline(c.t_first, c.k, c.period)
                masks[c.cycles] = publish(targets, zeros, states, inputs[c.cycles], now)
                deadlines[c.cycles] = now
                c.cycles += 1
                c.k += 1
            c.due = _deadline(c.t_first, c.k, c.period)
            c.floor = _floor_of(c.due, c.period)
        if h >= 0:
            size = f.size
            if size <= MAX_PAYLOAD:
                for b in range(size):
                    state.payload[b] = data[i, b]
            if f.pre >= 0:
                for v in range(values.shape[1]):
                    state.values[v] = values[f.pre, v]
            f.reason = check_frame(msgs, fields, slots, choices, checksums, states, h, size,
                                   t, f.checksum, f.values)
            f.where = state.where
        else:
            f.reason = -1
        if c.segments != c.seen:                # the replay loop's span of the stamps
            if c.has_first:
                c.span += c.last - c.first
            c.seen, c.has_first, c.first, c.last = c.segments, True, t, t
        elif c.has_first and t > c.last:
            c.last = t
        i += 1
    return i


__all__ = ["CLOCK", "play_frames"]
