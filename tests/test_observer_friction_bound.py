"""observers.friction_bound: eq. (12)'s F_y inside the Dugoff tire and the friction circle at
mu_max, the loads and the friction use it hands on."""

import numpy as np
import pytest

from estimator.conventions import G
from estimator.facade import Estimator
from estimator.model.dugoff import dugoff_g
from estimator.model.loads import normal_load_coefficients
from estimator.observer_config import load_observer_config
from estimator.observers.friction_bound import LOAD_MIN, FrictionBound, bound_lateral_forces
from estimator.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
C_SIGMA = np.asarray(VEHICLE.long_stiffness, dtype=float)
C_ALPHA = np.asarray(VEHICLE.cornering_stiffness, dtype=float)


def _bound(fx, fy, sigma, tan_alpha, ax=0.0, ay=0.0, mu_max=1.0):
    obs = FrictionBound(VEHICLE, mu_max, 1)
    col = lambda a: np.asarray(a, dtype=float).reshape(4, 1).copy()  # noqa: E731
    fy = col(fy)
    bound_lateral_forces(obs.state.rows, obs.params, col(fx), fy, col(sigma), col(tan_alpha),
                         np.array([ax]), np.array([ay]), col(C_SIGMA), col(C_ALPHA))
    return obs.state, fy[:, 0]


def test_a_force_against_its_slip_keeps_inside_the_friction_circle():
    """F_x 0.6 F_z at zero slip (the held Dugoff factor over a small 1 + sigma), 20 kN claimed
    at tan(alpha) 0.2: the Dugoff tire at mu_max allows almost mu_max F_z, the circle
    sqrt((mu_max F_z)^2 - F_x^2) = 0.8 F_z binds.  The loads are eq. (6)'s, the friction use
    what eq. (12) claimed."""
    c0, _, _ = normal_load_coefficients(VEHICLE)
    fx = 0.6 * c0
    state, fy = _bound(fx, np.full(4, 20000.0), np.zeros(4), np.full(4, 0.2))
    np.testing.assert_allclose(state.load[:, 0], c0)
    np.testing.assert_allclose(fy, 0.8 * c0, rtol=1e-12)
    assert state.use[0] == pytest.approx(np.max(np.hypot(fx, 20000.0) / c0))


def test_a_locked_wheel_gets_the_dugoff_force_of_its_slip():
    """sigma = -1 (locked): eqs. (4)-(5) at mu_max give the sliding tire's small lateral force,
    far below the circle; eq. (12)'s claim is cut to it, with its sign."""
    c0, _, _ = normal_load_coefficients(VEHICLE)
    _, fy = _bound(np.zeros(4), np.full(4, -20000.0), np.full(4, -1.0), np.full(4, 0.05))
    dugoff = np.abs(C_ALPHA * 0.05 * np.array([dugoff_g(-1.0, 0.05, c0[i], 1.0, C_SIGMA[i],
                                                         C_ALPHA[i]) for i in range(4)]))
    np.testing.assert_allclose(fy, -dugoff, rtol=1e-12)
    assert np.all(dugoff < 0.1 * c0)


def test_forces_inside_the_tire_are_untouched():
    """Small slip angle, free rolling: eq. (12)'s force below both bounds stays as it is."""
    tan_alpha = np.full(4, 0.005)
    fy = 0.5 * C_ALPHA * tan_alpha
    _, out = _bound(np.zeros(4), fy, np.zeros(4), tan_alpha)
    np.testing.assert_array_equal(out, fy)


def test_a_lifted_wheel_floors_the_load_handed_on():
    """A wheel unloaded by a_y beyond tip-up: eq. (6) < 0, so no force is allowed (cap 0), and
    the load handed on is LOAD_MIN."""
    state, fy = _bound(np.zeros(4), np.full(4, 500.0), np.zeros(4), np.full(4, 0.01), ay=30.0)
    lifted = state.load[:, 0] == LOAD_MIN
    assert lifted.any()
    np.testing.assert_array_equal(fy[lifted], 0.0)


def test_a_coasting_tire_past_the_linear_range_gets_the_dugoff_force():
    """In the chain: eq. (12) with the held Dugoff factor of a coasting wheel is the linear tire;
    the bound replaces it by eqs. (4)-(5) at mu_max wherever that is smaller (5 deg of front
    steer at 20 m/s: the linear tire claims C_alpha tan(alpha) > mu_max F_z)."""
    est = Estimator(VEHICLE, load_observer_config(vehicle=VEHICLE, mode="fused"), 1)
    variant, mu_max = est.variant, est.config.gains["fused"].mu_max
    est.inputs.wheel_speed[:] = 20.0 / VEHICLE.effective_radius
    est.step()                                 # v_x from the wheels
    est.inputs.steering_wheel_angle[:] = np.radians(5.0) * VEHICLE.steering_ratio
    est.step()
    for i in range(4):
        tan_a, sigma, fz = (float(a[i, 0]) for a in (variant._tan_alpha, variant._sigma,
                                                      variant.friction.state.load))
        dugoff = abs(C_ALPHA[i] * tan_a * dugoff_g(sigma, tan_a, fz, mu_max, C_SIGMA[i],
                                                   C_ALPHA[i]))
        assert abs(variant.lateral.force[i, 0]) <= dugoff + 1e-9
        if i < 2:                              # the steered tires: the bound is what acts
            assert abs(C_ALPHA[i] * tan_a) > mu_max * fz
            assert abs(variant.lateral.force[i, 0]) == pytest.approx(dugoff, rel=1e-9)
    assert fz == pytest.approx(VEHICLE.mass * G * VEHICLE.l_front / VEHICLE.wheelbase / 2,
                               rel=0.05)
