"""``ekf`` mode: extended Kalman filter with random-walk tire forces (the paper's ref. [6]).

A baseline on the same sensors as the paper's observer.  State (k = 17 per vehicle):

    x = [v_x, v_y, r, omega_1..4, F_x1..4, F_yF, F_yR, theta_r, phi_r, phi, dphi/dt]

(F_yF, F_yR: lateral force per axle in the wheel frames, split equally left/right for the outputs;
theta_r, phi_r: road grade and bank; phi: roll angle.)

Process (explicit Euler of step dt; forces and road angles are random walks):
    dv_x/dt = r*v_y + a_x - g*sin(theta_r)                         eq. (1), line 1
    dv_y/dt = a_y - r*v_x - g*sin(phi) - g*sin(phi_r)              eq. (1), line 2, ISO roll sign
                                                                    (estimator.conventions)
    dr/dt   = M_z(F_x, F_y, delta)/J_z                             eqs. (1)-(2)
    domega_i/dt = (T_i - R_eff*F_xi)/J_R                           eq. (7)
    dphi/dt = phi_dot; dphi_dot/dt = (-C_roll*phi_dot - K_roll*phi + m_s*h_roll*a_y)/J_x  eq. (13)
Standstill (all |omega| < OMEGA_STOP, |v_x| < V_STOP, |a_x| < A_STOP): v_x = v_y = 0 is
measured (zero-velocity update).
A braked wheel turning slower than OMEGA_BRAKE is locked: the static brake torque is unknown, so
its eq. (7) neither predicts nor corrects (its omega state is set to the sensor's).
Measurements (processed one scalar at a time; with diagonal R this equals the joint update, and
it needs no matrix inverse, only a division by the scalar innovation variance):
    omega_i (wheel speed sensors; through eq. (7) they observe F_xi), yaw rate r, roll rate,
    a_x = (sum F_xi cos d_i - F_yi sin d_i - C_x v_x|v_x|)/m            eq. (3), notes item 5
    a_y = (sum F_xi sin d_i + F_yi cos d_i)/m + g*sin(phi)              eq. (3), specific force
and pseudo-measurements of zero that tie the random-walk forces to the velocities (without them
v_x and v_y are unobservable, as the notes explain for eq. (16)); each is in m/s:
    slip:    R*omega_i - v_wx,i - |v_wx,i|*F_xi/C_sigma,i = 0   (eq. (4) linear: sigma = F_x/C_s)
             std = slip_std + slip_rel*|v_wx,i|*|F_xi|/C_sigma,i
    lateral: |v_x|_g*F_yF/(2 C_alpha,F) - delta*|v_x|_g + v_y + l_F*r = 0,
             |v_x|_g*F_yR/(2 C_alpha,R) + v_y - l_R*r = 0       (eq. (4) linearised, multiplied by
             the guarded speed |v_x|_g = max(|v_x|, V_MIN) so it stays well-posed at standstill)
             std = lat_std + lat_rel*|F_y|/(2 C_alpha)*|v_x|_g
Layout (allocation-free at any n): covariance, Jacobian and scratch (n, k, k) for batched matmul
with ``out=``; per-wheel work on (4, n) rows (``x.T`` views and wheel-major scratch); the
per-vehicle scalings of an update (gain = PHt/S, gain*innovation, the rank-1 term) are batched
matmuls of (n, k, 1) and (n, 1, 1) views, so that no numpy call needs an iterator buffer.
A pseudo-measurement is skipped for the step where its innovation exceeds ``gate`` standard
deviations, the tire's friction use |F|/(mu_max F_z) (F_z from eq. (6)) exceeds ``util_max``,
or (slip only) the slip measured against the current estimate exceeds ``slip_max``
(tire saturation, wheel spin or lock: the linear model is wrong there), so the filter integrates
a_x through high slip.  Grade and bank are bounded to +-MAX_ROAD.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from estimator.conventions import IS_FRONT, G
from estimator.model.loads import normal_load_coefficients, normal_loads
from estimator.observers.velocity import sideslip
from estimator.observers.wheel_force import wheel_torque
from estimator.params import VehicleParams
from estimator.yamlfile import Section

V_MIN = 0.5
"""Low-speed guard, m/s (lateral pseudo-measurement and beta)."""
OMEGA_BRAKE = 1.0
"""omega_b of the smoothed brake-torque sign (observers.wheel_force.wheel_torque), rad/s."""

VX, VY, R = 0, 1, 2
W = 3          # omega_1..4 at 3..6
FX = 7         # F_x1..4 at 7..10
FYF, FYR = 11, 12
GRADE, BANK, PHI, PHID = 13, 14, 15, 16
K = 17
OMEGA_STOP = 1.0
"""All four |omega| below this (rad/s, 0.3 m/s at the rim; above the sensor noise at rest) ..."""
V_STOP = 1.0
"""... and |v_x| estimated below this, m/s (four locked wheels at speed are a slide) ..."""
A_STOP = 2.0
"""... and |a_x| below this, m/s^2 (a locked slide decelerates at mu g): the car is at rest."""
STAND_STD = 0.02
"""m/s, std of the zero-velocity measurement at standstill."""
MAX_ROAD = 0.35
"""Bound of the grade and bank states, rad (20 deg; roads are steeper nowhere)."""


@dataclass(frozen=True)
class Gains:
    """Noise densities of the ``ekf`` mode (section ``ekf:`` of config/observer.yaml)."""

    q_accel: float       # m/s^(3/2), process noise of v_x, v_y (accelerometer noise density)
    q_yaw: float         # rad/s^2, process noise of r
    q_omega: float       # rad/s^2, process noise of the wheel speeds
    q_fx: float          # N/sqrt(s), random walk of each F_x
    q_fy: float          # N/sqrt(s), random walk of each axle's F_y
    q_road: float        # rad/sqrt(s), random walk of grade and bank
    q_roll: float        # rad/s^2, process noise of the roll acceleration
    r_omega: float       # rad/s, wheel-speed measurement noise
    r_accel: float       # m/s^2, accelerometer (force balance) measurement noise
    r_yaw: float         # rad/s, yaw-rate gyro noise
    r_roll_rate: float   # rad/s, roll-rate gyro noise
    slip_std: float      # m/s, base std of the slip pseudo-measurement
    slip_rel: float      # -, relative error of the linear slip model
    lat_std: float       # m/s, base std of the lateral pseudo-measurement
    lat_rel: float       # -, relative error of the linear cornering model
    gate: float          # -, innovation gate of the pseudo-measurements, standard deviations
    util_max: float      # -, friction use above which a pseudo-measurement is skipped
    slip_max: float      # -, measured slip above which the slip pseudo-measurement is skipped
    mu_max: float        # -, friction coefficient of the friction use


def parse_gains(section: Section, vehicle: VehicleParams, dt: float) -> Gains:
    """Read the ``ekf:`` section and check that the Euler prediction is stable at ``dt``."""
    names = Gains.__dataclass_fields__
    g = Gains(**{name: section.positive(name) for name in names})
    if g.util_max > 1.0:
        raise section.error("util_max", f"must be <= 1 (a friction use), got {g.util_max:g}")
    section.done()
    # The only stable mode of the process model is the roll oscillator of eq. (13); its explicit
    # Euler step must have spectral radius < 1 (the other modes are integrators).
    a = np.array([[0.0, 1.0],
                  [-vehicle.roll_stiffness / vehicle.roll_inertia,
                   -vehicle.roll_damping / vehicle.roll_inertia]])
    rho = max(abs(np.linalg.eigvals(np.eye(2) + dt * a)))
    if rho >= 1.0:
        raise section.error("q_roll", f"dt = {dt:g} s is too long for the roll model of eq. (13): "
                            f"Euler spectral radius {rho:.3f} >= 1")
    return g


class Variant:
    """EKF for a batch of ``n`` vehicles; all Jacobians and covariances are (n, k, k) arrays."""

    def __init__(self, vehicle: VehicleParams, gains: Gains, n: int, dt: float, inputs,
                 outputs) -> None:
        self.p, self.g, self.n, self.dt = vehicle, gains, n, dt
        self.inp, self.out = inputs, outputs
        p = vehicle
        self.xw = p.wheel_x.astype(float).reshape(4, 1)
        self.yw = p.wheel_y.astype(float).reshape(4, 1)
        self.steer_gain = (IS_FRONT.astype(float) / p.steering_ratio).reshape(4, 1)
        self.brake_gain = p.brake_gain.astype(float).reshape(4)
        self.inv_cs = 1.0 / p.long_stiffness.astype(float)             # (4,), per wheel i
        self.inv_caf = 1.0 / (2.0 * p.cornering_stiffness[0])
        self.inv_car = 1.0 / (2.0 * p.cornering_stiffness[2])
        self.x = np.zeros((n, K))
        self.P = np.zeros((n, K, K))
        self.F = np.zeros((n, K, K))
        self.FP = np.zeros((n, K, K))
        self.outer = np.zeros((n, K, K))
        self.Q = np.zeros(K)
        dt_ = dt
        self.Q[[VX, VY]] = gains.q_accel ** 2 * dt_
        self.Q[R] = gains.q_yaw ** 2 * dt_
        self.Q[W:W + 4] = gains.q_omega ** 2 * dt_
        self.Q[FX:FX + 4] = gains.q_fx ** 2 * dt_
        self.Q[[FYF, FYR]] = gains.q_fy ** 2 * dt_
        self.Q[[GRADE, BANK]] = gains.q_road ** 2 * dt_
        self.Q[PHID] = gains.q_roll ** 2 * dt_
        self.Q[PHI] = (gains.q_roll * dt_) ** 2 * dt_
        self.Qd = np.zeros((n, K, K))             # full (n, k, k): no broadcasting in step
        self.Qd[:, np.arange(K), np.arange(K)] = self.Q
        self.FT = np.zeros((n, K, K))
        # scratch, all (n,), (n, 4), (n, k) or (n, k, 1)
        self.xdot = np.zeros((n, K))
        self.h = np.zeros((n, K))
        self.PHt = np.zeros((n, K))
        self.gain = np.zeros((n, K))
        self.hk = np.zeros((n, K))
        self.e = np.zeros(n)
        self.var = np.zeros(n)
        self.S = np.zeros(n)
        self.a = np.zeros(n)
        self.b = np.zeros(n)
        self.ok = np.zeros(n, dtype=bool)
        self.use = np.zeros(n, dtype=bool)
        self.stand = np.zeros(n, dtype=bool)
        self.locked = np.zeros((4, n), dtype=bool)
        self.unlocked = np.zeros((4, n), dtype=bool)
        self.fz = np.zeros((4, n))
        self.util = np.zeros((4, n))
        self._loads = normal_load_coefficients(vehicle)
        self.okf = np.zeros(n)
        self.delta = np.zeros((4, n))
        self.cd = np.zeros((4, n))
        self.sd = np.zeros((4, n))
        self.fy4 = np.zeros((4, n))
        self.dmz_fx = np.zeros((4, n))
        self.dmz_fy = np.zeros((4, n))
        self.vwx = np.zeros((4, n))
        self.w4 = np.zeros((4, n))
        self.w4b = np.zeros((4, n))
        self.torque = np.zeros((4, n))
        self.vxg = np.zeros(n)
        self.started = np.zeros(n, dtype=bool)
        self.mask = np.zeros(n, dtype=bool)
        self.half = np.array([0.5, 0.5, 0.0, 0.0]).reshape(4, 1)
        self.halfr = np.array([0.0, 0.0, 0.5, 0.5]).reshape(4, 1)
        self.inv_s = np.zeros(n)
        # views: per-wheel rows (4, n) of the state-major transposes, matmul shapes
        self.xT, self.xdT, self.hT = self.x.T, self.xdot.T, self.h.T
        self.F_rfx = self.F[:, R, FX:FX + 4].T
        self.PHt3, self.gain3 = self.PHt[:, :, None], self.gain[:, :, None]
        self.hk3 = self.hk[:, :, None]
        self.PHt_row, self.h_row = self.PHt[:, None, :], self.h[:, None, :]
        self.S3, self.inv_s3 = self.S[:, None, None], self.inv_s[:, None, None]
        self.e3 = self.e[:, None, None]
        self.omega, self.motor, self.brake = (inputs.wheel_speed.T, inputs.motor_torque.T,
                                              inputs.brake_pressure.T)
        self.out_fx, self.out_fy = outputs.fx.T, outputs.fy.T
        self.reset()

    def reset(self) -> None:
        self.x[...] = 0.0
        self.P[...] = 0.0
        p0 = np.zeros(K)
        p0[[VX, VY, R]] = [4.0, 1.0, 0.01]
        p0[W:W + 4] = 0.01
        p0[FX:FX + 4] = 1000.0 ** 2
        p0[[FYF, FYR]] = 3000.0 ** 2
        p0[[GRADE, BANK]] = 0.05 ** 2
        p0[[PHI, PHID]] = [0.02 ** 2, 0.02 ** 2]
        self.P[:, np.arange(K), np.arange(K)] = p0
        self.started[...] = False
        p, dt = self.p, self.dt
        F = self.F
        F[...] = 0.0
        F[:, np.arange(K), np.arange(K)] = 1.0
        F[:, W + np.arange(4), FX + np.arange(4)] = -dt * p.effective_radius / p.wheel_inertia
        F[:, PHI, PHID] = dt
        F[:, PHID, PHI] = -dt * p.roll_stiffness / p.roll_inertia
        F[:, PHID, PHID] = 1.0 - dt * p.roll_damping / p.roll_inertia
        F[:, R, FYR] = -dt * p.l_rear / p.yaw_inertia

    # -- pieces --------------------------------------------------------------------------------

    def _start(self) -> None:
        """First step of a vehicle: v_x from the mean wheel speed, omega from the sensors."""
        np.logical_not(self.started, out=self.mask)
        if not self.mask.any():
            return
        np.mean(self.omega, axis=0, out=self.a)
        np.multiply(self.a, self.p.effective_radius, out=self.a)
        np.copyto(self.x[:, VX], self.a, where=self.mask)
        np.copyto(self.xT[W:W + 4], self.omega, where=self.mask)
        self.started[...] = True

    def _scalar_update(self, e: np.ndarray, var: np.ndarray, gated: bool,
                       unit: int | None = None, use: np.ndarray | None = None) -> None:
        """Kalman update with one scalar measurement per vehicle: innovation ``e`` (n,),
        variance ``var`` (n,), Jacobian row ``self.h`` (or the unit vector ``unit``).  ``gated``:
        skipped where the innovation is outside the gate or ``self.use`` is False; ``use``
        (n,) bool: skipped where False."""
        if unit is None:
            np.matmul(self.P, self.h[:, :, None], out=self.PHt3)
            np.matmul(self.h_row, self.PHt3, out=self.S3)
        else:
            np.copyto(self.PHt, self.P[:, :, unit])
            np.copyto(self.S, self.P[:, unit, unit])
        np.add(self.S, var, out=self.S)
        np.divide(1.0, self.S, out=self.inv_s)             # the gain is PHt / S, as matmuls
        if gated:
            np.multiply(e, e, out=self.a)
            np.multiply(self.S, self.g.gate ** 2, out=self.b)
            np.less_equal(self.a, self.b, out=self.ok)
            np.logical_and(self.ok, self.use, out=self.ok)
            np.copyto(self.okf, self.ok)
            np.multiply(self.inv_s, self.okf, out=self.inv_s)
        if use is not None:
            np.copyto(self.okf, use)
            np.multiply(self.inv_s, self.okf, out=self.inv_s)
        np.matmul(self.PHt3, self.inv_s3, out=self.gain3)
        np.copyto(self.e, e)
        np.matmul(self.gain3, self.e3, out=self.hk3)
        np.add(self.x, self.hk, out=self.x)
        np.matmul(self.gain3, self.PHt_row, out=self.outer)
        np.subtract(self.P, self.outer, out=self.P)

    def _predict(self) -> None:
        inp, p, dt, x, F = self.inp, self.p, self.dt, self.x, self.F
        xd = self.xdot
        vx, vy, r = x[:, VX], x[:, VY], x[:, R]
        fx = self.xT[FX:FX + 4]
        # per-wheel lateral forces from the axle states
        np.multiply(x[:, FYF], self.half, out=self.fy4)
        np.multiply(x[:, FYR], self.halfr, out=self.w4b)
        np.add(self.fy4, self.w4b, out=self.fy4)
        # dM_z/dF_x,i = x_i sin d - y_i cos d;  dM_z/dF_y,i = x_i cos d + y_i sin d   (eq. (2))
        np.multiply(self.sd, self.xw, out=self.dmz_fx)
        np.multiply(self.cd, self.yw, out=self.w4b)
        np.subtract(self.dmz_fx, self.w4b, out=self.dmz_fx)
        np.multiply(self.cd, self.xw, out=self.dmz_fy)
        np.multiply(self.sd, self.yw, out=self.w4b)
        np.add(self.dmz_fy, self.w4b, out=self.dmz_fy)
        # derivatives
        np.multiply(r, vy, out=xd[:, VX])
        np.add(xd[:, VX], inp.ax, out=xd[:, VX])
        np.sin(x[:, GRADE], out=self.a)
        np.multiply(self.a, G, out=self.a)
        np.subtract(xd[:, VX], self.a, out=xd[:, VX])
        np.multiply(r, vx, out=xd[:, VY])
        np.subtract(inp.ay, xd[:, VY], out=xd[:, VY])
        np.sin(x[:, PHI], out=self.a)
        np.sin(x[:, BANK], out=self.b)
        np.add(self.a, self.b, out=self.a)
        np.multiply(self.a, G, out=self.a)
        np.subtract(xd[:, VY], self.a, out=xd[:, VY])
        np.multiply(fx, self.dmz_fx, out=self.w4)
        np.multiply(self.fy4, self.dmz_fy, out=self.w4b)
        np.add(self.w4, self.w4b, out=self.w4)
        np.sum(self.w4, axis=0, out=xd[:, R])
        np.divide(xd[:, R], p.yaw_inertia, out=xd[:, R])
        np.multiply(fx, p.effective_radius, out=self.w4)
        np.subtract(self.torque, self.w4, out=self.w4)
        np.divide(self.w4, p.wheel_inertia, out=self.w4)
        np.copyto(self.xdT[W:W + 4], self.w4)
        np.logical_not(self.locked, out=self.unlocked)
        np.copyto(self.xdT[W:W + 4], 0.0, where=self.locked)
        np.copyto(xd[:, PHI], x[:, PHID])
        np.multiply(x[:, PHID], -p.roll_damping, out=xd[:, PHID])
        np.multiply(x[:, PHI], p.roll_stiffness, out=self.a)
        np.subtract(xd[:, PHID], self.a, out=xd[:, PHID])
        np.multiply(inp.ay, p.sprung_mass * p.roll_arm, out=self.a)
        np.add(xd[:, PHID], self.a, out=xd[:, PHID])
        np.divide(xd[:, PHID], p.roll_inertia, out=xd[:, PHID])
        # Jacobian F = I + dt*A (state-dependent entries; the constant ones are set in reset)
        np.multiply(r, dt, out=F[:, VX, VY])
        np.multiply(vy, dt, out=F[:, VX, R])
        np.cos(x[:, GRADE], out=F[:, VX, GRADE])
        np.multiply(F[:, VX, GRADE], -G * dt, out=F[:, VX, GRADE])
        np.multiply(r, -dt, out=F[:, VY, VX])
        np.multiply(vx, -dt, out=F[:, VY, R])
        np.cos(x[:, PHI], out=F[:, VY, PHI])
        np.multiply(F[:, VY, PHI], -G * dt, out=F[:, VY, PHI])
        np.cos(x[:, BANK], out=F[:, VY, BANK])
        np.multiply(F[:, VY, BANK], -G * dt, out=F[:, VY, BANK])
        np.multiply(self.dmz_fx, dt / p.yaw_inertia, out=self.F_rfx)
        np.add(self.dmz_fy[0], self.dmz_fy[1], out=F[:, R, FYF])
        np.multiply(F[:, R, FYF], 0.5 * dt / p.yaw_inertia, out=F[:, R, FYF])
        # state and covariance
        np.multiply(xd, dt, out=xd)
        np.add(x, xd, out=x)
        np.matmul(F, self.P, out=self.FP)
        np.copyto(self.FT, F.transpose(0, 2, 1))
        np.matmul(self.FP, self.FT, out=self.P)
        np.add(self.P, self.Qd, out=self.P)

    def _update(self) -> None:
        inp, p, g, x, h, e, var = self.inp, self.p, self.g, self.x, self.h, self.e, self.var
        vx, vy, r = x[:, VX], x[:, VY], x[:, R]
        # wheel speeds (eq. (7) through the process), yaw rate, roll rate
        var[...] = g.r_omega ** 2
        for i in range(4):
            np.subtract(self.omega[i], x[:, W + i], out=e)
            np.logical_not(self.locked[i], out=self.use)
            self._scalar_update(e, var, False, unit=W + i, use=self.use)
        # standstill (zero-velocity update): all wheels stopped -> v_x = v_y = 0 measured
        np.abs(self.omega, out=self.w4)
        np.max(self.w4, axis=0, out=self.a)
        np.less(self.a, OMEGA_STOP, out=self.stand)
        np.abs(vx, out=self.a)                       # four locked wheels at speed: a slide
        np.less(self.a, V_STOP, out=self.ok)
        np.logical_and(self.stand, self.ok, out=self.stand)
        np.abs(inp.ax, out=self.a)
        np.less(self.a, A_STOP, out=self.ok)
        np.logical_and(self.stand, self.ok, out=self.stand)
        var[...] = STAND_STD ** 2
        np.negative(vx, out=e)
        self._scalar_update(e, var, False, unit=VX, use=self.stand)
        np.negative(vy, out=e)
        self._scalar_update(e, var, False, unit=VY, use=self.stand)
        var[...] = g.r_yaw ** 2
        np.subtract(inp.yaw_rate, r, out=e)
        self._scalar_update(e, var, False, unit=R)
        var[...] = g.r_roll_rate ** 2
        np.subtract(inp.roll_rate, x[:, PHID], out=e)
        self._scalar_update(e, var, False, unit=PHID)
        # a_x = (sum F_x cos d - F_y sin d - C_x v_x |v_x|)/m   (eq. (3), notes item 5)
        m = p.mass
        fx = self.xT[FX:FX + 4]
        h[...] = 0.0
        np.divide(self.cd, m, out=self.hT[FX:FX + 4])
        np.add(self.sd[0], self.sd[1], out=h[:, FYF])
        np.multiply(h[:, FYF], -0.5 / m, out=h[:, FYF])
        np.abs(vx, out=h[:, VX])
        np.multiply(h[:, VX], -2.0 * p.drag_coefficient / m, out=h[:, VX])
        np.multiply(fx, self.cd, out=self.w4)
        np.multiply(x[:, FYF], self.half, out=self.fy4)
        np.multiply(x[:, FYR], self.halfr, out=self.w4b)
        np.add(self.fy4, self.w4b, out=self.fy4)
        np.multiply(self.fy4, self.sd, out=self.w4b)
        np.subtract(self.w4, self.w4b, out=self.w4)
        np.sum(self.w4, axis=0, out=self.a)
        np.abs(vx, out=self.b)
        np.multiply(self.b, vx, out=self.b)
        np.multiply(self.b, p.drag_coefficient, out=self.b)
        np.subtract(self.a, self.b, out=self.a)
        np.divide(self.a, m, out=self.a)
        np.subtract(inp.ax, self.a, out=e)
        var[...] = g.r_accel ** 2
        self._scalar_update(e, var, False)
        # a_y = (sum F_x sin d + F_y cos d)/m + g sin(phi)
        h[...] = 0.0
        np.divide(self.sd, m, out=self.hT[FX:FX + 4])
        np.add(self.cd[0], self.cd[1], out=h[:, FYF])
        np.multiply(h[:, FYF], 0.5 / m, out=h[:, FYF])
        h[:, FYR] = 1.0 / m
        np.cos(x[:, PHI], out=h[:, PHI])
        np.multiply(h[:, PHI], G, out=h[:, PHI])
        np.multiply(self.xT[FX:FX + 4], self.sd, out=self.w4)
        np.multiply(x[:, FYF], self.half, out=self.fy4)
        np.multiply(x[:, FYR], self.halfr, out=self.w4b)
        np.add(self.fy4, self.w4b, out=self.fy4)
        np.multiply(self.fy4, self.cd, out=self.w4b)
        np.add(self.w4, self.w4b, out=self.w4)
        np.sum(self.w4, axis=0, out=self.a)
        np.divide(self.a, m, out=self.a)
        np.sin(x[:, PHI], out=self.b)
        np.multiply(self.b, G, out=self.b)
        np.add(self.a, self.b, out=self.a)
        np.subtract(inp.ay, self.a, out=e)
        self._scalar_update(e, var, False)
        # friction use |F_x|/(mu_max F_z), F_z from eq. (6): the linear tire holds below util_max
        normal_loads(self._loads, inp.ax, inp.ay, self.fz)
        np.maximum(self.fz, 100.0, out=self.fz)
        np.abs(self.xT[FX:FX + 4], out=self.util)
        np.divide(self.util, self.fz, out=self.util)
        np.multiply(self.util, 1.0 / g.mu_max, out=self.util)
        # slip pseudo-measurements: 0 = R omega - v_wx - |v_wx| F_x/C_sigma   (eq. (4) linear)
        for i in range(4):
            xi, yi = self.xw[i], self.yw[i]
            c, s = self.cd[i], self.sd[i]
            v = self.vwx[i]
            # v_wx = (v_x - r y_i) cos d + (v_y + r x_i) sin d   (notes item 6)
            np.multiply(r, yi, out=self.a)
            np.subtract(vx, self.a, out=self.a)
            np.multiply(self.a, c, out=v)
            np.multiply(r, xi, out=self.a)
            np.add(vy, self.a, out=self.a)
            np.multiply(self.a, s, out=self.a)
            np.add(v, self.a, out=v)
            np.abs(v, out=self.b)                                   # |v_wx|
            np.multiply(x[:, FX + i], self.inv_cs[i], out=self.a)   # implied slip
            # innovation e = 0 - h(x)
            np.multiply(self.b, self.a, out=e)
            np.add(e, v, out=e)
            np.multiply(x[:, W + i], p.effective_radius, out=self.S)
            np.subtract(e, self.S, out=e)
            # variance (slip_std + slip_rel |v| |s|)^2
            np.abs(self.a, out=var)
            np.multiply(var, self.b, out=var)
            np.multiply(var, g.slip_rel, out=var)
            np.add(var, g.slip_std, out=var)
            np.multiply(var, var, out=var)
            # Jacobian of h(x) = R omega - v - |v| s (sign of v taken as +1 for forward speed)
            h[...] = 0.0
            h[:, W + i] = p.effective_radius
            np.sign(v, out=self.S)
            np.multiply(self.S, self.a, out=self.S)
            np.add(self.S, 1.0, out=self.S)                         # 1 + sign(v) s
            np.multiply(self.S, c, out=h[:, VX])
            np.negative(h[:, VX], out=h[:, VX])
            np.multiply(self.S, s, out=h[:, VY])
            np.negative(h[:, VY], out=h[:, VY])
            np.multiply(s, xi, out=h[:, R])
            np.multiply(c, yi, out=self.a)
            np.subtract(h[:, R], self.a, out=h[:, R])
            np.multiply(h[:, R], self.S, out=h[:, R])
            np.negative(h[:, R], out=h[:, R])
            np.multiply(self.b, -self.inv_cs[i], out=h[:, FX + i])
            np.less(self.util[i], g.util_max, out=self.use)
            # measured slip |R omega - v_wx| / max(|v_wx|, V_MIN) beyond slip_max: lock or spin
            np.multiply(x[:, W + i], p.effective_radius, out=self.a)
            np.subtract(self.a, v, out=self.a)
            np.abs(self.a, out=self.a)
            np.maximum(self.b, V_MIN, out=self.S)
            np.multiply(self.S, g.slip_max, out=self.S)
            np.less(self.a, self.S, out=self.ok)
            np.logical_and(self.use, self.ok, out=self.use)
            self._scalar_update(e, var, True)
        # lateral pseudo-measurements (eq. (4) linear, times the guarded speed)
        np.abs(vx, out=self.vxg)
        np.maximum(self.vxg, V_MIN, out=self.vxg)
        np.less_equal(self.vxg, V_MIN, out=self.mask)            # guarded: |v_x| <= V_MIN
        np.sign(vx, out=self.b)
        np.copyto(self.b, 0.0, where=self.mask)                    # d|v_x|_g/dv_x
        for axle in (FYF, FYR):
            inv_c = self.inv_caf if axle == FYF else self.inv_car
            arm = p.l_front if axle == FYF else -p.l_rear
            delta = self.delta[0] if axle == FYF else None
            # h(x) = |v|_g F/(2C) - delta |v|_g + v_y + arm r
            np.multiply(x[:, axle], inv_c, out=self.a)              # F/(2C), rad
            if delta is not None:
                np.subtract(self.a, delta, out=self.a)
            np.multiply(self.a, self.vxg, out=e)
            np.add(e, vy, out=e)
            np.multiply(r, arm, out=self.S)
            np.add(e, self.S, out=e)
            np.negative(e, out=e)
            h[...] = 0.0
            np.multiply(self.a, self.b, out=h[:, VX])
            h[:, VY] = 1.0
            h[:, R] = arm
            np.multiply(self.vxg, inv_c, out=h[:, axle])
            np.abs(x[:, axle], out=var)
            np.multiply(var, inv_c * g.lat_rel, out=var)
            np.multiply(var, self.vxg, out=var)
            np.add(var, g.lat_std, out=var)
            np.multiply(var, var, out=var)
            j = 0 if axle == FYF else 2
            np.add(self.fz[j], self.fz[j + 1], out=self.a)
            np.multiply(self.a, g.mu_max * g.util_max, out=self.a)
            np.abs(x[:, axle], out=self.S)
            np.less(self.S, self.a, out=self.use)
            self._scalar_update(e, var, True)

    def step(self) -> None:
        inp = self.inp
        np.multiply(inp.steering_wheel_angle, self.steer_gain, out=self.delta)
        np.cos(self.delta, out=self.cd)
        np.sin(self.delta, out=self.sd)
        wheel_torque(self.motor, self.brake, self.omega,
                     self.brake_gain, OMEGA_BRAKE, self.torque)
        self._start()
        # a braked wheel at |omega| < OMEGA_BRAKE is held by an unknown static brake torque:
        # eq. (7) says nothing there; its omega state follows the sensor, F_x is not updated
        np.abs(self.omega, out=self.w4)
        np.less(self.w4, OMEGA_BRAKE, out=self.locked)
        np.greater(self.brake, 0.0, out=self.unlocked)
        np.logical_and(self.locked, self.unlocked, out=self.locked)
        np.copyto(self.xT[W:W + 4], self.omega, where=self.locked)
        self._predict()
        self._update()
        for j in (GRADE, BANK):
            np.clip(self.x[:, j], -MAX_ROAD, MAX_ROAD, out=self.x[:, j])
        # keep P symmetric against round-off: P = (P + P^T)/2
        np.copyto(self.FT, self.P.transpose(0, 2, 1))
        np.add(self.P, self.FT, out=self.FP)
        np.multiply(self.FP, 0.5, out=self.P)
        self._write_outputs()

    def _write_outputs(self) -> None:
        x, out = self.x, self.out
        np.copyto(out.vx, x[:, VX])
        np.copyto(out.vy, x[:, VY])
        sideslip(x[:, VX], x[:, VY], V_MIN, out.beta)
        np.copyto(out.yaw_rate, x[:, R])
        np.copyto(out.roll, x[:, PHI])
        np.copyto(out.grade, x[:, GRADE])
        np.copyto(out.bank, x[:, BANK])
        np.copyto(self.out_fx, self.xT[FX:FX + 4])
        np.multiply(x[:, FYF], self.half, out=self.fy4)
        np.multiply(x[:, FYR], self.halfr, out=self.out_fy)
        np.add(self.out_fy, self.fy4, out=self.out_fy)
