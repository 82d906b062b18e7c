"""The service keeps fused's self-calibration across restarts (service.calibration_keeper):
the live loop on a virtual bus learns the yaw-gyro bias of a car standing still, saves it while
it runs and at the stop, and a new service restores it; a stored file of other vehicle
parameters, a damaged one, a failing write, a second service on the same directory and the modes
without a calibration, each as the docs say; ``estimator run`` as a real process restores from
systemd's $STATE_DIRECTORY and ends cleanly on SIGTERM."""

import json
import logging
import os
import signal
import subprocess
import sys

import can
import cantools
import numpy as np
import pytest
import yaml

from estimator.calibration import store
from estimator.service.loop import Service
from estimator.service_config import load_service_config
from sim.frames import encode_frames
from sim.run import simulate_batch

YAW_BIAS = 0.01
"""rad/s, the gyro's bias in the drive (the learner's bound is 0.03)."""


@pytest.fixture(scope="module")
def standing():
    """10 s of sim frames of the saloon standing on the brakes, its gyro reading YAW_BIAS (the
    learner claims it after 2 s at rest: 2 T_yaw)."""
    sim = simulate_batch("standstill_banked", [0], {"imu_bias_yaw_rate": [YAW_BIAS]})
    one = {k: v[0] for k, v in sim.sensors.items()}
    extra = {k: v[0] for k, v in sim.extra.items()}
    return encode_frames(sim.truth["t"][0], one, extra)


@pytest.fixture
def state_dir(tmp_path):
    d = tmp_path / "state"
    d.mkdir()
    return d


def _config(service_yaml, state_dir, save_every=1.0, vehicle=None, mode=None):
    def edit(d):
        d["calibration"] = {"state_dir": str(state_dir), "save_every": save_every}
        if vehicle is not None:
            d["vehicle"] = str(vehicle)
    return load_service_config(service_yaml(edit), mode=mode)


def _yaw(svc):
    cal = svc.est.variant.calibration
    return float(cal.values.yaw_rate_bias[0]), bool(cal.valid.yaw_rate_bias[0])


def _calib_frames(listener, db, seconds=0.0):
    """EST_CALIB_BIAS frames the listener heard (waiting up to ``seconds`` for the first),
    decoded with cantools from the output DBC."""
    got = []
    msg = listener.recv(seconds)
    while msg is not None:
        if msg.arbitration_id == db.get_message_by_name("EST_CALIB_BIAS").frame_id:
            got.append(db.decode_message(msg.arbitration_id, msg.data, decode_choices=False))
            if seconds:
                break
        msg = listener.recv(0.0)
    return got


def test_the_live_loop_learns_saves_and_a_restart_restores(service_yaml, state_dir, standing,
                                                           live, caplog):
    caplog.set_level(logging.INFO, "estimator")
    cfg = _config(service_yaml, state_dir)
    db = cantools.database.load_file(cfg.outputs.path)
    svc = Service(cfg, lambda: can.Bus(interface="virtual", channel="calib-live"), persist=True)
    assert "no stored calibration in" in caplog.text
    path = state_dir / store.FILE_NAME
    listener = can.Bus(interface="virtual", channel="calib-live")
    run = live(svc, "calib-live")
    # until it learnt the bias and saved twice (a loaded machine runs fewer cycles in 10 s)
    run.play(standing, stop_when=lambda: _yaw(svc)[1] and svc.calibration.saves >= 2)
    periodic = store.load(path)                      # a save every second while it learnt
    assert periodic is not None and svc.calibration.saves >= 2
    run.stop()
    learnt, valid = _yaw(svc)
    assert valid and abs(learnt - YAW_BIAS) < 0.2 * YAW_BIAS
    stored, saved_bytes = store.load(path), path.read_bytes()   # the stop saved the last values
    assert stored.values["yaw_rate_bias"][0] == learnt and stored.valid["yaw_rate_bias"][0]
    assert stored.matches(cfg.vehicle) and stored.mode == "fused"
    assert "calibration at stop: saved to" in caplog.text
    assert svc.calibration.save_errors == 0 and svc.calibration.encode_time < 0.01
    # on CAN, decoded from the output DBC: 0 and invalid at first, then the learnt bias, valid
    heard = _calib_frames(listener, db)
    listener.shutdown()
    assert len(heard) >= 20                          # every 10th cycle of 2 s or more
    assert heard[0]["YawRateBias"] == 0.0 and heard[0]["Valid_YawRateBias"] == 0
    assert heard[-1]["Valid_YawRateBias"] == 1 and heard[-1]["Valid_AxBias"] == 0
    lsb = db.get_message_by_name("EST_CALIB_BIAS").get_signal_by_name("YawRateBias").scale
    # the last frame went out up to 9 cycles before the stop, the bias still moving
    assert heard[-1]["YawRateBias"] == pytest.approx(learnt, abs=0.001)

    caplog.clear()
    again = Service(cfg, lambda: can.Bus(interface="virtual", channel="calib-live-2"),
                    persist=True)
    assert _yaw(again) == (learnt, True)
    assert f"calibration restored from {path} (saved at {stored.saved_at}" in caplog.text
    assert "1 of 6 quantities valid" in caplog.text
    for name, value in svc.est.variant.calibration.snapshot().items():
        assert np.array_equal(again.est.variant.calibration.snapshot()[name], value), name
    # the restored value goes out valid from the first cycle, before any input arrives
    listener = can.Bus(interface="virtual", channel="calib-live-2")
    run = live(again, "calib-live-2")
    first = _calib_frames(listener, db, seconds=5.0)
    run.stop()
    listener.shutdown()
    assert first and first[0]["Valid_YawRateBias"] == 1
    assert first[0]["YawRateBias"] == pytest.approx(learnt, abs=lsb / 2 + 1e-12)
    assert "calibration at stop: unchanged since the last save" in caplog.text
    assert path.read_bytes() == saved_bytes


