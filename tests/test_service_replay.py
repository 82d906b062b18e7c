"""Replay of odd logs: nothing is dropped silently.

Real parts: the simulator's frames (``weave``), written as a real log by python-can, replayed
through ``estimator replay`` (the command a user runs) or :func:`replay`.
"""

from __future__ import annotations

import logging
import math
import re

import can
import numpy as np
import pytest

from estimator.cli import main
from estimator.cli.replay import EXIT_DATA_LOST
from estimator.errors import EXIT_CONFIG, ConfigError
from estimator.service.estimates import COLUMNS, EstimateRecorder, read_csv, write_csv
from estimator.service.frame_clock import MAX_BACKSTEP
from estimator.service.loop import Service
from estimator.service.replay import replay


def _write_log(path, frames):
    with can.Logger(str(path)) as writer:
        for f in frames:
            writer(f)
    return path


def _shifted(frames, dt):
    return [can.Message(timestamp=f.timestamp + dt, arbitration_id=f.arbitration_id,
                        data=f.data, is_extended_id=f.is_extended_id) for f in frames]


def _replay_cli(log, out, *extra):
    return main(["replay", str(log), "--out", str(out), "--no-progress", *extra])


@pytest.fixture
def candump(tmp_path, weave):
    return _write_log(tmp_path / "run.log", weave.frames)


def test_the_streamed_csv_is_what_write_csv_writes_of_the_kept_rows(tmp_path, candump,
                                                                      service_config):
    out = tmp_path / "est.csv"
    result = replay(candump, service_config, out=out, keep_rows=True)
    assert result.rows == result.cycles == len(result.recorder.rows) > 500
    write_csv(tmp_path / "kept.csv", result.recorder.rows)
    assert out.read_bytes() == (tmp_path / "kept.csv").read_bytes()
    assert not result.data_lost and result.service.segments == 1


@pytest.mark.parametrize("bad", [b"(12.5) vcan0 1A", b"(12.5) vcan0 1A0#0011\xff\xfe",
                                 b"\xe9t\xe9", b"(x) vcan0 123#00"])
def test_a_bad_line_is_counted_and_skipped_not_the_whole_log(tmp_path, candump, capsys, caplog,
                                                             bad, service_config):
    good = replay(candump, service_config, keep_rows=True)
    lines = candump.read_bytes().split(b"\n")
    k = len(lines) // 2
    lines[k] = bad                              # in place of one frame, half way through
    broken = tmp_path / "broken.log"
    broken.write_bytes(b"\n".join(lines))
    out = tmp_path / "est.csv"
    assert _replay_cli(broken, out) == EXIT_DATA_LOST
    text = capsys.readouterr()
    assert "1 bad lines skipped" in text.out
    assert f"line {k + 1}: " in text.err and "part of the log was not read" in text.err
    est = read_csv(out)
    assert len(est["t"]) == len(good.recorder.rows)     # every cycle is still there
    assert _replay_cli(broken, out, "--lenient") == 0
    assert _replay_cli(broken, out, "--strict") == EXIT_CONFIG
    assert f"{broken}: line {k + 1}: " in caplog.text


def test_a_truncated_last_line_is_a_bad_line(tmp_path, candump, service_config):
    raw = candump.read_bytes()
    cut = tmp_path / "cut.log"
    cut.write_bytes(raw[:raw.rindex(b"(") + 5])     # the last line ends inside its timestamp
    result = replay(cut, service_config)
    assert result.read.bad_lines == 1 and result.data_lost
    assert result.frames == raw.count(b"\n") - 1


def test_a_timestamp_jump_starts_a_new_segment_instead_of_skipping(weave, service_config,
                                                                   caplog):
    """One frame stamped +1e6 s: 99999998 cycles 'skipped', then none at all, before."""
    caplog.set_level(logging.WARNING, logger="estimator.service")   # whatever ran before
    frames = list(weave.frames)
    k = len(frames) // 3
    frames[k] = _shifted([frames[k]], 1e6)[0]
    svc = Service(service_config, None)
    svc.play_all(frames)
    plain = Service(service_config, None)
    plain.play_all(weave.frames)
    assert svc.segments == 3                # the jump, and back
    assert abs(svc.cycles - plain.cycles) <= 3
    # the one frame at +1e6 s never started the estimator: one restart, when the clock is back
    assert svc.restarts == 1 and bool(svc.est.valid.vx[0])
    assert "frame clock jumps by +1e+06 s" in caplog.text


