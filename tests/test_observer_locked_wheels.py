"""observers.locked_wheels: the F_x of wheels that do not turn, from the force sum (a slide)
and from the deflections the stop left (a hold); on the simulator's hard stop on a slope."""

import numpy as np
import pytest

from estimator.conventions import G
from estimator.model.geometry import OMEGA_STOP, V_STOP
from estimator.observers.locked_wheels import (
    ROLL_TIME,
    LockedWheels,
    locked_wheel_forces,
    sliding_fx,
)
from estimator.vehicle_config import load_vehicle

DT = 0.01
LOAD = np.array([[5200.0], [5000.0], [3900.0], [3800.0]])
"""N, eq. (6) loads of a braking car (front-heavy)."""


@pytest.fixture
def wheels():
    return LockedWheels(load_vehicle(), 1, DT)


def _step(lw, omega, vx, f_x, observed):
    out = np.array(observed, dtype=float).reshape(4, 1)
    velocity = np.array([[vx], [0.0], [0.0]])
    locked_wheel_forces(lw.state.rows, lw.params, np.array(omega, float).reshape(4, 1),
                        velocity, LOAD, np.array([f_x]), out)
    return out[:, 0]


def _sum(lw, vx, f_x):
    return LOAD.sum() / G * f_x + lw.params[0]["drag_coefficient"] * vx * abs(vx)


def test_rolling_wheels_keep_the_observers_forces(wheels):
    observed = [-900.0, -880.0, -500.0, -510.0]
    np.testing.assert_array_equal(_step(wheels, [60.0] * 4, 20.0, -2.0, observed), observed)


def test_four_locked_wheels_in_a_slide_share_the_sum_by_load(wheels):
    vx, f_x = 18.0, -8.5
    out = _step(wheels, [0.1, -0.2, 0.0, 0.3], vx, f_x, [-3.0, 5.0, 0.0, 2.0])
    np.testing.assert_allclose(out, LOAD[:, 0] / LOAD.sum() * _sum(wheels, vx, f_x))
    assert out.sum() == pytest.approx(_sum(wheels, vx, f_x))          # drag included


def test_locked_wheels_carry_what_the_rolling_ones_do_not(wheels):
    vx, f_x = 15.0, -3.0                               # split mu: the right wheels locked
    rolling = [-2000.0, -550.0]
    out = _step(wheels, [40.0, 0.0, 41.0, 0.5], vx, f_x, [rolling[0], -10.0, rolling[1], -20.0])
    assert (out[0], out[2]) == (rolling[0], rolling[1])
    locked = _sum(wheels, vx, f_x) - sum(rolling)
    assert out[1] + out[3] == pytest.approx(locked)
    assert out[1] / out[3] == pytest.approx(LOAD[1, 0] / LOAD[3, 0])


def test_a_hold_keeps_the_deflections_of_the_stop(wheels):
    stop = _step(wheels, [0.0] * 4, 1.5 * V_STOP, -8.0, [0.0] * 4)    # sliding before it
    assert stop.sum() == pytest.approx(_sum(wheels, 1.5 * V_STOP, -8.0))
    f_x = -1070.0 / (LOAD.sum() / G)                   # held on the slope: the sum is the grade's
    out = _step(wheels, [0.0] * 4, 0.0, f_x, [0.0] * 4)
    assert out.sum() == pytest.approx(_sum(wheels, 0.0, f_x))
    change = (out.sum() - sum(stop)) / 4
    np.testing.assert_allclose(out, stop + change)
    assert out[2] > 0 > out[0]                         # the rear tires push forward, as measured


def test_a_rebound_within_a_hold_is_no_new_deflection_but_a_creep_is(wheels):
    stop = _step(wheels, [0.0] * 4, 1.5 * V_STOP, -8.0, [0.0] * 4)
    f_x = -0.6
    held = _step(wheels, [0.0] * 4, 0.0, f_x, [0.0] * 4)
    rebound = [-5000.0, 4000.0, 3000.0, -2000.0]        # the observer's reading of the spike
    for _ in range(int(ROLL_TIME / DT) - 1):
        np.testing.assert_array_equal(
            _step(wheels, [-1.2 * OMEGA_STOP] * 4, 0.1, f_x, rebound), rebound)
    np.testing.assert_allclose(_step(wheels, [0.0] * 4, 0.0, f_x, [0.0] * 4), held)
    creep = [300.0, 320.0, 250.0, 260.0]
    for _ in range(int(ROLL_TIME / DT) + 2):
        _step(wheels, [2.0 * OMEGA_STOP] * 4, 0.6, 0.1, creep)
    out = _step(wheels, [0.0] * 4, 0.0, f_x, [0.0] * 4)
    np.testing.assert_allclose(out, np.array(creep) + (out.sum() - sum(creep)) / 4)
    assert abs(stop[0] - stop[2]) > 0          # (the first hold started from the slide)


