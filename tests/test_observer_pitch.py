"""observers.pitch: the road-frame specific force from the body-fixed accelerometer."""

import numpy as np
import pytest

from estimator.conventions import G
from estimator.observers.pitch import pitch_compensated
from estimator.vehicle_config import load_vehicle

VEHICLE = load_vehicle()


def test_pitch_compensation_recovers_the_road_frame_specific_force():
    """a_x = f_x + g sin(k_p f_x) (sim/sensors.py, quasi-static pitch) -> f_x within 1e-3."""
    f_x = np.linspace(-12.0, 12.0, 49)
    a_x = f_x + G * np.sin(VEHICLE.pitch_gradient * f_x)
    out = np.zeros_like(a_x)
    pitch_compensated(a_x, VEHICLE.pitch_gradient, out)
    np.testing.assert_allclose(out, f_x, atol=1e-3)
    # the correction itself: 0.28 m/s^2 at 0.9 g braking for this vehicle's 1.8 deg/g
    braking = np.array([-0.9 * G])
    pitch_compensated(braking + G * np.sin(VEHICLE.pitch_gradient * braking),
                      VEHICLE.pitch_gradient, out[:1])
    assert out[0] == pytest.approx(braking[0], abs=1e-3)
    pitch_compensated(a_x, 0.0, out)                     # no pitch gradient: a_x unchanged
    np.testing.assert_array_equal(out, a_x)


def test_pitch_gradient_of_the_vehicle_file_is_the_plants():
    """k_p of config/vehicle.yaml; the plant pitches by m_s h_p / K_pitch."""
    from sim.plant_params import load_plant

    plant = load_plant()
    assert VEHICLE.pitch_gradient == pytest.approx(
        VEHICLE.sprung_mass * plant.pitch_arm / plant.pitch_stiffness, rel=0.01)
    assert np.degrees(VEHICLE.pitch_gradient * G) == pytest.approx(1.8, abs=0.1)  # deg per g