def test_two_logs_concatenated_are_two_segments_both_stepped(tmp_path, weave, service_config,
                                                             capsys):
    """The clock restarts half way: the second half was decoded but never stepped, before.
    A segment restarts the estimator as a daemon restart would: clean, but with what the
    self-calibration learnt (observers.calibration: a reset keeps it)."""
    log = _write_log(tmp_path / "two.log", list(weave.frames) + list(weave.frames))
    out = tmp_path / "est.csv"
    assert _replay_cli(log, out) == 0
    assert "in 2 segments" in capsys.readouterr().out
    est = read_csv(out)

    def run(calibration=None):
        svc = Service(service_config, None)
        if calibration is not None:
            svc.est.variant.calibration.restore(*calibration)
        rec = EstimateRecorder(svc.est)
        svc.on_cycle.append(rec)
        svc.play_all(weave.frames)
        cal = svc.est.variant.calibration
        return np.array(rec.rows), (cal.snapshot(), cal.valid_snapshot())

    first, learnt = run()
    second, _ = run(learnt)
    n = len(first)
    assert len(est["t"]) == 2 * n
    for name in ("t", "vx", "vy", "yaw_rate", "valid_vx"):
        j = COLUMNS.index(name)
        assert np.array_equal(est[name][:n], first[:, j]), name
        assert np.array_equal(est[name][n:], second[:, j]), name


def test_a_frame_stamped_earlier_does_not_make_its_input_stale(weave, service_config):
    """Every 20th frame stamped 0.3 s early (out of order, less than a clock restart)."""
    assert 0.3 < MAX_BACKSTEP
    frames = [_shifted([f], -0.3)[0] if i % 20 == 7 and f.timestamp > 1.0 else f
              for i, f in enumerate(weave.frames)]
    svc = Service(service_config, None)
    stale = []
    svc.on_cycle.append(lambda now: stale.append(svc.dec.stale_mask))
    svc.play_all(frames)
    assert svc.segments == 1
    assert svc.stale_events == 0
    assert sum(1 for m in stale[110:] if m) == 0, "cycles with a stale input"


def test_an_empty_log_is_an_error(tmp_path, caplog):
    empty = tmp_path / "empty.log"
    empty.write_text("")
    assert _replay_cli(empty, tmp_path / "est.csv") == EXIT_CONFIG
    assert f"{empty}: no frames in the log" in caplog.text


def test_a_garbage_blf_is_an_error(tmp_path, caplog):
    junk = tmp_path / "junk.blf"
    junk.write_bytes(bytes(range(256)) * 40)
    assert _replay_cli(junk, tmp_path / "est.csv") == EXIT_CONFIG
    assert f"{junk}: not a log python-can reads" in caplog.text


def test_a_blf_with_a_good_header_and_garbage_after_it_is_an_error(tmp_path, weave,
                                                                   service_config):
    blf = _write_log(tmp_path / "run.blf", weave.frames[:2000])
    raw = bytearray(blf.read_bytes())
    header = int.from_bytes(raw[4:8], "little")             # the file header's size
    raw[header:] = bytes(len(raw) - header)
    blf.write_bytes(bytes(raw))
    with pytest.raises(ConfigError) as err:
        replay(blf, service_config)
    assert err.value.problem.startswith("no frames in the log (unreadable after frame 0")


def test_a_truncated_blf_says_how_much_was_read(tmp_path, weave, capsys, service_config):
    blf = _write_log(tmp_path / "run.blf", weave.frames)
    raw = blf.read_bytes()
    cut = tmp_path / "cut.blf"
    cut.write_bytes(raw[:len(raw) // 2])
    out = tmp_path / "est.csv"
    assert _replay_cli(cut, out) == EXIT_DATA_LOST
    text = capsys.readouterr()
    assert f"truncated: {len(raw) // 2} of {len(raw)} bytes in the file" in text.out
    assert "truncated" in text.err
    result = replay(cut, service_config)
    assert 0 < result.frames < len(weave.frames)
    assert f"{result.frames} frames read of the {len(weave.frames)} objects" in \
        result.read.stopped
    assert _replay_cli(cut, out, "--lenient") == 0


def test_the_summary_counts_frames_read_decoded_rejected_cycles_segments(tmp_path, weave,
                                                                         capsys):
    frames = list(weave.frames)
    bad = frames[100]
    frames[100] = can.Message(timestamp=bad.timestamp, arbitration_id=bad.arbitration_id,
                              data=bytes(len(bad.data)), is_extended_id=False)  # checksum 0
    frames[200] = can.Message(timestamp=math.nan, arbitration_id=frames[200].arbitration_id,
                              data=frames[200].data, is_extended_id=False)
    log = _write_log(tmp_path / "run.log", frames)
    assert _replay_cli(log, tmp_path / "est.csv") == 0
    out = capsys.readouterr().out
    n = len(frames)
    m = re.search(r"frames: (\d+) read, (\d+) decoded, (\d+) rejected \(checksum 1, "
                  r"(counter \d+, )?decode 1\), 0 unmapped; 0 bad lines skipped", out)
    assert m, out
    assert int(m[1]) == n == int(m[2]) + int(m[3])
    m = re.search(r"cycles: (\d+) stepped \((\d+) estimator steps, 0 restarts\) in 1 segment,",
                  out)
    assert m and int(m[1]) >= int(m[2]) > 500, out
