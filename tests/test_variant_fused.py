"""The ``fused`` mode: gain checks of its additions, the friction bound on eq. (12) under full
braking, and the wheel-speed loop that makes grade observable."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from estimator.conventions import G
from estimator.errors import ConfigError
from estimator.facade import INPUTS, Estimator
from estimator.observer_config import DEFAULT_OBSERVER, load_observer_config
from estimator.vehicle_config import load_vehicle
from sim.maneuver import load_maneuver
from sim.run import simulate

VEHICLE = load_vehicle()


@pytest.mark.parametrize(("old", "new", "key"), [
    ("grade_poles: [-2.0, -2.5, -1.0]", "grade_poles: [-2.0, 2.5, -1.0]",
     "fused.wheel_speed.grade_poles"),
    ("grade_poles: [-2.0, -2.5, -1.0]", "grade_poles: [-1.5, -250.0]",
     "fused.wheel_speed.grade_poles"),                                  # Euler-unstable at dt
    ("grade_poles: [-2.0, -2.5, -1.0]", "grade_poles: [-2.0, -2.5, -1.0, -1.5]",
     "fused.wheel_speed.grade_poles"),                                  # four poles
    ("k_bank: 0.5 ", "k_bank: 500.0 ", "fused.road.k_bank"),
    ("use_full: 1.1 ", "use_full: 0.5 ", "fused.limit.use_full"),      # below use_start
    ("bank_hold: 1.0 ", "bank_hold: -1.0 ", "fused.limit.bank_hold"),
    ("slip_tol: 0.05 ", "slip_tol: -0.05 ", "fused.wheel_speed.slip_tol"),
    ("slip_tol: 0.05 ", "util_max: 0.6 ", "fused.wheel_speed.slip_tol"),   # the old key
    ("ratio_hi: 0.5 ", "ratio_hi: 0.2 ", "fused.friction.ratio_hi"),    # below ratio_lo
    ("dwell_time: 0.08 ", "dwell_time: 0.0 ", "fused.friction.dwell_time"),
    ("use_min: 0.1 ", "use_min: -0.1 ", "fused.friction.use_min"),
])
def test_bad_gains_name_the_key(edited, old, new, key):
    with pytest.raises(ConfigError) as err:
        load_observer_config(edited(DEFAULT_OBSERVER, old, new, unique=True), VEHICLE)
    assert err.value.key == key


def test_the_base_section_has_no_road_angles(tmp_path: Path):
    """fused's grade and bank come from its own observers: ``fused.base`` takes the paper
    chain's keys without ``road_angles`` (an unknown key there), while ``paper`` still
    requires it."""
    text = DEFAULT_OBSERVER.read_text()
    base = "  base:"
    assert text.count(base) == 1
    path = tmp_path / "observer.yaml"
    path.write_text(text.replace(base, base + "\n    road_angles:\n      filter_time: 2.0", 1))
    with pytest.raises(ConfigError) as err:
        load_observer_config(path, VEHICLE)
    assert (err.value.key, err.value.problem) == ("fused.base.road_angles", "unknown key")
    paper_road = "  road_angles:\n    filter_time: 2.0"
    assert text.count(paper_road) == 1
    path.write_text(text.replace(paper_road, "  road_angles_gone:\n    filter_time: 2.0"))
    with pytest.raises(ConfigError) as err:
        load_observer_config(path, VEHICLE, mode="paper")
    assert err.value.key == "paper.road_angles"


def test_grade_poles_give_the_loop_polynomial():
    """Three poles p: s^3 + k_v s^2 + k_grade s + k_rate = prod (s - p); two: k_rate = 0."""
    gains = load_observer_config(vehicle=VEHICLE, mode="fused").mode_gains
    poles = np.roots([1.0, gains.k_v, gains.k_grade, gains.k_rate])
    np.testing.assert_allclose(np.sort(poles.real), [-2.5, -2.0, -1.0], atol=1e-9)


def test_lateral_forces_stay_inside_the_friction_circle_under_full_braking():
    """braking_downhill locks the wheels; eq. (12) alone divides by 1 + sigma -> 0 there.
    With the friction bound every |F_y| stays below mu_max times the heaviest eq. (6) load."""
    man = dataclasses.replace(load_maneuver("braking_downhill"), duration=4.0)
    sensors = simulate(man, seed=0, frames=False).sensors
    est = Estimator(VEHICLE, load_observer_config(vehicle=VEHICLE, mode="fused"), 1)
    mu_max = est.config.gains["fused"].mu_max
    worst = 0.0
    for k in range(len(sensors["ax"])):
        for name, _ in INPUTS:
            getattr(est.inputs, name)[0] = sensors[name][k]
        est.step()
        worst = max(worst, float(np.abs(est.outputs.fy).max()))
    assert np.isfinite(worst)
    assert worst <= mu_max * VEHICLE.mass * G         # far below: one wheel never carries m g


def test_grade_is_reconstructed_from_the_wheel_speed_loop():
    """Straight at 20 m/s up 4 % with consistent sensors: grade within 0.1 deg after 10 s.
    The motors also carry the tires' rolling resistance (the vehicle file's f_r, which the
    self-calibration's force balance takes as known)."""
    est = Estimator(VEHICLE, load_observer_config(vehicle=VEHICLE, mode="fused"), 1)
    grade, speed = np.arctan(0.04), 20.0
    force = (VEHICLE.mass * G * np.sin(grade) + VEHICLE.drag_coefficient * speed**2) / 4
    rolling = VEHICLE.rolling_resistance * VEHICLE.mass * G * np.cos(grade) / 4
    est.inputs.wheel_speed[:] = speed / (1 - force / VEHICLE.long_stiffness) / (
        VEHICLE.effective_radius)
    est.inputs.motor_torque[:] = (force + rolling) * VEHICLE.effective_radius
    # the body-fixed accelerometer also reads the body's pitch under g sin(grade) (observers.pitch)
    est.inputs.ax[:] = G * np.sin(grade + VEHICLE.pitch_gradient * G * np.sin(grade))
    for _ in range(1000):
        est.step()
    assert np.degrees(est.outputs.grade[0]) == pytest.approx(np.degrees(grade), abs=0.1)
    assert est.outputs.vx[0] == pytest.approx(speed, abs=0.05)


