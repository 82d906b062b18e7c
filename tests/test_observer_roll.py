"""Roll observer, eq. (14) corrected: requested poles, error -> 0 on the linear plant (13)."""

import numpy as np
import pytest

from estimator.errors import ConfigError
from estimator.observer_config import load_observer_config
from estimator.observers.roll import (
    RollObserver,
    parse_roll_gains,
    roll_error_matrix,
    roll_gains_from_poles,
)
from estimator.vehicle_config import load_vehicle
from estimator.yamlfile import Section

P = load_vehicle()
GAINS = load_observer_config(vehicle=P, mode="paper").mode_gains.roll


@pytest.mark.parametrize("poles", [(-8.0, -10.0), (-3.0, -3.0), (-5 + 4j, -5 - 4j)])
def test_pole_placement_gives_the_requested_error_poles(poles):
    k_phi, k_varphi = roll_gains_from_poles(*poles, P)
    assert k_phi < 0 < k_varphi                   # notes item 2: one of them is negative
    a = roll_error_matrix(k_phi, k_varphi, P)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(a)), np.sort_complex(poles),
                               atol=1e-9)
    dt = 0.01
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(np.eye(2) + a * dt)),
                               np.sort_complex(1 + np.array(poles) * dt), atol=1e-9)


def test_observer_step_is_the_euler_map_with_that_error_matrix():
    """Error after one step from an initial error e0 equals (I + A dt) e0, whatever the input."""
    dt = 0.01
    obs = RollObserver(P, GAINS, 1, dt)
    a = roll_error_matrix(GAINS.k_phi, GAINS.k_varphi, P)
    phi, rate, ay = 0.02, 0.05, 4.0
    obs._state[:, 0] = [phi - 0.01, rate - 0.03]       # e0 = (0.01, 0.03)
    obs.step(np.array([rate]), np.array([ay]))
    # the plant's own Euler step from (phi, rate)
    acc = (-P.roll_damping * rate - P.roll_stiffness * phi
           + P.sprung_mass * P.roll_arm * ay) / P.roll_inertia
    plant = np.array([phi + dt * rate, rate + dt * acc])
    err = plant - np.array([obs.phi[0], obs.roll_rate_hat[0]])
    np.testing.assert_allclose(err, (np.eye(2) + a * dt) @ [0.01, 0.03], atol=1e-12)


def _run_plant(dt, sub, n_seconds=3.0):
    """Plant eq. (13) driven by an a_y sine, integrated with ``sub`` Euler substeps per sample
    (sub = 1: exactly the discrete model the observer uses).  Observer starts 3 deg off.
    Returns |phi - phi_hat| per step and the roll amplitude."""
    obs = RollObserver(P, GAINS, 1, dt)
    obs._state[0, 0] = np.radians(3.0)
    phi = rate = 0.0
    errs, phis = [], []
    for k in range(int(round(n_seconds / dt))):
        ay = 5.0 * np.sin(2 * np.pi * 0.5 * k * dt)
        obs.step(np.array([rate]), np.array([ay]))
        for _ in range(sub):
            acc = (-P.roll_damping * rate - P.roll_stiffness * phi
                   + P.sprung_mass * P.roll_arm * ay) / P.roll_inertia
            phi, rate = phi + dt / sub * rate, rate + dt / sub * acc
        errs.append(abs(phi - obs.phi[0]))
        phis.append(abs(phi))
    return np.array(errs), max(phis)


@pytest.mark.parametrize("dt", [0.01, 0.001])
def test_error_goes_to_zero_on_the_linear_plant(dt):
    errs, _ = _run_plant(dt, sub=1)
    # discrete error dynamics I + A dt: decays at least like the slowest discrete pole
    z = max(abs(1 + p * dt) for p in GAINS.poles)
    for t in (0.5, 1.0, 2.0):
        k = int(round(t / dt))
        assert errs[k] <= np.radians(3.0) * 10 * z ** k
    assert errs[-1] < 1e-10                      # rad: rounding level


@pytest.mark.parametrize(("dt", "bound"), [(0.01, 0.02), (0.001, 0.002)])
def test_continuous_plant_leaves_only_the_euler_residue(dt, bound):
    """On the continuous plant (fine substeps) the Euler observer keeps an O(dt) residue:
    below 2 % of the roll amplitude at 100 Hz and 0.2 % at 1 kHz."""
    errs, amplitude = _run_plant(dt, sub=50)
    tail = errs[int(round(2.0 / dt)):]
    assert tail.max() < bound * amplitude


def test_unstable_poles_are_config_errors():
    for poles, problem in (([-8.0, 1.0], "must be negative"),
                           ([-8.0, -250.0], "unstable in discrete time"),
                           ([-8.0], "two real numbers")):
        with pytest.raises(ConfigError) as info:
            parse_roll_gains(Section({"poles": poles}, "observer.yaml", "paper.roll"), P, 0.01)
        assert info.value.key == "paper.roll.poles" and problem in info.value.problem
