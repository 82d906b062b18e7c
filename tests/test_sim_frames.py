"""CAN frames of the plant: decode through dbc/vehicle.dbc back to the sensor values within one
quantisation step, with valid checksums and counters; log files replay with the same frames."""

import time

import can
import numpy as np
import pytest

from estimator.canbus.e2e import CHECKSUMS
from estimator.canbus.protection import counter_ok
from sim.frames import DEFAULT_DBC, FRAME_SIGNALS, load_dbc
from sim.run import play, simulate


@pytest.fixture(scope="module")
def run():
    return simulate("paper_sudden_steer", seed=3)


def test_frames_decode_to_sensor_values_within_one_step(run):
    db = load_dbc(DEFAULT_DBC)
    source = {**run.sensors, **run.extra}
    nsamp = len(run.truth["t"])
    by_id: dict[int, list[can.Message]] = {}
    for msg in run.frames:
        by_id.setdefault(msg.arbitration_id, []).append(msg)
    assert len(by_id) == len(FRAME_SIGNALS) == 10
    for name, (_, mapping) in FRAME_SIGNALS.items():
        m = db.get_message_by_name(name)
        frames = by_id[m.frame_id]
        assert len(frames) == nsamp
        decoded = [m.decode(f.data, decode_choices=False) for f in frames]
        for sig_name, (src, wheel, factor) in mapping.items():
            sig = m.get_signal_by_name(sig_name)
            got = np.array([d[sig_name] for d in decoded])
            want = source[src] if wheel is None else source[src][:, wheel]
            want = np.clip(want * factor, sig.minimum, sig.maximum)
            assert np.max(np.abs(got - want)) <= sig.scale * 0.5 + 1e-9, sig_name


def test_checksums_and_counters_are_valid(run):
    db = load_dbc(DEFAULT_DBC)
    crc = CHECKSUMS["crc8_j1850_id"]
    last: dict[int, int] = {}
    for msg in run.frames:
        m = db.get_message_by_frame_id(msg.arbitration_id)
        d = m.decode(msg.data, decode_choices=False)
        cs = next(k for k in d if k.endswith("_Checksum"))
        ct = next(k for k in d if k.endswith("_Counter"))
        assert d[cs] == crc(msg.arbitration_id, msg.data, 0)
        assert counter_ok(last.get(msg.arbitration_id), int(d[ct]), bits=4)
        last[msg.arbitration_id] = int(d[ct])
    # a flipped payload bit breaks the checksum
    bad = bytearray(run.frames[5].data)
    bad[3] ^= 0x10
    assert bad[0] != crc(run.frames[5].arbitration_id, bad, 0)


def test_frames_are_sorted_and_start_at_zero(run):
    ts = np.array([m.timestamp for m in run.frames])
    assert np.all(np.diff(ts) >= 0)
    assert 0.0 <= ts[0] < 0.01
    assert ts[-1] == pytest.approx(run.truth["t"][-1], abs=0.01)


@pytest.mark.parametrize("suffix", [".log", ".asc", ".blf"])
def test_log_round_trip_through_python_can(run, tmp_path, suffix):
    path = tmp_path / f"run{suffix}"
    frames = run.frames[:3000]
    with can.Logger(str(path)) as logger:
        for msg in frames:
            logger.on_message_received(msg)
    back = list(can.LogReader(str(path)))
    assert len(back) == len(frames)
    # .log and .blf keep the simulated timestamps; python-can's ASC writer counts from the first
    # frame, so an .asc log comes back shifted by the first timestamp (0.2 ms)
    t0 = back[0].timestamp - frames[0].timestamp
    assert t0 == pytest.approx(-frames[0].timestamp if suffix == ".asc" else 0.0, abs=2e-6)
    for a, b in zip(frames, back, strict=True):
        assert a.arbitration_id == b.arbitration_id
        assert bytes(a.data) == bytes(b.data)
        assert b.timestamp - t0 == pytest.approx(a.timestamp, abs=2e-6)


def test_play_sends_every_frame_on_a_virtual_bus(run):
    frames = run.frames[:200]
    with can.Bus(interface="virtual", channel="sim-play-test") as tx, \
            can.Bus(interface="virtual", channel="sim-play-test") as rx:
        play(frames, tx, realtime=False)
        got = [rx.recv(timeout=1.0) for _ in frames]
    assert [bytes(m.data) for m in got] == [bytes(m.data) for m in frames]


def test_play_in_real_time_never_sends_early(run):
    frames = [m for m in run.frames if m.timestamp < 0.25]
    with can.Bus(interface="virtual", channel="sim-play-rt") as tx, \
            can.Bus(interface="virtual", channel="sim-play-rt") as rx:
        t_call = time.time()                   # the virtual bus stamps frames with time.time()
        play(frames, tx, realtime=True)
        got = [rx.recv(timeout=1.0) for _ in frames]
    sent = np.array([m.timestamp for m in got]) - t_call
    sim_t = np.array([m.timestamp for m in frames])
    # pacing on absolute deadlines from the start of play: no frame leaves before its simulated
    # time (how late they are on a busy machine is a benchmark matter, not checked here)
    assert np.all(sent >= sim_t - 1e-3)
    assert sent[-1] >= 0.24
