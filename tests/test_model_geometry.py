"""The shared vehicle geometry: wheel positions, steering, the wheel-centre projection both ways
and the standstill test, against hand-computed numbers."""

import math

import numpy as np
import pytest

from estimator.model import geometry as geo
from estimator.vehicle_config import load_vehicle

P = load_vehicle()
G = geo.geometry(P)


def test_geometry_record_holds_the_wheel_positions_and_steering_gains():
    lf, lr, bf, br = P.l_front, P.l_rear, P.track_front / 2, P.track_rear / 2
    np.testing.assert_array_equal(G.x, [lf, lf, -lr, -lr])
    np.testing.assert_array_equal(G.y, [bf, -bf, br, -br])
    np.testing.assert_array_equal(G.steer, [1 / P.steering_ratio] * 2 + [0.0, 0.0])


def test_steering_cos_sin_turns_the_front_wheels_only():
    swa = np.array([0.0, math.radians(90.0), -1.0])
    cos_d, sin_d = np.ones((4, 3)), np.zeros((4, 3))
    geo.steering_cos_sin(swa, P.steering_ratio, cos_d, sin_d)
    delta = swa / P.steering_ratio
    for i in (0, 1):
        np.testing.assert_allclose(cos_d[i], np.cos(delta), rtol=0, atol=1e-15)
        np.testing.assert_allclose(sin_d[i], np.sin(delta), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(cos_d[2:], 1.0)
    np.testing.assert_array_equal(sin_d[2:], 0.0)


def _one(vx, vy, r, swa):
    cos_d, sin_d = np.ones((4, 1)), np.zeros((4, 1))
    geo.steering_cos_sin(np.array([swa]), P.steering_ratio, cos_d, sin_d)
    vwx, vwy = np.zeros((4, 1)), np.zeros((4, 1))
    geo.wheel_velocities(np.array([vx]), np.array([vy]), np.array([r]), G.x, G.y, cos_d, sin_d,
                         vwx, vwy)
    return cos_d, sin_d, vwx, vwy


def test_wheel_centre_velocity_in_a_steered_left_turn():
    vx, vy, r, swa = 20.0, 0.3, 0.4, 0.8
    cos_d, sin_d, vwx, vwy = _one(vx, vy, r, swa)
    d = swa / P.steering_ratio
    # front left: u = v_x - r b_F/2, w = v_y + r l_F, rotated by delta
    u, w = vx - r * P.track_front / 2, vy + r * P.l_front
    assert vwx[0, 0] == pytest.approx(math.cos(d) * u + math.sin(d) * w, rel=1e-14)
    assert vwy[0, 0] == pytest.approx(-math.sin(d) * u + math.cos(d) * w, rel=1e-14)
    # rear right: not steered, u = v_x + r b_R/2, w = v_y - r l_R
    assert vwx[3, 0] == pytest.approx(vx + r * P.track_rear / 2, rel=1e-14)
    assert vwy[3, 0] == pytest.approx(vy - r * P.l_rear, rel=1e-14)
    # the outer (right) wheels roll faster than the inner ones
    assert vwx[1, 0] > vwx[0, 0] and vwx[3, 0] > vwx[2, 0]


@pytest.mark.parametrize("vx, vy, r, swa", [(20.0, 0.3, 0.4, 0.8), (-3.0, -0.2, -0.5, -2.0),
                                            (0.0, 0.0, 0.0, 0.0), (35.0, 1.0, 0.05, 0.1)])
def test_cog_projection_inverts_the_wheel_centre_projection(vx, vy, r, swa):
    cos_d, sin_d, vwx, _ = _one(vx, vy, r, swa)
    out = np.zeros((4, 1))
    geo.cog_speeds(vwx, np.array([vy]), np.array([r]), G.x, G.y, cos_d, sin_d, out)
    np.testing.assert_allclose(out[:, 0], vx, rtol=0, atol=1e-12)


def test_cog_projection_of_rolling_wheels_in_a_turn_is_the_cog_speed():
    """Straight ahead (delta = 0), a wheel at y_i rolls at v_x - r y_i: projected it gives v_x."""
    vx, r = 10.0, 0.5
    wheel = np.array([[vx - r * y] for y in G.y])
    out = np.zeros((4, 1))
    geo.cog_speeds(wheel, np.zeros(1), np.array([r]), G.x, G.y, np.ones((4, 1)),
                   np.zeros((4, 1)), out)
    np.testing.assert_allclose(out[:, 0], vx, rtol=1e-15)


def _rest(omega, vx, ax):
    out = np.zeros(len(vx), dtype=bool)
    geo.standstill(np.asarray(omega, dtype=float), np.asarray(vx, dtype=float),
                   np.asarray(ax, dtype=float), out)
    return out


def test_standstill_needs_all_three_conditions():
    still = np.full((4, 1), 0.5)
    assert _rest(still, [0.2], [0.1]).tolist() == [True]
    assert _rest(still, [0.2], [-2.5]).tolist() == [False]          # a locked slide decelerates
    assert _rest(still, [1.5], [0.1]).tolist() == [False]           # four locked wheels at speed
    one_turning = still.copy()
    one_turning[2, 0] = -1.2                                        # |omega| counts, not omega
    assert _rest(one_turning, [0.2], [0.1]).tolist() == [False]


def test_standstill_thresholds_are_strict_and_nan_is_not_at_rest():
    omega = np.zeros((4, 4))
    omega[0, 0] = geo.OMEGA_STOP                  # exactly at the threshold: turning
    omega[1, 3] = np.nan
    vx = np.array([0.0, geo.V_STOP, 0.0, 0.0])
    ax = np.array([0.0, 0.0, -geo.A_STOP, 0.0])
    assert _rest(omega, vx, ax).tolist() == [False, False, False, False]
    assert _rest(np.zeros((4, 4)), np.zeros(4), np.zeros(4)).all()


def test_standstill_parts_are_the_instantaneous_test():
    """at_rest is exactly wheels_stopped and speed_low and accel_quiet, for any combination."""
    rng = np.random.default_rng(0)
    omega = rng.uniform(-2.0, 2.0, (4, 400))
    vx, ax = rng.uniform(-2.0, 2.0, 400), rng.uniform(-4.0, 4.0, 400)
    w_max = np.abs(omega).max(axis=0)
    expect = (w_max < geo.OMEGA_STOP) & (np.abs(vx) < geo.V_STOP) & (np.abs(ax) < geo.A_STOP)
    assert expect.any() and not expect.all()
    np.testing.assert_array_equal(_rest(omega, vx, ax), expect)
