"""The reference vehicles of sim/vehicles.py: each loads, is consistent between its vehicle and
plant files, runs every shipped manoeuvre inside the DBC's ranges, and the three differ as they
should (the compact rolls more, the SUV carries more on its rear axle)."""

import numpy as np
import pytest

from estimator.conventions import G
from estimator.vehicle_config import load_vehicle
from sim import vehicle as vm
from sim.frames import FRAME_SIGNALS, load_dbc
from sim.maneuver import list_maneuvers, load_maneuver
from sim.plant_params import load_plant
from sim.run import simulate_batch
from sim.tire import MagicFormula
from sim.vehicles import ALL, DEFAULT_REFERENCE, REFERENCE_VEHICLES, reference_vehicle, select

NAMES = tuple(REFERENCE_VEHICLES)


def _loaded(name):
    ref = reference_vehicle(name)
    return load_vehicle(ref.vehicle_file), load_plant(ref.plant_file)


def _static_loads(name) -> np.ndarray:
    vehicle, plant = _loaded(name)
    return vm.Plant(vehicle, plant).fz_static[0, :4]


def test_registry_names_three_cars_with_the_saloon_as_default():
    assert NAMES == ("saloon", "compact", "suv") and DEFAULT_REFERENCE == "saloon"
    assert [r.name for r in select(ALL)] == list(NAMES)
    with pytest.raises(ValueError, match="unknown vehicle 'lorry'; known: saloon, compact, suv"):
        reference_vehicle("lorry")


@pytest.mark.parametrize("name", NAMES)
def test_static_wheel_loads_sum_to_the_weight_and_match_the_tire_nominal_load(name):
    vehicle, plant = _loaded(name)
    fz = _static_loads(name)
    assert fz.sum() == pytest.approx(vehicle.mass * G, rel=1e-12)
    # the plant tire's nominal load is the static wheel load (rounded)
    np.testing.assert_allclose(plant.tire.fz0, fz, rtol=0.01)


@pytest.mark.parametrize("name", NAMES)
def test_plant_tire_is_close_to_but_not_the_estimators_stiffness(name):
    """At the static load the Magic Formula's slip stiffnesses lie 1-5 % above the vehicle file's
    C_sigma and C_alpha (close, not equal: the estimator's model is not the plant's)."""
    vehicle, plant = _loaded(name)
    k = MagicFormula(plant.tire).stiffness(_static_loads(name))
    for stiff, ref in ((k[:4], vehicle.long_stiffness), (k[4:], vehicle.cornering_stiffness)):
        ratio = stiff / ref
        assert np.all((ratio > 1.01) & (ratio < 1.05)), ratio


def test_the_suv_carries_more_of_its_weight_on_the_rear_axle():
    share = {n: _static_loads(n)[2:].sum() / _static_loads(n).sum() for n in NAMES}
    assert share["suv"] > 0.5 > share["saloon"] > share["compact"]
    assert share["suv"] == pytest.approx(0.53, abs=0.01)


def _dbc_ranges():
    """{(source, wheel): (lo, hi)} in SI of every value the plant sends, from the DBC."""
    db = load_dbc()
    ranges = {}
    for message, (_, mapping) in FRAME_SIGNALS.items():
        signals = {s.name: s for s in db.get_message_by_name(message).signals}
        for signal, (source, wheel, factor) in mapping.items():
            sig = signals[signal]
            ranges[(signal, source, wheel)] = (sig.minimum / factor, sig.maximum / factor)
    return ranges


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("maneuver", list_maneuvers())
def test_every_manoeuvre_runs_inside_the_dbc_ranges(name, maneuver):
    ref = reference_vehicle(name)
    res = simulate_batch(maneuver, [0], vehicle=ref.vehicle_file, plant=ref.plant_file)
    for group in (res.truth, res.sensors, res.extra):
        for key, value in group.items():
            assert np.all(np.isfinite(value)), key
    source = {**res.sensors, **res.extra}
    for (signal, key, wheel), (lo, hi) in _dbc_ranges().items():
        value = source[key][0] if wheel is None else source[key][0][:, wheel]
        assert lo <= value.min() and value.max() <= hi, (signal, value.min(), value.max())


def _steady_roll_per_g(name, tmp_path) -> tuple[float, float]:
    """Roll per g of a_y in a steady 20 m/s left turn on a flat dry road (a_y 2-3 m/s^2), and the
    textbook value m_s h / (K - m_s g h) of the vehicle file, both in rad per g."""
    path = tmp_path / "steady_turn.yaml"
    path.write_text("""
description: steady left turn
duration: 7.0
initial_speed: 20.0
road: {mu: 0.9}
inputs:
  steering_wheel_deg: [[0, 0], [0.5, 0], [1.5, 20]]
  speed_control: {target: 20.0, gain: 1.0}
""")
    ref = reference_vehicle(name)
    res = simulate_batch(load_maneuver(path), [0], vehicle=ref.vehicle_file,
                         plant=ref.plant_file, ideal_sensors=True)
    end = slice(-100, None)
    truth = {k: v[0][end] for k, v in res.truth.items()}
    a_y = float(np.mean(truth["yaw_rate"] * truth["vx"]))
    assert 1.5 < a_y < 4.0
    vehicle = load_vehicle(ref.vehicle_file)
    ms, h = vehicle.sprung_mass, vehicle.roll_arm
    return float(np.mean(truth["roll"])) / (a_y / G), ms * h * G / (vehicle.roll_stiffness
                                                                    - ms * G * h)


def test_the_compact_rolls_more_per_g_than_the_saloon(tmp_path):
    compact, compact_expected = _steady_roll_per_g("compact", tmp_path)
    saloon, saloon_expected = _steady_roll_per_g("saloon", tmp_path)
    assert compact == pytest.approx(compact_expected, rel=0.05)
    assert saloon == pytest.approx(saloon_expected, rel=0.05)
    assert np.degrees(saloon) == pytest.approx(3.2, abs=0.2)
    assert np.degrees(compact) > 1.5 * np.degrees(saloon)


@pytest.mark.parametrize("name", ["compact", "suv"])
def test_frames_decode_to_that_cars_sensor_values(name):
    """The same DBC frames for every car: decoded with cantools they give the car's own wheel
    speeds and torques within half a quantisation step (2 s of the sudden steer's acceleration)."""
    import dataclasses

    from sim.frames import RPM
    from sim.run import simulate

    ref = reference_vehicle(name)
    man = dataclasses.replace(load_maneuver("paper_sudden_steer"), duration=2.0)
    res = simulate(man, vehicle=ref.vehicle_file, plant=ref.plant_file)
    db = load_dbc()
    by_id = {m.frame_id: m for m in db.messages}
    speeds, torques = [], []
    for frame in res.frames:
        msg = by_id[frame.arbitration_id]
        values = msg.decode(frame.data)
        if msg.name == "WHEEL_SPEED_FRONT":
            speeds.append([values["WheelSpeed_FL"], values["WheelSpeed_FR"]])
        elif msg.name == "INVERTER_FL_STATUS":
            torques.append(values["InvTorqueActual_FL"])
    np.testing.assert_allclose(np.array(speeds) / RPM, res.sensors["wheel_speed"][:, :2],
                               atol=0.05 / RPM + 1e-9)
    np.testing.assert_allclose(torques, res.sensors["motor_torque"][:, 0], atol=0.05 + 1e-9)
    assert np.max(torques) > 250.0                 # the run's 280 N m drive torque got through
