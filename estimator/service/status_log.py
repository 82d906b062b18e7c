"""What the service tells whoever runs it: the STATUS= line for systemd, and log lines on
state changes only (inputs going stale and coming back, a summary of rejected frames at most
every :data:`REPORT_EVERY` s, the totals when the live loop stops), never one per frame."""

from __future__ import annotations

import logging

from estimator.canbus.decoder import InputDecoder, format_rejections
from estimator.canbus.encoder import ServiceStatus
from estimator.canbus.mapping import INPUT_BIT
from estimator.service.bus import BusLink
from estimator.service.ratekeeper import RateKeeper

log = logging.getLogger("estimator.service")

REPORT_EVERY = 10.0
"""Seconds between log lines about rejected frames (a summary, never one per frame)."""


def status_line(rate_hz: float, cycles: int, dec: InputDecoder, status: ServiceStatus,
                link: BusLink | None, keeper: RateKeeper | None) -> str:
    """The one-line state of the service (systemd's STATUS=)."""
    bus = "bus up" if link is not None and link.up else "bus down, reconnecting"
    stale = bin(dec.stale_mask).count("1")
    missed = f", missed {keeper.missed}, late {keeper.late}" if keeper is not None else ""
    why = f" ({format_rejections(dec.stats, limit=2)})" if status.rejected_frames else ""
    return (f"{bus}; {rate_hz:g} Hz, {cycles} cycles{missed}; "
            f"stale inputs {stale}/{len(dec.names)}; rejected {status.rejected_frames}"
            f"{why}; send errors {status.send_errors}")


class StatusLog:
    """The state-change log lines of one decoder's inputs and rejections: what was logged last."""

    def __init__(self, dec: InputDecoder) -> None:
        self.dec = dec
        self.bits = [(n, 1 << INPUT_BIT[n]) for n in dec.names]
        """(input name, its bit of the stale mask) of every mapped input."""
        self.stale_events = 0
        """Times one or more inputs went stale after start-up (each logged once)."""
        self._stale_logged = 0
        self._rejected_logged = 0
        self._rejected_at = -float("inf")

    def stale_changed(self) -> bool:
        """True when the decoder's stale mask differs from the one last logged."""
        return self.dec.stale_mask != self._stale_logged

    def log_stale(self, cycles: int) -> None:
        """Log the inputs that went stale and those fresh again since the last call."""
        mask = self.dec.stale_mask
        went = [n for n, b in self.bits if mask & b and not self._stale_logged & b]
        back = [n for n, b in self.bits if not mask & b and self._stale_logged & b]
        if went and cycles <= 1:
            log.info("waiting for inputs: %s", ", ".join(went))
        elif went:
            self.stale_events += 1
            log.warning("inputs stale: %s", ", ".join(went))
        if back:
            log.info("inputs fresh again: %s", ", ".join(back))
        self._stale_logged = mask

    def log_rejected(self, now: float) -> None:
        """A summary of the rejected frames, when more came and REPORT_EVERY s have passed."""
        stats = self.dec.stats
        if stats.rejected == self._rejected_logged:
            return
        if now - self._rejected_at >= REPORT_EVERY:
            log.warning("rejected %d frames so far (%s)", stats.rejected,
                        format_rejections(stats))
            self._rejected_logged = stats.rejected
            self._rejected_at = now


def log_totals(keeper: RateKeeper, dec: InputDecoder) -> None:
    """The live loop's totals when it stops: deadlines, frames and rejections."""
    log.info("stopped after %d cycles (%d missed deadlines, %d late, %d overruns)",
             keeper.cycles, keeper.missed, keeper.late, keeper.overruns)
    st = dec.stats
    log.info("frames: %d read, %d accepted, %d rejected, %d unmapped, %d late (read "
             "after their timeout, not decoded)", st.frames, st.accepted, st.rejected,
             st.unmapped, st.late)
    if st.rejected:
        log.info("rejected by reason and signal: %s", format_rejections(st, limit=20))
