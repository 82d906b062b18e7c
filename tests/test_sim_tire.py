"""Magic Formula tire: stiffnesses near (not equal to) the estimator's Dugoff parameters, combined
slip, load sensitivity, saturation at mu F_z."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from estimator.vehicle_config import load_vehicle
from sim.plant_params import load_plant
from sim.tire import MagicFormula

MF = MagicFormula(load_plant().tire)
VEH = load_vehicle()
FZ0 = np.asarray(load_plant().tire.fz0)


def _f(kappa, alpha, fz=FZ0, mu=0.9):
    slip = np.concatenate([np.full(4, kappa), np.full(4, np.tan(alpha))])[None]
    return MF.forces(slip, np.asarray(fz, dtype=float)[None], np.full((1, 4), mu))[0]


def test_stiffness_at_nominal_load_is_close_to_but_not_the_config():
    k = MF.stiffness(FZ0)
    ratio_x = k[:4] / VEH.long_stiffness
    ratio_y = k[4:] / VEH.cornering_stiffness
    assert np.all(np.abs(ratio_x - 1) < 0.05) and np.all(np.abs(ratio_y - 1) < 0.05)
    assert np.all(np.abs(ratio_x - 1) > 0.01) and np.all(np.abs(ratio_y - 1) > 0.01)
    # the initial slope of the evaluated curve is that stiffness
    eps = 1e-5
    np.testing.assert_allclose(_f(eps, 0.0)[:4] / eps, k[:4], rtol=1e-3)
    np.testing.assert_allclose(_f(0.0, eps)[4:] / eps, k[4:], rtol=1e-3)


def test_zero_slip_zero_force_and_odd_symmetry():
    assert np.allclose(_f(0.0, 0.0), 0.0)
    for kappa, alpha in ((0.05, 0.02), (0.3, 0.1), (-0.8, 0.3)):
        np.testing.assert_allclose(_f(-kappa, -alpha), -_f(kappa, alpha), atol=1e-9)


def test_force_saturates_near_mu_fz_and_falls_beyond_the_peak():
    slips = np.linspace(0.0, 1.0, 201)
    fx = np.array([_f(s, 0.0)[0] for s in slips])
    peak = fx.max()
    assert peak == pytest.approx(0.9 * FZ0[0], rel=0.03)
    assert 0.05 < slips[fx.argmax()] < 0.2                    # peak at a realistic slip
    assert fx[-1] < 0.85 * peak                               # sliding friction below peak
    alphas = np.radians(np.linspace(0, 30, 121))
    fy = np.array([_f(0.0, a)[4] for a in alphas])
    assert fy.max() == pytest.approx(0.9 * 0.97 * FZ0[0], rel=0.03)
    assert np.radians(5) < alphas[fy.argmax()] < np.radians(12)
    # ice: the same tire gives a fifth of it
    assert _f(0.3, 0.0, mu=0.2)[0] < 0.2 * FZ0[0]


def test_combined_slip_reduces_each_force():
    fx_pure, fy_pure = _f(0.08, 0.0)[0], _f(0.0, 0.06)[4]
    both = _f(0.08, 0.06)
    assert 0.3 * fx_pure < both[0] < 0.95 * fx_pure
    assert 0.3 * fy_pure < both[4] < 0.95 * fy_pure
    # and the resultant stays inside the friction circle
    assert np.hypot(both[0], both[4]) < 0.95 * FZ0[0] * 1.0


def test_load_sensitivity_friction_per_load_falls_with_load():
    low, high = 0.6 * FZ0, 1.6 * FZ0
    mu_low = _f(0.12, 0.0, fz=low)[0] / low[0]
    mu_high = _f(0.12, 0.0, fz=high)[0] / high[0]
    assert mu_high < mu_low
    k_low, k_high = MF.stiffness(low)[4], MF.stiffness(high)[4]
    assert k_high > k_low and k_high / k_low < high[0] / low[0]   # grows less than the load


@settings(max_examples=60, deadline=None)
@given(kappa=st.floats(-2.0, 2.0), alpha=st.floats(-1.2, 1.2), load=st.floats(0.2, 2.5),
       mu=st.floats(0.05, 1.2))
def test_force_stays_inside_the_friction_circle(kappa, alpha, load, mu):
    """The resultant never exceeds mu F_z times the load-dependent friction factor (above 1
    for light loads), on any road, at any combination of slips."""
    fz = load * FZ0
    f = _f(kappa, alpha, fz=fz, mu=mu)
    friction = 1.0 - 0.07 * (load - 1.0)                        # p_Dx1 + p_Dx2 dfz
    assert np.all(np.hypot(f[:4], f[4:]) <= 1.01 * mu * fz * friction)
    assert np.all(np.sign(f[:4]) * np.sign(kappa) >= 0)        # no force reversal
    assert np.all(np.sign(f[4:]) * np.sign(alpha) >= 0)


def test_combined_slip_acts_alike_on_every_road():
    """At the same slips relative to the peak (peak slip scales with mu), the combined-slip
    reduction is the same on ice as on asphalt."""
    dry = _f(0.10, 0.10, mu=1.0)
    ice = _f(0.02, np.arctan(0.2 * np.tan(0.10)), mu=0.2)
    pure_dry, pure_ice = _f(0.10, 0.0, mu=1.0)[0], _f(0.02, 0.0, mu=0.2)[0]
    assert dry[0] / pure_dry == pytest.approx(ice[0] / pure_ice, rel=0.05)
