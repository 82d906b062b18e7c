"""The ``ekf`` baseline: gain checks, a covariance that stays symmetric positive definite on a
simulated run, and locked wheels that neither predict nor correct through eq. (7)."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from estimator.errors import ConfigError
from estimator.facade import INPUTS, Estimator
from estimator.observer_config import DEFAULT_OBSERVER, load_observer_config
from estimator.vehicle_config import load_vehicle
from sim.maneuver import load_maneuver
from sim.run import simulate

VEHICLE = load_vehicle()


def test_friction_use_above_one_is_refused(tmp_path: Path):
    text = DEFAULT_OBSERVER.read_text()
    old = "  util_max: 0.5 "
    assert text.count(old) == 1
    path = tmp_path / "observer.yaml"
    path.write_text(text.replace(old, "  util_max: 1.5 "))
    with pytest.raises(ConfigError) as err:
        load_observer_config(path, VEHICLE, mode="ekf")
    assert err.value.key == "ekf.util_max"


def test_covariance_stays_symmetric_positive_definite_on_the_slalom():
    man = dataclasses.replace(load_maneuver("paper_slalom"), duration=5.0)
    sensors = simulate(man, seed=1, frames=False).sensors
    est = Estimator(VEHICLE, load_observer_config(vehicle=VEHICLE, mode="ekf"), 1)
    for k in range(len(sensors["ax"])):
        for name, _ in INPUTS:
            getattr(est.inputs, name)[0] = sensors[name][k]
        est.step()
        if k % 50 == 0:
            P = est.variant.P[0]
            np.testing.assert_allclose(P, P.T, atol=1e-12)
            assert np.linalg.eigvalsh(P).min() > 0.0


def test_locked_braked_wheel_does_not_move_the_estimate():
    """Braked wheels at rest are held by an unknown static torque; with the car at rest the
    filter must not invent a speed from eq. (7) (measured: it stays exactly at zero)."""
    est = Estimator(VEHICLE, load_observer_config(vehicle=VEHICLE, mode="ekf"), 1)
    est.inputs.brake_pressure[:] = 50e5
    for _ in range(300):
        est.step()
    assert abs(est.outputs.vx[0]) < 1e-3
    assert np.all(np.abs(est.outputs.fx) < 1.0)
