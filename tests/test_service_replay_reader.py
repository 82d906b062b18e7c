"""Replay's candump reader (estimator.service.replay.frames_of) against python-can's own
CanutilsLogReader: the same frames, attribute by attribute, for every kind of line; a line
python-can cannot read is counted and skipped, or with ``strict`` an error naming it."""

from __future__ import annotations

import can
import pytest

from estimator.errors import ConfigError
from estimator.service.replay import LogReadStats, frames_of, open_log

LINES = [
    "(0.000200) vcan0 0B0#D400AC17AE170000 R",
    "(0.000400) vcan0 0B1#7200B117B4170000 T",
    "(0.001100) can1 18FF0115#0102030405060708",
    "(1.5) 0 123#",
    "(1.6) 2 7FF#00 r",
    "(1.7) vcan0 00000123#AB t",
    "",
    "   (1.8) vcan0 0C0#E500FFFF1C000000 R   ",
    "(1.9) vcan0 18FF0115##10102030405060708090A0B0C",
    "(2.0) vcan0 123##3AB",
    "(2.1) vcan0 123#R",
    "(2.2) vcan0 123#R8 R",
    "(2.3) vcan0 20000080#0000000000000000",
    "(2.4) vcan0 123#ABC",            # odd length: python-can reads the last digit as a byte
    "(2.5) vcan0 123#+1",             # int() takes it, fromhex does not
    "(2.6) vcan0 123#0A0b",
    "(2.7) vcan0 0123#00",           # four digits: extended, by python-can's rule
]


def _attrs(m: can.Message):
    return (m.timestamp, m.arbitration_id, m.is_extended_id, m.is_remote_frame,
            m.is_error_frame, m.is_fd, m.is_rx, m.bitrate_switch, m.error_state_indicator,
            m.dlc, type(m.data), None if m.data is None else bytes(m.data), type(m.channel),
            m.channel)


def _both(tmp_path, lines):
    path = tmp_path / "x.log"
    path.write_text("\n".join(lines) + "\n")
    return list(frames_of(open_log(path))), list(can.LogReader(str(path)))


def test_same_frames_as_python_can_for_every_kind_of_line(tmp_path):
    ours, theirs = _both(tmp_path, LINES)
    assert len(ours) == len(theirs) == len(LINES) - 1
    assert [_attrs(m) for m in ours] == [_attrs(m) for m in theirs]


def test_a_log_written_by_python_can_reads_back_the_same(tmp_path):
    path = tmp_path / "w.log"
    msgs = [can.Message(timestamp=0.01 * k, arbitration_id=0x100 + k, is_extended_id=k % 3 == 0,
                        data=bytes(range(k % 9)), channel="vcan0", is_rx=k % 2 == 0)
            for k in range(40)]
    with can.CanutilsLogWriter(str(path)) as w:
        for m in msgs:
            w.on_message_received(m)
    ours, theirs = list(frames_of(open_log(path))), list(can.LogReader(str(path)))
    assert len(ours) == 40 and [_attrs(m) for m in ours] == [_attrs(m) for m in theirs]


@pytest.mark.parametrize("bad", ["(1.0) vcan0 12G#00", "(x) vcan0 123#00", "(1.0) vcan0 R",
                                 "(1.0) vcan0 123#-1"])
def test_a_bad_line_python_can_cannot_read_is_counted_and_skipped(tmp_path, bad):
    path = tmp_path / "bad.log"
    path.write_text(LINES[0] + "\n" + bad + "\n" + LINES[1] + "\n")
    with pytest.raises(Exception):                  # noqa: B017 - python-can's kinds vary
        list(can.LogReader(str(path)))
    stats = LogReadStats()
    ours = list(frames_of(open_log(path), stats))
    assert [m.arbitration_id for m in ours] == [0x0B0, 0x0B1]
    assert (stats.frames, stats.bad_lines) == (2, 1) and stats.first_bad.startswith("line 2: ")
    with pytest.raises(ConfigError) as err:
        list(frames_of(open_log(path), strict=True, path=str(path)))
    assert (err.value.file, err.value.key) == (str(path), "line 2")
