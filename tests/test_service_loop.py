"""The service end to end in one process, on the real simulator, DBCs, facade and virtual bus.

sim -> frames (dbc/vehicle.dbc) -> virtual bus -> Service -> frames (dbc/estimator.dbc) ->
cantools -> compared with the truth; replay of a log == the live run on the same frames;
stale inputs flag and recover; a bus failing on send and receive does not stop the service.
"""

import errno
import itertools
import sys
import threading
from pathlib import Path

import can
import cantools
import numpy as np
import pytest

from estimator.canbus.mapping import INPUT_BIT
from estimator.observers.convergence import poles_rate
from estimator.service.demo import run_demo
from estimator.service.estimates import EstimateRecorder
from estimator.service.loop import Service
from estimator.service.replay import replay
from estimator.service_config import load_service_config
from estimator.validity import N_TAU

sys.path.insert(0, str(Path(__file__).resolve().parent / "hil"))
import bounds  # noqa: E402  (tests/hil/bounds.py: the RMS bounds, shared with the HIL lane)

SECONDS = 6.0
VEHICLE_DBC = str(Path(__file__).resolve().parents[1] / "dbc" / "vehicle.dbc")


def test_end_to_end_over_a_virtual_bus_matches_the_truth_and_the_estimator(weave, service_config):
    sim = weave
    demo = run_demo(service_config, sim.frames, sim.truth, skip=bounds.SETTLE_S)
    svc = demo.service
    # every input frame reached the decoder and was accepted; one output set per cycle
    assert svc.dec.stats.frames == len(sim.frames)
    assert svc.dec.stats.accepted == len(sim.frames)
    assert svc.cycles == pytest.approx(SECONDS * 100, abs=2)
    assert demo.listener.frames == svc.enc.frames_in(svc.cycles)   # the calibration's 1 in 10
    assert demo.listener.decode_errors == 0 and svc.link.send_errors == 0
    out = demo.outputs
    assert np.all(np.diff(out["t"]) > 0)
    # after the first second every estimate is flagged valid (no input was stale)
    late = out["t"] > bounds.SETTLE_S
    for flag in bounds.VALID_AFTER_SETTLE:
        assert out[f"valid_{flag}"][late].all(), flag
    errors = {name: (rms, mx) for name, _, rms, mx, _ in demo.errors}
    # the bounds the HIL lane judges the same weave by (why these values: tests/hil/bounds.py)
    for name, bound in bounds.RMS_BOUNDS.items():
        assert errors[name][0] < bound, (name, errors[name][0], bound)


def test_decoded_outputs_equal_the_estimator_within_the_dbc_resolution(weave, service_config):
    sim = weave
    cfg = service_config
    svc_rec = {}

    def attach(service):
        rec = EstimateRecorder(service.est)
        service.on_cycle.append(rec)
        svc_rec["rec"] = rec

    demo = run_demo(cfg, sim.frames, sim.truth, skip=1.0, on_service=attach)
    est = svc_rec["rec"].arrays()
    out = demo.outputs
    assert np.allclose(est["t"], out["t"], rtol=0, atol=1e-6)   # the listener keys by µs
    db = cantools.database.load_file(cfg.outputs.path)
    def scale(message, signal):
        return db.get_message_by_name(message).get_signal_by_name(signal).scale

    res = {"vx": scale("EST_VELOCITY", "Vx"), "yaw_rate": scale("EST_VELOCITY", "YawRate"),
           "roll": scale("EST_BODY", "Roll"), "fx_fl": scale("EST_FX", "Fx_FL")}
    for name, scale in res.items():
        ok = np.isfinite(est[name])
        assert np.max(np.abs(out[name][ok] - est[name][ok])) <= scale / 2 + 1e-12, name


def _log_frames(tmp_path, suffix, weave):
    path = tmp_path / f"run{suffix}"
    with can.Logger(str(path)) as writer:
        for f in weave.frames:
            writer(f)
    return path


