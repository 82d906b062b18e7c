"""The daemon's self-calibration across restarts: restored at start, saved while it runs and
at a clean stop (``estimator run`` only; docs/service.md, Self-calibration).

:meth:`CalibrationKeeper.start` decides whether there is anything to keep: the ``fused`` mode
with ``fused.calibration.enabled`` and a state directory (estimator.calibration.settings) whose
lock (estimator.calibration.lock) this process holds; otherwise it logs why not and returns
None.  It then restores the stored file (estimator.calibration.store) when it is whole and was
learnt on the same vehicle parameters, and says what it did in one log line:

* ``calibration restored from F (saved at T, learning since S; 3 of 6 quantities valid)``;
* ``no stored calibration in D: starting from nominal values``;
* WARNING ``calibration F ignored: the vehicle parameters changed since it was saved (...)``;
* WARNING ``calibration F ignored: WHY; starting from nominal values (the file is left as it
  is until the next save replaces it)``.

Saving: :meth:`save_soon` (from the live loop, every ``save_every`` s) takes a snapshot and, only
when a value or a validity changed since the last save or the restore, encodes it (tens of
microseconds) and hands the bytes to a writer thread, which writes the file atomically: the
fsync's wait (milliseconds on flash, more on a busy card) happens outside the loop and without
the GIL.  A newer snapshot replaces one still waiting.  A failed write is counted
(``save_errors``) and logged as a WARNING when saving starts failing and as INFO when it works
again; never fatal.  :meth:`close` (a clean stop, SIGTERM/SIGINT/SIGHUP) ends the thread, writes
the last snapshot in the caller's thread when it changed, releases the lock and logs the totals.
"""

from __future__ import annotations

import logging
import threading
import time

import numpy as np

from estimator.calibration import store
from estimator.calibration.lock import StateLock
from estimator.calibration.settings import Persistence

log = logging.getLogger("estimator.calibration")

JOIN_TIMEOUT = 2.0
"""s a stop waits for a write under way in the thread before it writes the last one itself."""


