"""Fixed-rate scheduling on absolute deadlines, with lateness statistics.

Deadline ``k`` is ``t0 + k * period`` (s, on the clock given, by default ``time.monotonic``),
computed from ``k`` and never accumulated, so the schedule does not drift however late single
cycles run.  A cycle that starts a full period or more after its deadline has let the next
deadlines pass: those are *missed* (skipped, counted, never run in a burst) and the keeper
moves to the first deadline still ahead, on the same grid.

Counters (all since start):

``cycles``   cycles run (one per deadline reached);
``late``     cycles that started more than ``late_threshold`` (s, default half a period) after
             their deadline, but before the next one;
``missed``   deadlines skipped because the loop was a period or more behind;
``overruns`` cycles whose work ended after the next deadline (the cause of a late or missed
             cycle that follows).

Lateness samples (s) go into a ring buffer allocated at construction (``history`` entries), from
which :meth:`percentile` reads p50/p99 for the benchmark; ``max_lateness`` is the worst since
start.  Nothing here allocates after construction.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np


class RateKeeper:
    """Absolute-deadline scheduler for a loop at ``rate_hz`` (1..1000 Hz in the service)."""

    def __init__(self, rate_hz: float, *, clock: Callable[[], float] = time.monotonic,
                 start: float | None = None, late_threshold: float | None = None,
                 history: int = 65536) -> None:
        if not rate_hz > 0:
            raise ValueError(f"rate_hz must be > 0, got {rate_hz!r}")
        self.rate_hz = float(rate_hz)
        self.period = 1.0 / self.rate_hz
        self.clock = clock
        self.late_threshold = 0.5 * self.period if late_threshold is None else late_threshold
        self.t0 = (clock() if start is None else start) + self.period
        self.k = 0
        self.cycles = 0
        self.late = 0
        self.missed = 0
        self.overruns = 0
        self.max_lateness = 0.0
        self.last_lateness = 0.0
        self.last_work = 0.0
        self._cycle_started = 0.0
        self._lateness = np.zeros(history)
        self._n = 0

    @property
    def deadline(self) -> float:
        """The next deadline, s on :attr:`clock`."""
        return self.t0 + self.k * self.period

    def remaining(self) -> float:
        """Seconds left until the next deadline (negative when it has passed)."""
        return self.t0 + self.k * self.period - self.clock()

    def start_cycle(self) -> float:
        """Call when the loop begins the cycle of :attr:`deadline`; returns its lateness, s.

        Lateness of a period or more skips the deadlines that passed (``missed``) and rebases
        the cycle on the latest deadline at or before now, so it is the one that runs.
        """
        now = self.clock()
        lateness = now - (self.t0 + self.k * self.period)
        if lateness >= self.period:
            skip = int(lateness / self.period)
            self.missed += skip
            self.k += skip
            lateness = now - (self.t0 + self.k * self.period)
        elif lateness > self.late_threshold:
            self.late += 1
        self.last_lateness = lateness
        if lateness > self.max_lateness:
            self.max_lateness = lateness
        self._lateness[self._n % self._lateness.shape[0]] = lateness
        self._n += 1
        self.cycles += 1
        self._cycle_started = now
        return lateness

    def end_cycle(self) -> float:
        """Call when the cycle's work is done; advances to the next deadline.

        Returns the work time of the cycle, s.
        """
        now = self.clock()
        self.last_work = now - self._cycle_started
        self.k += 1
        if now > self.t0 + self.k * self.period:
            self.overruns += 1
        return self.last_work

    def percentile(self, q: float) -> float:
        """The ``q``-th percentile (0..100) of the lateness samples held, s (NaN if none).

        For reports only: this one allocates.
        """
        n = min(self._n, self._lateness.shape[0])
        if n == 0:
            return float("nan")
        return float(np.percentile(self._lateness[:n], q))

    @property
    def missed_fraction(self) -> float:
        """Deadlines missed over deadlines due (0..1)."""
        due = self.cycles + self.missed
        return self.missed / due if due else 0.0

    @property
    def samples(self) -> int:
        """Lateness samples held in the ring buffer."""
        return min(self._n, self._lateness.shape[0])


__all__ = ["RateKeeper"]
