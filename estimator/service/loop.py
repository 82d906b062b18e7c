"""The service: CAN frames in -> estimator step at a fixed rate -> CAN frames out.

One :class:`Service` owns one estimator (facade), its input decoder and output encoder, and a
:class:`~estimator.service.bus.BusLink`.  Timing is all it adds:

* **live** (:meth:`Service.run`): deadlines ``t0 + k / rate_hz`` on ``time.monotonic``
  (:class:`~estimator.service.ratekeeper.RateKeeper`, no drift).  The loop sleeps to each
  deadline while the frames queue in the socket, then reads every frame queued by then without
  waiting (:meth:`~estimator.service.bus.BusLink.drain`; on SocketCAN straight from the raw
  socket, :mod:`estimator.service.socketcan`) into the decoder, and runs :meth:`Service.cycle`
  with ``now = time.time()`` (the clock python-can and the kernel stamp received frames with,
  so that input ages are frame-time differences).  It wakes once per period, not once per
  frame;
* **frame time** (:meth:`Service.play`, :meth:`Service.run_frame_time`, and replay): the
  frames' own timestamps are the clock, in segments (:mod:`estimator.service.frame_clock`).
  The same frames in the same order give the same cycles, bit for bit, whether they come from
  a log or over a bus.  At a new segment the decoder forgets every input's age and the
  estimator restarts by the start-up rule below (nothing is skipped and nothing is stepped
  through).

:meth:`Service.cycle` is the one place a step happens: ``dec.publish(now)``, ``est.step()``,
the status, ``enc.encode(now, status)``, send.  Nothing raises out of it: a failing step is
counted (``step_errors``), logged once per state change, and makes the service unhealthy.

**Start-up and outages** (:mod:`estimator.service.start_rule`): the estimator is not stepped
until every mapped input has been fresh at once (or START_GRACE after the first one was);
until then the outputs go out flagged invalid.  After RESTART_AFTER without any input it is
reset and starts again by the same rule.

**Healthy** (the watchdog's condition; ``WATCHDOG=1`` is sent from the loop itself, so a hung
loop stops it by construction): since the last ping, every estimator step ran without raising
and fewer than half of the deadlines due were missed.  A bus that is down does *not* make the
service unhealthy: the link reopens it with backoff, the inputs go stale and the estimates are
flagged invalid meanwhile, and a systemd restart would do no better.  STATUS= says so.

**Garbage collection**: after start-up the loop runs ``gc.collect()``, ``gc.freeze()`` (every
object alive then is moved out of the collector's sight) and ``gc.disable()``.  The loop makes
no reference cycles in normal operation (frames, dicts and floats are freed by reference
counting), so automatic collections would only add pauses at moments the allocator chooses,
possibly just before a deadline.  Instead the loop collects explicitly once per second, right
after a cycle and only when more than half a period of slack is left (after 10 s without such
slack, anyway), which bounds what cyclic garbage a rare exception or a bus reconnect leaves.
``gc_collected`` counts what those collections freed.  ``run`` restores the collector on exit.

**Self-calibration** (``persist``, ``estimator run`` only;
:mod:`estimator.service.calibration_keeper`): restored when the service is built, saved every
``calibration.save_every`` s after a cycle with half a period of slack (the write in the
keeper's thread), and when :meth:`Service.run` ends.
"""

from __future__ import annotations

import gc
import logging
import math
import threading
import time
from collections.abc import Callable, Iterable

import can

from estimator.canbus.decoder import InputDecoder
from estimator.canbus.encoder import OutputEncoder, ServiceStatus
from estimator.errors import ConfigError
from estimator.facade import Estimator
from estimator.service.bus import BusLike, BusLink, link_for
from estimator.service.calibration_keeper import CalibrationKeeper
from estimator.service.frame_clock import FrameClock
from estimator.service.ratekeeper import RateKeeper
from estimator.service.sdnotify import Notifier
from estimator.service.start_rule import StartRule
from estimator.service.status_log import StatusLog, log_totals, status_line
from estimator.service_config import ServiceConfig
from estimator.signals import absent_inputs

log = logging.getLogger("estimator.service")


STATUS_EVERY = 1.0
"""Seconds between STATUS= updates and health checks of the loop."""

DRAIN_SHARE = 0.25
"""Share of a period a late loop may spend reading frames already queued before its cycle."""

GC_FORCE_AFTER = 10
"""The explicit collection waits for slack at most this many seconds, then runs anyway."""



