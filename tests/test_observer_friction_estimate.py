"""observers.friction_estimate: friction use per wheel, and the peak mu claimed only where the
slip-force relation is at its peak, long enough, in the longitudinal channel."""

import numpy as np
import pytest

from estimator.observer_config import load_observer_config
from estimator.observers.friction_estimate import FrictionEstimate, estimate_friction
from estimator.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
C_SIGMA = np.asarray(VEHICLE.long_stiffness, dtype=float) * np.ones(4)
C_ALPHA = np.asarray(VEHICLE.cornering_stiffness, dtype=float) * np.ones(4)
GAINS = load_observer_config(vehicle=VEHICLE, mode="fused").mode_gains.friction
DT = 0.01
FZ = 4000.0


def magic_formula(slip, mu, c_sigma, shape=1.65, curvature=0.1):
    """A pure-slip Magic Formula curve with slip stiffness ``c_sigma`` and peak mu F_z, N."""
    d = mu * FZ
    b = c_sigma / (shape * d)
    x = b * slip
    return d * np.sin(shape * np.arctan(x - curvature * (x - np.arctan(x))))


def run(slips, mu=0.5, tan_alpha=0.0, speed=20.0, fy_of=None):
    """Step the observer (one vehicle, four equal wheels) through the ``slips`` sequence; the
    force is the curve's (F_y from ``fy_of(slip)`` if given).  Returns the per-step (use, mu,
    confidence) of wheel FL."""
    obs = FrictionEstimate(C_SIGMA, C_ALPHA, GAINS, 1.0, 1, DT)
    col = lambda v: np.full((4, 1), float(v))  # noqa: E731
    load, tan_a, vel, stopped = col(FZ), col(tan_alpha), np.array([[speed], [0], [0]]), np.zeros(1)
    out = []
    for s in slips:
        fx = col(magic_formula(s, mu, C_SIGMA[0]))
        fy = col(0.0 if fy_of is None else fy_of(s))
        estimate_friction(obs.state.rows, obs.params, fx, fy, load, col(s), tan_a, vel, stopped)
        out.append((obs.state.use[0, 0], obs.state.mu[0, 0], obs.state.confidence[0, 0]))
    return np.array(out)


def ramp(to, seconds):
    return np.linspace(0.0, to, int(round(seconds / DT)))


@pytest.mark.parametrize("mu", [0.15, 0.5, 0.9])
def test_a_slow_pass_through_the_peak_gives_mu(mu):
    """Slip ramped to six times the peak slip in 2 s: the claim comes, after the peak, and the
    claimed mu is the peak force over the load to 2 %; the use is |F| / F_z at every step."""
    peak_slip = 1.45 * 1.65 * mu * FZ / C_SIGMA[0]           # B s = 1.45 at the peak
    slips = ramp(6 * peak_slip, 2.0)
    out = run(slips, mu)
    np.testing.assert_allclose(out[:, 0], np.abs(magic_formula(slips, mu, C_SIGMA[0])) / FZ)
    claimed = out[:, 2] > 0
    assert claimed.any()
    assert np.all(np.abs(out[claimed, 1] - mu) < 0.02 * mu + 1e-3)
    first = np.argmax(claimed)
    assert slips[first] > peak_slip
    assert np.all(out[claimed, 2] >= 0.5) and np.all(out[claimed, 2] <= 1.0)


def test_the_linear_tire_claims_nothing_and_mu_keeps_its_prior():
    out = run(ramp(0.004, 2.0), 0.9)
    assert np.all(out[:, 2] == 0.0) and np.all(out[:, 1] == 1.0)


def test_a_pass_faster_than_the_dwell_claims_nothing():
    """The peak passed in less than dwell_time (a wheel locking under a brake step): the force
    observer could not have followed it, so no claim, however far the slip goes."""
    mu = 0.9
    peak_slip = 1.45 * 1.65 * mu * FZ / C_SIGMA[0]
    slips = np.concatenate([ramp(0.5 * peak_slip, 0.3), np.full(2, 3 * peak_slip),
                            np.full(100, 1.0)])
    out = run(slips, mu)
    assert np.all(out[:, 2] == 0.0)


def test_below_the_speed_floor_nothing_is_claimed():
    mu = 0.5
    peak_slip = 1.45 * 1.65 * mu * FZ / C_SIGMA[0]
    out = run(ramp(6 * peak_slip, 2.0), mu, speed=0.5 * GAINS.v_min)
    assert np.all(out[:, 2] == 0.0)


def test_a_lateral_limit_claims_nothing():
    """The slip angle's linear force above the longitudinal one: eq. (12)'s per-wheel F_y is a
    model split, not a measurement, so the estimate does not read mu from it."""
    mu = 0.5
    peak_slip = 1.45 * 1.65 * mu * FZ / C_SIGMA[0]
    tan_alpha = 2.0 * 6 * peak_slip * C_SIGMA[0] / C_ALPHA[0]
    out = run(ramp(6 * peak_slip, 2.0), mu, tan_alpha=tan_alpha)
    assert np.all(out[:, 2] == 0.0)


def test_an_episode_restarts_the_peak():
    """After the tire returns to its linear range, a new pass on a lower road replaces the
    old peak instead of keeping the higher one."""
    peak = lambda mu: 1.45 * 1.65 * mu * FZ / C_SIGMA[0]  # noqa: E731
    obs_first = run(ramp(6 * peak(0.9), 2.0), 0.9)
    assert obs_first[-1, 1] == pytest.approx(0.9, abs=0.02)
    obs = FrictionEstimate(C_SIGMA, C_ALPHA, GAINS, 1.0, 1, DT)
    col = lambda v: np.full((4, 1), float(v))  # noqa: E731
    vel, stopped = np.array([[20.0], [0], [0]]), np.zeros(1)
    for mu, slips in ((0.9, ramp(6 * peak(0.9), 2.0)), (0.9, np.zeros(20)),
                      (0.3, ramp(6 * peak(0.3), 2.0))):
        for s in slips:
            estimate_friction(obs.state.rows, obs.params, col(magic_formula(s, mu, C_SIGMA[0])),
                              col(0.0), col(FZ), col(s), col(0.0), vel, stopped)
    assert obs.state.confidence[0, 0] > 0
    assert obs.state.mu[0, 0] == pytest.approx(0.3, abs=0.01)
