"""observers.convergence: fused's settling rates and observability conditions."""

import math

import numpy as np
import pytest

from estimator.observer_config import load_observer_config
from estimator.observers import friction_bound, grade_loop, standstill, wheel_speed
from estimator.observers.block import Block
from estimator.observers.convergence import (
    BANK,
    BETA,
    DRIFT_BUDGET,
    FY,
    GRADE,
    LAYOUT,
    ROLL,
    VX,
    VY,
    YAW,
    convergence_params,
    convergence_rates,
    poles_rate,
)
from estimator.signals import OUTPUTS
from estimator.validity import N_TAU
from estimator.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
GAINS = load_observer_config(vehicle=VEHICLE, mode="fused").mode_gains
DT = 0.01


def test_poles_rate_is_the_pole_alone_or_the_slow_mode_of_two():
    assert poles_rate([-8.0]) == 8.0
    assert poles_rate([-8.0, -10.0]) == pytest.approx(8.0 * N_TAU / (N_TAU + math.log(5.0)))
    # the error of e'' + 18 e' + 80 e = 0 from e = 1, e' = 0 is within 2 % at N_TAU / poles_rate
    t = N_TAU / poles_rate([-8.0, -10.0])
    assert 0.01 < 5 * math.exp(-8 * t) - 4 * math.exp(-10 * t) <= 0.02


class Car:
    def __init__(self, speed=20.0, used=4.0, use=0.2, u_y=0.0, rest=0.0):
        self.state = Block(LAYOUT, 1)
        self.params = convergence_params(VEHICLE, GAINS, DT)
        rows = len(OUTPUTS)
        self.rate, self.ok = np.zeros((rows, 1)), np.ones((rows, 1), dtype=bool)
        self.velocity = np.array([[speed], [0.0], [0.0]])
        self.u_y = np.array([u_y])
        self.wheels = Block(wheel_speed.LAYOUT, 1, initial={"used": used})
        self.rest = Block(standstill.LAYOUT, 1, initial={"rest": rest})
        self.grade = Block(grade_loop.layout(DT), 1, initial={"settle": 1.0, "age": 5.0})
        self.friction = Block(friction_bound.LAYOUT, 1, initial={"use": use})

    def step(self):
        convergence_rates(self.state.rows, self.params, self.rate, self.ok, self.velocity,
                          self.u_y, self.wheels.rows, self.rest.rows, self.grade.rows,
                          self.friction.rows)


def test_rates_follow_the_gains_and_the_speed():
    car = Car()
    car.step()
    vel = GAINS.base.velocity
    k_y = vel.l_y + vel.rho_y / vel.eta_y
    lateral = k_y * np.sum(VEHICLE.cornering_stiffness) / VEHICLE.mass / 20.0
    assert car.rate[YAW, 0] == pytest.approx(vel.l_r + vel.rho_r / vel.eta_r)
    assert car.rate[VX, 0] == GAINS.k_v
    assert car.rate[ROLL, 0] == pytest.approx(poles_rate(GAINS.base.roll.poles))
    assert car.rate[VY, 0] == pytest.approx(min(lateral, car.rate[ROLL, 0]))
    assert car.rate[BANK, 0] == pytest.approx(GAINS.k_bank * k_y)
    assert 0 < car.rate[GRADE, 0] < GAINS.k_v
    assert car.ok.all()
    fast = Car(speed=60.0)
    fast.step()
    assert fast.rate[VY, 0] == pytest.approx(lateral / 3)


def test_without_a_wheel_vx_stops_converging_and_is_unobservable_after_the_drift_budget():
    car = Car(used=0.0)
    steps = int(round(DRIFT_BUDGET / DT))
    for _ in range(steps):
        car.step()
        assert car.rate[VX, 0] == 0.0 and car.ok[VX, 0]
    car.step()
    assert not car.ok[VX, 0] and not car.ok[GRADE, 0] and not car.ok[BETA, 0]
    assert car.ok[VY, 0] and car.ok[ROLL, 0]
    car.wheels.used[0] = 1.0
    car.step()
    assert car.ok[VX, 0] and car.rate[VX, 0] == GAINS.k_v


def test_a_saturated_tire_holds_the_lateral_clock_and_a_large_correction_restarts_it():
    held = Car(use=GAINS.use_full)
    held.step()
    assert held.rate[VY, 0] == 0.0 and held.rate[FY, 0] == 0.0 and held.ok[VY, 0]
    half = Car(use=(GAINS.use_start + GAINS.use_full) / 2)
    half.step()
    free = Car()
    free.step()
    assert half.rate[VY, 0] == pytest.approx(free.rate[VY, 0] / 2)
    pushed = Car(u_y=5.0)
    pushed.step()
    assert not pushed.ok[VY, 0] and not pushed.ok[FY, 0] and not pushed.ok[BETA, 0]


def test_at_rest_the_road_angles_settle_with_rest_time():
    car = Car(speed=0.0, rest=1.0)
    car.step()
    assert car.rate[GRADE, 0] == car.rate[BANK, 0] == pytest.approx(1.0 / GAINS.rest_time)
    slow = Car(speed=0.5)                     # below V_GRADE and not at rest: grade held
    slow.step()
    assert slow.rate[GRADE, 0] == 0.0