def _stored(path, cfg, yaw=0.005):
    svc = Service(cfg, None)
    cal = svc.est.variant.calibration
    cal.restore({"yaw_rate_bias": [yaw]}, {"yaw_rate_bias": [True]})
    store.write_atomic(path, store.encode(
        cal.snapshot(), cal.valid_snapshot(), vehicle_file=cfg.vehicle.source,
        vehicle_fingerprint=store.fingerprint(cfg.vehicle), mode="fused", dt=0.01,
        since=store.now_text(), saved_at=store.now_text()))
    return path.read_bytes()


def test_a_changed_vehicle_file_makes_the_stored_calibration_ignored(
        service_yaml, state_dir, edited, caplog):
    cfg = _config(service_yaml, state_dir)
    path = state_dir / store.FILE_NAME
    before = _stored(path, cfg)
    heavier = edited(cfg.vehicle.source, "mass: 1830.0", "mass: 1650.0", unique=True)
    changed = _config(service_yaml, state_dir, vehicle=heavier)
    assert changed.vehicle.mass != cfg.vehicle.mass
    svc = Service(changed, None, persist=True)
    assert _yaw(svc) == (0.0, False)
    warning = [r.getMessage() for r in caplog.records if r.levelname == "WARNING"]
    assert any(f"calibration {path} ignored: the vehicle parameters changed" in w
               for w in warning), warning
    svc.calibration.close()
    assert path.read_bytes() == before            # nothing learnt: the file is untouched
    comment = edited(cfg.vehicle.source, "mass: 1830.0", "# a comment\nmass: 1830.0", unique=True)
    same = Service(_config(service_yaml, state_dir, vehicle=comment), None, persist=True)
    assert _yaw(same) == (0.005, True)              # a comment is no parameter change
    same.calibration.close()


@pytest.mark.parametrize("damage, why", [
    (b'{"format": "vse4wid-calibration", "vers', "not JSON (truncated or damaged?)"),
    (b"\x00" * 300, "not JSON"),
    (None, "format version 0; this estimator reads version 1"),
])
def test_a_damaged_file_is_ignored_with_a_warning_and_left_until_the_next_save(
        service_yaml, state_dir, standing, caplog, damage, why):
    cfg = _config(service_yaml, state_dir)
    path = state_dir / store.FILE_NAME
    if damage is None:
        _stored(path, cfg)
        doc = json.loads(path.read_text())
        doc["version"] = 0
        damage = json.dumps(doc).encode()
    path.write_bytes(damage)
    svc = Service(cfg, None, persist=True)
    assert _yaw(svc) == (0.0, False)
    warning = [r.getMessage() for r in caplog.records if r.levelname == "WARNING"]
    assert any(w.startswith(f"calibration {path} ignored: {why}") and "nominal values" in w
               for w in warning), warning
    assert path.read_bytes() == damage            # left as it was: nothing to save yet
    svc.play_all(standing)                        # frame time: it learns
    svc.calibration.close()                       # the stop's save replaces it
    assert store.load(path).valid["yaw_rate_bias"][0]


