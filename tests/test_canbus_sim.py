"""The simulator's frames (dbc/vehicle.dbc) decode through config/service.yaml's mapping back to
its ``.sensors`` within one quantization step, with no frame rejected."""

from __future__ import annotations

import dataclasses

import pytest
from canbus_frames import SERVICE_YAML, estimator

from estimator.canbus.decoder import InputDecoder
from estimator.canbus.mapping import load_input_mapping
from estimator.conventions import WHEELS
from estimator.yamlfile import read_yaml

SECONDS = 4.0


def _maneuvers():
    from sim.maneuver import list_maneuvers

    names = list_maneuvers()
    return [n for n in ("paper_slalom", "split_mu_braking") if n in names] or names[:1]


@pytest.mark.parametrize("name", _maneuvers())
def test_sim_frames_decode_to_its_sensors(name):
    from sim.maneuver import load_maneuver
    from sim.run import simulate

    man = dataclasses.replace(load_maneuver(name), duration=SECONDS)
    result = simulate(man, seed=3)
    mapping = load_input_mapping(read_yaml(SERVICE_YAML).section("inputs"), 0.315)
    est = estimator()
    dec = InputDecoder(mapping, est.inputs)
    t = result.truth["t"]
    dt = float(t[1] - t[0])
    step = {}         # one quantization step of each input, SI
    for name_, s in mapping.signals.items():
        sig = mapping.messages[s.message].dbc.get_signal_by_name(s.signal)
        step[name_] = abs(sig.scale * s.gain)
    frames = iter(result.frames)
    pending = next(frames, None)
    checked = fed = 0
    for k in range(len(t) - 1):
        # the frames of sample k are sent within its cycle, before sample k + 1
        while pending is not None and pending.timestamp < t[k + 1]:
            dec.feed(pending)
            fed += 1
            pending = next(frames, None)
        dec.publish(t[k] + 0.999 * dt)
        sensors = result.sensors
        for attr in ("wheel_speed", "motor_torque", "brake_pressure"):
            for i, w in enumerate(WHEELS):
                key = f"{attr}_{w}"
                got, want = getattr(est.inputs, attr)[0, i], sensors[attr][k, i]
                assert abs(got - want) <= step[key] * (1 + 1e-9), (k, key, got, want)
        for key in ("ax", "ay", "yaw_rate", "roll_rate", "steering_wheel_angle"):
            got, want = getattr(est.inputs, key)[0], sensors[key][k]
            assert abs(got - want) <= step[key] * (1 + 1e-9), (k, key, got, want)
        checked += 1
    s = dec.stats
    assert checked == len(t) - 1 and s.rejected == 0 and s.unmapped == 0
    assert s.accepted == fed >= 10 * (len(t) - 1)        # ten messages per sample
    assert not any(dec.stale.values())