def test_the_grade_is_followed_through_the_friction_limit():
    """paper_sudden_steer's limit cornering (6-8.5 s): the outer wheels coast at friction use
    0.8-0.9 and pass the slip-model gate, so the grade follows the road's from 3.1 to 0.9 deg
    (RMS error 0.64 deg; 1.49 deg with the friction-use gate of before, which held it)."""
    from estimator.bench.accuracy import evaluate
    from estimator.service_config import load_service_config

    _, t, truth, est = evaluate("paper_sudden_steer", ("fused",), load_service_config(), 0, 9.0)
    limit = (t > 6.0) & (t < 8.5)
    err = np.degrees(est["fused"]["grade"][limit] - truth["grade"][limit])
    assert np.sqrt(np.mean(err ** 2)) < 0.9


def test_the_stop_does_not_pull_the_grade():
    """braking_downhill stops at 6 s on its 6 % slope: the locked wheels' stop transient no
    longer teaches the grade (grade_loop.V_GRADE), so from 5.5 s on the grade stays within
    0.9 deg (the body's pitch rebound, through the standstill relaxation) and 0.25 deg RMS;
    before, 1.76 deg and 0.50 deg RMS."""
    from estimator.bench.accuracy import evaluate
    from estimator.service_config import load_service_config

    _, t, truth, est = evaluate("braking_downhill", ("fused",), load_service_config(), 0, 10.0)
    after = t > 5.5
    err = np.degrees(est["fused"]["grade"][after] - truth["grade"][after])
    assert np.max(np.abs(err)) < 0.9
    assert np.sqrt(np.mean(err ** 2)) < 0.25


def test_grade_found_before_a_lock_survives_it():
    """braking_downhill brakes at 1 s on a 6 % slope and locks the wheels: from then on v_x is
    a_x integrated with the grade found in the first second.  The boost (3x for 1 s) finds it,
    the rollback (grade_loop) undoes the pull of the slip onset: while the wheels are locked
    the grade is within 0.1 deg and v_x within 0.05 m/s (without the rollback: 0.24 deg)."""
    from estimator.bench.accuracy import evaluate
    from estimator.service_config import load_service_config

    _, t, truth, est = evaluate("braking_downhill", ("fused",), load_service_config(), 0, 3.0)
    locked = (t > 1.5) & (t < 3.0)
    grade_err = np.degrees(est["fused"]["grade"][locked] - truth["grade"][locked])
    assert np.max(np.abs(grade_err)) < 0.1
    assert np.max(np.abs(est["fused"]["vx"][locked] - truth["vx"][locked])) < 0.05


def test_at_the_friction_limit_v_y_follows_the_kinematics():
    """paper_sudden_steer runs into the friction limit at 5.5 s (mu 0.9).  There eq. (12)'s
    front/rear split is wrong (front too high, rear too low) and the lateral loop settled at too
    small a slip angle, whose force error the bank loop then took for bank (v_y error up to
    0.95 m/s and bank 4.8 deg off before the friction fade).  With the lateral feedback faded
    out and the bank held, over 5.5-7 s: v_y within 0.35 m/s (measured 0.25), bank within 2 deg
    (measured 1.5: the road's bank changes by 1.4 deg while it is held)."""
    from estimator.bench.accuracy import evaluate
    from estimator.service_config import load_service_config

    _, t, truth, est = evaluate("paper_sudden_steer", ("fused",), load_service_config(), 0, 7.0)
    limit = (t >= 5.5) & (t <= 7.0)
    assert np.max(np.abs(est["fused"]["vy"][limit] - truth["vy"][limit])) < 0.35
    bank_err = np.degrees(est["fused"]["bank"][limit] - truth["bank"][limit])
    assert np.max(np.abs(bank_err)) < 2.0


