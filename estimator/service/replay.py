"""Replay: the service driven by a recorded CAN log, in the log's time.

Any log python-can reads (:class:`can.LogReader`: candump ``.log``, ``.asc``, ``.blf``,
``.csv``, ``.trc``, ``.mf4`` with its extra) is played on the schedule of :meth:`Service.play
<estimator.service.loop.Service.play>`, the one the live service uses in frame time, so the
estimates are those of the service on the same frames: by default in blocks of arrays
(:mod:`estimator.service.replay_bulk`), with ``bulk=False`` frame by frame through
``Service.play`` itself (the same results, bit for bit).  There is no bus to send to, so the
output encoder is off (it reads the estimates and changes nothing in them).

Nothing is dropped silently (:class:`ReplayResult` counts it all):

* a candump line that does not parse (truncated, not UTF-8, not a frame) is counted in
  ``bad_lines`` and skipped (``strict=True``: a ConfigError naming the line instead);
* a reader of another format that raises part way (a corrupt ``.asc`` line, a ``.blf`` object
  that does not parse) ends the log there: ``stopped`` says after how many frames and why;
* a ``.blf`` shorter than its header says is ``stopped`` too, with the bytes and frames read;
* a log without a single frame is a ConfigError (nothing to replay);
* a timestamp jump or a clock restart starts a new segment (``segments``; Service.play).

The estimates are streamed to ``out`` (CSV and/or MDF 4, one row per cycle and mode, in
chunks: :mod:`estimator.service.replay_output`) as they are made, so memory does not grow
with the log; ``keep_rows=True`` also keeps them (``recorder``) for a caller that wants them
as arrays.
"""

from __future__ import annotations

import gc
import io
import os
import sys
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import can

from estimator.errors import ConfigError
from estimator.observer_config import ObserverConfig
from estimator.service.estimates import EstimateRecorder
from estimator.service.log_blocks import log_blocks
from estimator.service.loop import Service
from estimator.service.replay_bulk import Stages, play_blocks
from estimator.service.replay_modes import ModeFollowers
from estimator.service.replay_output import RowChunks, sinks_for
from estimator.service_config import ServiceConfig


@dataclass
class LogReadStats:
    """What reading a log met besides frames."""

    frames: int = 0                 # frames read (python-can's messages, error frames too)
    bad_lines: int = 0              # candump lines that did not parse, skipped
    first_bad: str = ""             # "line N: problem" of the first of them
    stopped: str = ""               # why the reader ended before the end of the file, or ""

    @property
    def data_lost(self) -> bool:
        return bool(self.bad_lines or self.stopped)


@dataclass
class ReplayResult:
    frames: int             # frames read from the log
    cycles: int             # estimator cycles run
    log_seconds: float      # sum of the segments' spans of timestamps, s
    wall_seconds: float     # time the replay took, s
    service: Service
    read: LogReadStats = field(default_factory=LogReadStats)
    rows: int = 0           # estimate rows written (one per cycle)
    recorder: EstimateRecorder | None = None    # the rows, with keep_rows=True
    followers: ModeFollowers | None = None      # the other modes' estimators, with also=
    stages: dict[str, float] | None = None
    """Bulk replay: seconds spent reading, decoding, stepping and writing (replay_bulk)."""
    steady_cycles: int = 0
    """Bulk replay: cycles run by its compiled loop (estimator.service.replay_cycles)."""

    @property
    def speed(self) -> float:
        """Log seconds per wall second (how many times faster than real time)."""
        return self.log_seconds / self.wall_seconds if self.wall_seconds > 0 else float("inf")

    @property
    def data_lost(self) -> bool:
        """True when part of the log was not read (bad lines, a reader that stopped)."""
        return self.read.data_lost


