"""When the service steps the estimator: the start-up rule and the restart after a silence.

The observers initialise from their first step's inputs (v_x from the wheel speeds), so the
estimator is not stepped until every mapped input has been fresh at once (or
:data:`START_GRACE` after the first one was).  When no input at all has been fresh for
:data:`RESTART_AFTER`, the rule waits again: a state held through a long silence is stale, and
the estimator restarts by the same rule when inputs return.  Times are s on the cycle's clock.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence

log = logging.getLogger("estimator.service")

START_GRACE = 1.0
"""s: the estimator starts once every mapped input is fresh, or this long after the first one
is (a mapped input that never comes must not keep it from starting)."""

RESTART_AFTER = 1.0
"""s: with no input fresh for longer than this (bus down, ECUs off), the estimator is reset
and starts again by the start-up rule when inputs return."""


class StartRule:
    """``ready(now, mask)`` per cycle: False while waiting for inputs.

    ``bits``: (input name, stale bit) of every mapped input; ``on_start()`` runs at each start
    (the service resets an estimator that has stepped before)."""

    def __init__(self, bits: Sequence[tuple[str, int]], on_start: Callable[[], None]) -> None:
        self.bits = tuple(bits)
        self.all_stale = sum(b for _, b in self.bits)
        self.on_start = on_start
        self.waiting = True
        self._waiting_since: float | None = None
        self._silent_since: float | None = None

    def ready(self, now: float, mask: int) -> bool:
        """The rule at ``now`` with the stale bits ``mask`` of this cycle."""
        if mask == self.all_stale:
            if self._silent_since is None:
                self._silent_since = now
            elif not self.waiting and now - self._silent_since > RESTART_AFTER:
                self.waiting = True
                self._waiting_since = None
                log.warning("no input for %.3g s: the estimator restarts when inputs return",
                            now - self._silent_since)
        else:
            self._silent_since = None
        if not self.waiting:
            return True
        if mask != self.all_stale and self._waiting_since is None:
            self._waiting_since = now
        if mask == 0 or (self._waiting_since is not None
                         and now - self._waiting_since >= START_GRACE):
            self.waiting = False
            self.on_start()
            missing = [n for n, b in self.bits if mask & b]
            log.info("estimator started%s", f" without {', '.join(missing)}" if missing else "")
            return True
        return False

    def running(self) -> None:
        """What :meth:`ready` does at a cycle with an input fresh while running (it returns
        True): the silence is forgotten (the bulk replay's compiled cycles)."""
        self._silent_since = None

    def wait_again(self) -> None:
        """Start by the rule again (a new frame-time segment)."""
        self.waiting, self._waiting_since, self._silent_since = True, None, None


__all__ = ["RESTART_AFTER", "START_GRACE", "StartRule"]
