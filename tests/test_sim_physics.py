"""Plant physics against textbook results (not against the plant's own equations):
linear single-track yaw gain, steady roll, standing still on a slope, coast-down, wheel lock and
spin.  Runs are short and use ideal (noise- and bias-free) sensors."""

import dataclasses

import numpy as np
import pytest

from estimator.conventions import G
from estimator.vehicle_config import load_vehicle
from sim.maneuver import load_maneuver
from sim.plant_params import load_plant
from sim.road import Road, Table
from sim.run import simulate_batch
from sim.tire import MagicFormula

VEH = load_vehicle()
PLANT = load_plant()


def _maneuver(tmp_path, name, text):
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    return load_maneuver(path)


def _run(man, **kw):
    res = simulate_batch(man, [0], ideal_sensors=True, **kw)
    truth = {k: v[0] for k, v in res.truth.items()}
    sensors = {k: v[0] for k, v in res.sensors.items()}
    return truth, sensors


STEADY_TURN = """
description: steady low-acceleration left turn
duration: 7.0
initial_speed: 20.0
road: {mu: 0.9}
inputs:
  steering_wheel_deg: [[0, 0], [0.5, 0], [1.5, 10]]
  speed_control: {target: 20.0, gain: 1.0}
"""
"""20 m/s on a flat dry road, steering wheel 10 deg left, speed held: a_y about 1.3 m/s^2."""


@pytest.fixture(scope="module")
def steady_turn(tmp_path_factory):
    """20 m/s on a flat dry road, steering wheel 10 deg left, speed held: a_y about 1.3 m/s^2."""
    tmp = tmp_path_factory.mktemp("turn")
    man = _maneuver(tmp, "steady_turn", STEADY_TURN)
    return _run(man)


def _understeer_gradient() -> float:
    """K_us = m / L (l_R / C_f - l_F / C_r), rad per m/s^2, with the plant tire's cornering
    stiffness at the static axle loads (two tires per axle)."""
    L = VEH.wheelbase
    fz = VEH.mass * G / 2 * np.array([VEH.l_rear, VEH.l_rear, VEH.l_front, VEH.l_front]) / L
    ky = MagicFormula(PLANT.tire).stiffness(fz)[4:]
    c_f, c_r = 2 * ky[0], 2 * ky[2]
    return VEH.mass / L * (VEH.l_rear / c_f - VEH.l_front / c_r)


def test_steady_cornering_yaw_gain_matches_linear_single_track(steady_turn):
    truth, _ = steady_turn
    end = slice(-100, None)                                  # the last second
    vx = truth["vx"][end].mean()
    r = truth["yaw_rate"][end].mean()
    delta = truth["steer"][end, :2].mean()                   # mean front road-wheel angle
    k_us = _understeer_gradient()
    assert 1.5e-3 < k_us < 2.6e-3                            # about 1.1 deg/g: understeer
    expected = vx / (VEH.wheelbase + k_us * vx * vx)         # r / delta, single-track model
    assert 0.5 < vx * r < 2.5                                # low lateral acceleration
    assert r / delta == pytest.approx(expected, rel=0.05)
    # and the neutral-steer gain would be clearly off: the check can tell understeer apart
    assert abs(r / delta - vx / VEH.wheelbase) > 0.05 * expected


def test_steady_roll_angle(steady_turn):
    truth, _ = steady_turn
    end = slice(-100, None)
    a_y = (truth["yaw_rate"] * truth["vx"])[end].mean()     # steady: dv_y/dt = 0
    ms, h = VEH.sprung_mass, VEH.roll_arm
    expected = ms * h * a_y / (VEH.roll_stiffness - ms * G * h)
    roll = truth["roll"][end].mean()
    assert roll > 0                                          # left turn: left side up
    assert roll == pytest.approx(expected, rel=0.05)
    assert np.all(np.abs(truth["roll_rate"][end]) < 1e-3)


def test_standing_still_on_banked_graded_road():
    man = dataclasses.replace(load_maneuver("standstill_banked"), duration=4.0)
    truth, sensors = _run(man)
    late = truth["t"] > 1.0
    grade, bank = np.radians(5.0), np.radians(4.0)
    assert np.allclose(truth["grade"], grade) and np.allclose(truth["bank"], bank)
    assert np.max(np.abs(truth["vx"][late])) < 1e-3
    assert np.max(np.abs(truth["vy"][late])) < 1e-3
    assert np.ptp(truth["distance"][late]) < 1e-3
    # the accelerometer reads g sin of each angle (road plus the body's own small lean on it)
    ax, ay = sensors["ax"][late], sensors["ay"][late]
    assert ax == pytest.approx(G * np.sin(grade + truth["pitch"][late]), abs=0.01)
    assert ay == pytest.approx(G * np.sin(bank + truth["roll"][late]), abs=0.01)
    assert ax == pytest.approx(G * np.sin(grade), abs=0.05)
    assert ay == pytest.approx(G * np.sin(bank), abs=0.05)
    assert np.all(truth["roll"][late] > 0) and np.all(truth["pitch"][late] > 0)


