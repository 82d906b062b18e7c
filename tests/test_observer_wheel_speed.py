"""observers.wheel_speed: the slip-corrected wheel-speed residual, its gates and the widening."""

import numpy as np
import pytest

from estimator.observer_config import load_observer_config
from estimator.observers.wheel_speed import GATE_GROWTH, WheelSpeedResidual, wheel_residual
from estimator.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
GAINS = load_observer_config(vehicle=VEHICLE, mode="fused").mode_gains
DT = 0.01


def _col(a):
    return np.asarray(a, dtype=float).reshape(4, 1).copy()


class Straight:
    """One vehicle driving straight (r = v_y = 0, no steer) with the given per-wheel forces,
    loads and wheel speeds, through the real observer with the gains of the file."""

    def __init__(self, fx, fy, load, omega, vx, ax=0.0):
        self.obs = WheelSpeedResidual(VEHICLE, 1, DT, GAINS.mu_ref, GAINS.slip_tol,
                                      GAINS.gate_speed, GAINS.gate_ratio, GAINS.gate_accel)
        self.c_sigma = _col(VEHICLE.long_stiffness)
        self.fx, self.fy, self.load, self.omega = _col(fx), _col(fy), _col(load), _col(omega)
        self.velocity = np.array([[vx], [0.0], [0.0]])
        self.r, self.ax = np.zeros(1), np.array([ax])
        self.cos_d, self.sin_d = np.ones((4, 1)), np.zeros((4, 1))
        self.obs.start(self.omega)

    def step(self):
        wheel_residual(self.obs.state.rows, self.obs.params, self.fx, self.fy, self.load,
                       self.c_sigma, self.omega, self.velocity, self.r, self.ax, self.cos_d,
                       self.sin_d)
        return self.obs.state


def test_a_coasting_wheel_near_the_limit_measures_v_x():
    """The slip-model gate at 20 m/s: a wheel at friction use 0.8 that coasts (F_x 220 N: the
    linear slip speed 0.055 m/s, Dugoff's f = 0.64 misses 0.031 m/s) is used; the same use with
    F_x 2000 N (misses 0.28 m/s) is not, nor a wheel at use 1 (sliding); a wheel at use 0.3 is."""
    vx, fz = 20.0, 4000.0
    fx = np.array([220.0, 2000.0, 0.0, 500.0])
    use = np.array([0.8, 0.8, 1.0, 0.3])
    fy = np.sqrt((use * fz) ** 2 - fx ** 2)
    # each wheel turns at the speed its linear slip correction maps to v_x exactly
    omega = vx / (VEHICLE.effective_radius * (1.0 - fx / VEHICLE.long_stiffness))
    state = Straight(fx, fy, np.full(4, fz), omega, vx).step()
    assert state.used[0] == 2.0
    np.testing.assert_allclose(state.residual[:, 0], 0.0, atol=1e-9)
    assert state.eps[0] == pytest.approx(0.0, abs=1e-9)


def test_the_residual_is_the_mean_of_the_used_wheels():
    """Two free-rolling wheels 0.1 and 0.2 m/s above v_x (inside the 0.35 m/s + 2 % gate) and
    two 1 m/s above (outside): eps = 0.15 m/s from two wheels."""
    vx, radius = 10.0, VEHICLE.effective_radius
    omega = (vx + np.array([0.1, 0.2, 1.0, 1.0])) / radius
    state = Straight(np.zeros(4), np.zeros(4), np.full(4, 4000.0), omega, vx).step()
    assert state.used[0] == 2.0
    assert state.eps[0] == pytest.approx(0.15, abs=1e-9)
    np.testing.assert_allclose(state.residual[:, 0], [0.1, 0.2, 1.0, 1.0], atol=1e-9)


def test_a_wheel_spinning_up_fails_the_acceleration_gate_at_once():
    """A wheel whose speed jumps by 0.1 m/s in one step (R domega/dt 10 m/s^2, low-passed over
    ACCEL_TIME: 2 m/s^2 after one step, 3.6 after two) is out of the 2 m/s^2 gate within two
    steps, while its residual is still inside the residual gate."""
    vx, radius = 10.0, VEHICLE.effective_radius
    run = Straight(np.zeros(4), np.zeros(4), np.full(4, 4000.0), np.full(4, vx / radius), vx)
    assert run.step().used[0] == 4.0
    run.omega[0, 0] += 0.1 / radius
    run.step()
    run.omega[0, 0] += 0.1 / radius
    state = run.step()
    assert state.wheel_accel[0, 0] > GAINS.gate_accel
    assert abs(state.residual[0, 0]) < GAINS.gate_speed
    assert state.used[0] == 3.0


def test_the_gate_widens_to_two_rolling_wheels_beside_two_locked_ones():
    """After a split-mu stop v_x_hat is 1.5 m/s below the two rolling (left) wheels, outside
    the residual gate, and the right wheels are locked.  The two rolling wheels agree, so the
    gate widens (GATE_GROWTH 2 m/s per s) until they are caught; then the widening shrinks step
    by step (a reset to zero would close the gate again on the next step)."""
    vx = 12.0
    radius = VEHICLE.effective_radius
    omega = np.array([(vx + 1.5) / radius, 0.0, (vx + 1.5) / radius, 0.0])
    run = Straight(np.zeros(4), np.zeros(4), np.full(4, 4000.0), omega, vx,
                   ax=-1.0)             # locked wheels: R domega/dt = 0 within 2 of a_x
    gate = 0.35 + 0.02 * vx
    steps = 0
    while run.obs.state.used[0] == 0.0:
        run.step()
        steps += 1
        assert steps < 100
    state = run.obs.state
    assert state.used[0] == 2.0 and state.eps[0] == pytest.approx(1.5)
    assert steps * DT * GATE_GROWTH == pytest.approx(1.5 - gate, abs=0.05)   # +1 step
    widened = state.widening[0]
    run.velocity[0, 0] += 0.5                  # v_x converges towards the caught wheels
    run.step()
    assert state.used[0] == 2.0
    assert 0.0 < state.widening[0] < widened   # shrinking, not reset
    # the two candidates still agree (+ GATE_GROWTH dt) and a wheel is used (- 2 GATE_GROWTH dt)
    assert state.widening[0] == pytest.approx(widened - GATE_GROWTH * DT)


def test_reset_vehicles_restarts_only_the_masked_vehicle():
    obs = WheelSpeedResidual(VEHICLE, 2, DT, GAINS.mu_ref, GAINS.slip_tol, GAINS.gate_speed,
                             GAINS.gate_ratio, GAINS.gate_accel)
    obs.state.rows[...] = 7.0
    omega = np.full((4, 2), 30.0)
    obs.reset_vehicles(np.array([True, False]), omega)
    assert obs.state.eps[0] == 0.0 and obs.state.widening[0] == 0.0
    np.testing.assert_array_equal(obs.state.omega_before[:, 0], 30.0)
    np.testing.assert_array_equal(obs.state.wheel_accel[:, 0], 0.0)
    np.testing.assert_array_equal(obs.state.rows[:, 1], 7.0)
