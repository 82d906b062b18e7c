"""The ``wheel`` baseline: its gain checks, and the ESC logic of dropping the wheel-speed
correction while the wheels spin."""

import numpy as np
import pytest

from estimator.errors import ConfigError
from estimator.facade import Estimator
from estimator.observer_config import DEFAULT_OBSERVER, load_observer_config
from estimator.vehicle_config import load_vehicle

VEHICLE = load_vehicle()


@pytest.mark.parametrize(("old", "new", "key"), [
    ("  k_wheel: 5.0 ", "  k_wheel: 150.0 ", "wheel.k_wheel"),       # k dt > 1
    ("  tau_force: auto ", "  tau_force: 0.001 ", "wheel.tau_force"),  # tau < dt
    ("  tau_vy: 1.0 ", "  tau_vee: 1.0 ", "wheel.tau_vy"),             # missing key
])
def test_bad_gains_name_the_key(edited, old, new, key):
    with pytest.raises(ConfigError) as err:
        load_observer_config(edited(DEFAULT_OBSERVER, old, new, unique=True), VEHICLE,
                             mode="wheel")
    assert err.value.key == key


def test_spinning_wheels_switch_to_integrating_ax():
    """Cruise at 10 m/s, then all four wheels spin up at 6 m/s^2 while the car accelerates at
    1 m/s^2 (a_x): the correction is dropped and v_x follows a_x, not the wheels."""
    est = Estimator(VEHICLE, load_observer_config(vehicle=VEHICLE, mode="wheel"), 1)
    radius, dt = VEHICLE.effective_radius, est.dt
    inp = est.inputs
    inp.motor_torque[:] = 200.0
    v_car = v_wheel = 10.0
    for k in range(400):
        if k >= 100:
            v_car += 1.0 * dt
            v_wheel += 6.0 * dt
            inp.ax[:] = 1.0
        inp.wheel_speed[:] = v_wheel / radius
        est.step()
    assert v_wheel - v_car > 10.0
    assert est.outputs.vx[0] == pytest.approx(v_car, abs=0.3)
    assert np.isfinite(est.outputs.fx).all()
