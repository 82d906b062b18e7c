"""observers.rolling_resistance: the offset of the wheel observer's F_x, learnt from fresh
inputs on rolling wheels."""

import numpy as np
import pytest

from estimator.observers.rolling_resistance import RR_TIME, RollingResistance, learn_offset
from estimator.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
DT = 0.01


def _run(steps, fresh=True, stopped=0.0, offset=80.0):
    """Cruise at 20 m/s at a_x = 0: the wheels' F_x carry drag plus ``offset`` N each."""
    rr = RollingResistance(VEHICLE, 1, DT)
    vx = 20.0
    fx = np.full((4, 1), VEHICLE.drag_coefficient * vx * vx / 4 + offset)
    velocity = np.array([[vx], [0.0], [0.0]])
    flag = np.array([fresh])
    for _ in range(steps):
        learn_offset(rr.state.rows, rr.params, fx, velocity, np.zeros(1), np.array([stopped]),
                     flag, flag, flag, np.ones(1, dtype=bool))
    return rr.state.offset[0]


def test_the_offset_converges_to_the_force_the_body_does_not_feel():
    assert _run(int(RR_TIME / DT)) == pytest.approx(80.0 * (1 - np.exp(-1.0)), rel=0.01)
    assert _run(int(6 * RR_TIME / DT)) == pytest.approx(80.0, rel=0.005)


def test_held_inputs_and_stopped_wheels_do_not_teach_it():
    assert _run(100, fresh=False) == 0.0
    assert _run(100, stopped=1.0) == 0.0
