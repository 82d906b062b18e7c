"""``fused`` pulling away from rest on the simulator, flat and on grades, every reference car:
v_x follows the wheels as soon as they show the motion, backwards too, and the grade does not
take the pull-away's acceleration for a slope (observers.standstill)."""

import numpy as np
import pytest

from estimator.conventions import G
from estimator.facade import INPUTS, Estimator
from estimator.observer_config import load_observer_config
from estimator.observers.grade_loop import ROLLBACK_TIME, V_GRADE
from estimator.observers.standstill import OMEGA_CREEP
from estimator.vehicle_config import load_vehicle
from sim.maneuver import load_maneuver
from sim.run import simulate
from sim.vehicles import reference_vehicle

PULL_AWAY = """
description: >
  Standing 4 s on the brakes on a constant grade, the brakes off over 3.7-4 s while the driver
  asks for {accel} m/s^2 from 4 s (speed control; it feels the grade, so the car does not roll
  back).
duration: 7.0
initial_speed: 0.0
road: {{grade_deg: {grade}, bank_deg: 0.0, mu: 0.9}}
inputs:
  steering_wheel_deg: 0.0
  speed_control: {{target: [[0, 0], [4.0, 0], [8.0, {v_end}]], gain: 1.5}}
  brake_pressure_bar: [[0, 15], [3.7, 15], [4.0, 0]]
"""
RELEASE = 3.7
"""s, the brakes start to let go."""
WHEEL_NOISE = 0.05
"""rad/s, std of each wheel-speed reading (sim/plant.yaml's wheel_speed_noise, every car)."""


def _drive(tmp_path, vehicle_name, text):
    path = tmp_path / "pull_away.yaml"
    path.write_text(text)
    ref = reference_vehicle(vehicle_name)
    vehicle = load_vehicle(ref.vehicle_file)
    res = simulate(load_maneuver(path), seed=0, frames=False, vehicle=vehicle,
                   plant=ref.plant_file)
    est = Estimator(vehicle, load_observer_config(vehicle=vehicle), 1)
    vx, grade = [], []
    for k in range(len(res.truth["t"])):
        for name, _ in INPUTS:
            getattr(est.inputs, name)[0] = res.sensors[name][k]
        est.step()
        vx.append(est.outputs.vx[0])
        grade.append(est.outputs.grade[0])
    return vehicle, est, res.truth, np.array(vx), np.array(grade)


@pytest.mark.parametrize("vehicle_name", ["saloon", "compact", "suv"])
@pytest.mark.parametrize(("grade_deg", "accel"), [(0.0, 1.0), (6.0, 0.3), (-11.0, 1.0)])
def test_pulling_away_v_x_follows_the_wheels_and_the_grade_stays(tmp_path, vehicle_name,
                                                                 grade_deg, accel):
    """Flat at 1 m/s^2, a gentle hill start up 6 deg, and down the steepest parking slope the
    standstill covers (11 deg), from the brakes' release for 3 s:
      * v_x within R (OMEGA_CREEP + 3 sigma/2) of the truth (0.071 m/s on the saloon): the car
        is at rest for the estimator until R mean(omega) shows the motion, at R OMEGA_CREEP
        plus the four wheels' mean noise (sigma/2); before, until each wheel reached OMEGA_STOP
        (1 rad/s, 0.3 m/s at the rim);
      * the grade, against its error at rest: within R OMEGA_CREEP / (g rest_time) (0.6 deg)
        throughout, the most the relaxation at rest can take for a slope before the test sees
        the motion; from the end of rest until V_GRADE (where the wheels start to teach it)
        within v_x(ROLLBACK_TIME before the end) / (g rest_time), the part of that the
        rollback does not reach, plus 0.1 deg, how much the rest's value wanders as the brakes
        let go (0.07 deg measured down 11 deg).
    Measured: v_x 0.041-0.054 m/s, the grade 0.36-0.46 deg and, held, 0.02-0.15 deg; before
    the mean test v_x was 0.27-0.38 m/s low and the grade 1.2-2.4 deg off."""
    vehicle, est, truth, vx, grade = _drive(
        tmp_path, vehicle_name, PULL_AWAY.format(grade=grade_deg, accel=accel, v_end=4 * accel))
    t = truth["t"]
    rest_time = est.config.mode_gains.rest_time
    radius = vehicle.effective_radius
    pull = (t >= RELEASE) & (t <= RELEASE + 3.0)
    assert truth["vx"][pull].max() > 1.5 * accel                # it did pull away
    assert truth["vx"][pull].min() > -0.005                    # ... without rolling back
    v_tol = radius * (OMEGA_CREEP + 3.0 * WHEEL_NOISE / 2.0)
    assert np.abs(vx[pull] - truth["vx"][pull]).max() < v_tol
    err = np.degrees(grade - truth["grade"])
    at_rest = err[(t >= RELEASE - 0.3) & (t < RELEASE)].mean()
    lag = np.degrees(radius * OMEGA_CREEP / (G * rest_time))
    assert np.abs(err[pull] - at_rest).max() < lag
    end = t[pull][np.argmax(vx[pull] != 0.0)]                  # v_x = 0 exactly at rest
    unreached = abs(np.interp(end - ROLLBACK_TIME, t, truth["vx"])) / (G * rest_time)
    held = pull & (t >= end) & (truth["vx"] < V_GRADE)
    assert held.sum() > 20
    assert np.abs(err[held] - at_rest).max() < np.degrees(unreached) + 0.1


HILL_START = """
description: >
  Standing 4 s on the brakes up a 6 deg grade; the brakes are off over 3.7-4 s before the
  drive torque rises (from 4.2 s), so the car rolls back before it pulls away.
duration: 7.0
initial_speed: 0.0
road: {grade_deg: 6.0, bank_deg: 0.0, mu: 0.9}
inputs:
  steering_wheel_deg: 0.0
  drive_torque: [[0, 0], [4.2, 0], [5.0, 500.0]]
  brake_pressure_bar: [[0, 15], [3.7, 15], [4.0, 0]]
"""


def test_a_car_rolling_back_on_a_hill_start_is_followed(tmp_path):
    """The saloon rolls back at up to 0.33 m/s with its wheels below OMEGA_STOP, then pulls
    away: v_x within the same R (OMEGA_CREEP + 3 sigma/2) of the truth throughout (measured
    0.052 m/s, as it starts to roll, before the test sees it); the locked-wheel clamp held it
    at 0 while the wheels turned backwards (0.32 m/s off)."""
    vehicle, _, truth, vx, _ = _drive(tmp_path, "saloon", HILL_START)
    t = truth["t"]
    window = (t >= RELEASE) & (t <= RELEASE + 3.0)
    assert truth["vx"][window].min() < -0.25
    assert truth["vx"][window].max() > 1.0
    v_tol = vehicle.effective_radius * (OMEGA_CREEP + 3.0 * WHEEL_NOISE / 2.0)
    assert np.abs(vx[window] - truth["vx"][window]).max() < v_tol
