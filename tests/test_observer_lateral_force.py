"""Lateral forces from eq. (12) with the small-slip rule (notes item 7)."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from estimator.model.dugoff import dugoff_forces
from estimator.observer_config import load_observer_config
from estimator.observers.lateral_force import LateralForceObserver
from estimator.vehicle_config import load_vehicle

P = load_vehicle()
GAINS = load_observer_config(vehicle=P, mode="paper").mode_gains.lateral_force
DT = 0.01


def _dugoff(sigma, tan_a, fz, mu):
    """Dugoff forces of the four tires (rows) of one vehicle, wheel-major (4, 1)."""
    args = [np.full((4, 1), x, dtype=float) for x in (sigma, tan_a, fz)]
    fx, fy = np.zeros((4, 1)), np.zeros((4, 1))
    dugoff_forces(*args, mu, P.long_stiffness.reshape(4, 1),
                  P.cornering_stiffness.reshape(4, 1), fx, fy)
    return fx[:, 0], fy[:, 0]


def _step(obs, fx, sigma, tan_a, speed=20.0):
    obs.step(np.broadcast_to(np.reshape(fx, (-1, 1)), (4, 1)).astype(float),
             np.full((4, 1), sigma, float), np.full((4, 1), tan_a, float),
             np.full((4, 1), speed, float))
    return obs.fy[0].copy()


slip = st.floats(-0.95, 1.0).filter(lambda s: abs(s) > GAINS.sigma_min)


@settings(max_examples=80, deadline=None)
@given(slip, st.floats(-0.25, 0.25), st.floats(800, 9000), st.floats(0.1, 1.2))
def test_eq12_gives_back_the_dugoff_lateral_force(sigma, tan_a, fz, mu):
    fx, fy = _dugoff(sigma, tan_a, fz, mu)
    obs = LateralForceObserver(P, GAINS, 1, DT)
    got = _step(obs, fx, sigma, tan_a)
    np.testing.assert_allclose(got, fy, rtol=1e-9, atol=1e-9)
    # and it is literally eq. (12): C_alpha tan(alpha) / (C_sigma sigma) F_x
    eq12 = P.cornering_stiffness * tan_a / (P.long_stiffness * sigma) * fx
    np.testing.assert_allclose(got, eq12, rtol=1e-9, atol=1e-9)


def test_free_rolling_uses_the_linear_tire_scaled_by_the_held_factor():
    obs = LateralForceObserver(P, GAINS, 1, DT)
    got = _step(obs, 0.0, 0.0, 0.05)              # sigma = 0, F_x = 0: 0/0 in eq. (12)
    np.testing.assert_allclose(got, P.cornering_stiffness * 0.05)
    fx, fy = _dugoff(-0.1, 0.05, 3000.0, 0.5)     # braking on a slippery road: f < 1
    got = _step(obs, fx, -0.1, 0.05)
    np.testing.assert_allclose(got, fy, rtol=1e-9)
    f_braking = obs.factor[:, 0].copy()
    assert np.all(f_braking < 0.9)
    got = _step(obs, 0.0, 0.0, 0.05)              # back to free rolling: held, relaxing to 1
    a = DT / GAINS.relax_time
    np.testing.assert_allclose(obs.factor[:, 0], f_braking * (1 - a) + a)
    np.testing.assert_allclose(got, P.cornering_stiffness * 0.05 * obs.factor[:, 0])
    for _ in range(int(5 * GAINS.relax_time / DT)):
        _step(obs, 0.0, 0.0, 0.05)
    np.testing.assert_allclose(obs.factor, 1.0, atol=0.01)


def test_zero_speed_gives_zero_and_finite_forces():
    obs = LateralForceObserver(P, GAINS, 1, DT)
    got = _step(obs, 0.0, 0.0, 0.0, speed=0.3)    # guarded slips at standstill are 0
    assert np.all(got == 0.0)


def test_slow_wheels_do_not_update_the_factor():
    """Below v_trust a force/slip pair (here noise at rest: 30 N against a velocity-error
    slip of 0.5) would drive f_hat towards 0; it is ignored."""
    obs = LateralForceObserver(P, GAINS, 1, DT)
    _step(obs, 30.0, 0.5, 0.1, speed=0.3)
    np.testing.assert_allclose(obs.factor, 1.0)
    _step(obs, 30.0, 0.5, 0.1, speed=GAINS.v_trust + 1.0)
    assert np.all(obs.factor < 0.01)


def test_full_braking_locked_wheel_is_finite_and_equals_dugoff():
    fx, fy = _dugoff(-1.0, 0.08, 4000.0, 0.9)
    obs = LateralForceObserver(P, GAINS, 1, DT)
    got = _step(obs, fx, -1.0, 0.08)
    assert np.all(np.isfinite(got))
    np.testing.assert_allclose(got, fy, rtol=1e-6)
    expected = P.cornering_stiffness * 0.08 * fx / (P.long_stiffness * -1.0)
    np.testing.assert_allclose(got, expected, rtol=1e-9)


def test_locked_wheel_without_a_consistent_force_stays_bounded():
    """sigma = -1 with F_x = 0 or driving (inconsistent): not trusted, the linear force with
    the held factor, not f / (1 + sigma) -> infinity."""
    obs = LateralForceObserver(P, GAINS, 1, DT)
    for fx in (0.0, 300.0):
        got = _step(obs, fx, -1.0, 0.05)
        np.testing.assert_allclose(got, P.cornering_stiffness * 0.05 * obs.factor[:, 0])


def test_inconsistent_or_tiny_slip_is_not_trusted():
    obs = LateralForceObserver(P, GAINS, 1, DT)
    got = _step(obs, -800.0, 0.05, 0.05)          # force and slip disagree in sign: held f
    np.testing.assert_allclose(obs.factor, 1.0)
    np.testing.assert_allclose(got, P.cornering_stiffness * 0.05)
    got = _step(obs, 400.0, GAINS.sigma_min / 2, 0.05)   # huge ratio at tiny slip: ignored
    assert np.all(obs.factor <= 1.0)
    assert math.isfinite(float(np.sum(got)))


def test_load_dependent_stiffness_splits_an_axle_by_its_loads():
    """In a 6 m/s^2 left turn the same slip angle on both front tires gives the loaded right
    tire (1) more force than the unloaded left one (0) by the ratio of their C_alpha(F_z), less
    than the ratio of their loads; the shipped paper config keeps the constant tire."""
    from estimator.model.tire_stiffness import TireStiffness, load_stiffness

    assert not GAINS.load_dependent
    stiff = TireStiffness(P, 1)
    load_stiffness(stiff.params, np.zeros(1), np.array([6.0]), stiff.load, stiff.c_sigma,
                   stiff.c_alpha)
    obs = LateralForceObserver(P, GAINS, 1, DT)
    obs.step(np.zeros((4, 1)), np.zeros((4, 1)), np.full((4, 1), 0.03), np.full((4, 1), 20.0),
             stiff.c_sigma, stiff.c_alpha)
    fy = obs.fy[0]
    np.testing.assert_allclose(fy, 0.03 * stiff.c_alpha[:, 0], rtol=1e-12)
    assert 1.0 < fy[1] / fy[0] < stiff.load[1, 0] / stiff.load[0, 0]
    default = LateralForceObserver(P, GAINS, 1, DT)
    default.step(np.zeros((4, 1)), np.zeros((4, 1)), np.full((4, 1), 0.03),
                 np.full((4, 1), 20.0))
    np.testing.assert_allclose(default.fy[0], 0.03 * P.cornering_stiffness, rtol=1e-12)
