"""Dugoff tire forces, eqs. (4)-(5), against the textbook formula; limits are finite."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from estimator.model.dugoff import dugoff_f_of_use, dugoff_forces
from estimator.vehicle_config import load_vehicle

P = load_vehicle()
CS, CA = P.long_stiffness, P.cornering_stiffness


def _dugoff(sigma, tan_a, fz, mu):
    args = [np.full((1, 4), x, dtype=float) for x in (sigma, tan_a, fz)]
    fx, fy = np.zeros((1, 4)), np.zeros((1, 4))
    dugoff_forces(*args, mu, CS, CA, fx, fy)
    return fx[0], fy[0]


def _textbook_f(sigma, tan_a, fz, mu, cs, ca):
    lam = mu * fz * (1 + sigma) / (2 * math.sqrt((cs * sigma) ** 2 + (ca * tan_a) ** 2))
    return 1.0 if lam >= 1 else (2 - lam) * lam


def _textbook(sigma, tan_a, fz, mu, cs, ca):
    f = _textbook_f(sigma, tan_a, fz, mu, cs, ca)
    return cs * sigma / (1 + sigma) * f, ca * tan_a / (1 + sigma) * f


@settings(max_examples=60, deadline=None)
@given(st.floats(-0.9, 1.0), st.floats(-0.3, 0.3), st.floats(500, 9000), st.floats(0.1, 1.2))
def test_matches_eqs_4_5(sigma, tan_a, fz, mu):
    if abs(sigma) < 1e-6 and abs(tan_a) < 1e-6:
        return
    fx, fy = _dugoff(sigma, tan_a, fz, mu)
    for i in (0, 2):
        ex, ey = _textbook(sigma, tan_a, fz, mu, CS[i], CA[i])
        assert math.isclose(fx[i], ex, rel_tol=1e-9, abs_tol=1e-6)
        assert math.isclose(fy[i], ey, rel_tol=1e-9, abs_tol=1e-6)
    # friction bound: |F| = (2 - lambda) mu F_z / 2 for lambda < 1, <= mu F_z / 2 otherwise
    assert np.all(np.hypot(fx, fy) <= mu * fz * (1 + 1e-9))


def test_limits_are_finite():
    fx, fy = _dugoff(0.0, 0.0, 4000.0, 1.0)          # no slip: no force
    assert np.all(fx == 0) and np.all(fy == 0)
    fx, fy = _dugoff(-1.0, 0.1, 4000.0, 1.0)         # locked wheel: textbook form is 0/0
    assert np.all(np.isfinite(fx)) and np.all(np.isfinite(fy))
    s = np.hypot(CS * 1.0, CA * 0.1)
    np.testing.assert_allclose(fx, -CS * 4000.0 / s)  # g = mu F_z / S at lambda = 0
    np.testing.assert_allclose(np.hypot(fx, fy), 4000.0)   # the full friction force, sliding
    fx, _ = _dugoff(0.001, 0.0, 4000.0, 1.0)         # small slip: linear, f = 1
    np.testing.assert_allclose(fx, CS * 0.001 / 1.001)


@settings(max_examples=60, deadline=None)
@given(st.floats(-0.5, 0.5), st.floats(-0.3, 0.3), st.floats(500, 9000), st.floats(0.1, 1.2))
def test_f_follows_from_the_friction_use(sigma, tan_a, fz, mu):
    """The factor f(lambda) is a function of the friction use |F|/(mu F_z) alone (fused's wheel
    gate reads it so, without the slips)."""
    if abs(sigma) < 1e-3 and abs(tan_a) < 1e-3:
        return
    fx, fy = _dugoff(sigma, tan_a, fz, mu)
    for i in (0, 2):
        use = math.hypot(fx[i], fy[i]) / (mu * fz)
        f = _textbook_f(sigma, tan_a, fz, mu, CS[i], CA[i])
        assert math.isclose(dugoff_f_of_use(use), f, abs_tol=1e-9)


def test_f_of_use_at_the_ends():
    assert dugoff_f_of_use(0.0) == 1.0 and dugoff_f_of_use(0.5) == 1.0
    assert dugoff_f_of_use(0.75) == 0.75
    assert dugoff_f_of_use(1.0) == 0.0 and dugoff_f_of_use(3.0) == 0.0
