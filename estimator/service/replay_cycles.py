"""The bulk replay's steady cycles in one compiled call.

A replay cycle in Python (:meth:`Service.cycle_published
<estimator.service.loop.Service.cycle_published>`) costs a few microseconds around the
estimator's compiled step: the start-up rule, the status, the callbacks.  While nothing
happens that needs them, the cycles run instead in the facade's compiled loop
(:meth:`Estimator.run_cycles <estimator.facade.Estimator.run_cycles>`): inputs in, the
step's program, the estimates and flags into the output chunk (:class:`RowChunks
<estimator.service.replay_output.RowChunks>`), cycle after cycle.

A cycle is steady when the estimator runs its compiled program (:attr:`Estimator.primed`),
the start-up rule is running and the cycle's stale mask is the decoder's (unchanged) and not
"every input stale": then ``published(mask)`` changes nothing, ``ready`` returns True and only
forgets the silence, and no stale change is logged.  Where the loop stops (the program's check
found an input or an output not finite), the facade finishes that step and the service the rest
of the cycle, as its per-cycle path would.  So the estimates, flags, counts and logs are the
per-cycle path's bit for bit (tests/test_replay_bulk.py).

Only for a service without a bus or encoder (replay) whose only ``on_cycle`` callback is the
output chunk of its own estimator, or none: another callback (a recorder, the other modes of
``--mode all``) sees every cycle in Python.
"""

from __future__ import annotations

import time

import numpy as np

from estimator.service.replay_output import RowChunks


class SteadyCycles:
    """The compiled run of steady cycles for ``service`` (module doc), writing into ``writer``
    (a RowChunks of the service's estimator, or None: nothing recorded)."""

    def __init__(self, service, writer: RowChunks | None) -> None:
        self.service = service
        self.writer = writer
        self.progress = np.zeros(4, np.int64)
        self.cycles = 0
        """Cycles run by the compiled loop."""
        est = service.est
        self._none = (np.zeros(1), np.zeros((1, est.outputs.rows.shape[0])),
                      np.zeros((1, est.valid.rows.shape[0]), bool))
        self._usable = True

    @classmethod
    def for_service(cls, service) -> SteadyCycles | None:
        """None where the service's cycles must all run in Python (module doc)."""
        est = service.est
        if not est.compiled or service.encode or service.link is not None:
            return None
        callbacks = service.on_cycle
        if not callbacks:
            return cls(service, None)
        writer = callbacks[0]
        if (len(callbacks) == 1 and isinstance(writer, RowChunks) and len(writer.ests) == 1
                and writer.ests[0][1] is est):
            return cls(service, writer)
        return None

    def ready(self, mask: int) -> bool:
        """True if the cycle with stale mask ``mask`` is steady (module doc)."""
        s = self.service
        return (self._usable and s.est.primed and not s.start_rule.waiting
                and mask == s.dec.stale_mask and mask != s.start_rule.all_stale)

    def run(self, inputs: np.ndarray, deadlines: np.ndarray, first: int, last: int,
            ) -> tuple[int, bool]:
        """Cycles ``first`` to ``last`` (steady, every one) of the bulk replay's arrays
        ``inputs`` (cycles, inputs, 1) and ``deadlines``; returns the next cycle to run and
        whether that one must go through the per-cycle path (only where an AOT build has no
        loop)."""
        s, w, p = self.service, self.writer, self.progress
        started = time.perf_counter()
        if w is not None:
            *chunk, row = w.chunk()
            p[:] = (first, -1, row, 1)
        else:
            p[:] = (first, -1, 0, 0)
            chunk = self._none
        if not s.est.run_cycles(inputs, deadlines, first, last, *chunk, p):
            self._usable = False               # an AOT build without the loop
            return first, True
        reached, stopped, row = int(p[0]), int(p[1]), int(p[2])
        ran = reached - first
        if ran:
            s.cycles += ran
            s.steps += ran
            s.start_rule.running()
            s.last_work = (time.perf_counter() - started) / ran
            self.cycles += ran
        if w is not None:
            w.filled(row)
        if stopped < 0:
            return reached, False
        started = time.perf_counter()          # something not finite: finish this cycle
        s.est.finish_stopped(stopped)
        s.steps += 1
        s.start_rule.running()
        s.cycle_stepped(float(deadlines[reached]), started)
        return reached + 1, False


__all__ = ["SteadyCycles"]
