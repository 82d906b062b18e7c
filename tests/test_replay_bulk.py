"""The bulk replay (estimator.service.replay_bulk) against the per-frame replay: the same
estimates, CSV bytes, decoder counts (rejections by signal in the same order), segments,
restarts, span and log lines, on the simulator's log with faults; and its candump parser
(estimator.service.candump_kernel, log_blocks) against the per-line reader, line by line.

Real parts throughout: the simulator's frames written as real logs by python-can, the shipped
config, the replay a user runs.
"""

from __future__ import annotations

import functools
import logging
import math

import can
import cantools
import numpy as np
import pytest
from test_service_replay_reader import LINES

from estimator.canbus.frame_block import messages_block
from estimator.errors import ConfigError
from estimator.resources import DBC_DIR
from estimator.service import log_blocks as log_blocks_module
from estimator.service import replay as replay_module
from estimator.service import replay_bulk
from estimator.service.candump_kernel import FRAME, MAX_DATA, POW10, parse_lines
from estimator.service.log_blocks import log_blocks
from estimator.service.replay import LogReadStats, frames_of, line_frames, open_log, replay
from estimator.service.replay_output import RowChunks

MORE_LINES = [
    "(1.5)vcan0 123#00",                    # no space after the stamp
    "(1.5) vcan0 123#00 R x",               # five fields
    "(1e3) vcan0 123#00",                   # float() reads it, the kernel does not
    "(+1.5) vcan0 123#00",
    "(1.5) vcan0 0x12#00",                  # int(_, 16) takes 0x
    "(1.5) vcan0 1_2#00",
    "(1.5) vcan0 123#001122334455667788",   # 9 bytes on a classic line
    "\t(1.5)\tvcan0\t123#00\t",
    "(1.5) vcan0 123#00\r",
    "(9007199254.740993) vcan0 123#00",     # 2**53 + 1 as digits: float() rounds it
    "(9007199254.740991) vcan0 123#00",     # 2**53 - 1: the kernel's largest
    "(0.1) vcan0 1FFFFFFF#00",
    "(0.1) vcan0 3FFFFFFF#00",               # the error flag
    "(0.1) vcan0 123456789#00",              # nine digits
    "(1.5) vcan0 123#00 RX",
    "(1.5) vc\xe4n0 123#00",
    "(1.5) vcan0 123#00\x0b",
    "(1.5) vcan0 123#0g",
    "(1.5) vcan0 123#00 R",
    "(.5) vcan0 123#00",
    "(5.) vcan0 123#00",
    "(1.2.3) vcan0 123#00",
    "() vcan0 123#00",
    "(1.5) vcan0 #00",
    "(1.5) 12 123#0011",
    "(0.0000000000000000000001) vcan0 123#00",
    "(0.00000000000000000000001) vcan0 123#00",
    "   ",
    "\x1c",
]


def _parse(text: bytes):
    buf = np.frombuffer(text, np.uint8)
    starts, ends = np.array([0]), np.array([len(buf)])
    kind, t = np.zeros(1, np.int64), np.zeros(1)
    can_id, size = np.zeros(1, np.int64), np.zeros(1, np.int64)
    extended, data = np.zeros(1, np.bool_), np.zeros((1, MAX_DATA), np.uint8)
    parse_lines(buf, starts, ends, kind, t, can_id, extended, size, data, POW10)
    return int(kind[0]), float(t[0]), int(can_id[0]), bool(extended[0]), bytes(
        data[0, :size[0]])


@pytest.mark.parametrize("line", LINES + MORE_LINES)
def test_a_line_the_kernel_parses_is_the_per_line_readers_frame(line):
    raw = line.encode("latin-1")
    kind, t, can_id, extended, data = _parse(raw)
    stats = LogReadStats()
    try:
        msgs = line_frames(raw + b"\n", 1, stats)
    except ConfigError:
        msgs = None
    if kind != FRAME:
        return                              # the per-line reader decides what it is
    (m,) = msgs
    assert not (m.is_fd or m.is_remote_frame or m.is_error_frame)
    assert (t, can_id, extended, data) == (m.timestamp, m.arbitration_id, m.is_extended_id,
                                           bytes(m.data))
    assert math.copysign(1, t) == math.copysign(1, m.timestamp)


def test_the_kernel_takes_the_common_lines():
    for line in ("(0.000200) vcan0 0B0#D400AC17AE170000 R", "(1700000000.123456) can0 123#",
                 "(1.5) 0 18FF0115#0102030405060708"):
        assert _parse(line.encode())[0] == FRAME, line


def _arrays(block):
    return [block.t.tolist(), block.can_id.tolist(), block.flags.tolist(),
            block.size.tolist(), [bytes(r[:n]) for r, n in zip(block.data, block.size,
                                                                strict=True)]]


