"""Sensor models: the gyro sees the road turning under the car, noise has the configured size."""

import numpy as np
import pytest

from estimator.conventions import G
from estimator.vehicle_config import load_vehicle
from sim.maneuver import load_maneuver
from sim.plant_params import load_plant
from sim.run import simulate_batch

ROAD = """description: straight at 20 m/s while the bank rises 0 -> 4 deg over 100 m
duration: 9.0
initial_speed: 20.0
road:
  bank_deg: [[20, 0.0], [120, 4.0]]
  mu: 0.9
inputs:
  speed_control: {target: 20.0, gain: 1.0}
"""


@pytest.fixture(scope="module")
def bank_ramp(tmp_path_factory):
    path = tmp_path_factory.mktemp("ramp") / "ramp.yaml"
    path.write_text(ROAD)
    return simulate_batch(load_maneuver(path), [5])


def test_roll_gyro_sees_the_bank_changing_under_the_car(bank_ramp):
    truth = {k: v[0] for k, v in bank_ramp.truth.items()}
    j = (truth["distance"] > 40) & (truth["distance"] < 100)      # on the ramp, settled
    bank_rate = 20.0 * np.radians(4.0) / 100.0                    # rad/s at 20 m/s
    v = load_vehicle()
    ms_gh = v.sprung_mass * G * v.roll_arm
    body = ms_gh / (v.roll_stiffness - ms_gh)                     # body roll per unit bank
    flat = truth["distance"] < 15                                  # before the ramp: the bias
    gyro = bank_ramp.sensors["roll_rate"][0]
    gyro = gyro[j].mean() - gyro[flat].mean()
    assert gyro == pytest.approx(bank_rate * (1 + body), rel=0.1)
    assert np.abs(truth["roll_rate"][j].mean()) < 0.1 * bank_rate  # the body itself barely rolls


def test_noise_has_the_configured_size(bank_ramp):
    p = load_plant()
    truth = {k: v[0] for k, v in bank_ramp.truth.items()}
    sens = {k: v[0] for k, v in bank_ramp.sensors.items()}
    err_ax = sens["ax"] - truth["ax"]
    assert np.std(err_ax) == pytest.approx(p.accel_noise, rel=0.1)
    err_w = sens["wheel_speed"] - truth["wheel_speed"]
    assert np.std(err_w) == pytest.approx(p.wheel_speed_noise, rel=0.1)
    err_swa = sens["steering_wheel_angle"] - truth["steering_wheel_angle"]
    assert np.std(err_swa) == pytest.approx(p.steering_noise, rel=0.1)


def test_a_turn_on_a_grade_shows_in_the_roll_gyro():
    """A steady left turn up a constant 5 % grade (a helical ramp): the road turns about the world
    vertical, which leans forward in the road frame, so the roll gyro reads r tan(grade) and the
    yaw gyro r (the rates of a frame turning at r / cos(grade) about the vertical)."""
    from sim.sensors import imu_truth

    t = np.arange(0.0, 2.0, 0.01)
    grade, r = np.arctan(0.05), 0.3
    zero = np.zeros_like(t)
    truth = {"t": t, "grade": zero + grade, "bank": zero, "pitch": zero, "roll": zero,
             "roll_rate": zero, "yaw_rate": zero + r}
    imu = imu_truth(truth, np.zeros((len(t), 3)))
    vertical = r / np.cos(grade)
    np.testing.assert_allclose(imu["roll_rate"], vertical * np.sin(grade), rtol=1e-12)
    np.testing.assert_allclose(imu["yaw_rate"], r, rtol=1e-12)
    np.testing.assert_allclose(imu["pitch_rate"], 0.0, atol=1e-15)