def test_limit_weight_fades_the_lateral_feedback_out(edited):
    """The friction fade (observers.friction_fade) in the chain: below use_start v_y keeps
    eq. (16)'s sliding term and the bank loop integrates; at use_full and for bank_hold s after,
    v_y is the kinematics alone and the bank is held.  Without the self-calibration, whose a_y
    bias learner would move the a_y the chain reads (and so the suspension's bank rate) from
    step to step."""
    path = edited(DEFAULT_OBSERVER, "enabled: true    # false", "enabled: false    # false",
                  unique=True)
    est = Estimator(VEHICLE, load_observer_config(path, VEHICLE, mode="fused"), 1)
    variant = est._variant
    g = variant.fused_gains
    sin_bank, hold = variant.bank.state.sin_bank, variant.fade.state.hold
    speed = 20.0
    est.inputs.wheel_speed[:] = speed / VEHICLE.effective_radius
    est.inputs.ay[:] = 2.0                   # lateral specific force without any slip angle
    for _ in range(50):
        est.step()
    assert abs(variant.velocity.sliding_rows[1, 0]) > 0.1    # the loop pulls v_y
    bank_before = float(sin_bank[0])
    assert bank_before != 0.0
    # claim a friction use beyond use_full through the bound's mu: the same inputs, mu_max tiny
    variant.friction.params["mu_max"] = 0.01
    vy = float(variant.velocity.vy[0])
    u_y = float(variant.velocity.sliding_rows[1, 0])
    est.step()
    assert variant.friction.state.use[0] > g.use_full
    assert float(sin_bank[0]) == pytest.approx(bank_before, abs=1e-12)
    # v_y moved by the kinematics only: dt (a_y - g sin(phi) - r v_x - g sin(bank)), r = 0
    phi = float(variant.roll.phi[0])
    expect = vy + est.dt * (2.0 - G * np.sin(phi) - G * bank_before)
    assert float(variant.velocity.vy[0]) == pytest.approx(expect, abs=1e-9)
    assert u_y != 0.0
    # back below use_start: the hold falls linearly over bank_hold s, the bank loop's weight
    # is 1 - hold, so the bank comes back slowly and then integrates fully again
    variant.friction.params["mu_max"] = g.mu_max
    est.step()
    assert hold[0] == pytest.approx(1.0 - est.dt / g.bank_hold)
    step_near = abs(float(sin_bank[0]) - bank_before)
    for _ in range(int(g.bank_hold / est.dt)):
        est.step()
    assert hold[0] == 0.0
    before = float(sin_bank[0])
    est.step()
    assert abs(float(sin_bank[0]) - before) > 10 * step_near


def test_axle_forces_at_the_limit_follow_the_specific_force_and_yaw_moment():
    """observers.axle_forces: over paper_sudden_steer's limit cornering (6-8 s) each axle's F_y
    output is within 300 N RMS of the plant's (measured 129 N front, 126 N rear; eq. (12) alone,
    bounded: 1050 and 1074 N)."""
    from estimator.bench.accuracy import evaluate
    from estimator.service_config import load_service_config

    _, t, truth, est = evaluate("paper_sudden_steer", ("fused",), load_service_config(), 0, 8.0)
    limit = (t >= 6.0) & (t <= 8.0)
    for axle in (slice(0, 2), slice(2, 4)):
        err = est["fused"]["fy"][limit][:, axle].sum(1) - truth["fy"][limit][:, axle].sum(1)
        assert np.sqrt(np.mean(err ** 2)) < 300.0


def test_bank_rate_comes_from_the_roll_gyro():
    """The gyro bank rate (observers.road_bank): driving straight at 20 m/s onto a road whose bank
    grows at 1 deg/s for 3 s, with the sensors that road gives (a_y = g sin(bank); the roll gyro
    reads the bank rate plus the suspension's roll rate under that a_y), the bank is within 0.15
    deg of the road's at the end of the ramp and 1 s later. Through the lateral loop alone
    (k_bank 0.5 1/s) the lag would be rate/k_bank = 2 deg."""
    est = Estimator(VEHICLE, load_observer_config(vehicle=VEHICLE, mode="fused"), 1)
    dt, rate, speed = est.dt, np.radians(1.0), 20.0
    gain = VEHICLE.sprung_mass * VEHICLE.roll_arm / VEHICLE.roll_stiffness   # phi per a_y
    est.inputs.wheel_speed[:] = speed / VEHICLE.effective_radius
    bank_prev = 0.0
    for k in range(int(6.0 / dt)):
        t = k * dt
        bank = rate * min(max(t - 1.0, 0.0), 3.0)
        ay = G * np.sin(bank)
        body_rate = gain * G * np.cos(bank) * (bank - bank_prev) / dt     # d(gain a_y)/dt
        est.inputs.ay[:] = ay
        est.inputs.roll_rate[:] = (bank - bank_prev) / dt + body_rate
        bank_prev = bank
        est.step()
        if abs(t - 4.0) < dt / 2 or abs(t - 5.0) < dt / 2:
            assert np.degrees(est.outputs.bank[0]) == pytest.approx(np.degrees(bank), abs=0.15)