@pytest.mark.parametrize("chunk", [1 << 21, 64])
def test_log_blocks_are_the_frames_the_per_frame_reader_reads(tmp_path, monkeypatch, chunk):
    monkeypatch.setattr(log_blocks_module, "CHUNK_BYTES", chunk)
    path = tmp_path / "all.log"
    path.write_bytes("\n".join(LINES + MORE_LINES).encode("latin-1"))   # no final newline
    ours, theirs = LogReadStats(), LogReadStats()
    blocks = list(log_blocks(open_log(path), ours))
    msgs = list(frames_of(open_log(path), theirs))
    got = [sum((_arrays(b)[k] for b in blocks), []) for k in range(5)]
    assert got == _arrays(messages_block(msgs))
    assert ours == theirs and ours.bad_lines > 3


# --------------------------------------------------------------------- the log with faults

def _msg(f, **kw):
    fields = dict(timestamp=f.timestamp, arbitration_id=f.arbitration_id,
                  is_extended_id=f.is_extended_id, data=f.data)
    fields.update(kw)
    return can.Message(**fields, check=False)


def _faulty_frames(weave) -> list[can.Message]:
    """The weave with every fault the replay handles: a message gone for 1 s (stale), a bus
    silence of 1.5 s (restart), checksum, length, counter and NaN-stamp faults, unmapped,
    remote and error frames, frames 0.3 s early, a jump of 1e6 s and back, and the whole run
    again from its start (a clock restart)."""
    db = cantools.database.load_file(str(DBC_DIR / "vehicle.dbc"))
    rates = db.get_message_by_name("IMU_RATES").frame_id
    frames = [f for f in weave.frames if not (f.arbitration_id == rates
                                              and 2.0 <= f.timestamp < 3.0)]
    frames = [f for f in frames if not 3.5 <= f.timestamp < 5.0]
    out = []
    for i, f in enumerate(frames):
        if i == 300:
            out.append(_msg(f, data=bytes(len(f.data))))                # checksum 0
        elif i == 310:
            out.append(_msg(f, data=f.data[:-1]))                       # length
        elif i == 320:
            out += [f, f]                                               # counter repeat
        elif i == 330:
            out.append(_msg(f, timestamp=math.nan))
        elif i == 340:
            out += [f, _msg(f, arbitration_id=0x7AB)]                   # unmapped
        elif i == 350:
            out += [f, _msg(f, is_remote_frame=True, data=b"")]
        elif i == 360:
            out += [f, _msg(f, is_error_frame=True, arbitration_id=0x80, data=bytes(8))]
        elif i % 20 == 7 and f.timestamp > 1.0:
            out.append(_msg(f, timestamp=f.timestamp - 0.3))
        elif i == len(frames) // 3:
            out.append(_msg(f, timestamp=f.timestamp + 1e6))
        else:
            out.append(f)
    return out + list(weave.frames)


def _write(path, frames):
    with can.Logger(str(path)) as writer:
        for f in frames:
            writer(f)
    return path


def _run(log, config, bulk, caplog, out, keep_rows=True):
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="estimator.service"):
        result = replay(log, config, out=out, keep_rows=keep_rows, bulk=bulk)
    return result, [r.getMessage() for r in caplog.records]


def _same(a, b, out_a, out_b, lines_a, lines_b):
    sa, sb = a.service, b.service
    if a.recorder is not None:
        assert a.recorder.rows == b.recorder.rows                   # every float, bit for bit
    assert out_a.read_bytes() == out_b.read_bytes()
    da, db = sa.dec.stats, sb.dec.stats
    assert da == db
    assert list(da.rejections_by_signal.items()) == list(db.rejections_by_signal.items())
    assert (a.frames, a.cycles, a.rows, a.log_seconds, a.read) == (
        b.frames, b.cycles, b.rows, b.log_seconds, b.read)
    assert (sa.segments, sa.steps, sa.restarts, sa.step_errors, sa.stale_events) == (
        sb.segments, sb.steps, sb.restarts, sb.step_errors, sb.stale_events)
    assert lines_a == lines_b


@pytest.mark.parametrize(("chunk", "keep_rows"), [(1 << 21, True), (4096, True),
                                                 (1 << 21, False), (4096, False)])
