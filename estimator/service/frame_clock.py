"""The frame-time schedule of the service: deadlines on the frames' own timestamps, in
segments.

Deadlines are ``t_first + k / rate_hz`` (k >= 1, with ``t_first`` the first frame's
timestamp); a frame stamped ``t`` is fed after every cycle whose deadline is earlier than
``t``, so a frame stamped exactly on a deadline counts for it.  A frame stamped more than
:data:`MAX_GAP` after the next deadline (a timestamp jump, a long silence) or more than
:data:`MAX_BACKSTEP` before the last one (a clock restart: two logs concatenated) starts a new
**segment**: the schedule restarts at that frame (``segments`` counts them).

The arithmetic is :func:`deadline`, :func:`floor_of` and :func:`jumped`, plain functions on
floats that :class:`FrameClock` calls and the bulk replay's kernel runs compiled
(:mod:`estimator.service.replay_kernel`), so that both place frames on the same cycles.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

MAX_GAP = 5.0
"""Frame time: a frame this much (s) after the next deadline starts a new segment."""

MAX_BACKSTEP = 1.0
"""Frame time: a frame this much (s) before the last deadline starts a new segment (a clock
restart); one stamped less early is fed as it comes (its input's age does not go back)."""


def deadline(t_first: float, k: int, period: float) -> float:
    """The k-th deadline of a segment that started at ``t_first`` (s)."""
    return t_first + k * period


def floor_of(due: float, period: float) -> float:
    """The earliest stamp (s) that does not start a new segment when ``due`` is next."""
    return due - period - MAX_BACKSTEP


def jumped(t: float, due: float, floor: float) -> bool:
    """True when a frame stamped ``t`` (finite) is too far after ``due`` or before ``floor``."""
    return t - due > MAX_GAP or t < floor


class FrameClock:
    """The deadlines of one frame-time run at ``period`` s (module docstring)."""

    __slots__ = ("period", "t_first", "k", "due", "floor", "segments")

    def __init__(self, period: float) -> None:
        self.period = period
        self.t_first: float | None = None
        """The first frame's timestamp of the current segment (None before any frame)."""
        self.k = 1
        self.due = -math.inf
        """The next deadline, t_first + k * period (-inf before the first frame)."""
        self.floor = -math.inf
        """A frame stamped before this starts a new segment (last deadline less
        MAX_BACKSTEP)."""
        self.segments = 0
        """Runs of frames on one clock (1 for a log without jumps)."""

    def jumps(self, t: float) -> bool:
        """True when a frame stamped ``t`` starts a new segment (or is the first)."""
        return self.t_first is None or jumped(t, self.due, self.floor)

    def start_segment(self, t: float) -> None:
        """Restart the schedule at a frame stamped ``t``."""
        self.segments += 1
        self.t_first, self.k = t, 1

    def due_before(self, t: float) -> Iterator[float]:
        """Every deadline earlier than ``t``, in order (consume it all)."""
        period, t_first = self.period, self.t_first
        due = deadline(t_first, self.k, period)
        while due < t:
            yield due
            self.k += 1
            due = deadline(t_first, self.k, period)
        self._advanced()

    def due_until(self, t_end: float) -> Iterator[float]:
        """Every deadline up to ``t_end`` inclusive, in order (consume it all)."""
        period, t_first = self.period, self.t_first
        due = deadline(t_first, self.k, period)
        while due <= t_end:
            yield due
            self.k += 1
            due = deadline(t_first, self.k, period)
        self._advanced()

    def _advanced(self) -> None:
        self.due = deadline(self.t_first, self.k, self.period)
        self.floor = floor_of(self.due, self.period)