@pytest.mark.parametrize("suffix", [".log", ".blf", ".asc"])
def test_replay_of_a_log_equals_the_live_service_on_the_same_frames_bit_for_bit(
        tmp_path, suffix, weave, service_config):
    path = _log_frames(tmp_path, suffix, weave)
    frames = list(can.LogReader(str(path)))
    assert len(frames) == len(weave.frames)
    # live: the frames over a virtual bus, the service clocked by their timestamps
    channel = f"replay-live-{suffix}"
    live = Service(service_config, lambda: can.Bus(interface="virtual", channel=channel,
                                             preserve_timestamps=True))
    rec_live = EstimateRecorder(live.est)
    live.on_cycle.append(rec_live)
    live.link.open()
    player = can.Bus(interface="virtual", channel=channel, preserve_timestamps=True)
    done = threading.Event()
    for f in frames:
        player.send(f)
    done.set()
    live.run_frame_time(done, poll=0.05)
    player.shutdown()
    live.close()
    # replay: the same log file through can.LogReader
    result = replay(path, service_config, keep_rows=True)
    assert result.frames == len(frames)
    assert len(rec_live.rows) == len(result.recorder.rows) > 500
    assert rec_live.rows == result.recorder.rows          # every float, bit for bit
    a = result.recorder.arrays()
    assert np.isfinite(a["vx"]).all() and a["valid_vx"][-100:].all()


def test_replay_csv_round_trips_bit_for_bit(tmp_path, weave, service_config):
    from estimator.service.estimates import read_csv

    result = replay(_log_frames(tmp_path, ".log", weave), service_config, keep_rows=True)
    out = tmp_path / "est.csv"
    result.recorder.write_csv(out)
    back = read_csv(out)
    mine = result.recorder.arrays()
    for name in ("t", "vx", "vy", "roll", "fx_fl", "fy_rr"):
        assert np.array_equal(back[name], mine[name]), name


def _without(frames, message_id, t0, t1):
    return [f for f in frames if not (f.arbitration_id == message_id and t0 <= f.timestamp < t1)]


def test_stale_input_flags_dependent_estimates_and_they_recover(weave, service_config):
    cfg = service_config
    imu_rates = cantools.database.load_file(VEHICLE_DBC).get_message_by_name("IMU_RATES").frame_id
    frames = _without(weave.frames, imu_rates, 2.0, 3.0)     # the gyro drops out for 1 s
    svc = Service(cfg, None)
    rows = []

    def record(now):
        rows.append((now, svc.dec.stale_mask, bool(svc.est.valid.roll[0]),
                     bool(svc.est.valid.fx[0])))

    svc.on_cycle.append(record)
    svc.play_all(frames)
    t = np.array([r[0] for r in rows])
    yaw_bit = 1 << INPUT_BIT["yaw_rate"]
    roll_bit = 1 << INPUT_BIT["roll_rate"]
    stale = np.array([bool(r[1] & yaw_bit) and bool(r[1] & roll_bit) for r in rows])
    roll_valid = np.array([r[2] for r in rows])
    fx_valid = np.array([r[3] for r in rows])
    timeout = cfg.inputs.signals["yaw_rate"].timeout
    inside = (t > 2.0 + timeout + 0.02) & (t < 2.99)
    # recovered once roll's settling clock has run (estimator.validity): N_TAU / its rate
    settle = N_TAU / poles_rate(service_config.observer.mode_gains.base.roll.poles)
    after = t > 3.0 + timeout + settle + 0.05
    before = (t > 1.0) & (t < 1.99)
    assert stale[inside].all() and not stale[before].any() and not stale[after].any()
    assert not roll_valid[inside].any()          # roll needs the roll rate
    assert fx_valid[inside].all()                # F_x does not (wheel speeds and torques)
    assert roll_valid[after].all()               # recovered
    assert svc.dec.stats.rejected == 0