class Service:
    """The estimator between two CAN edges, stepped at ``config.rate_hz``.

    ``bus``: an open python-can bus, a function that opens one (then the service reopens it
    after a failure), a ready :class:`BusLink`, or None (no bus: replay; frames are dropped).
    ``stop`` ends :meth:`run` / :meth:`run_frame_time` when set.  ``encode`` False skips the
    output encoder (replay without an output log: the estimates are the same).  ``persist``
    keeps the self-calibration across restarts as ``config.calibration`` says (the daemon).
    """

    def __init__(self, config: ServiceConfig, bus: BusLike = None, *,
                 stop: threading.Event | None = None, notifier: Notifier | None = None,
                 name: str = "", encode: bool = True, persist: bool = False) -> None:
        self.config = config
        self.period = 1.0 / config.rate_hz
        self.stop = stop if stop is not None else threading.Event()
        self.est = Estimator(config.vehicle, config.observer, n=1,
                             absent=absent_inputs(config.inputs.signals))
        self.calibration = CalibrationKeeper.start(config, self.est) if persist else None
        """The persisted self-calibration (None: not kept)."""
        self.dec = InputDecoder(config.inputs, self.est.inputs)
        self.enc = OutputEncoder(config.outputs, self.est.outputs, self.est.valid,
                                 calibration=getattr(self.est.variant, "calibration", None))
        self.status = ServiceStatus()
        self.encode = encode
        self.notifier = notifier if notifier is not None else Notifier({})
        self.link = link_for(bus, self.dec.can_filters, self.stop, name)
        self.keeper: RateKeeper | None = None
        self.on_cycle: list[Callable[[float], None]] = []
        """Called after every cycle with its ``now`` (replay and demo record estimates here)."""
        self.cycles = 0
        self.steps = 0
        """Estimator steps run (cycles while waiting for inputs run none)."""
        self.restarts = 0
        self.step_errors = 0
        self.encode_errors = 0
        self.sent = 0
        self.gc_runs = 0
        self.gc_collected = 0
        """Objects the loop's explicit collections freed (0 when it makes no cycles)."""
        self.last_work = 0.0
        self.frames = FrameClock(self.period)
        """The frame-time schedule (play, finish)."""
        # state-change logging and health
        self.report = StatusLog(self.dec)
        self.start_rule = StartRule(self.report.bits, self._on_start)
        """When the estimator is stepped (``start_rule.ready(now, stale_mask)``)."""
        self._step_failing = False
        self._health_step_errors = 0
        self._health_missed = 0
        self._health_due = 0

    # -- one cycle ------------------------------------------------------------------------

    def feed(self, msg: can.Message) -> None:
        """Give one received frame to the decoder (never raises)."""
        self.dec.feed(msg)

    def cycle(self, now: float) -> None:
        """One deadline at ``now`` (s, frame clock): publish, step, encode, send."""
        started = time.perf_counter()
        self.dec.publish(now)
        self.cycle_published(now, started)

    def cycle_published(self, now: float, started: float) -> None:
        """:meth:`cycle` after the publish: the decoder has written the inputs for ``now``
        (the bulk replay writes them from its arrays); ``started`` is the cycle's
        ``time.perf_counter()``."""
        dec = self.dec
        if self.start_rule.ready(now, dec.stale_mask):
            try:
                self.est.step()
            except Exception:  # noqa: BLE001 - the loop must outlive a failing observer
                self.step_errors += 1
                if not self._step_failing:
                    log.exception("estimator step failed (outputs hold their last values)")
                    self._step_failing = True
            else:
                self.steps += 1
                if self._step_failing:
                    log.info("estimator step runs again after %d failures", self.step_errors)
                    self._step_failing = False
        self.cycle_stepped(now, started)

    def cycle_stepped(self, now: float, started: float) -> None:
        """:meth:`cycle_published` after the start-up rule and the step: the status, the
        encode and send, the ``on_cycle`` callbacks."""
        st, dec = self.status, self.dec
        st.rejected_frames = dec.stats.rejected
        st.stale_inputs = dec.stale_mask
        keeper = self.keeper
        if keeper is not None:
            st.overruns = keeper.overruns + keeper.missed
            st.late_cycles = keeper.late
        link = self.link
        if link is not None:
            st.send_errors = link.send_errors
        st.cycle_time_s = self.last_work
        frames = ()
        wire = link is not None and link.sends_wire     # frame structs straight to the socket
        if self.encode:
            try:
                frames = self.enc.encode_wire(now, st) if wire else self.enc.encode(now, st)
            except Exception:  # noqa: BLE001 - never seen; counted and logged if it happens
                self.encode_errors += 1
                if self.encode_errors == 1:
                    log.exception("encoding the outputs failed")
        if link is not None:
            send = link.send_wire if wire else link.send
            for frame in frames:
                if send(frame):
                    self.sent += 1
        self.cycles += 1
        for callback in self.on_cycle:
            callback(now)
        self.last_work = time.perf_counter() - started
        if self.report.stale_changed():
            self.report.log_stale(self.cycles)

    def _on_start(self) -> None:
        """A (re)start by the start-up rule: an estimator that has stepped is reset."""
        if self.steps:
            self.est.reset()
            self.restarts += 1

    # -- frame time (replay, simulated-time demo) ------------------------------------------

    def play(self, msg: can.Message) -> None:
        """Run every cycle due before ``msg.timestamp``, then feed ``msg`` (frame time)."""
        fc = self.frames
        if fc.floor <= msg.timestamp <= fc.due:  # the common case (NaN: below)
            self.dec.feed(msg)
            return
        t = msg.timestamp
        if not math.isfinite(t):
            self.feed(msg)              # the decoder rejects it; it is no clock tick
            return
        if fc.jumps(t):
            self._new_segment(t)
        for deadline in fc.due_before(t):
            self.cycle(deadline)
        self.feed(msg)

    @property
    def segments(self) -> int:
        """Frame time: runs of frames on one clock (1 for a log without jumps)."""
        return self.frames.segments

    def _new_segment(self, t: float) -> None:
        """Restart the frame-time schedule at a frame stamped ``t`` (module docstring)."""
        fc = self.frames
        if fc.t_first is not None:
            last = fc.due - self.period
            log.warning("frame clock jumps by %+.6g s (from %.6f to %.6f): segment %d starts "
                        "there, the estimator restarts", t - last, last, t, fc.segments + 1)
            self.dec.clock_restarted()
            self.start_rule.wait_again()
        fc.start_segment(t)

    def finish(self, t_end: float | None = None) -> None:
        """Run the cycles due up to ``t_end`` (s, frame time; inclusive)."""
        fc = self.frames
        if fc.t_first is None or t_end is None or not math.isfinite(t_end):
            return                      # a non-finite time is no clock tick (and +inf no end)
        if fc.jumps(t_end):
            return                      # not this segment's time (play starts a new one)
        for deadline in fc.due_until(t_end):
            self.cycle(deadline)

    def play_all(self, frames: Iterable[can.Message]) -> float | None:
        """:meth:`play` every frame, then run the cycles due up to the last one; its time."""
        last = None
        for msg in frames:
            self.play(msg)
            if math.isfinite(msg.timestamp):
                last = msg.timestamp
        self.finish(last)
        return last

    def run_frame_time(self, done: threading.Event, poll: float = 0.05) -> None:
        """Receive from the bus, clocked by the frames' timestamps, until ``stop`` is set or
        ``done`` is set and no frame came for ``poll`` s; then run the cycles still due."""
        link = self._require_link()
        link.open()
        last = None
        while not self.stop.is_set():
            msg = link.recv(poll)
            if msg is None:
                if done.is_set():
                    break
                continue
            self.play(msg)
            last = msg.timestamp
        self.finish(last)

    # -- live -----------------------------------------------------------------------------

    def run(self) -> None:
        """The live loop on absolute monotonic deadlines until ``stop`` is set; then the
        calibration's last save."""
        try:
            self._run_live()
        finally:
            if self.calibration is not None:
                self.calibration.close()

    def _run_live(self) -> None:
        link = self._require_link()
        if not self._open_live(link):
            self.notifier.stopping()
            return
        self.notifier.ready(self._status_line())
        log.info("running at %g Hz, %d mapped messages", self.config.rate_hz,
                 len(self.dec.can_filters))
        gc_was_enabled = gc.isenabled()
        gc.collect()
        gc.freeze()
        gc.disable()
        keeper = self.keeper = RateKeeper(self.config.rate_hz)
        try:
            self._live_cycles(link, keeper)
        finally:
            self.notifier.stopping(self._status_line())
            link.shutdown()
            gc.unfreeze()
            if gc_was_enabled:
                gc.enable()
            log_totals(keeper, self.dec)

    def _open_live(self, link: BusLink) -> bool:
        """Open the bus, retrying with the link's backoff; False when ``stop`` came first.
        A bus python-can cannot open at all is a ConfigError on ``bus``."""
        try:
            opened = link.open(raise_setup_errors=True)
        except (can.CanInterfaceNotImplementedError, TypeError) as exc:
            raise ConfigError(self.config.source, "bus",
                              f"python-can cannot open this bus: {exc}") from None
        while not opened:
            if self.stop.wait(link.retry_in()):
                return False
            opened = link.open()
        return True

    def _live_cycles(self, link: BusLink, keeper: RateKeeper) -> None:
        """Sleep to each deadline, read the queued frames, run the cycle, then the once-a-
        while duties (:meth:`_after_cycle`), until ``stop`` is set."""
        stop = self.stop
        drain_budget = DRAIN_SHARE * self.period
        wall = time.time
        sleep = time.sleep
        dec = self.dec
        drain = link.drain
        duties = self._after_cycle(keeper)
        backlog = False
        while not stop.is_set():
            remaining = keeper.remaining()
            if remaining > 0 and backlog:
                # The last read stopped on its budget with frames still queued (a
                # backlog after a stall): read on in the slack before the deadline.
                dec.reading(wall())
                backlog = drain(dec, remaining)
                remaining = keeper.remaining()
            if remaining > 0:
                # Sleep to the deadline: the frames queue in the socket meanwhile and are
                # read in one go below, instead of waking once per frame.
                sleep(remaining)
            # Every frame queued by now, without waiting, for at most DRAIN_SHARE of a
            # period, so that a backlog cannot starve the cycles (the rest is read in the
            # slack above or at the next deadline).  A late loop (a cycle that overran)
            # comes straight here and still reads the bus: without this a step longer
            # than the period would never read it and every input would go stale.  The
            # lateness counts this read (the cycle starts when its inputs are in).  Frames
            # already older than their timeout are counted late and skipped, not decoded
            # (InputDecoder.reading): a backlog costs the receive alone.
            dec.reading(wall())
            backlog = drain(dec, drain_budget)
            keeper.start_cycle()
            self.cycle(wall())
            keeper.end_cycle()
            duties()

    def _after_cycle(self, keeper: RateKeeper) -> Callable[[], None]:
        """The duties after each live cycle, as one function: the watchdog ping (only while
        :meth:`_healthy`), STATUS= and the rejection summary every STATUS_EVERY s, and the
        explicit garbage collection (module docstring)."""
        notifier, clock = self.notifier, keeper.clock
        ping_every = notifier.watchdog_interval
        next_ping = clock() if ping_every is not None else float("inf")
        next_status = clock() + STATUS_EVERY
        gc_every = max(1, int(round(self.config.rate_hz)))
        last_gc = 0
        calibration = self.calibration
        save_every = calibration.every if calibration is not None else float("inf")
        next_save = clock() + save_every

        def duties() -> None:
            nonlocal next_ping, next_status, last_gc, next_save
            now = clock()
            if now >= next_ping:
                if self._healthy():
                    notifier.watchdog()
                next_ping = now + ping_every
            if now >= next_status:
                notifier.status(self._status_line())
                self.report.log_rejected(now)
                next_status = now + STATUS_EVERY
            since_gc = keeper.cycles - last_gc
            if since_gc >= gc_every and (keeper.remaining() > 0.5 * self.period
                                         or since_gc >= GC_FORCE_AFTER * gc_every):
                self.gc_collected += gc.collect()
                self.gc_runs += 1
                last_gc = keeper.cycles
            if now >= next_save and (keeper.remaining() > 0.5 * self.period
                                     or now >= next_save + GC_FORCE_AFTER):
                calibration.save_soon()
                next_save = now + save_every
        return duties

    # -- health, status and logging -------------------------------------------------------

    def _healthy(self) -> bool:
        """See the module docstring; also moves the window to now."""
        keeper = self.keeper
        due = keeper.cycles + keeper.missed
        window_due = due - self._health_due
        window_missed = keeper.missed - self._health_missed
        ok = self.step_errors == self._health_step_errors and window_missed * 2 < max(
            window_due, 1)
        self._health_due, self._health_missed = due, keeper.missed
        self._health_step_errors = self.step_errors
        return ok

    def _status_line(self) -> str:
        return status_line(self.config.rate_hz, self.cycles, self.dec, self.status, self.link,
                           self.keeper)

    @property
    def stale_events(self) -> int:
        """Times one or more inputs went stale after start-up (each logged once)."""
        return self.report.stale_events

    def _require_link(self) -> BusLink:
        if self.link is None:
            raise ValueError("this service has no bus (give bus= to run it live)")
        return self.link

    def close(self) -> None:
        if self.link is not None:
            self.link.shutdown()


__all__ = ["Service"]
