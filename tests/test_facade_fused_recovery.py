"""The default mode (`fused`) behind the facade: bad inputs are flagged, and the state returns
to that of an undisturbed run once they are good again.  On the simulator's sensors, because
fused checks the wheels against the accelerometer: synthetic data that contradicts itself
would test the gates, not the recovery."""

import dataclasses

import numpy as np
import pytest

from estimator.facade import INPUTS, Estimator
from estimator.observer_config import load_observer_config
from estimator.validity import N_TAU
from estimator.vehicle_config import load_vehicle
from sim.maneuver import load_maneuver
from sim.run import simulate

VEHICLE = load_vehicle()
CONFIG = load_observer_config(vehicle=VEHICLE)
NAMES = tuple(name for name, _ in INPUTS)   # the simulator's sensors carry every input


@pytest.fixture(scope="module")
def slalom():
    man = dataclasses.replace(load_maneuver("paper_slalom"), duration=10.0)
    return simulate(man, seed=1, frames=False)


def _run(res, outage: tuple[float, float] | None, poison: float | None = None):
    est = Estimator(VEHICLE, CONFIG, 1)
    vx, fx, valid = [], [], []
    for k, t in enumerate(res.truth["t"]):
        for name in NAMES:
            getattr(est.inputs, name)[0] = res.sensors[name][k]
        if outage and outage[0] <= t < outage[1]:
            if poison is None:
                est.inputs.wheel_speed[0] = np.nan
                est.inputs.ax[0] = np.nan
            else:                                  # finite but absurd: overflows the products
                est.inputs.yaw_rate[0] = poison
        est.step()
        vx.append(est.outputs.vx[0])
        fx.append(est.outputs.fx[0].copy())
        valid.append(bool(est.valid.vx[0] and est.valid.fx[0]))
    return np.array(vx), np.array(fx), np.array(valid)


def test_fused_is_the_default_mode():
    assert CONFIG.mode == "fused"


def test_wheel_speed_and_ax_outage_is_flagged_and_the_state_returns(slalom):
    t = slalom.truth["t"]
    vx0, fx0, _ = _run(slalom, None)
    vx1, fx1, valid = _run(slalom, (5.0, 5.5))
    during = (t >= 5.0) & (t < 5.5)
    assert not valid[during].any()
    # valid again once v_x's clock has run (estimator.validity; F_x's is faster): N_TAU / k_v
    settle = N_TAU / CONFIG.mode_gains.k_v
    assert not valid[(t >= 5.5) & (t < 5.5 + settle - 0.02)].any()
    assert valid[t >= 5.5 + settle + 0.02].all()
    first = np.nonzero(valid & (t >= 5.5))[0][0]
    assert abs(vx1[first] - slalom.truth["vx"][first]) < 0.15          # the v_x target
    later = t >= 6.5                               # 1 s after the inputs returned
    assert np.max(np.abs(vx1[later] - vx0[later])) < 0.02       # measured 0.004 m/s
    assert np.max(np.abs(fx1[later] - fx0[later])) < 10.0       # measured 1.8 N
    assert np.sqrt(np.mean((vx1[later] - slalom.truth["vx"][later]) ** 2)) < 0.1


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")
def test_absurd_finite_input_resets_and_fused_state_comes_back_finite(slalom):
    t = slalom.truth["t"]
    vx, fx, valid = _run(slalom, (3.0, 3.05), poison=1e300)
    after = t >= 5.0
    assert np.all(np.isfinite(vx[after])) and np.all(np.isfinite(fx[after]))
    assert valid[after].all()
    assert np.sqrt(np.mean((vx[after] - slalom.truth["vx"][after]) ** 2)) < 0.1
