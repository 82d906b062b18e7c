"""Velocity observer, eqs. (16)-(19), on consistent synthetic data (full paper chain)."""

import math

import numpy as np
import pytest

from estimator.conventions import G
from estimator.facade import Estimator
from estimator.model.dugoff import dugoff_forces
from estimator.model.forces import body_forces, force_matrix, total_forces
from estimator.model.loads import normal_load_coefficients, normal_loads
from estimator.model.slips import slips, wheel_velocities
from estimator.observer_config import load_observer_config
from estimator.observers.velocity import VelocityObserver
from estimator.vehicle_config import load_vehicle

P = load_vehicle()
CONFIG = load_observer_config(vehicle=P, mode="paper")
GAINS = CONFIG.gains["paper"].velocity


def _plant(t_end, swa, torque, v0, mu=1.0, dt_out=0.01, sub=10):
    """Consistent data: body v_x, v_y, r (eqs. (1)-(3), flat road), roll (eq. (13)), four
    wheels (eq. (7)), Dugoff tires (eqs. (4)-(6)); Euler with ``sub`` substeps per sample.
    Accelerometer = specific force: a_x = F_x/m, a_y = F_y/m + g sin(phi).  Wheel-major
    arrays (4, 1) for the one vehicle, as the model functions take them."""
    dt = dt_out / sub
    z = lambda: np.zeros((4, 1))  # noqa: E731
    col = lambda a: np.asarray(a, float).reshape(4, 1)  # noqa: E731
    c0, c_ax, c_ay = normal_load_coefficients(P)
    coef = (c0, c_ax, c_ay)
    xw, yw, cs, ca = P.wheel_x, P.wheel_y, col(P.long_stiffness), col(P.cornering_stiffness)
    w = force_matrix(xw, yw)
    vx, vy, r, phi, rate, ax, ay = v0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    omega = np.full((4, 1), v0 / P.effective_radius)
    cos_d, sin_d = np.ones((4, 1)), z()
    vwx, vwy, sig, ta, den, fx, fy, fz = (z() for _ in range(8))
    body, tot = np.zeros((8, 1)), np.zeros((3, 1))
    rows = []
    for k in range(int(round(t_end / dt))):
        d = swa(k * dt) / P.steering_ratio
        cos_d[:2], sin_d[:2] = math.cos(d), math.sin(d)
        wheel_velocities(np.array([vx]), np.array([vy]), np.array([r]), xw, yw,
                         cos_d, sin_d, vwx, vwy)
        slips(omega, vwx, vwy, P.effective_radius, 0.1, sig, ta, den)
        normal_loads(coef, np.array([ax]), np.array([ay]), fz)
        dugoff_forces(sig, ta, fz, mu, cs, ca, fx, fy)
        body_forces(fx, fy, cos_d, sin_d, body)
        total_forces(body, w, np.array([vx]), P.drag_coefficient, tot)
        f_x, f_y, m_z = tot[:, 0]
        ax, ay = f_x / P.mass, f_y / P.mass + G * math.sin(phi)
        if k % sub == 0:
            rows.append((vx, vy, r, phi, rate, ax, ay, swa(k * dt), *omega[:, 0]))
        acc = (-P.roll_damping * rate - P.roll_stiffness * phi
               + P.sprung_mass * P.roll_arm * ay) / P.roll_inertia
        vx, vy, r = vx + dt * (r * vy + ax), vy + dt * (ay - r * vx - G * math.sin(phi)), \
            r + dt * m_z / P.yaw_inertia
        phi, rate = phi + dt * rate, rate + dt * acc
        omega = omega + dt * (torque - P.effective_radius * fx) / P.wheel_inertia
    return np.array(rows)


def _feed(est, row, torque):
    i = est.inputs
    i.ax[0], i.ay[0], i.yaw_rate[0], i.roll_rate[0], i.steering_wheel_angle[0] = row[[5, 6, 2, 4,
                                                                                      7]]
    i.wheel_speed[0] = row[8:12]
    i.motor_torque[0] = torque
    est.step()


@pytest.mark.parametrize("dt", [0.01, 0.001])
def test_converges_from_2_ms_vx_and_half_ms_vy_errors_while_cornering(dt):
    """Steady left turn (45 deg steering wheel, ~15 m/s, r ~ 0.26 rad/s, a_y ~ 4 m/s^2, linear
    tire range); the estimate starts 2 m/s high in v_x and 0.5 m/s high in v_y.  At 100 Hz and
    at 1 kHz (same gains, checked at that dt)."""
    torque = 30.0
    config = CONFIG if dt == CONFIG.dt else load_observer_config(vehicle=P, mode="paper", dt=dt)
    data = _plant(25.0, lambda t: math.radians(45) * min(t / 2.0, 1.0), torque, v0=14.0,
                  dt_out=dt, sub=max(1, int(round(dt / 0.001))))   # plant step 1 ms
    est = Estimator(P, config, 1)
    err = []
    for k, row in enumerate(data):
        _feed(est, row, torque)
        if k == 0:
            est.variant.velocity.state[0, :2] += (2.0, 0.5)
        err.append((est.outputs.vx[0] - row[0], est.outputs.vy[0] - row[1]))
    err = np.abs(np.array(err))
    assert err[int(round(1.0 / dt)), 0] > 1.5      # still far off after 1 s ...
    late = err[int(round(20.0 / dt)):]             # ... converged after 20 s
    assert late[:, 0].max() < 0.05
    assert late[:, 1].max() < 0.03
    assert data[-1, 2] > 0.2 and data[-1, 6] > 3.5  # it was a real turn


