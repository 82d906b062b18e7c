"""The ``fused`` mode: gain checks of its additions, the friction bound on eq. (12) under full
braking, and the wheel-speed loop that makes grade observable."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from estimator.conventions import G
from estimator.errors import ConfigError
from estimator.facade import INPUTS, Estimator
from estimator.gains import DEFAULT_OBSERVER, load_observer_config
from estimator.params import load_vehicle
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
])
def test_bad_gains_name_the_key(tmp_path: Path, old, new, key):
    text = DEFAULT_OBSERVER.read_text()
    assert text.count(old) == 1
    path = tmp_path / "observer.yaml"
    path.write_text(text.replace(old, new))
    with pytest.raises(ConfigError) as err:
        load_observer_config(path, VEHICLE)
    assert err.value.key == key


def test_grade_poles_give_the_loop_polynomial():
    """Three poles p: s^3 + k_v s^2 + k_grade s + k_rate = prod (s - p); two: k_rate = 0."""
    gains = load_observer_config(vehicle=VEHICLE, mode="fused").mode_gains
    poles = np.roots([1.0, gains.k_v, gains.k_grade, gains.k_rate])
    np.testing.assert_allclose(np.sort(poles.real), [-2.5, -2.0, -1.0], atol=1e-9)


def test_lateral_forces_stay_inside_the_friction_circle_under_full_braking():
    """braking_downhill locks the wheels; eq. (12) alone divides by 1 + sigma -> 0 there.
    With addition 0 every |F_y| stays below mu_max times the heaviest eq. (6) load."""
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
    """Straight at 20 m/s up 4 % with consistent sensors: grade within 0.1 deg after 10 s."""
    est = Estimator(VEHICLE, load_observer_config(vehicle=VEHICLE, mode="fused"), 1)
    grade, speed = np.arctan(0.04), 20.0
    force = (VEHICLE.mass * G * np.sin(grade) + VEHICLE.drag_coefficient * speed**2) / 4
    est.inputs.wheel_speed[:] = speed / (1 - force / VEHICLE.long_stiffness) / (
        VEHICLE.effective_radius)
    est.inputs.motor_torque[:] = force * VEHICLE.effective_radius
    # the body-fixed accelerometer also reads the body's pitch under g sin(grade) (addition 8)
    est.inputs.ax[:] = G * np.sin(grade + VEHICLE.pitch_gradient * G * np.sin(grade))
    for _ in range(1000):
        est.step()
    assert np.degrees(est.outputs.grade[0]) == pytest.approx(np.degrees(grade), abs=0.1)
    assert est.outputs.vx[0] == pytest.approx(speed, abs=0.05)


def test_pitch_gradient_of_the_vehicle_file_is_the_plants():
    """Addition 8 takes k_p from config/vehicle.yaml; the plant pitches by m_s h_p / K_pitch."""
    from sim.plant_params import load_plant

    plant = load_plant()
    assert VEHICLE.pitch_gradient == pytest.approx(
        VEHICLE.sprung_mass * plant.pitch_arm / plant.pitch_stiffness, rel=0.01)


def test_pitch_compensation_recovers_the_road_frame_specific_force():
    """a_x = f_x + g sin(k_p f_x) (sim/sensors.py, quasi-static pitch) -> f_x within 1e-3."""
    from estimator.variants.fused import _pitch_compensated

    f_x = np.linspace(-12.0, 12.0, 49)
    a_x = f_x + G * np.sin(VEHICLE.pitch_gradient * f_x)
    out = np.zeros_like(a_x)
    _pitch_compensated(a_x, VEHICLE.pitch_gradient, out)
    np.testing.assert_allclose(out, f_x, atol=1e-3)
    _pitch_compensated(a_x, 0.0, out)                     # no pitch gradient: a_x unchanged
    np.testing.assert_array_equal(out, a_x)


def _residual_args(state, fx, fy, fz, omega, vx, ax=0.0):
    """Arguments of fused._wheel_residual for one vehicle driving straight (r = v_y = 0, no
    steer) with the given per-wheel forces, loads and wheel speeds; the gains of the file.
    ``state`` = (eps, used, unused), arrays (1,) the kernel writes."""
    from estimator.variants.fused import GATE_GROWTH

    gains = load_observer_config(vehicle=VEHICLE, mode="fused").mode_gains
    col = lambda a: np.asarray(a, dtype=float).reshape(4, 1).copy()  # noqa: E731
    one = lambda x: np.array([float(x)])  # noqa: E731
    eps, used, unused = state
    omega = col(omega)
    return [eps, used, unused, np.zeros((4, 1)), col(fz), omega.copy(), np.zeros((4, 1)),
            col(fx), col(fy), omega, one(vx), one(0.0), one(0.0), one(ax), np.ones((4, 1)),
            np.zeros((4, 1)), np.zeros(4), np.zeros(4), 1.0 / VEHICLE.long_stiffness,
            VEHICLE.effective_radius, 0.01, 1.0 / gains.mu_ref, gains.slip_tol,
            gains.gate_ratio, gains.gate_speed, gains.gate_accel, GATE_GROWTH]


def test_a_coasting_wheel_near_the_limit_measures_v_x():
    """Addition 1's slip-model gate: at 20 m/s, a wheel at friction use 0.8 that coasts
    (F_x 220 N: the linear slip speed 0.055 m/s, Dugoff's f = 0.64 misses 0.031 m/s) is used; the
    same use with F_x 2000 N (misses 0.28 m/s) is not, nor a wheel at use 1 (sliding); a wheel
    at use 0.3 is.  The friction-use gate of before (use < 0.6) kept only the last."""
    from estimator.variants.fused import _wheel_residual

    vx, fz = 20.0, 4000.0
    fx = np.array([220.0, 2000.0, 0.0, 500.0])
    use = np.array([0.8, 0.8, 1.0, 0.3])
    fy = np.sqrt((use * fz) ** 2 - fx ** 2)
    # each wheel turns at the speed its linear slip correction maps to v_x exactly
    omega = vx / (VEHICLE.effective_radius * (1.0 - fx / VEHICLE.long_stiffness))
    state = (np.zeros(1), np.zeros(1), np.zeros(1))
    args = _residual_args(state, fx, fy, np.full(4, fz), omega, vx)
    _wheel_residual(*args)
    eps, used, _ = state
    assert used[0] == 2.0
    np.testing.assert_allclose(args[3][:, 0], 0.0, atol=1e-9)    # residuals
    assert eps[0] == pytest.approx(0.0, abs=1e-9)


def test_the_gate_widens_to_two_rolling_wheels_beside_two_locked_ones():
    """Addition 1's widening: after a split-mu stop v_x_hat is 1.5 m/s below the two rolling
    (left) wheels, outside the residual gate, and the right wheels are locked.  The two rolling
    wheels agree, so the gate widens (GATE_GROWTH 2 m/s per s) until they are caught; then the
    widening shrinks step by step (a reset to zero would close the gate again on the next
    step), and while it is widened the grade does not learn (addition 15)."""
    from estimator.variants.fused import GATE_GROWTH, _wheel_residual

    vx = 12.0
    radius = VEHICLE.effective_radius
    omega = np.array([(vx + 1.5) / radius, 0.0, (vx + 1.5) / radius, 0.0])
    state = (np.zeros(1), np.zeros(1), np.zeros(1))
    args = _residual_args(state, np.zeros(4), np.zeros(4), np.full(4, 4000.0), omega, vx,
                          ax=-1.0)             # locked wheels: R domega/dt = 0 within 2 of a_x
    eps, used, unused = state
    gate = 0.35 + 0.02 * vx
    steps = 0
    while used[0] == 0.0:
        _wheel_residual(*args)
        steps += 1
        assert steps < 100
    assert used[0] == 2.0 and eps[0] == pytest.approx(1.5)
    assert steps * 0.01 * GATE_GROWTH == pytest.approx(1.5 - gate, abs=0.05)   # +1 step
    widened = unused[0]
    args[10][0] += 0.5                         # v_x converges towards the caught wheels
    _wheel_residual(*args)
    assert used[0] == 2.0
    assert 0.0 < unused[0] < widened           # shrinking, not reset


def _corrections_args(vx, used, unused, settle, eps, sin_grade):
    """Arguments of fused._corrections for one vehicle driving straight at vx on fresh inputs."""
    gains = load_observer_config(vehicle=VEHICLE, mode="fused").mode_gains
    one = lambda x: np.array([float(x)])  # noqa: E731
    zeros4 = np.zeros((4, 1))
    omega = np.full((4, 1), vx / VEHICLE.effective_radius)
    true = np.ones(1, dtype=bool)
    return [one(vx), one(0.0), sin_grade, one(0.0), one(0.0), one(0.0),
            np.zeros(1, dtype=bool), np.zeros(1, dtype=bool), one(0.0), one(eps), one(0.0),
            one(0.0), one(0.0), omega, one(0.0), one(0.0), one(0.0), one(0.0), zeros4, true,
            true, true, true, 0.01, gains.k_v, gains.k_grade / G, gains.k_rate / G, one(0.0),
            one(used), gains.k_bank / G, VEHICLE.l_rear, 0.01 / gains.rest_time,
            VEHICLE.drag_coefficient, VEHICLE.mass, gains.use_start,
            1.0 / (gains.use_full - gains.use_start), 0.01 / gains.bank_hold, one(0.0),
            one(unused), settle]


@pytest.mark.parametrize(("case", "vx", "used", "unused", "settle", "learns"), [
    ("two wheels, settled", 20.0, 2.0, 0.0, 0.5, True),
    ("one wheel", 20.0, 1.0, 0.0, 0.5, False),
    ("two wheels, just back", 20.0, 2.0, 0.0, 0.0, False),
    ("gate widened", 20.0, 2.0, 0.3, 0.5, False),
    ("below V_GRADE", 0.8, 4.0, 0.0, 0.5, False),
])
def test_when_the_wheels_teach_the_grade(case, vx, used, unused, settle, learns):
    """Addition 15: a residual of 0.1 m/s always corrects v_x (k_v eps dt), but moves the grade
    only from two or more wheels used for SETTLE_TIME, outside a widened gate, above V_GRADE."""
    from estimator.variants.fused import _corrections

    sin_grade, settle_state = np.array([0.02]), np.array([settle])
    args = _corrections_args(vx, used, unused, settle_state, 0.1, sin_grade)
    gains = load_observer_config(vehicle=VEHICLE, mode="fused").mode_gains
    _corrections(*args)
    vx_new = args[0][0]
    assert vx_new == pytest.approx(vx + (0.1 * gains.k_v - G * 0.02) * 0.01)
    if learns:
        assert sin_grade[0] < 0.02
    else:
        assert sin_grade[0] == 0.02


def test_the_grade_is_followed_through_the_friction_limit():
    """paper_sudden_steer's limit cornering (6-8.5 s): the outer wheels coast at friction use
    0.8-0.9 and pass the slip-model gate, so the grade follows the road's from 3.1 to 0.9 deg
    (RMS error 0.64 deg; 1.49 deg with the friction-use gate of before, which held it)."""
    from estimator.bench.accuracy import evaluate
    from estimator.config import load_service_config

    _, t, truth, est = evaluate("paper_sudden_steer", ("fused",), load_service_config(), 0, 9.0)
    limit = (t > 6.0) & (t < 8.5)
    err = np.degrees(est["fused"]["grade"][limit] - truth["grade"][limit])
    assert np.sqrt(np.mean(err ** 2)) < 0.9


def test_the_stop_does_not_pull_the_grade():
    """braking_downhill stops at 6 s on its 6 % slope: the locked wheels' stop transient no
    longer teaches the grade (addition 15, V_GRADE), so from 5.5 s on the grade stays within
    0.9 deg (the body's pitch rebound, through the standstill relaxation) and 0.25 deg RMS;
    before, 1.76 deg and 0.50 deg RMS."""
    from estimator.bench.accuracy import evaluate
    from estimator.config import load_service_config

    _, t, truth, est = evaluate("braking_downhill", ("fused",), load_service_config(), 0, 10.0)
    after = t > 5.5
    err = np.degrees(est["fused"]["grade"][after] - truth["grade"][after])
    assert np.max(np.abs(err)) < 0.9
    assert np.sqrt(np.mean(err ** 2)) < 0.25


def test_grade_found_before_a_lock_survives_it():
    """braking_downhill brakes at 1 s on a 6 % slope and locks the wheels: from then on v_x is
    a_x integrated with the grade found in the first second.  The boost (5x for 1 s) finds it,
    the rollback (addition 10) undoes the pull of the slip onset: while the wheels are locked
    the grade is within 0.1 deg and v_x within 0.05 m/s (without the rollback: 0.24 deg)."""
    from estimator.bench.accuracy import evaluate
    from estimator.config import load_service_config

    _, t, truth, est = evaluate("braking_downhill", ("fused",), load_service_config(), 0, 3.0)
    locked = (t > 1.5) & (t < 3.0)
    grade_err = np.degrees(est["fused"]["grade"][locked] - truth["grade"][locked])
    assert np.max(np.abs(grade_err)) < 0.1
    assert np.max(np.abs(est["fused"]["vx"][locked] - truth["vx"][locked])) < 0.05


def test_at_the_friction_limit_v_y_follows_the_kinematics():
    """paper_sudden_steer runs into the friction limit at 5.5 s (mu 0.9).  There eq. (12)'s
    front/rear split is wrong (front too high, rear too low) and the lateral loop settled at too
    small a slip angle, whose force error the bank loop then took for bank (v_y error up to
    0.95 m/s and bank 4.8 deg off before addition 12).  With the lateral feedback faded out and
    the bank held, over 5.5-7 s: v_y within 0.35 m/s (measured 0.25), bank within 2 deg
    (measured 1.5: the road's bank changes by 1.4 deg while it is held)."""
    from estimator.bench.accuracy import evaluate
    from estimator.config import load_service_config

    _, t, truth, est = evaluate("paper_sudden_steer", ("fused",), load_service_config(), 0, 7.0)
    limit = (t >= 5.5) & (t <= 7.0)
    assert np.max(np.abs(est["fused"]["vy"][limit] - truth["vy"][limit])) < 0.35
    bank_err = np.degrees(est["fused"]["bank"][limit] - truth["bank"][limit])
    assert np.max(np.abs(bank_err)) < 2.0


def test_limit_weight_fades_the_lateral_feedback_out():
    """Addition 12 on its own: below use_start v_y keeps eq. (16)'s sliding term and the bank
    loop integrates; at use_full and for bank_hold s after, v_y is the kinematics alone and the
    bank is held."""
    est = Estimator(VEHICLE, load_observer_config(vehicle=VEHICLE, mode="fused"), 1)
    variant = est._variant
    g = variant.g
    speed = 20.0
    est.inputs.wheel_speed[:] = speed / VEHICLE.effective_radius
    est.inputs.ay[:] = 2.0                   # lateral specific force without any slip angle
    for _ in range(50):
        est.step()
    assert abs(variant.velocity.sliding_rows[1, 0]) > 0.1    # the loop pulls v_y
    bank_before = float(variant.sin_bank[0])
    assert bank_before != 0.0
    # claim a friction use beyond use_full through the bound's mu: the same inputs, mu_max tiny
    variant.g = dataclasses.replace(g, mu_max=0.01)
    vy = float(variant.velocity.vy[0])
    u_y = float(variant.velocity.sliding_rows[1, 0])
    est.step()
    assert variant._limit[0] > g.use_full
    assert float(variant.sin_bank[0]) == pytest.approx(bank_before, abs=1e-12)
    # v_y moved by the kinematics only: dt (a_y - g sin(phi) - r v_x - g sin(bank)), r = 0
    phi = float(variant.roll.phi[0])
    expect = vy + est.dt * (2.0 - G * np.sin(phi) - G * bank_before)
    assert float(variant.velocity.vy[0]) == pytest.approx(expect, abs=1e-9)
    assert u_y != 0.0
    # back below use_start: the hold falls linearly over bank_hold s, the bank loop's weight
    # is 1 - hold, so the bank comes back slowly and then integrates fully again
    variant.g = g
    est.step()
    assert variant._hold[0] == pytest.approx(1.0 - est.dt / g.bank_hold)
    step_near = abs(float(variant.sin_bank[0]) - bank_before)
    for _ in range(int(g.bank_hold / est.dt)):
        est.step()
    assert variant._hold[0] == 0.0
    before = float(variant.sin_bank[0])
    est.step()
    assert abs(float(variant.sin_bank[0]) - before) > 10 * step_near


def test_axle_forces_at_the_limit_follow_the_specific_force_and_yaw_moment():
    """Addition 13: over paper_sudden_steer's limit cornering (6-8 s) each axle's F_y output is
    within 300 N RMS of the plant's (measured 129 N front, 126 N rear; eq. (12) alone, bounded:
    1050 and 1074 N)."""
    from estimator.bench.accuracy import evaluate
    from estimator.config import load_service_config

    _, t, truth, est = evaluate("paper_sudden_steer", ("fused",), load_service_config(), 0, 8.0)
    limit = (t >= 6.0) & (t <= 8.0)
    for axle in (slice(0, 2), slice(2, 4)):
        err = est["fused"]["fy"][limit][:, axle].sum(1) - truth["fy"][limit][:, axle].sum(1)
        assert np.sqrt(np.mean(err ** 2)) < 300.0


def test_a_coasting_tire_past_the_linear_range_gets_the_dugoff_force():
    """Addition 0: eq. (12) with the held Dugoff factor of a coasting wheel is the linear tire;
    the bound replaces it by eqs. (4)-(5) at mu_max wherever that is smaller (5 deg of front
    steer at 20 m/s: the linear tire claims C_alpha tan(alpha) > mu_max F_z)."""
    from estimator.model.dugoff import dugoff_g

    est = Estimator(VEHICLE, load_observer_config(vehicle=VEHICLE, mode="fused"), 1)
    variant, mu_max = est._variant, est.config.gains["fused"].mu_max
    speed = 20.0
    est.inputs.wheel_speed[:] = speed / VEHICLE.effective_radius
    est.step()                                 # v_x from the wheels
    est.inputs.steering_wheel_angle[:] = np.radians(5.0) * VEHICLE.steering_ratio
    est.step()
    for i in range(4):
        tan_a, sigma, fz = (float(a[i, 0]) for a in (variant._tan_alpha, variant._sigma,
                                                      variant._fz))
        c_a = VEHICLE.cornering_stiffness[i]
        dugoff = abs(c_a * tan_a * dugoff_g(sigma, tan_a, fz, mu_max,
                                            VEHICLE.long_stiffness[i], c_a))
        assert abs(variant.lateral.force[i, 0]) <= dugoff + 1e-9
        if i < 2:                              # the steered tires: the bound is what acts
            assert abs(c_a * tan_a) > mu_max * fz
            assert abs(variant.lateral.force[i, 0]) == pytest.approx(dugoff, rel=1e-9)


def test_bank_rate_comes_from_the_roll_gyro():
    """Addition 14: driving straight at 20 m/s onto a road whose bank grows at 1 deg/s for 3 s,
    with the sensors that road gives (a_y = g sin(bank); the roll gyro reads the bank rate plus
    the suspension's roll rate under that a_y), the bank is within 0.15 deg of the road's at the
    end of the ramp and 1 s later.  Through the lateral loop alone (k_bank 0.5 1/s) the lag would
    be rate/k_bank = 2 deg."""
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


def test_a_turn_on_a_grade_is_not_taken_for_a_bank_rate():
    """Addition 14 against sim/sensors.py: turning at r on a road of grade theta (the road turns
    about the vertical), the roll gyro reads r tan(theta)/cos(bank) with no bank change; with
    the grade known, the bank rate left is 0 (and r tan(theta) without the correction)."""
    from estimator.variants.fused import _bank_rate

    grade, bank, r, ay = np.arctan(0.05), np.radians(2.0), 0.3, 4.0
    gain = VEHICLE.sprung_mass * VEHICLE.roll_arm / VEHICLE.roll_stiffness
    phi_m, rate_m, out = np.array([gain * ay]), np.zeros(1), np.zeros(1)
    gyro = np.array([r * np.tan(grade) / np.cos(bank)])
    args = (VEHICLE.roll_damping / VEHICLE.roll_inertia,
            VEHICLE.roll_stiffness / VEHICLE.roll_inertia,
            VEHICLE.sprung_mass * VEHICLE.roll_arm / VEHICLE.roll_inertia, 0.01)
    for _ in range(100):
        _bank_rate(phi_m, rate_m, out, gyro, np.array([ay]), np.array([r]),
                   np.array([np.sin(grade)]), np.array([np.sin(bank)]), *args)
        assert abs(out[0]) < 1e-9
    _bank_rate(phi_m, rate_m, out, gyro, np.array([ay]), np.array([r]), np.zeros(1),
               np.zeros(1), *args)
    assert out[0] == pytest.approx(gyro[0], rel=1e-6)
