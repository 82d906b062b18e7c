"""observers.kinematic_vy: v_y relaxes to l_R r where the tires carry no lateral force."""

import numpy as np
import pytest

from estimator.conventions import G
from estimator.observers.kinematic_vy import KIN_ALAT, KIN_TIME, anchor_vy, kinematic_vy_params

DT, L_REAR = 0.01, 1.5


def test_v_y_relaxes_to_the_rear_axle_kinematics():
    """Straight (a_y = g sin(phi): only the body's roll) with a yaw rate 0.05 rad/s: after
    KIN_TIME v_y has gone 1 - 1/e of the way from 0.4 m/s to l_R r = 0.075 m/s."""
    params = kinematic_vy_params(L_REAR, DT)
    velocity = np.array([[20.0], [0.4], [0.0]])
    phi = np.array([0.01])
    ay = G * np.sin(phi) + 0.5 * KIN_ALAT
    for _ in range(int(round(KIN_TIME / DT))):
        anchor_vy(params, velocity, phi, ay, np.array([0.05]))
    target = L_REAR * 0.05
    assert velocity[1, 0] - target == pytest.approx((0.4 - target) * np.exp(-1.0), rel=0.01)


def test_in_a_turn_v_y_is_left_to_the_tires():
    params = kinematic_vy_params(L_REAR, DT)
    velocity = np.array([[20.0], [0.4], [0.0]])
    anchor_vy(params, velocity, np.zeros(1), np.array([1.01 * KIN_ALAT]), np.array([0.05]))
    assert velocity[1, 0] == 0.4
