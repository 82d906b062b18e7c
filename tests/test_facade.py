"""The estimator facade: buffers, sanitising of bad inputs, validity flags, batch behaviour."""

import numpy as np
import pytest

from estimator.facade import INPUTS, OUTPUTS, Estimator
from estimator.gains import load_observer_config
from estimator.params import load_vehicle

VEHICLE = load_vehicle()
CONFIG = load_observer_config(vehicle=VEHICLE)


def _cruise(est: Estimator, speed: float = 20.0) -> None:
    """Steady straight driving on a flat road: wheels free rolling, torque balancing drag."""
    drag = VEHICLE.drag_coefficient * speed**2
    est.inputs.wheel_speed[:] = speed / VEHICLE.effective_radius
    est.inputs.motor_torque[:] = drag / 4 * VEHICLE.effective_radius
    est.inputs.brake_pressure[:] = 0.0
    est.inputs.ax[:] = 0.0      # specific force: tires push drag/m forward, drag pulls back
    est.inputs.ay[:] = 0.0
    est.inputs.yaw_rate[:] = 0.0
    est.inputs.roll_rate[:] = 0.0
    est.inputs.steering_wheel_angle[:] = 0.0


def test_buffers_have_documented_shapes_and_cannot_be_rebound():
    est = Estimator(VEHICLE, CONFIG, n=3)
    for name, width in INPUTS:
        assert getattr(est.inputs, name).shape == ((3,) if width == 1 else (3, 4))
        assert getattr(est.input_fresh, name).shape == (3,)
    for name, width in OUTPUTS:
        assert getattr(est.outputs, name).shape == ((3,) if width == 1 else (3, 4))
        assert getattr(est.valid, name).dtype == bool
    with pytest.raises(AttributeError):
        est.inputs.ax = np.zeros(3)


def test_steady_cruise_holds_speed_and_reads_valid():
    est = Estimator(VEHICLE, CONFIG, n=1)
    _cruise(est)
    for _ in range(300):
        est.step()
    assert est.outputs.vx[0] == pytest.approx(20.0, abs=0.05)
    assert abs(est.outputs.vy[0]) < 1e-6
    assert all(getattr(est.valid, name)[0] for name, _ in OUTPUTS)