def test_a_failing_write_is_counted_and_logged_once_and_the_service_runs_on(
        service_yaml, state_dir, standing, caplog, monkeypatch):
    caplog.set_level(logging.INFO, "estimator")
    cfg = _config(service_yaml, state_dir)
    svc = Service(cfg, None, persist=True)
    keeper = svc.calibration

    def full(path, data):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(store, "write_atomic", full)
    for k in range(3):
        svc.play_all(standing[k * 400:(k + 1) * 400])
        keeper._write(keeper._encode())             # what the writer thread does
    assert keeper.save_errors == 3 and keeper.saves == 0
    assert caplog.text.count("calibration: cannot save") == 1
    assert "No space left on device" in caplog.text
    monkeypatch.undo()
    svc.play_all(standing[1200:1600])
    keeper.close()
    assert keeper.saves == 1 and "again after 3 failed saves" in caplog.text
    assert store.load(state_dir / store.FILE_NAME).values["yaw_rate_bias"][0] == _yaw(svc)[0]
    assert svc.steps > 0


def test_one_service_per_state_directory(service_yaml, state_dir, caplog):
    cfg = _config(service_yaml, state_dir)
    first = Service(cfg, None, persist=True)
    second = Service(cfg, None, persist=True)
    assert first.calibration is not None and second.calibration is None
    assert f"{state_dir} is in use by another estimator (PID {os.getpid()})" in caplog.text
    first.calibration.close()
    third = Service(cfg, None, persist=True)
    assert third.calibration is not None
    third.calibration.close()


@pytest.mark.parametrize("mode", ["paper", "off"])
def test_nothing_is_kept_without_a_learner(service_yaml, state_dir, edited, caplog, mode):
    if mode == "off":
        from estimator.resources import CONFIG_DIR

        observer = edited(CONFIG_DIR / "observer.yaml", "    enabled: true",
                          "    enabled: false", unique=True)
        cfg = load_service_config(service_yaml(lambda d: d.update(
            observer=str(observer), calibration={"state_dir": str(state_dir)})))
        text = "fused.calibration.enabled is false"
    else:
        cfg = _config(service_yaml, state_dir, mode="paper")
        text = "mode paper has no self-calibration"
    _stored(state_dir / store.FILE_NAME, _config(service_yaml, state_dir))
    caplog.set_level(logging.INFO, "estimator")
    svc = Service(cfg, None, persist=True)
    assert svc.calibration is None and text in caplog.text
    assert not (state_dir / "calibration.lock").exists()


def test_the_daemon_restores_from_the_state_directory_systemd_names(
        service_yaml, state_dir, notify_socket):
    cfg = _config(service_yaml, state_dir)
    before = _stored(state_dir / store.FILE_NAME, cfg, yaw=-0.004)
    config = service_yaml(lambda d: d.pop("calibration", None))     # state_dir: auto
    assert "calibration" not in yaml.safe_load(config.read_text())
    env = dict(os.environ, NOTIFY_SOCKET=notify_socket.path, STATE_DIRECTORY=str(state_dir))
    env.pop("WATCHDOG_USEC", None)
    daemon = subprocess.Popen([sys.executable, "-m", "estimator", "run", "--config", str(config),
                               "--interface", "virtual", "--channel", "calib-daemon"],
                              env=env, stderr=subprocess.PIPE, text=True)
    try:
        ready = notify_socket.until("READY=1", 120.0)
        assert ready and "READY=1" in ready[-1], daemon.poll()
        daemon.send_signal(signal.SIGTERM)
        rc = daemon.wait(30.0)
    finally:
        if daemon.poll() is None:
            daemon.kill()
            daemon.wait()
    err = daemon.stderr.read()
    assert rc == 0, err
    assert f"calibration restored from {state_dir / store.FILE_NAME}" in err, err
    assert "calibration at stop: unchanged since the last save" in err, err
    assert (state_dir / store.FILE_NAME).read_bytes() == before