def test_bulk_replay_of_a_log_with_faults_is_the_per_frame_replay(tmp_path, weave,
                                                                  service_config, caplog,
                                                                  monkeypatch, chunk,
                                                                  keep_rows):
    """With ``keep_rows`` the recorder sees every cycle in Python; without, the steady
    cycles run in the compiled loop (estimator.service.replay_cycles), into output chunks of
    97 rows here (a chunk fills inside a run)."""
    monkeypatch.setattr(log_blocks_module, "CHUNK_BYTES", chunk)
    monkeypatch.setattr(replay_module, "RowChunks", functools.partial(RowChunks, chunk=97))
    frames = _faulty_frames(weave)
    log = _write(tmp_path / "faults.log", frames)
    raw = log.read_bytes().split(b"\n")
    raw[len(raw) // 2] = b"(12.5) vcan0 1A"                          # a bad line
    raw[len(raw) // 4] = b"(12.5) vcan0 1A0#0011\xff\xfe"
    log.write_bytes(b"\n".join(raw))
    one, lines_one = _run(log, service_config, False, caplog, tmp_path / "one.csv", keep_rows)
    bulk, lines_bulk = _run(log, service_config, True, caplog, tmp_path / "bulk.csv",
                            keep_rows)
    _same(one, bulk, tmp_path / "one.csv", tmp_path / "bulk.csv", lines_one, lines_bulk)
    assert one.steady_cycles == 0
    assert (bulk.steady_cycles == 0) if keep_rows else (bulk.steady_cycles > bulk.cycles // 2)
    s, svc = one.service.dec.stats, one.service
    # the faults were there: each rejection, the segments, a restart after the silence
    assert min(s.checksum, s.length, s.counter, s.decode) >= 1 and s.unmapped >= 3
    assert svc.segments == 4 and svc.restarts >= 3 and svc.stale_events >= 1
    assert one.read.bad_lines == 2 and one.rows > 1000
    assert set(bulk.stages) == {"read", "decode", "step", "write"}


@pytest.mark.parametrize(("suffix", "keep_rows"), [(".blf", True), (".asc", False)])
def test_bulk_replay_of_other_formats_is_the_per_frame_replay(tmp_path, weave, service_config,
                                                              caplog, suffix, keep_rows):
    frames = [f for f in _faulty_frames(weave) if math.isfinite(f.timestamp)
              and f.timestamp < 1e5]
    log = _write(tmp_path / f"faults{suffix}", frames)
    one, lines_one = _run(log, service_config, False, caplog, tmp_path / "one.csv", keep_rows)
    bulk, lines_bulk = _run(log, service_config, True, caplog, tmp_path / "bulk.csv",
                            keep_rows)
    _same(one, bulk, tmp_path / "one.csv", tmp_path / "bulk.csv", lines_one, lines_bulk)
    assert one.service.segments == 2


def test_a_strict_bulk_replay_stops_where_the_per_frame_one_does(tmp_path, weave,
                                                                 service_config):
    log = _write(tmp_path / "run.log", weave.frames)
    raw = log.read_bytes().split(b"\n")
    raw[len(raw) // 2] = b"(12.5) vcan0 1A"
    log.write_bytes(b"\n".join(raw))
    outs = []
    for bulk in (False, True):
        out = tmp_path / f"{bulk}.csv"
        with pytest.raises(ConfigError) as err:
            replay(log, service_config, out=out, strict=True, bulk=bulk)
        assert err.value.key == f"line {len(raw) // 2 + 1}"
        outs.append(out.read_bytes())
    assert outs[0] == outs[1] and outs[0].count(b"\n") > 200


def test_the_kernel_fills_its_cycle_arrays_and_goes_on(tmp_path, weave, service_config,
                                                       monkeypatch):
    """A gap of 4.5 s (no segment: less than MAX_GAP) at 100 Hz is 450 cycles from one frame;
    with arrays of CYCLES = 1 (the floor: MAX_GAP's worth) every call fills them."""
    monkeypatch.setattr(replay_bulk, "CYCLES", 1)
    frames = [f for f in weave.frames if not 0.5 <= f.timestamp < 5.0]
    log = _write(tmp_path / "gap.log", frames)
    one = replay(log, service_config, keep_rows=True, bulk=False)
    bulk = replay(log, service_config, keep_rows=True, bulk=True)
    assert one.recorder.rows == bulk.recorder.rows and one.service.segments == 1
    assert one.service.restarts == 1


def test_bulk_replay_of_every_mode_is_the_per_frame_replay(tmp_path, weave):
    from estimator.service.replay_modes import replay_configs
    from estimator.service_config import DEFAULT_SERVICE

    config, also = replay_configs(DEFAULT_SERVICE, "all")
    log = _write(tmp_path / "run.log", [f for f in weave.frames if f.timestamp < 3.0])
    outs = []
    for bulk in (False, True):
        out = tmp_path / f"{bulk}.csv"
        replay(log, config, out=out, also=also, bulk=bulk)
        outs.append(out.read_bytes())
    assert outs[0] == outs[1] and b",paper," in outs[0]


def test_the_kernels_stamps_are_floats_of_their_digits():
    """Random stamps of 1 to 16 digits with the point anywhere: M / 10**k is float(text)."""
    rng = np.random.default_rng(0)
    lines = []
    for _ in range(5000):
        digits = str(int(rng.integers(0, 1 << 53)))[:int(rng.integers(1, 17))]
        point = int(rng.integers(0, len(digits) + 1))
        lines.append(f"({digits[:point]}.{digits[point:]}) vcan0 123#00".encode())
    text = b"\n".join(lines)
    buf = np.frombuffer(text, np.uint8)
    ends = np.flatnonzero(buf == 10)
    ends = np.append(ends, len(buf))
    starts = np.concatenate([[0], ends[:-1] + 1])
    n = len(lines)
    kind, t = np.zeros(n, np.int64), np.zeros(n)
    can_id, size = np.zeros(n, np.int64), np.zeros(n, np.int64)
    extended, data = np.zeros(n, np.bool_), np.zeros((n, MAX_DATA), np.uint8)
    parse_lines(buf, starts, ends, kind, t, can_id, extended, size, data, POW10)
    assert (kind == FRAME).all()
    assert t.tolist() == [float(x.split(b")")[0][1:]) for x in lines]
