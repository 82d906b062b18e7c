"""Total forces and yaw moment, eqs. (2)-(3), drag as notes item 5."""

import math

import numpy as np

from estimator.model.forces import body_forces, force_matrix, total_forces
from estimator.vehicle_config import load_vehicle

P = load_vehicle()


def _totals(fx, fy, delta, vx):
    col = lambda a: np.asarray(a, float).reshape(4, 1)  # noqa: E731
    d = col([delta, delta, 0.0, 0.0])
    body, out3 = np.zeros((8, 1)), np.zeros((3, 1))
    body_forces(col(fx), col(fy), np.cos(d), np.sin(d), body)
    w = force_matrix(P.wheel_x, P.wheel_y)
    total_forces(body, w, np.array([vx], float), P.drag_coefficient, out3)
    return out3[:, 0]


def test_matches_eq2_eq3_written_out():
    fx = [300.0, -200.0, 500.0, 100.0]
    fy = [2500.0, 1800.0, 2100.0, 1500.0]
    d, vx = 0.08, 22.0
    c, s = math.cos(d), math.sin(d)
    lf, lr, bf, br, cx = P.l_front, P.l_rear, P.track_front, P.track_rear, P.drag_coefficient
    ex = (fx[0] + fx[1]) * c - (fy[0] + fy[1]) * s + fx[2] + fx[3] - cx * vx * abs(vx)
    ey = (fx[0] + fx[1]) * s + (fy[0] + fy[1]) * c + fy[2] + fy[3]
    mz = (lf * ((fx[0] + fx[1]) * s + (fy[0] + fy[1]) * c) - lr * (fy[2] + fy[3])
          + bf * ((fy[0] - fy[1]) * s - (fx[0] - fx[1]) * c) / 2 - br * (fx[2] - fx[3]) / 2)
    np.testing.assert_allclose(_totals(fx, fy, d, vx), [ex, ey, mz], rtol=1e-12)


def test_drag_opposes_motion_both_ways_and_left_force_turns_right():
    zero = [0.0] * 4
    assert _totals(zero, zero, 0.0, 30.0)[0] < 0 < _totals(zero, zero, 0.0, -30.0)[0]
    # a forward force on the left side only turns the car right (M_z < 0), notes conventions
    assert _totals([500.0, 0.0, 500.0, 0.0], zero, 0.0, 0.0)[2] < 0
    # lateral force at the front axle turns left, at the rear turns right
    assert _totals(zero, [1000.0, 1000.0, 0.0, 0.0], 0.0, 0.0)[2] > 0
    assert _totals(zero, [0.0, 0.0, 1000.0, 1000.0], 0.0, 0.0)[2] < 0


def test_scaled_matrix_gives_accelerations():
    w = force_matrix(P.wheel_x, P.wheel_y, (1 / P.mass, 1 / P.mass, 1 / P.yaw_inertia))
    unscaled = force_matrix(P.wheel_x, P.wheel_y)
    np.testing.assert_allclose(w, unscaled * np.array([[1 / P.mass], [1 / P.mass],
                                                        [1 / P.yaw_inertia]]))