class CalibrationKeeper:
    """Persistence of one daemon's calibration (module doc); :meth:`start` makes one."""

    def __init__(self, settings: Persistence, calibration, vehicle, mode: str, dt: float,
                 lock: StateLock) -> None:
        self.settings = settings
        self.path = settings.file
        self.every = settings.save_every
        self.calibration = calibration
        self.vehicle, self.mode, self.dt = vehicle, mode, dt
        self.fingerprint = store.fingerprint(vehicle)
        self.lock = lock
        self.since = store.now_text()
        self.saves = 0
        self.save_errors = 0
        self.unchanged = 0
        """Saves skipped because nothing changed since the last one."""
        self.write_times: list[float] = []
        """s per write (open to the directory's fsync), the last 100."""
        self.encode_time = 0.0
        """s, the last snapshot and encoding in the loop's thread."""
        self._last = self._state()
        self._failing = False
        self._pending: bytes | None = None
        self._closing = False
        self._cv = threading.Condition()
        self._thread = threading.Thread(target=self._writer, name="calibration-save",
                                        daemon=True)

    @classmethod
    def start(cls, config, estimator) -> CalibrationKeeper | None:
        """The keeper of service config ``config`` for ``estimator`` (the facade), restored;
        None (and one log line why) when nothing is kept."""
        settings: Persistence = config.calibration
        calibration = getattr(estimator.variant, "calibration", None)
        mode = config.observer.mode
        if calibration is None:
            log.info("calibration: none to keep (mode %s has no self-calibration)", mode)
            return None
        if not calibration.enabled:
            log.info("calibration: not restored or saved (fused.calibration.enabled is false "
                     "in %s)", config.observer.source or "the observer config")
            return None
        if settings.state_dir is None:
            log.info("calibration: not kept across restarts (%s)", settings.why)
            return None
        lock = StateLock(settings.state_dir)
        try:
            if not lock.acquire():
                log.warning("calibration: not kept across restarts: %s is in use by another "
                            "estimator (PID %s)", settings.state_dir, lock.holder())
                return None
        except OSError as exc:
            log.warning("calibration: not kept across restarts: cannot lock %s (%s)",
                        lock.path, exc)
            return None
        keeper = cls(settings, calibration, config.vehicle, mode, float(config.observer.dt),
                     lock)
        keeper.restore()
        keeper._thread.start()
        return keeper

    # -- start ------------------------------------------------------------------------------

    def restore(self) -> None:
        """Load the stored file into the calibration where it fits (module doc)."""
        path = self.path
        try:
            stored = store.load(path)
        except store.Unusable as exc:
            log.warning("calibration %s ignored: %s; starting from nominal values (the file is "
                        "left as it is until the next save replaces it)", path, exc)
            return
        except OSError as exc:
            log.warning("calibration %s ignored: cannot read it (%s); starting from nominal "
                        "values", path, exc)
            return
        if stored is None:
            log.info("no stored calibration in %s: starting from nominal values",
                     self.settings.state_dir)
            return
        if stored.fingerprint != self.fingerprint:
            log.warning("calibration %s ignored: the vehicle parameters changed since it was "
                        "saved at %s (learnt on %s, now %s); starting from nominal values",
                        path, stored.saved_at, stored.vehicle_file or "?",
                        self.vehicle.source or "?")
            return
        self.calibration.restore(stored.values, stored.valid)
        self.since = stored.since
        self._last = self._state()
        log.info("calibration restored from %s (saved at %s, learning since %s; %d of %d "
                 "quantities valid)", path, stored.saved_at, stored.since, stored.n_valid(),
                 len(stored.valid))

    # -- saving -----------------------------------------------------------------------------

    def _state(self) -> tuple[bytes, bytes]:
        cal = self.calibration
        return cal.values.rows.tobytes(), cal.valid.rows.tobytes()

    def changed(self) -> bool:
        """True when a value or a validity differs from the last save (or the restore)."""
        return self._state() != self._last

    def _encode(self) -> bytes:
        cal = self.calibration
        self._last = self._state()
        return store.encode(cal.snapshot(), cal.valid_snapshot(),
                            vehicle_file=self.vehicle.source, vehicle_fingerprint=self.fingerprint,
                            mode=self.mode, dt=self.dt, since=self.since,
                            saved_at=store.now_text())

    def save_soon(self) -> None:
        """From the loop: hand a changed snapshot to the writer thread (module doc)."""
        started = time.perf_counter()
        if not self.changed():
            self.unchanged += 1
            return
        data = self._encode()
        with self._cv:
            self._pending = data
            self._cv.notify()
        self.encode_time = time.perf_counter() - started

    def _writer(self) -> None:
        while True:
            with self._cv:
                while self._pending is None and not self._closing:
                    self._cv.wait()
                if self._pending is None:
                    return
                data, self._pending = self._pending, None
            self._write(data)

    def _write(self, data: bytes) -> bool:
        started = time.perf_counter()
        try:
            store.write_atomic(self.path, data)
        except OSError as exc:
            self.save_errors += 1
            if not self._failing:
                log.warning("calibration: cannot save %s (%s); the service runs on, the next "
                            "save is tried in %g s", self.path, exc, self.every)
                self._failing = True
            return False
        self.write_times = self.write_times[-99:] + [time.perf_counter() - started]
        self.saves += 1
        if self._failing:
            log.info("calibration: saved %s again after %d failed saves", self.path,
                     self.save_errors)
            self._failing = False
        else:
            log.debug("calibration saved to %s (%.2f ms)", self.path,
                      1e3 * self.write_times[-1])
        return True

    def close(self) -> None:
        """A clean stop: the last snapshot saved when it changed, the lock released (once)."""
        if self._closing:
            return
        with self._cv:
            self._closing = True
            self._cv.notify()
        if self._thread.is_alive():
            self._thread.join(JOIN_TIMEOUT)
        if self._thread.is_alive():     # a write hangs (the disk): do not race it
            final = f"not saved (a save under way did not end in {JOIN_TIMEOUT:g} s)"
        else:
            with self._cv:
                pending, self._pending = self._pending, None
            data = pending if pending is not None else (
                self._encode() if self.changed() else None)
            final = "unchanged since the last save"
            if data is not None:
                final = (f"saved to {self.path}" if self._write(data)
                         else "not saved (write failed)")
        self.lock.release()
        times = np.array(self.write_times) * 1e3
        spread = (f" (write {np.median(times):.2f} ms median, {times.max():.2f} ms max)"
                  if len(times) else "")
        log.info("calibration at stop: %s; %d saves%s, %d failed, %d skipped unchanged",
                 final, self.saves, spread, self.save_errors, self.unchanged)