def open_log(path: str | Path) -> can.io.MessageReader:
    """:class:`can.LogReader` on ``path``; an unreadable file or format is a ConfigError."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(str(path), "", "log file not found")
    try:
        return can.LogReader(str(path))
    except Exception as exc:  # noqa: BLE001 - python-can's readers raise many kinds
        raise ConfigError(str(path), "", f"not a log python-can reads "
                          f"({type(exc).__name__}: {exc})") from None


_CAN_ERR_FLAG = 0x20000000      # an error frame's ID flag in candump logs (python-can's rule)
_RX = {"R": True, "r": True, "T": False, "t": False}


def frames_of(reader, stats: LogReadStats | None = None, *, strict: bool = False,
              path: str = "") -> Iterator[can.Message]:
    """The frames of ``reader`` (from :func:`open_log`), as python-can reads them.

    For candump ``.log`` files, the common line (``(t) channel ID#hexdata`` with an optional
    ``R``/``T``: a classic data frame, no error flag) is parsed here, about 2 us a frame less
    than python-can's reader (``bytearray.fromhex`` instead of one ``int`` per byte), into the
    same :class:`can.Message`; every other line (FD, remote, error frames, anything odd) goes
    to python-can's own parser, so that the frames are python-can's
    (tests/test_service_replay_reader.py compares the two line by line).  A line neither
    parses (or one not UTF-8) is counted in ``stats`` and skipped; with ``strict`` it is a
    ConfigError ``path: line N: problem``.  Another format's reader that raises ends the
    frames there (``stats.stopped``); a ``.blf`` shorter than its header says, too."""
    stats = stats if stats is not None else LogReadStats()
    if not isinstance(reader, can.CanutilsLogReader):
        yield from _other_frames(reader, stats, path)
        return
    number = 0
    for raw in reader.file.buffer:
        number += 1
        yield from line_frames(raw, number, stats, strict, path)


def line_frames(raw: bytes, number: int, stats: LogReadStats, strict: bool = False,
                path: str = "") -> list[can.Message]:
    """The frames of line ``number`` (``raw``, bytes) of a candump log, counted in ``stats``
    (:func:`frames_of`; a line that does not parse is counted and gives none)."""
    try:
        line = raw.decode("ascii")
    except UnicodeDecodeError as exc:
        _bad_line(stats, strict, path, number, f"not ASCII text (byte 0x{raw[exc.start]:02x})")
        return []
    parts = line.split()
    n = len(parts)
    if n == 3 or (n == 4 and parts[3] in _RX):
        cid, sep, data = parts[2].partition("#")
        if sep and data[:1] not in ("#", "r", "R"):
            try:
                can_id = int(cid, 16)
                payload = bytearray.fromhex(data) if not len(data) % 2 else None
                ts = float(parts[0][1:-1]) if parts[0][:1] == "(" else None
            except ValueError:
                payload = None
            if payload is not None and ts is not None and not can_id & _CAN_ERR_FLAG:
                ch = parts[1]
                stats.frames += 1
                return [can.Message(timestamp=ts, arbitration_id=can_id & 0x1FFFFFFF,
                                    is_extended_id=len(cid) > 3, is_remote_frame=False,
                                    is_fd=False, is_rx=_RX[parts[3]] if n == 4 else True,
                                    bitrate_switch=False, error_state_indicator=False,
                                    dlc=len(payload), data=payload,
                                    channel=int(ch) if ch.isdigit() else ch)]
    if not n:
        return []
    try:
        msgs = list(can.CanutilsLogReader(io.StringIO(line)))
    except Exception as exc:  # noqa: BLE001 - python-can's parser raises many kinds
        _bad_line(stats, strict, path, number, f"not a candump frame "
                  f"({type(exc).__name__}: {exc})")
        return []
    stats.frames += len(msgs)
    return msgs


def _bad_line(stats: LogReadStats, strict: bool, path: str, number: int, problem: str) -> None:
    if strict:
        raise ConfigError(path, f"line {number}", f"{problem} (strict: the replay stops at the "
                          "first bad line)")
    stats.bad_lines += 1
    if not stats.first_bad:
        stats.first_bad = f"line {number}: {problem}"


def _other_frames(reader, stats: LogReadStats, path: str) -> Iterator[can.Message]:
    """Frames of a reader that cannot resume after an error: it ends the log there."""
    frames = iter(reader)
    while True:
        try:
            msg = next(frames)
        except StopIteration:
            break
        except Exception as exc:  # noqa: BLE001 - python-can's readers raise many kinds
            stats.stopped = (f"unreadable after frame {stats.frames} "
                             f"({type(exc).__name__}: {exc or 'no detail'})")
            return
        stats.frames += 1
        yield msg
    if isinstance(reader, can.BLFReader) and path:
        size = os.path.getsize(path)
        if reader.file_size and size < reader.file_size:
            stats.stopped = (f"truncated: {size} of {reader.file_size} bytes in the file, "
                             f"{stats.frames} frames read of the {reader.object_count} objects "
                             "its header counts")


def replay(log_path: str | Path, config: ServiceConfig, *,
           out: str | Path | Sequence[str | Path] | None = None, keep_rows: bool = False,
           strict: bool = False, progress: Progress | None = None,
           also: dict[str, ObserverConfig] | None = None, bulk: bool = True) -> ReplayResult:
    """Run the service over every frame of ``log_path``; estimates streamed to ``out`` (a
    path or several: CSV, or MDF 4 for ``.mf4``/``.mdf``, :mod:`estimator.service.replay_output`)
    and, with ``keep_rows``, kept in ``result.recorder``.  ``also`` (mode -> observer config)
    runs those modes too over the same decode (:mod:`estimator.service.replay_modes`); the
    tables then have a ``mode`` column.  A log without frames is a ConfigError.

    ``bulk`` (default) parses and decodes the log in blocks of arrays
    (:mod:`estimator.service.replay_bulk`; ``result.stages`` says where the time went);
    ``bulk=False`` plays it frame by frame through :meth:`Service.play`, with the same
    results bit for bit."""
    service = Service(config, None, encode=False)   # no bus: nothing to encode for
    recorder = EstimateRecorder(service.est) if keep_rows else None
    if recorder is not None:
        service.on_cycle.append(recorder)
    followers = ModeFollowers(service, also) if also else None
    if followers is not None:
        service.on_cycle.append(followers)
    reader = open_log(log_path)
    paths = [] if out is None else [out] if isinstance(out, str | Path) else list(out)
    writer = None
    if paths:
        ests = [(config.observer.mode, service.est)] + (followers.ests if followers else [])
        writer = RowChunks(ests, sinks_for(paths, multi_mode=followers is not None))
        service.on_cycle.append(writer)
    started = time.perf_counter()
    read = LogReadStats()
    stages = None
    try:
        if bulk:
            stages = Stages()
            span = _play_bulk(service, reader, read, strict, str(log_path), progress, stages,
                              writer)
        else:
            span = _play(service, frames_of(reader, read, strict=strict, path=str(log_path)),
                         reader, read, progress)
    finally:
        reader.stop()
        if writer is not None:
            closing = time.perf_counter()
            writer.close()
            if stages is not None:
                stages.write += time.perf_counter() - closing
    wall = time.perf_counter() - started
    if progress is not None:
        progress.update(os.path.getsize(log_path), read.frames)
        progress.close()
    if read.frames == 0:
        problem = "no frames in the log"
        if read.stopped or read.bad_lines:
            problem += f" ({read.stopped or read.first_bad})"
        raise ConfigError(str(log_path), "", problem)
    return ReplayResult(frames=read.frames, cycles=service.cycles, log_seconds=span,
                        wall_seconds=wall, service=service, read=read,
                        rows=writer.rows if writer is not None else service.cycles,
                        recorder=recorder, followers=followers,
                        stages=stages.as_dict() if stages is not None else None,
                        steady_cycles=stages.steady_cycles if stages is not None else 0)


def _play(service: Service, frames_in: Iterator[can.Message], reader, read: LogReadStats,
          progress: Progress | None) -> float:
    """Every frame through ``service.play``, then the cycles due up to the last; the sum of
    the segments' spans of timestamps (s)."""
    first = last = None
    span = 0.0
    segments = 0
    # As in the live loop (estimator.service.loop): the replay makes no reference cycles, so
    # the collector is held off while it runs (automatic collections rescan every live object).
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        for msg in frames_in:
            if msg.is_error_frame:
                service.feed(msg)       # counted as unmapped; never a clock tick
                continue
            service.play(msg)
            t = msg.timestamp
            if service.segments != segments:    # a new segment (or the first): its own span
                if first is not None:
                    span += last - first
                segments, first, last = service.segments, t, t
            elif first is not None and t > last:
                last = t
            if progress is not None and read.frames % 2048 == 0:
                progress.update(_position(reader), read.frames)
        service.finish(last)
    finally:
        if gc_was_enabled:
            gc.enable()
    if first is not None:
        span += last - first
    return span


def _play_bulk(service: Service, reader, read: LogReadStats, strict: bool, path: str,
               progress: Progress | None, stages: Stages, writer: RowChunks | None) -> float:
    """:func:`_play` in blocks of arrays (:func:`estimator.service.replay_bulk.play_blocks`)."""
    def on_block(_frames: int) -> None:
        if progress is not None:
            progress.update(_position(reader), read.frames)

    gc_was_enabled = gc.isenabled()
    gc.disable()                # as in _play
    try:
        return play_blocks(service, log_blocks(reader, read, strict=strict, path=path),
                           on_block=on_block, stages=stages,
                           sink_seconds=(lambda: writer.seconds) if writer is not None
                           else None)
    finally:
        if gc_was_enabled:
            gc.enable()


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


__all__ = ["LogReadStats", "Progress", "ReplayResult", "frames_of", "open_log", "replay"]
