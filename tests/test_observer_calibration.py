"""Self-calibration (observers.calibration*): what the fused mode learns of a perturbed car on
the simulator's drive cycle, that what is learnt survives a reset and is bounded, and the
``fused.calibration`` section's switch and errors."""

from __future__ import annotations

import numpy as np
import pytest

from estimator.bench.calibration_error import calibration_truth
from estimator.calibration.schema import BY_NAME
from estimator.errors import ConfigError
from estimator.facade import INPUTS, Estimator
from estimator.observer_config import DEFAULT_OBSERVER, load_observer_config
from estimator.vehicle_config import load_vehicle
from sim.plant_params import load_plant
from sim.run import simulate_batch

VEHICLE = load_vehicle()
MASS = np.array([1.15, 0.85, 1.10, 0.90])            # x the vehicle file's mass
AX_BIAS = np.array([0.15, -0.15, 0.08, -0.05])       # m/s^2
YAW_BIAS = np.array([0.005, -0.004, 0.002, -0.005])  # rad/s
CORNERING = np.array([0.85, 1.15, 1.0, 0.8])         # x every tire's cornering stiffness
RADIUS_ERROR = np.array([[0.02, -0.02, 0.01, -0.01],  # wheel-speed sensor scale - 1, per wheel
                         [-0.015, 0.02, -0.02, 0.015],
                         [0.0, 0.01, 0.02, -0.02],
                         [-0.02, 0.0, 0.015, 0.01]])


def drive(est: Estimator, sensors: dict) -> None:
    for k in range(sensors["ax"].shape[1]):
        for name, _ in INPUTS:
            getattr(est.inputs, name)[...] = sensors[name][:, k]
        est.step()


@pytest.fixture(scope="module")
def drive_cycle_sensors():
    """The 60 s drive cycle of four cars, each with its own mass, a_x and gyro bias, tire
    cornering stiffness and per-wheel radius errors (the sensors scaled as the robustness
    bench does)."""
    sim = simulate_batch("drive_cycle", range(4), {
        "mass": VEHICLE.mass * MASS, "imu_bias_ax": AX_BIAS, "imu_bias_yaw_rate": YAW_BIAS,
        "cornering_scale": CORNERING})
    sensors = dict(sim.sensors)
    sensors["wheel_speed"] = sensors["wheel_speed"] * (1.0 + RADIUS_ERROR)[:, None, :]
    return sensors


@pytest.fixture(scope="module")
def learnt(drive_cycle_sensors):
    est = Estimator(VEHICLE, load_observer_config(vehicle=VEHICLE), 4)
    drive(est, drive_cycle_sensors)
    cal = est.variant.calibration
    return cal.snapshot(), cal.valid_snapshot()


def test_a_drive_cycle_learns_the_relative_radii(learnt):
    """The sensor reads (1 + e_i) of the wheel's speed: the radius scale that corrects it is
    1/(1 + e_i), learnt relative to the four's mean to 0.1 % (from errors of up to 4 %); the
    mean is not learnt (observers.calibration_radius) and stays 1."""
    values, valid = learnt
    truth = 1.0 / (1.0 + RADIUS_ERROR)
    learnt_rel = values["radius_scale"] / values["radius_scale"].mean(axis=1, keepdims=True)
    truth_rel = truth / truth.mean(axis=1, keepdims=True)
    np.testing.assert_allclose(learnt_rel, truth_rel, atol=0.001)
    np.testing.assert_allclose(values["radius_scale"].mean(axis=1), 1.0, atol=0.002)
    assert valid["radius_scale"].all()


def test_a_drive_cycle_learns_the_mass_and_the_accelerometer_bias(learnt):
    """Force balance: mass to 2.5 % from +-15 %, the a_x bias to 0.04 m/s^2 from 0.15 (the
    grade of the drive cycle's road, up to 2 deg, is not taken for bias)."""
    values, valid = learnt
    np.testing.assert_allclose(values["mass_scale"], MASS, rtol=0.025)
    np.testing.assert_allclose(values["ax_bias"], AX_BIAS, atol=0.04)
    assert valid["mass_scale"].all() and valid["ax_bias"].all()


def test_the_stops_of_a_drive_cycle_learn_the_yaw_gyro_bias(learnt):
    values, valid = learnt
    np.testing.assert_allclose(values["yaw_rate_bias"], YAW_BIAS, atol=0.0005)
    assert valid["yaw_rate_bias"].all()


def test_the_curves_of_a_drive_cycle_learn_the_cornering_stiffness(learnt):
    """What eq. (12) needs is the stiffness at the car's own load, which the plant's tire
    raises with the mass (bench.calibration_error's truth), learnt to 5 % of it (the plant's
    K_y is also 3 % above the vehicle file's C_alpha at the nominal load, and the curves' load
    transfer lowers an axle's sum)."""
    values, valid = learnt
    pert = {"mass": VEHICLE.mass * MASS, "cornering_scale": CORNERING, "imu_bias_ax": AX_BIAS,
            "imu_bias_ay": np.zeros(4), "imu_bias_yaw_rate": YAW_BIAS}
    truth = calibration_truth(pert, RADIUS_ERROR, VEHICLE, load_plant().tire.pky2)
    np.testing.assert_allclose(values["cornering_scale"], truth["cornering_scale"], rtol=0.05)
    assert valid["cornering_scale"].all()