def test_a_hold_without_a_stop_before_it_shares_by_load(wheels):
    f_x = 0.5
    out = _step(wheels, [0.2 * OMEGA_STOP] * 4, 0.0, f_x, [0.0] * 4)
    np.testing.assert_allclose(out, LOAD[:, 0] / LOAD.sum() * _sum(wheels, 0.0, f_x))
    wheels.reset()
    _step(wheels, [30.0] * 4, 10.0, 0.0, [100.0] * 4)
    wheels.reset_vehicles(np.array([True]))            # a reset forgets the stop
    out = _step(wheels, [0.0] * 4, 0.0, f_x, [0.0] * 4)
    np.testing.assert_allclose(out, LOAD[:, 0] / LOAD.sum() * _sum(wheels, 0.0, f_x))


def test_held_forces_on_the_simulators_hard_stop_on_a_slope():
    """braking_downhill (110 / 70 bar, every wheel locks, the car stops and is held on 6 %):
    after the stop each wheel's F_x within 60 N of the plant's, whose front and rear tires
    hold opposite forces; the eq. (6) load share was 500-700 N off."""
    from estimator.bench.accuracy import evaluate
    from estimator.service_config import load_service_config

    _, t, truth, est = evaluate("braking_downhill", ["fused"],
                                load_service_config("config/service.yaml"))
    held = t > 7.0
    true_fx, est_fx = truth["fx"][held], est["fused"]["fx"][held]
    assert np.all(true_fx[:, :2] < -800.0) and np.all(true_fx[:, 2:] > 300.0)
    rms = np.sqrt(np.mean((est_fx - true_fx) ** 2, axis=0))
    assert np.all(rms < 60.0), rms


def test_eq12_reads_a_sliding_wheels_force_from_the_slide():
    """sliding_fx: a wheel that does not turn while the car slides takes the last step's
    slide force, the others (and every wheel of a car below V_STOP) the observer's."""
    omega = np.array([[0.0], [40.0], [0.5], [41.0]])
    last = np.array([[-3300.0], [-900.0], [-1800.0], [-850.0]])
    observed = np.array([[-5.0], [-880.0], [3.0], [-860.0]])
    out = np.zeros((4, 1))
    sliding_fx(omega, np.array([[15.0], [0.0], [0.0]]), last, observed, out)
    np.testing.assert_array_equal(out[:, 0], [-3300.0, -880.0, -1800.0, -860.0])
    sliding_fx(omega, np.array([[0.5 * V_STOP], [0.0], [0.0]]), last, observed, out)
    np.testing.assert_array_equal(out, observed)


def test_a_lateral_accelerometer_bias_in_a_locked_slide():
    """braking_downhill, every wheel locked for 4.5 s, the lateral accelerometer biased by
    +-0.15 m/s^2 and no calibration: with the slide's F_x in eq. (12) the locked tires' lateral
    forces follow v_y (their Coulomb direction) and v_y stays within 0.15 m/s RMS (with eq.
    (7)'s F_x of about 0 eq. (12) gave them none, and v_y was 0.12 and 0.20 m/s off)."""
    from estimator.bench import robustness
    from estimator.observer_config import load_observer_config
    from sim.maneuver import load_maneuver
    from sim.run import simulate_batch

    vehicle = load_vehicle()
    n = 2
    pert = {"mass": np.full(n, vehicle.mass), "mu_scale": np.ones(n),
            "torque_scale_error": np.zeros(n), "imu_bias_ax": np.zeros(n),
            "imu_bias_yaw_rate": np.zeros(n), "imu_bias_ay": np.array([0.15, -0.15]),
            "cornering_scale": np.ones(n)}
    sim = simulate_batch(load_maneuver("braking_downhill"), [1, 2], pert)
    observer = load_observer_config(vehicle=vehicle)
    est = robustness.run_batch("fused", sim.sensors, vehicle, observer)
    t = sim.truth["t"][0] if sim.truth["t"].ndim == 2 else sim.truth["t"]
    rms = robustness.rms_per_vehicle(t, est, sim.truth)
    assert np.all(rms["vy"] < 0.15), rms["vy"]
