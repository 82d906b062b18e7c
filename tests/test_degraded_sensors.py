"""Degraded sensor sets: each optional input (roll-rate gyro, brake pressures, inverter torques)
left out of the mapping.  The service still runs on the real CAN edge and the simulator's frames;
the outputs that need the missing input (estimator.signals.needs) are never flagged valid;
check-config prints the table; brake_gain is required only where pressures are mapped."""

from __future__ import annotations

import dataclasses
import math

import pytest
import yaml
from canbus_frames import SERVICE_YAML, service_dict, write_config

from estimator import signals
from estimator.cli import main
from estimator.errors import ConfigError
from estimator.service.estimates import EstimateRecorder
from estimator.service.loop import Service
from estimator.service_config import load_service_config
from estimator.vehicle_config import load_vehicle
from sim.maneuver import Sine, load_maneuver
from sim.run import simulate

OPTIONAL = tuple(i.name for i in signals.INPUTS if not i.required)
MESSAGES = {"brake_pressure": ("BRAKE_PRESSURE",),
            "motor_torque": tuple(f"INVERTER_{w}_STATUS" for w in ("FL", "FR", "RL", "RR")),
            "roll_rate": ()}                   # IMU_RATES still carries the yaw rate


def _without(d: dict, name: str) -> dict:
    entry = next(i for i in signals.INPUTS if i.name == name)
    for key in signals.mapping_keys(entry):
        d["inputs"]["signals"].pop(key)
    for msg in MESSAGES[name]:
        d["inputs"]["messages"].pop(msg)
    return d


@pytest.fixture(scope="module")
def frames():
    man = dataclasses.replace(load_maneuver("coast_down"), name="weave", duration=4.0,
                              initial_speed=20.0,
                              steering_wheel=Sine(math.radians(40.0), 1.0, 1.0, 3.0))
    return simulate(man, seed=0).frames


def test_the_optional_inputs_are_the_issue_s():
    assert set(OPTIONAL) == {"brake_pressure", "motor_torque", "roll_rate"}


@pytest.mark.parametrize("missing", OPTIONAL)
def test_service_runs_without_the_sensor_and_never_flags_what_needs_it(tmp_path, frames,
                                                                       missing):
    cfg = load_service_config(write_config(tmp_path, _without(service_dict(), missing)))
    svc = Service(cfg, None)
    available = signals.available(set(signals.DEPENDS["vx"]) - {missing}, cfg.observer.mode)
    assert svc.est.available == available
    assert not all(available.values()) and any(available.values())
    rec = EstimateRecorder(svc.est)
    svc.on_cycle.append(rec)
    svc.play_all(frames)
    a = rec.arrays()
    assert svc.step_errors == 0 and svc.stale_events == 0   # absent is not stale
    assert len(a["t"]) > 350
    for out, ok in available.items():
        flags = a[f"valid_{out}"]
        if ok and out not in ("bank", "grade"):   # these settle later than 4 s
            assert flags[-1], out
        elif not ok:
            assert not flags.any(), out
    needs = signals.needs(cfg.observer.mode)
    for out, ok in available.items():
        assert ok == (missing not in needs[out])


def test_check_config_prints_the_outputs_available(tmp_path, capsys):
    path = write_config(tmp_path, _without(service_dict(), "roll_rate"))
    assert main(["check-config", str(path)]) == 0
    text = capsys.readouterr().out
    assert "outputs available with the mapped inputs (mode fused; not mapped: roll_rate):" in text
    lines = {ln.split()[0]: ln for ln in text.splitlines()[text.splitlines().index(
        "outputs available with the mapped inputs (mode fused; not mapped: roll_rate):") + 1:]
        if ln.startswith("  ")}
    assert lines["vx"].split()[1] == "yes" and lines["fx"].split()[1] == "yes"
    assert "NO (needs roll_rate): flagged invalid at every step" in lines["roll"]
    assert "NO (needs roll_rate)" in lines["vy"]
    assert main(["check-config", str(SERVICE_YAML)]) == 0
    full = capsys.readouterr().out
    assert "NO (needs" not in full and "not mapped:" not in full


def _vehicle_without_brake_gain(tmp_path):
    raw = yaml.safe_load((SERVICE_YAML.parent / "vehicle.yaml").read_text())
    raw.pop("brake_gain")
    path = tmp_path / "vehicle.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def test_brake_gain_is_required_only_where_pressures_are_mapped(tmp_path):
    vehicle = _vehicle_without_brake_gain(tmp_path)
    assert not load_vehicle(vehicle).brake_gain.any()
    d = service_dict()
    d["vehicle"] = str(vehicle)
    with pytest.raises(ConfigError) as err:
        load_service_config(write_config(tmp_path, d))
    assert (err.value.file, err.value.key) == (str(vehicle), "brake_gain")
    assert "maps brake pressures" in err.value.problem and "service.yaml" in err.value.problem
    d = _without(service_dict(), "brake_pressure")
    d["vehicle"] = str(vehicle)
    cfg = load_service_config(write_config(tmp_path, d))
    assert "brake_pressure" in signals.absent_inputs(cfg.inputs.signals)


def test_an_input_with_one_wheel_unmapped_is_absent():
    keys = set(signals.columns(signals.INPUTS)) - {"brake_pressure_rl"}
    assert signals.absent_inputs(keys) == ("brake_pressure",)
    assert signals.absent_inputs(signals.columns(signals.INPUTS)) == ()