def test_true_state_is_a_fixed_point_with_exact_forces_erratum_sign():
    """With exact forces the residuals vanish, so the observer must reproduce the true
    kinematics: v_y' = a_y - r v_x - g sin(phi) (minus: the erratum fix, notes/conventions)."""
    dt = 0.01
    obs = VelocityObserver(P, GAINS, 1, dt)
    vx, vy, r, phi = 18.0, -0.3, 0.25, 0.04
    fx_m, fy_m, mz_j = -0.2, 4.4, 0.1               # F_x/m, F_y/m, M_z/J_z
    ax, ay = fx_m, fy_m + G * math.sin(phi)         # accelerometer: specific force
    obs.state[0] = (vx, vy, r)
    obs.step(np.array([ax]), np.array([ay]), np.array([r]), np.array([phi]),
             np.array([[fx_m], [fy_m], [mz_j]]))
    np.testing.assert_allclose(obs.sliding[0], 0.0, atol=1e-15)
    np.testing.assert_allclose(obs.state[0], (vx + dt * (r * vy + ax),
                                              vy + dt * (ay - r * vx - G * math.sin(phi)),
                                              r + dt * mz_j), rtol=1e-14)


def _steady_grade_inputs(est, speed, grade):
    """Constant speed up a grade, straight: tires push drag + m g sin(grade); the wheels turn
    at the Dugoff slip of that force (linear range), torque balances it (eq. (7))."""
    fx = (P.drag_coefficient * speed**2 + P.mass * G * math.sin(grade)) / 4
    sigma = fx / (P.long_stiffness - fx)            # F_x = C sigma / (1 + sigma), f = 1
    i = est.inputs
    i.wheel_speed[0] = speed * (1 + sigma) / P.effective_radius
    i.motor_torque[0] = fx * P.effective_radius
    i.ax[0] = G * math.sin(grade)                   # specific force of v_x' = 0 on the grade
    return sigma


def _equilibrium_error(slope_accel):
    """e_x solving e (l_x + rho_x/(|e| + eta_x)) = g sin(grade) (bisection)."""
    lo, hi = 0.0, slope_accel / GAINS.l_x
    for _ in range(100):
        mid = (lo + hi) / 2
        if mid * (GAINS.l_x + GAINS.rho_x / (mid + GAINS.eta_x)) < slope_accel:
            lo = mid
        else:
            hi = mid
    return lo


def test_straight_on_a_3_percent_grade_vx_drifts_to_the_predicted_equilibrium():
    """Grade is not in a_x - F_x/m (notes): at the true speed e_x = 0 and v_x_hat' = a_x =
    g sin(grade), so v_x starts to drift at that rate; the only feedback is the drag term, so it
    settles where C_x (v_hat^2 - v^2)/m = e_x with e_x (l_x + rho_x/(|e_x| + eta_x)) =
    g sin(grade).  The sliding term then equals -g sin(grade): the grade estimate is right,
    v_x is not (docs/estimator.md has the figures)."""
    speed, grade = 20.0, math.atan(0.03)
    est = Estimator(P, CONFIG, 1)
    _steady_grade_inputs(est, speed, grade)
    est.step()
    v0 = est.outputs.vx[0]
    for _ in range(int(1.0 / CONFIG.dt)):
        est.step()
    assert est.outputs.vx[0] - v0 == pytest.approx(G * math.sin(grade), rel=0.05)
    for _ in range(int(299.0 / CONFIG.dt)):      # 4.5 drag time constants (~67 s)
        est.step()
    e_x = _equilibrium_error(G * math.sin(grade))
    predicted = math.sqrt(speed**2 + e_x * P.mass / P.drag_coefficient) - speed
    error = est.outputs.vx[0] - speed
    assert predicted > 5.0
    assert error == pytest.approx(predicted, rel=0.02)
    assert est.outputs.grade[0] == pytest.approx(grade, abs=math.radians(0.02))


def test_standing_still_on_a_bank_estimates_no_lateral_velocity_and_the_bank():
    """At rest on a road banked 5 % left-up: a_y = g sin(bank + phi), phi the static roll of
    eq. (13); tires hold the car with zero slip."""
    bank = math.atan(0.05)
    k = P.roll_stiffness
    phi = 0.0
    for _ in range(50):                             # K phi = m_s h_roll g sin(bank + phi)
        phi = P.sprung_mass * P.roll_arm * G * math.sin(bank + phi) / k
    est = Estimator(P, CONFIG, 1)
    est.inputs.ay[0] = G * math.sin(bank + phi)
    for _ in range(int(20.0 / CONFIG.dt)):
        est.step()
    assert abs(est.outputs.vy[0]) < 0.02
    assert abs(est.outputs.vx[0]) < 1e-9
    assert est.outputs.roll[0] == pytest.approx(phi, rel=1e-3)
    assert est.outputs.bank[0] == pytest.approx(bank, abs=math.radians(0.05))