def test_live_loop_survives_send_and_receive_failures_and_recovers(weave, service_config,
                                                                   flaky_bus, live):
    # the faults follow the loop's own cycles, not the wall clock: a loaded machine runs the
    # same phases, only later (each cycle is at least one 10 ms period, so the 30 cycles
    # down outlast the inputs' 50 ms timeout however slow the machine is)
    channel = "flaky-live"
    faults = {}
    svc = Service(service_config, lambda: flaky_bus(channel, faults))
    svc.link.backoff_initial = svc.link._backoff = 0.05
    listen = can.Bus(interface="virtual", channel=channel)
    run = live(svc, channel)
    start = svc.cycles
    timeline = []                                   # (cycle, stale mask, valid v_x, valid roll)
    sent_before = [None]                            # frames sent before the recovery

    def each(now):
        k = svc.cycles - start
        faults["send"] = errno.ENOBUFS if 100 <= k < 150 else None   # transmit queue full
        faults["recv"] = errno.ENETDOWN if 200 <= k < 230 else None  # interface down 30 cycles
        timeline.append((k, svc.dec.stale_mask, bool(svc.est.valid.vx[0]),
                         bool(svc.est.valid.roll[0])))
        if k == 230:
            sent_before[0] = svc.sent

    svc.on_cycle.append(each)
    span = weave.frames[-1].timestamp + 0.01
    frames = (can.Message(timestamp=f.timestamp + span * (k // len(weave.frames)),
                          arbitration_id=f.arbitration_id, data=f.data, is_extended_id=False)
              for k, f in enumerate(itertools.cycle(weave.frames)))
    # play until the loop has run 100 fresh and valid cycles after the faults (120 s only
    # bounds a loop that never recovers)
    recovered = lambda: sum(1 for k, mask, vx, roll in timeline     # noqa: E731
                            if k >= 230 and mask == 0 and vx and roll) >= 100
    run.play(frames, until=120.0, stop_when=recovered)
    assert run.runner.is_alive()                    # nothing ended the loop
    run.stop()
    assert not run.runner.is_alive()
    st = svc.status
    assert svc.link.send_errors > 0 and st.send_errors == svc.link.send_errors
    assert svc.link.send_retries_done > 0
    assert svc.link.reconnects >= 1 and faults["opens"] >= 2
    assert svc.link.recv_errors >= 1
    # inputs went stale while the bus was down, the estimates that need them invalid
    down = [row for row in timeline if 220 <= row[0] < 230]
    assert down and all(row[1] for row in down) and not any(row[2] for row in down)
    # fresh and valid again afterwards
    assert recovered()
    # every output frame the loop sent reached the listener, and they flowed again after
    # the faults: every fresh cycle since sent its frames
    got = 0
    while (m := listen.recv(0.0)) is not None:
        got += m.arbitration_id >= 0x300
    listen.shutdown()
    assert got == svc.sent
    assert svc.sent - sent_before[0] >= svc.enc.frames_in(100)


def test_estimator_waits_for_every_input_then_restarts_after_a_long_silence(weave, service_config):
    frames = weave.frames
    steering = cantools.database.load_file(VEHICLE_DBC).get_message_by_name("STEERING").frame_id
    frames = _without(frames, steering, 0.0, 0.5)           # steering angle comes 0.5 s late
    frames = [f for f in frames if not 2.0 <= f.timestamp < 3.5]   # 1.5 s: nothing at all
    svc = Service(service_config, None)
    rows = []
    svc.on_cycle.append(lambda now: rows.append((now, svc.steps, float(svc.est.outputs.vx[0]),
                                                 bool(svc.est.valid.vx[0]))))
    svc.play_all(frames)
    t, steps, vx, valid = (np.array(c) for c in zip(*rows, strict=True))
    first_step = t[np.argmax(steps > 0)]
    assert 0.5 <= first_step < 0.52            # no step until the steering angle arrived
    assert not valid[t < 0.5].any()
    assert svc.restarts == 1                   # 1.5 s without any input > start_rule.RESTART_AFTER
    truth_vx = np.interp(t, weave.truth["t"], weave.truth["vx"])
    # restarted from the wheel speeds: right at once, not after a slow convergence, but
    # flagged valid only once v_x's settling clock has run (estimator.validity: N_TAU / k_v,
    # longer than the warm-up of config/observer.yaml)
    after = (t > 3.52) & (t < 3.7)
    assert np.max(np.abs(vx[after] - truth_vx[after])) < 1.0
    settle = N_TAU / service_config.observer.mode_gains.k_v
    assert settle > service_config.observer.warmup
    assert not valid[(t > 3.5) & (t < 3.5 + settle - 0.05)].any()
    assert valid[(t > 3.5 + settle + 0.05) & (t < 5.0)].all()


def test_realtime_demo_runs_the_live_loop_on_the_wall_clock(weave, service_config):
    # what the loop did, on its own clock (a loaded machine runs fewer cycles, each of which
    # must still be on the deadline grid and carry the estimator's values); how close the
    # estimates come to the truth is checked in frame time above, where it is deterministic
    frames = [f for f in weave.frames if f.timestamp < 3.0]
    rows = []                       # per cycle: (clock, deadline index, stale mask, v_x, yaw)

    def attach(service):
        def record(now):
            k = service.keeper
            rows.append((k.clock(), k.k, service.dec.stale_mask,
                         float(service.est.outputs.vx[0]) if service.est.valid.vx[0] else None,
                         float(service.est.outputs.yaw_rate[0])))
        service.on_cycle.append(record)

    demo = run_demo(service_config, frames, weave.truth, realtime=True, skip=1.0,
                    on_service=attach)
    svc = demo.service
    keeper = svc.keeper
    assert keeper is not None                           # the live loop ran
    assert keeper.cycles == svc.cycles == len(rows) > 0
    clock, index = np.array([r[0] for r in rows]), np.array([r[1] for r in rows])
    # each cycle ran at or after its own deadline, on the grid; every deadline between the
    # first and the last either ran or was counted missed
    assert np.all(clock >= keeper.t0 + index * keeper.period - 1e-9)
    assert np.all(np.diff(index) >= 1)
    assert index[-1] + 1 == keeper.cycles + keeper.missed
    # every cycle's frames reached the listener, decoded with the output DBC alone
    assert demo.listener.frames == svc.enc.frames_in(svc.cycles)
    assert demo.listener.decode_errors == 0
    # the inputs were read and the estimator ran on them: fresh cycles with a valid v_x
    assert svc.steps > 0 and svc.dec.stats.accepted > 0
    fresh_valid = [r for r in rows if r[2] == 0 and r[3] is not None]
    assert fresh_valid and all(abs(r[3] - 20.0) < 2.0 for r in fresh_valid)
    # the listener's rows are the loop's estimates, within the DBC resolution
    out = demo.outputs
    assert len(out["t"]) == len(rows)
    yaw_scale = cantools.database.load_file(service_config.outputs.path).get_message_by_name(
        "EST_VELOCITY").get_signal_by_name("YawRate").scale
    yaw = np.array([r[4] for r in rows])
    ok = np.isfinite(yaw)
    assert ok.any()
    assert np.max(np.abs(out["yaw_rate"][ok] - yaw[ok])) <= yaw_scale / 2 + 1e-12


def test_a_long_gap_in_a_log_starts_a_new_segment_and_restarts_the_estimator(weave, service_config):
    frames = weave.frames
    late = [can.Message(timestamp=f.timestamp + 60.0, arbitration_id=f.arbitration_id,
                        data=f.data, is_extended_id=False) for f in frames if f.timestamp > 3.0]
    svc = Service(service_config, None)
    svc.play_all([f for f in frames if f.timestamp <= 3.0] + late)
    assert svc.segments == 2 and svc.restarts == 1
    assert svc.cycles < (SECONDS + 2 * 5.0) * 100        # the minute was not stepped through
    assert bool(svc.est.valid.vx[0])


def test_can_fd_outputs_end_to_end(weave, service_yaml):
    def fd(d):
        d["outputs"]["fd"] = True
        d["bus"]["fd"] = True

    cfg = load_service_config(service_yaml(fd))
    assert len(cfg.outputs.messages) == 1           # EST_ALL_FD carries everything
    sim = weave
    demo = run_demo(cfg, sim.frames, sim.truth, skip=1.0)
    assert demo.listener.frames == demo.service.cycles and demo.listener.decode_errors == 0
    assert demo.service.link.send_errors == 0
    yaw = next(r for r in demo.errors if r[0] == "yaw_rate")
    assert yaw[4] > 400 and yaw[2] < 0.06            # the same bound as the classic frames
