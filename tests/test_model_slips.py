"""Wheel-centre velocities, slips and sideslips (notes item 6) with the low-speed guard."""

import math

import numpy as np

from estimator.model.slips import slip_angles, slips, steering_angles, wheel_velocities
from estimator.vehicle_config import load_vehicle

P = load_vehicle()
R = P.effective_radius
V_MIN = 1.0


def _kin(vx, vy, r, swa, omega):
    """One vehicle, wheel-major (4, 1) arrays; returns the four wheels' values."""
    delta = np.zeros((4, 1))
    steering_angles(np.array([swa]), P.steering_ratio, delta[:2])
    cos_d, sin_d = np.cos(delta), np.sin(delta)
    vwx, vwy, sigma, tan_a, den = (np.zeros((4, 1)) for _ in range(5))
    wheel_velocities(np.array([vx]), np.array([vy]), np.array([r]), P.wheel_x, P.wheel_y,
                     cos_d, sin_d, vwx, vwy)
    slips(np.asarray(omega, float).reshape(4, 1), vwx, vwy, R, V_MIN, sigma, tan_a, den)
    alpha = slip_angles(tan_a, np.zeros((4, 1)))
    return delta[:, 0], vwx[:, 0], vwy[:, 0], sigma[:, 0], alpha[:, 0]


def test_rigid_body_velocities_rotated_into_each_wheel_frame():
    vx, vy, r, swa = 15.0, 0.4, 0.3, math.radians(90)
    delta, vwx, vwy, _, alpha = _kin(vx, vy, r, swa, np.full(4, vx / R))
    assert delta[0] == delta[1] == math.radians(90) / P.steering_ratio and delta[2] == 0.0
    for i in range(4):
        # v + r x (x_i, y_i): u = v_x - r y_i, w = v_y + r x_i, then rotate by -delta_i
        u, w = vx - r * P.wheel_y[i], vy + r * P.wheel_x[i]
        c, s = math.cos(delta[i]), math.sin(delta[i])
        assert math.isclose(vwx[i], c * u + s * w, rel_tol=1e-12)
        assert math.isclose(vwy[i], -s * u + c * w, rel_tol=1e-12, abs_tol=1e-12)
        # notes item 6: alpha = delta - atan2(w, u) front, -atan2(w, u) rear
        assert math.isclose(alpha[i], delta[i] - math.atan2(w, u), rel_tol=1e-9)


def test_free_rolling_straight_has_zero_slips_and_driving_slip_is_positive():
    _, vwx, _, sigma, alpha = _kin(20.0, 0.0, 0.0, 0.0, np.full(4, 20.0 / R))
    np.testing.assert_allclose(sigma, 0.0, atol=1e-14)
    np.testing.assert_allclose(alpha, 0.0, atol=1e-14)
    _, _, _, sigma, _ = _kin(20.0, 0.0, 0.0, 0.0, np.full(4, 21.0 / R))
    np.testing.assert_allclose(sigma, 0.05)


def test_locked_wheel_is_minus_one_and_standstill_is_guarded():
    _, _, _, sigma, _ = _kin(20.0, 0.0, 0.0, 0.0, np.zeros(4))
    np.testing.assert_allclose(sigma, -1.0)
    _, _, _, sigma, alpha = _kin(0.0, 0.0, 0.0, math.radians(200), np.zeros(4))
    assert np.all(np.isfinite(sigma)) and np.all(np.isfinite(alpha))
    np.testing.assert_allclose(sigma, 0.0)
    np.testing.assert_allclose(alpha, 0.0)
    # spinning at standstill: slip bounded by R omega / v_min instead of infinite
    _, _, _, sigma, _ = _kin(0.0, 0.0, 0.0, 0.0, np.full(4, 2.0))
    np.testing.assert_allclose(sigma, 2.0 * R / V_MIN)


def test_reversing_lateral_slide_still_gives_opposing_sideslip():
    _, _, _, _, alpha = _kin(-5.0, 0.5, 0.0, 0.0, np.full(4, -5.0 / R))
    assert np.all(alpha < 0)            # sliding left -> tire force to the right
    _, _, _, _, alpha = _kin(5.0, 0.5, 0.0, 0.0, np.full(4, 5.0 / R))
    assert np.all(alpha < 0)
