"""Rejected frames explained by reason and by message/signal where the user reads them: the
replay summary, the daemon's STATUS= line, and the live loop's log when it stops.  The log is
the simulator's weave (negative and positive steering angles) and the config narrows the
steering angle's range to [0, 255] deg, as the real DBC of the issue did; the count is checked
against the frames of the log decoded by cantools."""

from __future__ import annotations

import dataclasses
import logging
import math
import threading
import time

import can
import cantools
import pytest
from canbus_frames import VEHICLE_DBC, service_dict, write_config

from estimator.canbus.e2e import crc8_j1850_id
from estimator.cli import main
from estimator.service.loop import Service
from estimator.service_config import load_service_config
from sim.maneuver import Sine, load_maneuver
from sim.run import simulate


@pytest.fixture(scope="module")
def weave_log(tmp_path_factory):
    d = tmp_path_factory.mktemp("rejections")
    man = dataclasses.replace(load_maneuver("coast_down"), name="weave", duration=2.0,
                              initial_speed=20.0,
                              steering_wheel=Sine(math.radians(40.0), 1.0, 0.5, 2.0))
    frames = simulate(man, seed=0).frames
    log = d / "weave.log"
    with can.Logger(str(log)) as writer:
        for f in frames:
            writer(f)
    db = cantools.database.load_file(str(VEHICLE_DBC))
    steer = db.get_message_by_name("STEERING")
    negative = sum(1 for f in frames if f.arbitration_id == steer.frame_id
                   and steer.decode(f.data)["SteeringWheelAngle"] < 0)
    cfg = service_dict()
    cfg["inputs"]["signals"]["steering_wheel_angle"]["range"] = [0, 255]
    return log, write_config(d, cfg), frames, negative


def test_replay_prints_the_rejections_by_reason_and_signal(weave_log, tmp_path, capsys,
                                                           caplog):
    log, cfg, _, negative = weave_log
    assert negative > 20
    caplog.set_level(logging.WARNING, logger="estimator.replay")
    rc = main(["replay", str(log), "--config", str(cfg), "--out", str(tmp_path / "e.csv"),
               "--no-progress"])
    assert rc == 0
    out = capsys.readouterr().out
    assert f"{negative} rejected (range {negative})," in out
    assert (f"rejected by reason and signal: range: STEERING.SteeringWheelAngle {negative}\n"
            in out)
    # and the lint said so at start: the mapping's range excludes every left turn
    assert (f"DBC lint: {VEHICLE_DBC}: STEERING.SteeringWheelAngle: the mapping's range "
            "[0|255] deg excludes every negative value") in caplog.text


def test_the_status_line_names_the_signal(weave_log):
    _, cfg, frames, negative = weave_log
    service = Service(load_service_config(cfg), None)
    for f in frames:
        service.feed(f)
    assert service.dec.stats.rejected == negative
    service.status.rejected_frames = service.dec.stats.rejected
    line = service._status_line()
    assert f"rejected {negative} (range: STEERING.SteeringWheelAngle {negative});" in line


def test_the_live_loop_logs_the_rejections_by_signal_when_it_stops(weave_log, caplog):
    _, cfg, _, _ = weave_log
    db = cantools.database.load_file(str(VEHICLE_DBC))
    steer = db.get_message_by_name("STEERING")
    stop = threading.Event()
    svc = Service(load_service_config(cfg), lambda: can.Bus(interface="virtual",
                                                             channel="rejections-live"),
                  stop=stop)
    player = can.Bus(interface="virtual", channel="rejections-live")
    runner = threading.Thread(target=svc.run)
    caplog.set_level(logging.INFO, logger="estimator.service")
    runner.start()
    try:
        while svc.cycles < 2:                       # the loop runs (start-up collection done)
            time.sleep(0.005)
        # left turns until five are rejected (a frame read after its timeout on a busy
        # machine is counted late, not rejected: send on until five are)
        k = 0
        while svc.dec.stats.range < 5 and k < 500:
            data = bytearray(steer.encode({"STR_Checksum": 0, "STR_Counter": k % 16,
                                           "SteeringWheelAngle": -10.0 - k,
                                           "SteeringWheelSpeed": 0}))
            data[0] = crc8_j1850_id(steer.frame_id, data, 0)
            player.send(can.Message(timestamp=time.time(), arbitration_id=steer.frame_id,
                                    is_extended_id=False, data=data))
            k += 1
            time.sleep(0.01)
    finally:
        stop.set()
        runner.join(5.0)
        player.shutdown()
    assert not runner.is_alive()
    n = svc.dec.stats.range
    assert n >= 5 and svc.dec.stats.rejected == n
    assert f"rejected by reason and signal: range: STEERING.SteeringWheelAngle {n}\n" in \
        caplog.text + "\n"


def test_demo_prints_the_rejections_by_reason_and_signal(weave_log, capsys):
    _, cfg, _, _ = weave_log
    frames = simulate("split_mu_braking", seed=0).frames
    db = cantools.database.load_file(str(VEHICLE_DBC))
    steer = db.get_message_by_name("STEERING")
    negative = sum(1 for f in frames if f.arbitration_id == steer.frame_id
                   and steer.decode(f.data)["SteeringWheelAngle"] < 0)
    assert negative > 0
    assert main(["demo", "--maneuver", "split_mu_braking", "--config", str(cfg)]) == 0
    out = capsys.readouterr().out
    assert f"rejected {negative};" in out
    assert (f"rejected by reason and signal: range: STEERING.SteeringWheelAngle {negative}\n"
            in out)
