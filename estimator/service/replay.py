"""Replay: the service driven by a recorded CAN log, in the log's time.

Any log python-can reads (:class:`can.LogReader`: candump ``.log``, ``.asc``, ``.blf``,
``.csv``, ``.trc``, ``.mf4`` with its extra) is played frame by frame through
:meth:`Service.play <estimator.service.loop.Service.play>`, the schedule the live service uses
in frame time, so the estimates are those of the service on the same frames.  There is no bus
to send to, so the output encoder is off (it reads the estimates and changes nothing in them).
"""

from __future__ import annotations

import gc
import io
import os
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import can

from estimator.config import ServiceConfig
from estimator.errors import ConfigError
from estimator.service.estimates import EstimateRecorder
from estimator.service.loop import Service


@dataclass
class ReplayResult:
    frames: int             # frames read from the log
    cycles: int             # estimator cycles run
    log_seconds: float      # span of the log's timestamps, s
    wall_seconds: float     # time the replay took, s
    recorder: EstimateRecorder
    service: Service

    @property
    def speed(self) -> float:
        """Log seconds per wall second (how many times faster than real time)."""
        return self.log_seconds / self.wall_seconds if self.wall_seconds > 0 else float("inf")


def open_log(path: str | Path) -> can.io.MessageReader:
    """:class:`can.LogReader` on ``path``; an unreadable file or format is a ConfigError."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(str(path), "", "log file not found")
    try:
        return can.LogReader(str(path))
    except (ValueError, ImportError, OSError) as exc:
        raise ConfigError(str(path), "", f"not a log python-can reads ({exc})") from None


_CAN_ERR_FLAG = 0x20000000      # an error frame's ID flag in candump logs (python-can's rule)
_RX = {"R": True, "r": True, "T": False, "t": False}


def frames_of(reader) -> Iterator[can.Message]:
    """The frames of ``reader`` (from :func:`open_log`), as python-can reads them.

    For candump ``.log`` files, the common line (``(t) channel ID#hexdata`` with an optional
    ``R``/``T``: a classic data frame, no error flag) is parsed here, about 2 us a frame less
    than python-can's reader (``bytearray.fromhex`` instead of one ``int`` per byte), into the
    same :class:`can.Message`; every other line (FD, remote, error frames, anything odd) goes
    to python-can's own parser, so that the frames and the errors are python-can's
    (tests/test_service_replay_reader.py compares the two line by line)."""
    if not isinstance(reader, can.CanutilsLogReader):
        yield from reader
        return
    message, fromhex = can.Message, bytearray.fromhex
    for line in reader.file:
        parts = line.split()
        n = len(parts)
        if n == 3 or (n == 4 and parts[3] in _RX):
            cid, sep, data = parts[2].partition("#")
            if sep and data[:1] not in ("#", "r", "R"):
                try:
                    can_id = int(cid, 16)
                    payload = fromhex(data) if not len(data) % 2 else None
                except ValueError:
                    payload = None
                if payload is not None and not can_id & _CAN_ERR_FLAG:
                    ts, ch = parts[0], parts[1]
                    yield message(timestamp=float(ts[1:-1]), arbitration_id=can_id & 0x1FFFFFFF,
                                  is_extended_id=len(cid) > 3, is_remote_frame=False,
                                  is_fd=False, is_rx=_RX[parts[3]] if n == 4 else True,
                                  bitrate_switch=False, error_state_indicator=False,
                                  dlc=len(payload), data=payload,
                                  channel=int(ch) if ch.isdigit() else ch)
                    continue
        if n:
            yield from can.CanutilsLogReader(io.StringIO(line))


def replay(log_path: str | Path, config: ServiceConfig, *,
           progress: Progress | None = None) -> ReplayResult:
    """Run the service over every frame of ``log_path``; the estimates are in ``recorder``."""
    service = Service(config, None, encode=False)   # no bus: nothing to encode for
    recorder = EstimateRecorder(service.est)
    service.on_cycle.append(recorder)
    reader = open_log(log_path)
    size = os.path.getsize(log_path)
    first = last = None
    frames = 0
    started = time.perf_counter()
    frames_in = frames_of(reader)
    # As in the live loop (estimator.service.loop): the replay makes no reference cycles (frames
    # and rows are freed or kept by reference counting), so the collector is held off while it
    # runs; automatic collections rescan every recorded row (and in a process that holds a
    # simulation, every frame of it): 70x -> 117x real time in `estimator bench loop`.
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        while True:
            try:
                msg = next(frames_in)
            except StopIteration:
                break
            except Exception as exc:  # noqa: BLE001 - python-can's readers raise many kinds
                raise ConfigError(str(log_path), f"after frame {frames}",
                                  f"log unreadable ({type(exc).__name__}: {exc})") from None
            if msg.is_error_frame:
                service.feed(msg)       # counted as unmapped; never a clock tick
                continue
            service.play(msg)
            if first is None:
                first = msg.timestamp
            last = msg.timestamp
            frames += 1
            if progress is not None and frames % 2048 == 0:
                progress.update(_position(reader), frames)
    finally:
        reader.stop()
        if gc_was_enabled:
            gc.enable()
    service.finish(last)
    wall = time.perf_counter() - started
    if progress is not None:
        progress.update(size, frames)
        progress.close()
    return ReplayResult(frames=frames, cycles=service.cycles,
                        log_seconds=(last - first) if first is not None else 0.0,
                        wall_seconds=wall, recorder=recorder, service=service)


def _position(reader) -> int | None:
    f = getattr(reader, "file", None)
    for obj in (getattr(f, "buffer", None), f):
        try:
            return int(obj.tell())
        except (AttributeError, OSError, ValueError):
            continue
    return None


class Progress:
    """A one-line progress bar on a stream (stderr), drawn only once a run lasts ``after`` s.

    ``update(done, frames)`` with ``done`` out of ``total`` (bytes of the log; None when the
    position is unknown).  On a terminal it redraws in place at most 10 times a second;
    elsewhere (a pipe, the journal) it writes a plain line every 10 %.
    """

    def __init__(self, total: int | None, stream=None, *, after: float = 0.5,
                 width: int = 30) -> None:
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.after = after
        self.width = width
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.started = time.monotonic()
        self._drawn = 0.0
        self._decile = -1
        self.shown = False

    def update(self, done: int | None, frames: int) -> None:
        now = time.monotonic()
        if now - self.started < self.after:
            return
        frac = min(max(done / self.total, 0.0), 1.0) if done is not None and self.total else None
        if self.tty:
            if now - self._drawn < 0.1 and (frac is None or frac < 1.0):
                return
            self._drawn = now
            if frac is None:
                line = f"\rreplay: {frames} frames, {now - self.started:.1f} s"
            else:
                fill = int(round(frac * self.width))
                line = (f"\rreplay [{'#' * fill}{'.' * (self.width - fill)}] {frac * 100:5.1f} %"
                        f"  {frames} frames  {now - self.started:.1f} s")
            self.stream.write(line)
        else:
            decile = int(frac * 10) if frac is not None else int(now - self.started) // 10
            if decile == self._decile:
                return
            self._decile = decile
            what = f"{frac * 100:.0f} %" if frac is not None else f"{now - self.started:.0f} s"
            self.stream.write(f"replay: {what}, {frames} frames\n")
        self.shown = True
        self.stream.flush()

    def close(self) -> None:
        if self.shown and self.tty:
            self.stream.write("\n")
            self.stream.flush()


__all__ = ["Progress", "ReplayResult", "open_log", "replay"]
