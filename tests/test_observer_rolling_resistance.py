"""observers.rolling_resistance: the coefficient of the wheel observer's F_x excess over the
body's specific force, learnt from fresh inputs on rolling wheels, taken off each wheel in
proportion to its load."""

import numpy as np
import pytest

from estimator.conventions import G
from estimator.model.forces import body_forces
from estimator.model.loads import normal_load_coefficients
from estimator.observers.rolling_resistance import RR_TIME, RollingResistance, learn_offset
from estimator.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
DT = 0.01
F_R = 0.012
"""The rolling-resistance coefficient of the runs, -."""


def _run(steps, fresh=True, stopped=0.0, ax=0.0, steer=0.0, fy_front=0.0, noise=0.0, rr=None,
         mass=1.0, mass_scale=1.0):
    """Cruise at 20 m/s at specific force ``ax``: each wheel's F_x (wheel frame) carries
    f_r F_z,i more than the tire force (the loads of eq. (6) at ``ax``); the front wheels are
    steered by ``steer`` rad with lateral force ``fy_front`` N each; the body forces come from
    model.forces.body_forces as in the variant.  The car weighs ``mass`` times the vehicle
    file's; the learner is told ``mass_scale``."""
    rr = rr or RollingResistance(VEHICLE, 1, DT)
    vx, m = 20.0, VEHICLE.mass * mass
    c0, c_ax, _ = normal_load_coefficients(VEHICLE)
    load = (c0 + c_ax * ax).reshape(4, 1) * mass
    cos_d = np.cos([[steer], [steer], [0.0], [0.0]])
    sin_d = np.sin([[steer], [steer], [0.0], [0.0]])
    fy = np.array([[fy_front], [fy_front], [0.0], [0.0]])
    drag = VEHICLE.drag_coefficient * vx * vx
    share = load / load.sum() * (m * ax + drag)                # each wheel's body-x tire force
    fx = (share + fy * sin_d) / cos_d + F_R * load             # wheel frame, with the RR
    body = np.zeros((8, 1))
    body_forces(fx, fy, cos_d, sin_d, body)
    velocity = np.array([[vx], [0.0], [0.0]])
    flag = np.array([fresh])
    rng = np.random.default_rng(0)
    for _ in range(steps):
        a = np.array([ax + noise * rng.standard_normal()])
        learn_offset(rr.state.rows, rr.params, body, velocity, a, load, np.array([stopped]),
                     np.array([mass_scale]), flag, flag, flag, np.ones(1, dtype=bool))
    return rr, load[:, 0]


def test_the_offset_is_each_wheels_rolling_resistance():
    rr, load = _run(10)
    np.testing.assert_allclose(rr.state.offset[:, 0], F_R * load, rtol=1e-9)
    assert rr.state.offset[0, 0] > rr.state.offset[2, 0]       # the loaded front carries more
    rr, load = _run(10, ax=-6.0)                                # braking: more still
    np.testing.assert_allclose(rr.state.offset[:, 0], F_R * load, rtol=1e-9)


def test_a_heavier_car_needs_its_learnt_mass():
    """1.15 times the file's mass, accelerating at 2 m/s^2: with mass_scale 1.15 the
    coefficient is f_r; taken as the file's mass, 0.15 a_x / g of it is the acceleration's."""
    rr, _ = _run(10, ax=2.0, mass=1.15, mass_scale=1.15)
    assert rr.state.coefficient[0] == pytest.approx(F_R, rel=1e-9)
    rr, _ = _run(10, ax=2.0, mass=1.15)
    assert rr.state.coefficient[0] == pytest.approx(1.15 * F_R + 0.15 * 2.0 / G, rel=1e-9)


def test_steered_wheels_lateral_force_does_not_enter():
    rr, load = _run(10, steer=0.08, fy_front=3000.0)     # -F_y sin(delta) = -240 N per wheel
    rr_along_body = F_R * (load[:2].sum() * np.cos(0.08) + load[2:].sum()) / (VEHICLE.mass * G)
    assert rr.state.coefficient[0] == pytest.approx(rr_along_body, rel=1e-9)
    assert rr.state.coefficient[0] == pytest.approx(F_R, rel=5e-3)


def test_it_starts_as_a_running_mean_then_filters_over_rr_time():
    rr, _ = _run(100, noise=0.05)        # accelerometer noise: m 0.05 / (m g) per sample
    assert rr.state.coefficient[0] == pytest.approx(F_R, abs=3 * 0.05 / G / np.sqrt(100))
    assert rr.state.samples[0] == 100
    rr, _ = _run(int(RR_TIME / DT), rr=rr)
    held = rr.state.samples[0]
    assert RR_TIME / DT - 1 <= held <= RR_TIME / DT        # held: a first-order filter now
    rr, _ = _run(10, rr=rr)
    assert rr.state.samples[0] == held
    rr.state.coefficient[0] = 0.0
    rr, _ = _run(int(RR_TIME / DT), rr=rr)
    assert rr.state.coefficient[0] == pytest.approx(F_R * (1 - np.exp(-1.0)), rel=0.01)


def test_held_inputs_and_stopped_wheels_do_not_teach_it():
    for kwargs in ({"fresh": False}, {"stopped": 1.0}):
        rr, _ = _run(100, **kwargs)
        assert rr.state.coefficient[0] == 0.0
        assert rr.state.samples[0] == 0.0
        np.testing.assert_array_equal(rr.state.offset, 0.0)
