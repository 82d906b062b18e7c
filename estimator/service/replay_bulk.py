"""Bulk replay: a log through the service block by block, everything but the estimator step
done on arrays.

Per block of frames (:mod:`estimator.service.log_blocks`): the frames are parsed into arrays,
prepared for the decoder (:class:`~estimator.canbus.bulk_decode.BulkDecode`), and one kernel
call (:mod:`estimator.service.replay_kernel`) runs the frame clock and the decoder over them,
publishing every due cycle's inputs into preallocated arrays; then each cycle copies its
inputs into the facade and runs :meth:`Service.cycle_published
<estimator.service.loop.Service.cycle_published>` (start-up rule, ``Estimator.step()``, the
``on_cycle`` callbacks: the estimates written in chunks).  A new segment is started by the
service itself (:meth:`Service._new_segment <estimator.service.loop.Service._new_segment>`)
between two kernel calls, the last cycles by :meth:`Service.finish
<estimator.service.loop.Service.finish>`.

The estimates, the decoder's counts, the segments and the span are those of the per-frame
replay (``replay(..., bulk=False)``) bit for bit: the same frames in the same order meet the
same code (tests/test_replay_bulk.py).  What differs is only when the decoder's counters are
added up: once per kernel call, not per frame, so a cycle's ``ServiceStatus`` (encoded only
when there is a bus, never in replay) may count frames of later cycles of the same call.
:func:`play_blocks` says how long each stage took (:class:`Stages`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from estimator.canbus.bulk_decode import BulkDecode
from estimator.canbus.frame_block import FrameBlock
from estimator.service.frame_clock import MAX_GAP
from estimator.service.replay_cycles import SteadyCycles
from estimator.service.replay_kernel import CLOCK, play_frames

CYCLES = 4096
"""Cycles published per kernel call at most (more when the rate needs MAX_GAP's worth)."""


@dataclass
class Stages:
    """Seconds (perf_counter) spent per stage of a bulk replay."""

    read: float = 0.0       # parsing the log into arrays
    decode: float = 0.0     # preparing the frames, the kernel (clock, decode, publish)
    step: float = 0.0       # the cycles: inputs in, start-up rule, step, callbacks
    write: float = 0.0      # the estimates' sinks (CSV, MDF): flushes and the close
    write_in_step: float = 0.0  # the flushes, made by a callback of a cycle (within step)
    steady_cycles: int = 0     # cycles run by the compiled loop (replay_cycles)

    def as_dict(self) -> dict[str, float]:
        """The four stages, each counted once (step without the flushes)."""
        return {"read": self.read, "decode": self.decode,
                "step": self.step - self.write_in_step, "write": self.write}


class _Cycles:
    """The arrays one kernel call publishes cycles into."""

    def __init__(self, service) -> None:
        capacity = max(CYCLES, int(math.ceil(MAX_GAP / service.period)) + 8)
        rows = service.est.inputs.rows
        self.inputs = np.empty((capacity,) + rows.shape)
        self.inputs[:] = rows          # rows publish does not write keep their value
        self.masks = np.zeros(capacity, np.int64)
        self.deadlines = np.zeros(capacity)


def play_blocks(service, blocks: Iterable[FrameBlock], *, on_block=None,
                stages: Stages | None = None, sink_seconds=None) -> float:
    """Every frame of ``blocks`` through ``service`` (module docstring), then the cycles due
    up to the last stamp; the sum of the segments' spans of stamps (s).  ``on_block(frames)``
    runs after each block (progress); ``sink_seconds()`` is the time the sinks took so far,
    for ``stages``."""
    stages = stages if stages is not None else Stages()
    bulk = BulkDecode(service.dec)
    cycles = _Cycles(service)
    steady = SteadyCycles.for_service(service)
    clock = np.zeros(1, CLOCK)
    clock["period"] = service.period
    dec = service.dec
    plan, state = dec._plan, dec._state
    fixed = (plan.msgs, plan.fields, plan.slots, plan.choices, plan.checksums.rows, state,
             plan.targets, plan.zeros)
    c = clock[0]
    it = iter(blocks)
    while True:
        t0 = time.perf_counter()
        block = next(it, None)
        t1 = time.perf_counter()
        stages.read += t1 - t0
        if block is None:
            break
        prepared = bulk.prepare(block)
        frames = prepared.frames
        i, n = 0, len(frames)
        while i < n:
            _load(service.frames, c)
            t1 = time.perf_counter()
            j = int(play_frames(*fixed, frames, prepared.data, prepared.values, clock,
                                cycles.inputs, cycles.masks, cycles.deadlines, np.int64(i)))
            _store(c, service.frames)
            bulk.count(frames[i:j])
            t2 = time.perf_counter()
            stages.decode += t2 - t1
            _step(service, cycles, int(c["cycles"]), steady)
            c["cycles"] = 0
            stages.step += time.perf_counter() - t2
            if c["jump"]:
                _start_segment(service, float(frames["t"][j]))
                c["resume"] = True
            elif j == i and j < n:
                raise RuntimeError("bulk replay: the kernel made no progress")
            i = j
        if on_block is not None:
            on_block(n)
    stages.steady_cycles = steady.cycles if steady is not None else 0
    t2 = time.perf_counter()
    last = float(c["last"]) if c["has_first"] else None
    service.finish(last)
    stages.step += time.perf_counter() - t2
    if sink_seconds is not None:
        stages.write_in_step = sink_seconds()
        stages.write += stages.write_in_step
    return float(c["span"]) + (last - float(c["first"]) if last is not None else 0.0)


def _step(service, cycles: _Cycles, n: int, steady: SteadyCycles | None) -> None:
    """Run the ``n`` cycles published in ``cycles``: runs of steady ones in one compiled call
    each (``steady``, :mod:`estimator.service.replay_cycles`), the others one by one."""
    if not n:
        return
    rows = service.est.inputs.rows
    published, cycle = service.dec.published, service.cycle_published
    copyto, clock = np.copyto, time.perf_counter
    inputs, masks, deadlines = cycles.inputs, cycles.masks[:n], cycles.deadlines
    k = 0
    while k < n:
        mask = int(masks[k])
        if steady is not None and steady.ready(mask):
            other = np.flatnonzero(masks[k:] != mask)
            k, by_cycle = steady.run(inputs, deadlines, k, k + int(other[0]) if len(other)
                                     else n)
            if not by_cycle:
                continue
        started = clock()
        copyto(rows, inputs[k])
        published(mask)
        cycle(float(deadlines[k]), started)
        k += 1


def _start_segment(service, t: float) -> None:
    """What Service.play does at a frame stamped ``t`` that starts a segment, before it is
    fed (no cycle is due before it in a new segment)."""
    service._new_segment(t)
    for deadline in service.frames.due_before(t):
        service.cycle(deadline)


def _load(fc, c) -> None:
    """The clock record from the service's FrameClock."""
    c["started"] = fc.t_first is not None
    c["t_first"] = fc.t_first if fc.t_first is not None else math.nan
    c["k"], c["due"], c["floor"], c["segments"] = fc.k, fc.due, fc.floor, fc.segments


def _store(c, fc) -> None:
    """The FrameClock from the clock record (the kernel moves k, due and floor)."""
    fc.k, fc.due, fc.floor = int(c["k"]), float(c["due"]), float(c["floor"])


__all__ = ["CYCLES", "Stages", "play_blocks"]
