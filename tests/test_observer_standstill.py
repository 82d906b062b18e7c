"""observers.standstill: rest, a locked slide, and the road angles at rest."""

import numpy as np
import pytest

from estimator.conventions import G
from estimator.model.geometry import A_STOP, OMEGA_STOP, V_STOP
from estimator.observers import grade_loop, road_bank
from estimator.observers.block import Block
from estimator.observers.standstill import (
    OMEGA_CREEP,
    T_STOP,
    Standstill,
    zero_velocity_update,
)

DT = 0.01


class Car:
    def __init__(self, vx, omega, ax, ay=0.0, phi=0.0, rest_time=0.5):
        self.obs = Standstill(rest_time, 1, DT)
        self.grade = Block(grade_loop.layout(DT), 1)
        self.bank = Block(road_bank.LAYOUT, 1)
        self.velocity = np.array([[vx], [0.3], [0.0]])
        self.omega = np.full((4, 1), float(omega))
        self.ax, self.ay, self.phi = np.array([ax]), np.array([ay]), np.array([phi])

    def step(self):
        zero_velocity_update(self.obs.state.rows, self.obs.params, self.omega, self.ax, self.ay,
                             self.phi, self.velocity, self.grade.rows, self.bank.rows)
        grade_loop.remember(self.grade.rows)           # the step's final grade, as fused does
        return self.obs.state


def test_at_rest_the_velocities_are_zero_and_the_road_angles_relax_to_the_specific_force():
    """Parked on 3 % grade, 2 % bank (a_x = g sin(grade), a_y = g (sin(bank) + sin(phi))):
    v_x = v_y = 0 and after 5 rest_time the road angles are within 1 % of the static ones."""
    phi = 0.004
    car = Car(0.2, 0.0, G * 0.03, G * (0.02 + np.sin(phi)), phi)
    for _ in range(int(2.5 / DT)):
        state = car.step()
    assert state.rest[0] == 1.0 and state.wheels_stopped[0] == 1.0
    assert car.velocity[0, 0] == 0.0 and car.velocity[1, 0] == 0.0
    assert car.grade.sin_grade[0] == pytest.approx(0.03, rel=0.01)
    assert car.bank.sin_bank[0] == pytest.approx(0.02, rel=0.01)


def test_four_locked_wheels_at_speed_are_a_slide_until_t_stop():
    """Locked at 8 m/s on a slope where the low-passed a_x stays below A_STOP: not at rest
    (|v_x| > V_STOP) until both tests have held for T_STOP; v_x is never driven below 0."""
    car = Car(8.0, 0.0, -0.5 * A_STOP)
    assert 8.0 > V_STOP
    steps = 0
    while car.step().rest[0] == 0.0:
        assert car.obs.state.wheels_stopped[0] == 1.0
        steps += 1
        assert steps < 200
    assert steps * DT == pytest.approx(T_STOP, abs=1.5 * DT)
    assert car.velocity[0, 0] == 0.0


def test_a_decelerating_body_is_not_at_rest():
    """Wheels stopped but |LP(a_x)| >= A_STOP (a locked slide braking at mu g, the low-pass
    settled): never rest, even below V_STOP."""
    car = Car(0.5, 0.0, -1.5 * A_STOP)
    car.obs.state.ax_lp[0] = -1.5 * A_STOP
    for _ in range(300):
        assert car.step().rest[0] == 0.0
    assert car.obs.state.stopped[0] == 0.0


def test_rolling_wheels_are_not_stopped():
    car = Car(-2.0, 10.0, 0.0)
    state = car.step()
    assert state.wheels_stopped[0] == 0.0 and state.rest[0] == 0.0
    assert car.velocity[0, 0] == -2.0                    # reversing is allowed while rolling


def test_wheels_turning_together_below_omega_stop_end_the_rest():
    """At rest, then the four wheels turn at OMEGA_CREEP (0.05 m/s at the rim, far below
    OMEGA_STOP): rest ends at that step, v_x is left to the wheels, and the grade goes back to
    its value ROLLBACK_TIME before (the relaxation to a_x/g took the pull-away's acceleration
    for a slope in the meantime)."""
    assert OMEGA_CREEP < OMEGA_STOP
    car = Car(0.0, 0.0, 0.0)
    for _ in range(200):
        assert car.step().rest[0] == 1.0
    car.ax[0] = 1.0                                   # pulling away, not yet seen by the wheels
    grades = []
    for _ in range(50):
        assert car.step().rest[0] == 1.0
        grades.append(float(car.grade.sin_grade[0]))
    assert grades[-1] > 0.05                          # the acceleration taken for a slope
    car.omega[:] = OMEGA_CREEP
    car.velocity[0, 0] = 0.04
    state = car.step()
    assert state.rest[0] == 0.0 and state.wheels_stopped[0] == 1.0
    assert car.velocity[0, 0] == 0.04
    steps = int(round(grade_loop.ROLLBACK_TIME / DT))
    assert car.grade.sin_grade[0] == grades[-steps]             # stored ROLLBACK_TIME s ago


def test_rest_is_entered_below_half_the_bound_it_is_left_at():
    """Hysteresis: at rest, a mean wheel speed just below OMEGA_CREEP keeps it; off rest, the
    mean must fall below OMEGA_CREEP/2 to enter it (and each wheel below OMEGA_STOP)."""
    car = Car(0.0, 0.0, 0.0)
    car.step()
    car.omega[:] = 0.9 * OMEGA_CREEP
    assert car.step().rest[0] == 1.0
    car.omega[:] = -OMEGA_CREEP                       # backwards counts as well
    assert car.step().rest[0] == 0.0
    car.omega[:] = 0.6 * OMEGA_CREEP
    for _ in range(50):
        assert car.step().rest[0] == 0.0
    car.omega[:] = 0.4 * OMEGA_CREEP
    assert car.step().rest[0] == 1.0
    car.omega[:] = [[0.9 * OMEGA_STOP], [-0.9 * OMEGA_STOP], [0.0], [0.0]]   # mean 0
    assert car.step().rest[0] == 1.0


def test_standing_still_with_noisy_wheel_speeds_stays_at_rest():
    """Four wheels at rest reading N(0, 0.05 rad/s) each (the simulator's tone-wheel jitter):
    the mean's standard deviation is 0.025 rad/s, OMEGA_CREEP six of them, so in 100 s of
    standing the car never leaves rest."""
    rng = np.random.default_rng(7)
    car = Car(0.0, 0.0, 0.0)
    for _ in range(int(100.0 / DT)):
        car.omega[:, 0] = rng.normal(0.0, 0.05, 4)
        assert car.step().rest[0] == 1.0


def test_wheels_rolling_back_together_are_not_locked():
    """Four wheels turning backwards below OMEGA_STOP (a car rolling back on a hill start):
    v_x follows them below 0; four stopped wheels still do not let v_x reverse."""
    car = Car(-0.2, -0.2 / 0.33, 0.0)
    assert -0.2 / 0.33 > -OMEGA_STOP
    state = car.step()
    assert state.wheels_stopped[0] == 1.0 and state.rest[0] == 0.0
    assert car.velocity[0, 0] == -0.2
    car.omega[:] = 0.0
    car.velocity[0, 0] = -0.2
    car.step()
    assert car.velocity[0, 0] == 0.0
