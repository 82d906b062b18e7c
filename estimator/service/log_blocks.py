"""The frames of a log in blocks of arrays (bulk replay): :func:`log_blocks` reads a log
opened by :func:`estimator.service.replay.open_log` into
:class:`~estimator.canbus.frame_block.FrameBlock` s of about :data:`BLOCK` frames, the frames
the per-frame replay reads as :class:`can.Message` objects:

* candump ``.log``: the file is read in chunks of whole lines; one kernel call
  (:mod:`estimator.service.candump_kernel`) parses the common line, every other line goes to
  :func:`~estimator.service.replay.line_frames`, the per-frame replay's reader, so that the
  frames, bad lines and their messages are the same.  With ``strict`` the block stops before
  the first bad line and the error comes after it (the frames before it are replayed first,
  as in the per-frame replay);
* any other format: python-can's reader, as the per-frame replay reads it
  (:func:`~estimator.service.replay.frames_of`: a reader that raises part way ends the log),
  its messages copied into arrays.
"""

from __future__ import annotations

from collections.abc import Iterator

import can
import numpy as np

from estimator.canbus.decode_plan import MAX_PAYLOAD
from estimator.canbus.frame_block import FrameBlock, messages_block
from estimator.errors import ConfigError
from estimator.service.candump_kernel import FRAME, MAX_DATA, POW10, PYTHON, parse_lines

BLOCK = 1 << 16
"""Frames per block (about 6 s of a 10 kHz bus, a few MB of arrays)."""
CHUNK_BYTES = 1 << 21
"""Bytes of candump text read at a time."""


def log_blocks(reader, stats, *, strict: bool = False, path: str = "",
               block: int = BLOCK) -> Iterator[FrameBlock]:
    """The frames of ``reader`` in blocks (module docstring), counted in ``stats``
    (:class:`~estimator.service.replay.LogReadStats`) as the per-frame replay counts them."""
    if isinstance(reader, can.CanutilsLogReader):
        yield from _candump_blocks(reader.file.buffer, stats, strict, path)
        return
    from estimator.service.replay import frames_of

    msgs = []
    for msg in frames_of(reader, stats, path=path):
        msgs.append(msg)
        if len(msgs) == block:
            yield messages_block(msgs)
            msgs = []
    if msgs:
        yield messages_block(msgs)


def _candump_blocks(file, stats, strict: bool, path: str) -> Iterator[FrameBlock]:
    number = 0                          # lines before this chunk
    rest = b""
    while True:
        chunk = file.read(CHUNK_BYTES)
        text = rest + chunk
        if not chunk:
            rest = b""
        else:
            cut = text.rfind(b"\n") + 1
            text, rest = text[:cut], text[cut:]
        if text:
            out, error = _candump_lines(text, number, stats, strict, path)
            number += text.count(b"\n") + (not text.endswith(b"\n"))
            if len(out):
                yield out
            if error is not None:
                raise error
        if not chunk:
            return


def _candump_lines(text: bytes, number: int, stats, strict: bool,
                   path: str) -> tuple[FrameBlock, ConfigError | None]:
    """The frames of whole lines ``text`` (line ``number + 1`` first), and the strict error
    of its first bad line (the frames stop before it) or None."""
    from estimator.service.replay import line_frames

    buf = np.frombuffer(text, np.uint8)
    ends = np.flatnonzero(buf == 10)
    if not text.endswith(b"\n"):
        ends = np.append(ends, len(buf))
    starts = np.empty_like(ends)
    starts[0], starts[1:] = 0, ends[:-1] + 1
    n = len(ends)
    kind = np.empty(n, np.int64)
    t, can_id, size = np.empty(n), np.empty(n, np.int64), np.empty(n, np.int64)
    extended = np.empty(n, np.bool_)
    data = np.empty((n, MAX_DATA), np.uint8)
    parse_lines(buf, starts, ends, kind, t, can_id, extended, size, data, POW10)
    fast = kind == FRAME
    slow = np.flatnonzero(kind == PYTHON)
    flags = extended.astype(np.uint8)          # EXTENDED is bit 0
    error = None
    if not len(slow):
        stats.frames += int(fast.sum())
        return FrameBlock(t[fast], can_id[fast], flags[fast], size[fast], data[fast]), error
    # lines for the per-line reader: in order, their frames between the kernel's
    lines, msgs = [], []
    for j in slow.tolist():
        try:
            got = line_frames(text[starts[j]:ends[j] + 1], number + j + 1, stats, strict, path)
        except ConfigError as exc:
            error = exc
            fast[j:] = False
            break
        lines.append(j)
        msgs.append(got)
    stats.frames += int(fast.sum())
    count = fast.astype(np.int64)
    count[lines] = [len(m) for m in msgs]
    offset = np.cumsum(count) - count
    total = int(count.sum())
    extra = [m for got in msgs for m in got]
    width = max([MAX_DATA] + [min(len(m.data), MAX_PAYLOAD) for m in extra])
    out = FrameBlock(np.empty(total), np.empty(total, np.int64), np.empty(total, np.uint8),
                     np.empty(total, np.int64), np.zeros((total, width), np.uint8))
    at = offset[fast]
    out.t[at], out.can_id[at], out.flags[at], out.size[at] = (t[fast], can_id[fast],
                                                              flags[fast], size[fast])
    out.data[at, :MAX_DATA] = data[fast]
    if extra:
        more = messages_block(extra)
        at = np.concatenate([offset[j] + np.arange(len(got)) for j, got in zip(lines, msgs,
                                                                                 strict=True)])
        out.t[at], out.can_id[at], out.flags[at], out.size[at] = (more.t, more.can_id,
                                                                  more.flags, more.size)
        out.data[at, :more.data.shape[1]] = more.data
    return out, error


__all__ = ["BLOCK", "log_blocks"]