def test_coast_down_deceleration_is_drag_plus_rolling_resistance():
    man = dataclasses.replace(load_maneuver("coast_down"), duration=8.0)
    truth, _ = _run(man)
    t, vx = truth["t"], truth["vx"]
    dvdt = np.gradient(vx, t)
    j = (t > 1.0) & (t < 7.5)
    m_eff = VEH.mass + 4 * VEH.wheel_inertia / VEH.effective_radius ** 2   # rotating wheels
    resist = VEH.drag_coefficient * vx[j] ** 2 + PLANT.tire.rolling_resistance * VEH.mass * G
    np.testing.assert_allclose(-dvdt[j], resist / m_eff, rtol=0.02)
    # drag alone would be clearly too little: rolling resistance is in the plant
    assert np.all(-dvdt[j] > 1.2 * VEH.drag_coefficient * vx[j] ** 2 / m_eff)


def test_excessive_brake_torque_on_low_mu_locks_the_wheels(tmp_path):
    man = _maneuver(tmp_path, "lock", """
description: 60 bar on mu 0.3
duration: 3.0
initial_speed: 20.0
road: {mu: 0.3}
inputs:
  brake_pressure_bar: [[0, 0], [0.5, 0], [0.7, 60]]
""")
    truth, _ = _run(man)
    j = (truth["t"] > 1.2) & (truth["vx"] > 5.0)
    assert j.sum() > 50
    assert np.all(truth["wheel_speed"][j] < 0.5)             # rad/s: the wheels stand still
    assert np.all(truth["slip"][j] < -0.95)
    # the car slides at the sliding friction the tire gives at full slip on mu 0.3
    assert 0.1 * G < -np.gradient(truth["vx"], truth["t"])[j].mean() < 0.3 * G


def test_excessive_drive_torque_on_ice_spins_the_wheels():
    man = dataclasses.replace(load_maneuver("ice_acceleration"), duration=4.0)
    truth, _ = _run(man)
    j = (truth["t"] > 2.5) & (truth["t"] < 4.0)
    R = VEH.effective_radius
    assert np.all(R * truth["wheel_speed"][j] > 1.5 * truth["vx"][j][:, None])
    assert np.all(truth["slip"][j] > 0.5)
    # the road, not the motor, limits the push: acceleration at most mu g
    assert np.gradient(truth["vx"], truth["t"])[j].max() < 0.2 * G
    # the same torque on a dry road does not spin the wheels
    road = man.road
    dry = dataclasses.replace(man, road=Road(road.grade, road.bank, (Table.constant(0.9),) * 4))
    truth_dry, _ = _run(dry)
    assert np.all(np.abs(truth_dry["slip"][j]) < 0.1)
    assert np.gradient(truth_dry["vx"], truth_dry["t"])[j].mean() > 0.25 * G


def test_hard_stop_on_a_downhill_grade_then_held_by_the_brakes():
    truth, _ = _run(dataclasses.replace(load_maneuver("braking_downhill"), duration=8.5))
    t, vx = truth["t"], truth["vx"]
    stop = np.argmax(vx < 0.05)
    assert 4.0 < t[stop] < 7.0
    locked = (t > 2.2) & (vx > 3.0)
    assert np.all(truth["slip"][locked] < -0.95)                   # high slip: wheels locked
    # after the stop the car settles, rocking back a little on its tire springs, and stays
    assert truth["distance"][-1] - truth["distance"][stop] > -0.05   # m
    assert np.max(np.abs(vx[t > t[stop] + 1.0])) < 0.01
    assert np.max(np.abs(truth["wheel_speed"][t > t[stop] + 1.0])) < 0.05


def test_cornering_scale_scales_the_lateral_tire_stiffness_in_a_steady_turn(tmp_path):
    """The same small-slip steady turn (a_y about 1.3 m/s^2) on tires of 0.8, 1 and 1.2 times the
    cornering stiffness: each wheel's slip angle per unit lateral force scales as
    1/cornering_scale (the tire's secant stiffness F_y / alpha is cornering_scale K_y(F_z)),
    and the yaw gain follows the single-track model with K_us / cornering_scale."""
    man = _maneuver(tmp_path, "steady_turn", STEADY_TURN)
    scale = np.array([0.8, 1.0, 1.2])
    res = simulate_batch(man, [0, 0, 0], {"cornering_scale": scale}, ideal_sensors=True)
    end = slice(-100, None)
    alpha = res.truth["sideslip"][:, end].mean(axis=1)         # (3, 4) rad
    fy = res.truth["fy"][:, end].mean(axis=1)                   # (3, 4) N
    fz = res.truth["fz"][:, end].mean(axis=1)
    assert np.all(np.abs(alpha) < np.radians(1.0))              # linear range
    ky = np.stack([MagicFormula(PLANT.tire).stiffness(f)[4:] for f in fz])
    np.testing.assert_allclose(fy / alpha, scale[:, None] * ky, rtol=0.03)
    compliance = alpha / fy * scale[:, None]                    # rad/N, per wheel, times scale
    np.testing.assert_allclose(compliance, np.broadcast_to(compliance[1], (3, 4)), rtol=0.02)
    vx = res.truth["vx"][:, end].mean(axis=1)
    r = res.truth["yaw_rate"][:, end].mean(axis=1)
    delta = res.truth["steer"][:, end, :2].mean(axis=(1, 2))
    expected = vx / (VEH.wheelbase + _understeer_gradient() / scale * vx * vx)
    np.testing.assert_allclose(r / delta, expected, rtol=0.05)
    assert r[0] < r[1] < r[2]                                   # stiffer tires: less understeer
