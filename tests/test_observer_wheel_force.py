"""Wheel-force observer, eqs. (9)-(11), on an exact wheel (eq. (7)) with a known force."""

import math

import numpy as np
import pytest

from estimator.observer_config import load_observer_config
from estimator.observers.wheel_force import WheelForceObserver, wheel_torque
from estimator.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
GAINS = load_observer_config(vehicle=VEHICLE, mode="paper").mode_gains.wheel_force
J, R = VEHICLE.wheel_inertia, VEHICLE.effective_radius


def _lag(dt: float) -> float:
    """Delay of the force read-out, s: first-order observer lag 1/K (K = l + rho/eta), the
    low-pass tau and half a step of the sampled wheel speed."""
    return 1.0 / (GAINS.l + GAINS.rho / GAINS.eta) + GAINS.filter_time + dt / 2


def _run(force, force_integral, dt, t_end, torque=400.0, omega0=60.0):
    """Exact wheel J w' = -R F(t) + T, T constant: w(t) = w0 + (T t - R int_0^t F) / J.
    Returns times, true force and estimate at every step (all four wheels equal)."""
    obs = WheelForceObserver(VEHICLE, GAINS, 1, dt)
    steps = int(round(t_end / dt))
    t = np.arange(steps) * dt
    est = np.zeros(steps)
    motor = np.full((4, 1), torque)                 # wheel-major: (4 wheels, 1 vehicle)
    brake = np.zeros((4, 1))
    omega = np.zeros((4, 1))
    for k in range(steps):
        omega[:] = omega0 + (torque * t[k] - R * force_integral(t[k])) / J
        obs.step(omega, motor, brake)
        assert np.all(obs.fx[0] == obs.fx[0, 0])       # fx: the (n, 4) view of force
        est[k] = obs.force[0, 0]
    return t, np.array([force(x) for x in t]), est


@pytest.mark.parametrize("dt", [0.01, 0.001])
def test_step_force_is_recovered_within_2_percent_after_settling(dt):
    f0, amp, t_step = 500.0, 2000.0, 0.5
    force = lambda t: f0 + (amp if t >= t_step else 0.0)  # noqa: E731
    integral = lambda t: f0 * t + amp * max(t - t_step, 0.0)  # noqa: E731
    t, true, est = _run(force, integral, dt, 1.5)
    settle = 8 * _lag(dt)                      # first-order chain: e^-8 of the step is left
    after = t >= t_step + settle
    assert settle < 0.3
    assert np.max(np.abs(est[after] - true[after])) < 0.02 * amp
    before = (t > settle) & (t < t_step)
    assert np.max(np.abs(est[before] - true[before])) < 0.02 * amp


@pytest.mark.parametrize("dt", [0.01, 0.001])
def test_sine_force_is_tracked_within_2_percent_below_the_bandwidth(dt):
    """Error of a first-order lag L on a sine of frequency f is about 2 pi f L of its amplitude;
    a 0.1 Hz sine (L ~ 27 ms at 100 Hz) stays below 2 %."""
    f0, amp, freq = 800.0, 1500.0, 0.1
    w = 2 * math.pi * freq
    force = lambda t: f0 + amp * math.sin(w * t)  # noqa: E731
    integral = lambda t: f0 * t + amp * (1 - math.cos(w * t)) / w  # noqa: E731
    assert w * _lag(dt) < 0.02
    t, true, est = _run(force, integral, dt, 12.0)
    after = t > 1.0
    assert np.max(np.abs(est[after] - true[after])) < 0.02 * amp


def test_brake_torque_opposes_rotation_and_vanishes_at_standstill():
    motor = np.array([[100.0], [100.0], [0.0], [0.0]])   # wheel-major (4 wheels, 1 vehicle)
    pressure = np.full((4, 1), 20e5)                  # 20 bar
    omega = np.array([[50.0], [-50.0], [0.0], [50.0]])
    out = np.zeros((4, 1))
    wheel_torque(motor, pressure, omega, VEHICLE.brake_gain, GAINS.brake_sign_speed, out)
    k_b = VEHICLE.brake_gain * 20e5
    s = 50.0 / (50.0 + GAINS.brake_sign_speed)
    np.testing.assert_allclose(out[:, 0], [100 - k_b[0] * s, 100 + k_b[1] * s, 0.0, -k_b[3] * s])


def test_batch_of_vehicles_gives_identical_rows():
    n = 5
    obs1 = WheelForceObserver(VEHICLE, GAINS, 1, 0.01)
    obsn = WheelForceObserver(VEHICLE, GAINS, n, 0.01)
    rng = np.random.default_rng(1)
    for _ in range(50):
        omega = rng.uniform(40, 60, (4, 1))
        motor = rng.uniform(-300, 300, (4, 1))
        obs1.step(omega, motor, np.zeros((4, 1)))
        obsn.step(np.repeat(omega, n, 1), np.repeat(motor, n, 1), np.zeros((4, n)))
    assert np.array_equal(obsn.fx, np.repeat(obs1.fx, n, 0))
