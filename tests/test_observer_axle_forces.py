"""observers.axle_forces: scale factors that make the axles' F_y satisfy the lateral and yaw
balances."""

import numpy as np
import pytest

from estimator.observers.axle_forces import FY_ALAT, SCALE_MAX, AxleForces, axle_scales
from estimator.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
DT = 0.01
M, LF, LR = VEHICLE.mass, VEHICLE.l_front, VEHICLE.l_rear


def _scales(fy, ay, u_r=0.0, hold=0.0, steps=1):
    axle = AxleForces(VEHICLE, 1, DT)
    fy = np.asarray(fy, dtype=float).reshape(4, 1)
    for _ in range(steps):
        axle_scales(axle.state.rows, axle.params, np.zeros((4, 1)), fy, np.ones((4, 1)),
                    np.zeros((4, 1)), np.zeros(1), np.array([ay]), np.array([u_r]),
                    np.array([hold]))
    return axle.state


def test_a_steady_turn_gets_the_lateral_balance_and_keeps_the_yaw_moment():
    """a_y 6 m/s^2 (above FY_ALAT: full weight), eq. (12) claims 1.2 m a_y split 60/40 %, no
    yaw moment missing (u_r = 0): the axles are scaled to F_f + F_r = m a_y with eq. (12)'s
    yaw moment l_F F_f - l_R F_r = l_F A_f - l_R A_r."""
    ay = 6.0
    assert ay > FY_ALAT
    total = M * ay
    a_f, a_r = 0.72 * total, 0.48 * total
    state = _scales([a_f / 2, a_f / 2, a_r / 2, a_r / 2], ay)
    front, rear = a_f * state.front_scale[0], a_r * state.rear_scale[0]
    assert front + rear == pytest.approx(total, rel=1e-12)
    assert LF * front - LR * rear == pytest.approx(LF * a_f - LR * a_r, abs=1e-9 * total)


def test_straight_running_keeps_eq_12s_forces_in_proportion():
    """Below FY_ALAT the weight is |a_y|/FY_ALAT (or the fade's hold, if larger): at a_y =
    1 m/s^2 the scale moves a quarter of the way that the full weight (hold 1) takes it."""
    ay = 1.0
    fy = [0.3 * M * ay] * 4
    full = _scales(fy, ay, hold=1.0)
    part = _scales(fy, ay)
    assert full.front_scale[0] != 1.0
    assert part.front_scale[0] - 1.0 == pytest.approx((full.front_scale[0] - 1.0) * ay / FY_ALAT,
                                                      rel=1e-12)
    assert part.rear_scale[0] - 1.0 == pytest.approx((full.rear_scale[0] - 1.0) * ay / FY_ALAT,
                                                     rel=1e-12)


def test_the_scales_are_bounded():
    ay = 8.0
    state = _scales([10.0, 10.0, 200.0, 200.0], ay)      # front below FY_MIN: one factor
    assert state.front_scale[0] == state.rear_scale[0] == SCALE_MAX


def test_the_missing_yaw_moment_moves_force_to_the_front():
    """u_r > 0 (the gyro turns faster than M_z_hat says): J_z LP(u_r) more on l_F F_f - l_R F_r."""
    ay, u_r = 6.0, 0.5
    total = M * ay
    fy = [0.5 * total * LR / (LF + LR)] * 2 + [0.5 * total * LF / (LF + LR)] * 2
    state = _scales(fy, ay, u_r, steps=200)            # LP(u_r) settled
    assert state.u_r_lp[0] == pytest.approx(u_r, rel=1e-6)
    front = total * LR / (LF + LR) * state.front_scale[0]
    rear = total * LF / (LF + LR) * state.rear_scale[0]
    assert front + rear == pytest.approx(total, rel=1e-9)
    assert LF * front - LR * rear == pytest.approx(VEHICLE.yaw_inertia * u_r, rel=1e-6)