def test_the_lateral_accelerometer_bias_is_not_valid_after_one_drive_cycle(learnt):
    """Its time constant (300 s) is five drive cycles."""
    assert not learnt[1]["ay_bias"].any()


def test_a_short_ay_time_constant_learns_the_lateral_bias_by_time_scale(edited):
    """On a flat straight road any lasting bank estimate is bias: with T_ay = 5 s the a_y bias
    is found on a 20 s coast-down (no bank, so nothing true is taken for bias), to 0.04 m/s^2:
    at so short a T_ay the learner and the bank loop overshoot as a second-order pair."""
    path = edited(DEFAULT_OBSERVER, "ay_bias_time: 300.0", "ay_bias_time: 5.0")
    config = load_observer_config(path, VEHICLE)
    bias = np.array([0.12, -0.1])
    sim = simulate_batch("coast_down", range(2), {"imu_bias_ay": bias})
    est = Estimator(VEHICLE, config, 2)
    drive(est, sim.sensors)
    np.testing.assert_allclose(est.variant.calibration.values.ay_bias, bias, atol=0.04)


def test_a_reset_keeps_what_was_learnt_and_restore_clips_to_the_bounds():
    est = Estimator(VEHICLE, load_observer_config(vehicle=VEHICLE), 2)
    cal = est.variant.calibration
    cal.restore({"mass_scale": np.array([1.1, 9.0]), "ax_bias": np.array([0.1, -0.1])},
                {"mass_scale": np.array([True, False])})
    est.reset()
    np.testing.assert_array_equal(cal.values.mass_scale, [1.1, BY_NAME["mass_scale"].hi])
    np.testing.assert_array_equal(cal.values.ax_bias, [0.1, -0.1])
    np.testing.assert_array_equal(cal.valid_snapshot()["mass_scale"], [True, False])
    cal.clear(np.array([True, False]))
    np.testing.assert_array_equal(cal.values.mass_scale, [1.0, BY_NAME["mass_scale"].hi])


def test_the_learnt_values_correct_the_inputs_the_chain_reads():
    """radius_scale multiplies each wheel speed, the biases come off a_x, a_y and r; the
    facade's own (held) inputs are left as measured."""
    est = Estimator(VEHICLE, load_observer_config(vehicle=VEHICLE), 1)
    est.variant.calibration.restore(
        {"radius_scale": np.array([[1.01, 0.99, 1.02, 0.98]]), "ax_bias": np.array([0.1]),
         "ay_bias": np.array([-0.2]), "yaw_rate_bias": np.array([0.003])}, {})
    est.inputs.wheel_speed[:] = 50.0
    est.inputs.ax[:], est.inputs.ay[:], est.inputs.yaw_rate[:] = 1.0, 2.0, 0.1
    est.step()
    chain = est.variant.inputs
    np.testing.assert_allclose(chain.wheel_speed[0], [50.5, 49.5, 51.0, 49.0])
    np.testing.assert_allclose([chain.ax[0], chain.ay[0], chain.yaw_rate[0]],
                               [0.9, 2.2, 0.097])
    np.testing.assert_array_equal(est.variant.measured.wheel_speed[0], 50.0)


def test_calibration_off_learns_nothing(edited, drive_cycle_sensors):
    path = edited(DEFAULT_OBSERVER, "enabled: true    # false", "enabled: false    # false",
                  unique=True)
    est = Estimator(VEHICLE, load_observer_config(path, VEHICLE), 4)
    drive(est, {k: v[:, :1500] for k, v in drive_cycle_sensors.items()})
    values = est.variant.calibration.snapshot()
    for name, q in BY_NAME.items():
        np.testing.assert_array_equal(values[name], q.nominal, err_msg=name)


@pytest.mark.parametrize("old, new, message", [
    ("enabled: true    # false", "enabled: 1    # false", "must be true or false"),
    ("mass_time: 5.0", "mass_time: 0.0", "mass_time"),
    ("    yaw_bias_time: 1.0", "", "yaw_bias_time"),
])
def test_a_bad_calibration_section_names_the_key(edited, old, new, message):
    path = edited(DEFAULT_OBSERVER, old, new, unique=True)
    with pytest.raises(ConfigError) as exc:
        load_observer_config(path, VEHICLE)
    assert "fused.calibration" in str(exc.value) and message in str(exc.value)
    assert str(path) in str(exc.value)


def test_the_roll_moment_takes_the_learnt_payload_as_sprung_mass():
    """Eq. (14)'s m_s h_roll a_y with m_s + (mass_scale - 1) m: the chain's roll observer is
    driven by a_y (1 + (mass_scale - 1) m / m_s)."""
    est = Estimator(VEHICLE, load_observer_config(vehicle=VEHICLE), 2)
    est.variant.calibration.restore({"mass_scale": np.array([1.0, 1.15])}, {})
    est.inputs.ay[:] = 4.0
    est.step()
    payload = 0.15 * VEHICLE.mass / VEHICLE.sprung_mass
    np.testing.assert_allclose(est.variant._roll_ay, [4.0, 4.0 * (1.0 + payload)])
