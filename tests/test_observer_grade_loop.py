"""observers.grade_loop: the v_x correction, when the wheels teach the grade, the boost, the
rollback and the ring of past grades."""

import numpy as np
import pytest

from estimator.conventions import G
from estimator.observer_config import load_observer_config
from estimator.observers import wheel_speed
from estimator.observers.block import Block
from estimator.observers.grade_loop import (
    BOOST,
    BOOST_TIME,
    ROLLBACK_TIME,
    SETTLE_TIME,
    GradeLoop,
    correct_and_learn,
    loop_coefficients,
    remember,
)
from estimator.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
GAINS = load_observer_config(vehicle=VEHICLE, mode="fused").mode_gains
DT = 0.01


def _loop(sin_grade=0.02, settle=SETTLE_TIME, age=BOOST_TIME):
    loop = GradeLoop(GAINS.k_v, GAINS.k_grade, GAINS.k_rate, 1, DT)
    loop.state.sin_grade[0], loop.state.settle[0], loop.state.age[0] = sin_grade, settle, age
    return loop


def _wheels(eps, used, widening=0.0):
    wheels = Block(wheel_speed.LAYOUT, 1)
    wheels.eps[0], wheels.used[0], wheels.widening[0] = eps, used, widening
    return wheels


def test_loop_coefficients_are_the_polynomial_of_the_poles():
    """Three poles p: s^3 + k_v s^2 + k_grade s + k_rate = prod (s - p); two: k_rate = 0."""
    k_v, k_grade, k_rate = loop_coefficients((-2.0, -2.5, -1.0))
    np.testing.assert_allclose(np.sort(np.roots([1.0, k_v, k_grade, k_rate]).real),
                               [-2.5, -2.0, -1.0], atol=1e-9)
    assert loop_coefficients((-1.5, -2.0)) == (3.5, 3.0, 0.0)


@pytest.mark.parametrize(("case", "vx", "used", "widening", "settle", "learns"), [
    ("two wheels, settled", 20.0, 2.0, 0.0, 0.5, True),
    ("one wheel", 20.0, 1.0, 0.0, 0.5, False),
    ("two wheels, just back", 20.0, 2.0, 0.0, 0.0, False),
    ("gate widened", 20.0, 2.0, 0.3, 0.5, False),
    ("below V_GRADE", 0.8, 4.0, 0.0, 0.5, False),
])
def test_when_the_wheels_teach_the_grade(case, vx, used, widening, settle, learns):
    """A residual of 0.1 m/s always corrects v_x (k_v eps dt), but moves the grade only from two
    or more wheels used for SETTLE_TIME, outside a widened gate, above V_GRADE."""
    loop = _loop(settle=settle)
    velocity = np.array([[vx], [0.0], [0.0]])
    correct_and_learn(loop.state.rows, loop.params, _wheels(0.1, used, widening).rows, velocity)
    assert velocity[0, 0] == pytest.approx(vx + (0.1 * GAINS.k_v - G * 0.02) * DT)
    if learns:
        # one Euler step of the third-order loop: q = -dt k_rate eps/g, grade += that and
        # -dt k_grade eps/g
        rate = -DT * GAINS.k_rate / G * 0.1
        assert loop.state.rate[0] == pytest.approx(rate)
        assert loop.state.sin_grade[0] == pytest.approx(0.02 - DT * GAINS.k_grade / G * 0.1
                                                        + rate * DT)
    else:
        assert loop.state.sin_grade[0] == 0.02
        assert loop.state.rate[0] == 0.0


def test_the_boost_speeds_the_loop_for_its_first_second():
    """At the start k_v x BOOST and k_grade x BOOST^2; after BOOST_TIME the plain gains."""
    velocity = np.array([[20.0], [0.0], [0.0]])
    wheels = _wheels(0.1, 4.0).rows
    fresh = _loop(sin_grade=0.0, age=0.0)
    correct_and_learn(fresh.state.rows, fresh.params, wheels, velocity)
    assert velocity[0, 0] == pytest.approx(20.0 + 0.1 * GAINS.k_v * BOOST * DT)
    grade_step = -DT * GAINS.k_grade / G * 0.1
    assert fresh.state.sin_grade[0] == pytest.approx(grade_step * BOOST ** 2
                                                     + fresh.state.rate[0] * DT)
    assert fresh.state.age[0] == pytest.approx(DT)


def test_losing_the_last_wheel_rolls_the_grade_back():
    """The grade the wheels pulled during the last ROLLBACK_TIME s is undone when no wheel is
    left (the slip onset before the gates closed): sin_grade is its value ROLLBACK_TIME ago."""
    loop = _loop(sin_grade=0.0)
    velocity = np.array([[20.0], [0.0], [0.0]])
    history = []
    steps = int(round(ROLLBACK_TIME / DT))
    for _ in range(3 * steps):                       # a steady pull: the grade moves each step
        correct_and_learn(loop.state.rows, loop.params, _wheels(0.05, 4.0).rows, velocity)
        remember(loop.state.rows)
        history.append(float(loop.state.sin_grade[0]))
    assert history[-1] < history[-steps] < 0.0
    correct_and_learn(loop.state.rows, loop.params, _wheels(0.0, 0.0).rows, velocity)
    assert loop.state.sin_grade[0] == history[-steps]       # stored ROLLBACK_TIME s ago
    assert loop.state.rate[0] == 0.0                  # no wheel: no rate extrapolated


def test_reset_vehicles_keeps_the_boost_clock():
    loop = GradeLoop(GAINS.k_v, GAINS.k_grade, GAINS.k_rate, 2, DT)
    loop.state.rows[...] = 0.3
    loop.reset_vehicles(np.array([False, True]))
    assert loop.state.sin_grade[1] == 0.0 and loop.state.settle[1] == SETTLE_TIME
    assert loop.state.age[1] == 0.3
    np.testing.assert_array_equal(loop.state.history[:, 1], 0.0)
    np.testing.assert_array_equal(loop.state.rows[:, 0], 0.3)
