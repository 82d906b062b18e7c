"""``wheel`` mode: what a production ESC estimates without a tire-force model (a baseline).

Velocity (longitudinal), per vehicle and step:
    Each wheel's rolling speed R_eff*omega_i is projected to the centre of gravity by inverting the
    wheel-centre kinematics of notes item 6 (v_wx = (v_x - r*y_i) cos(delta_i) + (v_y + r*x_i)
    sin(delta_i)) with the current v_y:  v_x,i = (R*omega_i - (v_y + r*x_i) sin(delta_i)) /
    cos(delta_i) + r*y_i.
    Reference: all four wheels are driven, so there is no free-rolling wheel; the least-slipping
    wheel is the slowest while driving (sum of wheel torques > +torque_band), the fastest while
    braking (< -torque_band), else the mean of the middle two.
    Prediction: v_x <- v_x + dt*(a_x + r*v_y - g*sin(grade_hat))  (eq. (1), first line).
    Correction: v_x <- v_x + k_wheel*dt*(v_ref - v_x), unless the wheels slip: the residual
    exceeds slip_speed + slip_ratio*|v_x|, or the reference's acceleration differs from the
    kinematic one by more than slip_accel.  While slipping (and for slip_hold seconds after) the
    correction is off and v_x is the integral of a_x alone.
Standstill (all |omega| < OMEGA_STOP, |v_x| < V_STOP, |a_x| < A_STOP): v_x = v_y = 0
(zero-velocity update).
Lateral: v_y <- v_y + dt*(a_y - r*v_x - g*sin(phi_hat) - g*sin(bank_hat) - v_y/tau_vy): the
    kinematics of eq. (1) with the sign of the gravity term for ISO roll (estimator.conventions),
    plus a leak (time constant tau_vy) that bounds the drift of an open integration.
Roll: complementary filter of the roll-rate gyro and the steady roll of eq. (13),
    phi_ss = m_s*h_roll*a_y/K_roll:  phi <- phi + dt*(roll_rate + (phi_ss - phi)/tau_roll).
Road angles (as an ESC does, from the steady-state residuals, first-order low-pass tau_road):
    grade: sin(theta_r) = (a_x - dv_ref/dt + r*v_y)/g, updated only while the wheels do not slip;
    bank:  sin(phi_r) = (a_y - r*v_x)/g - sin(phi_hat)  (dv_y/dt taken as zero).
Forces (no tire model): F_x,i = (T_i - J_R*domega_i/dt)/R_eff, eq. (7) solved for the force with
    a filtered derivative (tau_force); F_y from the static axle split of m*(a_y - g sin(phi_hat)),
    F_y,front = m*a_lat*l_R/L and F_y,rear = m*a_lat*l_F/L, halved per wheel.
Wheel torque: observers.wheel_force.wheel_torque (brake torque opposing the rotation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from estimator.conventions import IS_FRONT, G
from estimator.observers.velocity import sideslip
from estimator.observers.wheel_force import wheel_torque
from estimator.params import VehicleParams
from estimator.yamlfile import Section

V_MIN = 0.5
"""Low-speed guard for beta = atan2(v_y, max(|v_x|, V_MIN)), m/s."""
OMEGA_STOP = 1.0
"""All four |omega| below this (rad/s, 0.3 m/s at the rim; above the sensor noise at rest) ..."""
RESYNC = 2.0
"""s: a residual beyond the slip threshold for this long, with wheel accelerations that match
a_x, re-synchronises v_x to the wheels (an ESC's reference re-initialisation)."""
V_STOP = 1.0
"""... and |v_x| estimated below this, m/s (four locked wheels at speed are a slide) ..."""
A_STOP = 2.0
"""... and |a_x| below this, m/s^2 (a locked slide decelerates at mu g): the car is at rest."""
OMEGA_BRAKE = 1.0
"""omega_b of the smoothed brake-torque sign (observers.wheel_force.wheel_torque), rad/s."""


@dataclass(frozen=True)
class Gains:
    """Gains of the ``wheel`` mode (section ``wheel:`` of config/observer.yaml)."""

    k_wheel: float       # 1/s, wheel-speed correction of v_x
    slip_speed: float    # m/s, absolute slip threshold on the residual
    slip_ratio: float    # -, relative slip threshold on the residual
    slip_accel: float    # m/s^2, threshold on reference vs kinematic acceleration
    slip_hold: float     # s, correction stays off this long after slip ends
    torque_band: float   # N m, |sum of torques| below which the middle wheels are used
    tau_vy: float        # s, leak of the lateral integration
    tau_roll: float      # s, complementary-filter time constant of roll
    tau_road: float      # s, low-pass of grade and bank
    tau_force: float     # s, low-pass of the wheel acceleration for F_x
    tau_deriv: float     # s, low-pass of the reference acceleration


def parse_gains(section: Section, vehicle: VehicleParams, dt: float) -> Gains:
    """Read the ``wheel:`` section; every first-order filter must be stable at ``dt``."""
    g = Gains(
        k_wheel=section.positive("k_wheel", unit="1/s"),
        slip_speed=section.positive("slip_speed", unit="m/s"),
        slip_ratio=section.number("slip_ratio", lo=0.0, hi=0.5),
        slip_accel=section.positive("slip_accel", unit="m/s^2"),
        slip_hold=section.number("slip_hold", lo=0.0, hi=10.0, unit="s"),
        torque_band=section.number("torque_band", lo=0.0, unit="N m"),
        tau_vy=section.positive("tau_vy", unit="s"),
        tau_roll=section.positive("tau_roll", unit="s"),
        tau_road=section.positive("tau_road", unit="s"),
        tau_force=section.positive("tau_force", unit="s"),
        tau_deriv=section.positive("tau_deriv", unit="s"),
    )
    section.done()
    # Explicit Euler of x' = -x/tau (or k*(u - x)) is monotone only for dt/tau <= 1.
    if g.k_wheel * dt > 1.0:
        raise section.error("k_wheel", f"k_wheel*dt = {g.k_wheel * dt:g} must be <= 1 at dt={dt:g}")
    for name in ("tau_vy", "tau_roll", "tau_road", "tau_force", "tau_deriv"):
        if getattr(g, name) < dt:
            raise section.error(name, f"must be >= dt ({dt:g} s) for a stable Euler step")
    return g


class Variant:
    """Production-style velocity estimator for a batch of ``n`` vehicles (see module doc)."""

    def __init__(self, vehicle: VehicleParams, gains: Gains, n: int, dt: float, inputs,
                 outputs) -> None:
        self.p, self.g, self.n, self.dt = vehicle, gains, n, dt
        self.inp, self.out = inputs, outputs
        f = np.float64
        self.x_pos = vehicle.wheel_x.astype(f).reshape(4, 1)
        self.y_pos = vehicle.wheel_y.astype(f).reshape(4, 1)
        self.front = IS_FRONT.astype(f).reshape(4, 1)
        self.brake_gain = vehicle.brake_gain.astype(f).reshape(4)
        self.steer_gain = self.front / vehicle.steering_ratio        # delta_i per rad of swa
        self.roll_gain = vehicle.sprung_mass * vehicle.roll_arm / vehicle.roll_stiffness
        L = vehicle.wheelbase
        self.fy_share = np.array([vehicle.l_rear, vehicle.l_rear, vehicle.l_front,
                                  vehicle.l_front]).reshape(4, 1) / L * vehicle.mass / 2.0
        # state
        self.vx = np.zeros(n)
        self.vy = np.zeros(n)
        self.roll = np.zeros(n)
        self.sin_grade = np.zeros(n)
        self.sin_bank = np.zeros(n)
        self.vref_prev = np.zeros(n)
        self.dvref = np.zeros(n)
        self.omega_prev = np.zeros((4, n))
        self.domega = np.zeros((4, n))
        self.hold = np.zeros(n)             # s left with the wheel correction off
        self.started = np.zeros(n, dtype=bool)
        # scratch
        self.delta = np.zeros((4, n))
        self.cos_d = np.zeros((4, n))
        self.sin_d = np.zeros((4, n))
        self.w4 = np.zeros((4, n))
        self.w4b = np.zeros((4, n))
        self.torque = np.zeros((4, n))
        self.vxi = np.zeros((4, n))
        self.vmin = np.zeros(n)
        self.vmax = np.zeros(n)
        self.vmid = np.zeros(n)
        self.vref = np.zeros(n)
        self.tsum = np.zeros(n)
        self.a = np.zeros(n)
        self.b = np.zeros(n)
        self.c = np.zeros(n)
        self.slip = np.zeros(n, dtype=bool)
        self.mask = np.zeros(n, dtype=bool)
        self.mask2 = np.zeros(n, dtype=bool)
        self.resid_time = np.zeros(n)       # s the residual alone has flagged slip
        # wheel-major views of the facade's buffers (contiguous rows, no iterator buffers)
        self.omega, self.motor, self.brake = (inputs.wheel_speed.T, inputs.motor_torque.T,
                                              inputs.brake_pressure.T)
        self.out_fx, self.out_fy = outputs.fx.T, outputs.fy.T
        self.reset()

    def reset(self) -> None:
        for arr in (self.vx, self.vy, self.roll, self.sin_grade, self.sin_bank, self.vref_prev,
                    self.dvref, self.omega_prev, self.domega, self.hold, self.resid_time):
            arr[...] = 0.0
        self.started[...] = False

    def step(self) -> None:
        inp, g, dt, p = self.inp, self.g, self.dt, self.p
        r = inp.yaw_rate
        # steering angles per wheel
        np.multiply(inp.steering_wheel_angle, self.steer_gain, out=self.delta)
        np.cos(self.delta, out=self.cos_d)
        np.sin(self.delta, out=self.sin_d)
        # v_x,i = (R*omega - (v_y + r*x_i) sin d)/cos d + r*y_i
        np.multiply(r, self.x_pos, out=self.w4)
        np.add(self.w4, self.vy, out=self.w4)
        np.multiply(self.w4, self.sin_d, out=self.w4)
        np.multiply(self.omega, p.effective_radius, out=self.vxi)
        np.subtract(self.vxi, self.w4, out=self.vxi)
        np.divide(self.vxi, self.cos_d, out=self.vxi)
        np.multiply(r, self.y_pos, out=self.w4)
        np.add(self.vxi, self.w4, out=self.vxi)
        # reference: slowest driving, fastest braking, middle two otherwise
        np.min(self.vxi, axis=0, out=self.vmin)
        np.max(self.vxi, axis=0, out=self.vmax)
        np.sum(self.vxi, axis=0, out=self.vmid)
        np.subtract(self.vmid, self.vmin, out=self.vmid)
        np.subtract(self.vmid, self.vmax, out=self.vmid)
        np.multiply(self.vmid, 0.5, out=self.vmid)
        wheel_torque(self.motor, self.brake, self.omega,
                     self.brake_gain, OMEGA_BRAKE, self.torque)
        np.sum(self.torque, axis=0, out=self.tsum)
        np.copyto(self.vref, self.vmid)
        np.greater(self.tsum, g.torque_band, out=self.mask)
        np.copyto(self.vref, self.vmin, where=self.mask)
        np.less(self.tsum, -g.torque_band, out=self.mask)
        np.copyto(self.vref, self.vmax, where=self.mask)
        # first step: start from the reference
        np.logical_not(self.started, out=self.mask)
        np.copyto(self.vx, self.vmid, where=self.mask)
        np.copyto(self.vref_prev, self.vref, where=self.mask)
        np.copyto(self.omega_prev, self.omega, where=self.mask)
        self.started[...] = True
        # reference acceleration, low-passed: dvref += (dt/tau_d)*((vref - prev)/dt - dvref)
        np.subtract(self.vref, self.vref_prev, out=self.a)
        np.divide(self.a, dt, out=self.a)
        np.subtract(self.a, self.dvref, out=self.a)
        np.multiply(self.a, dt / g.tau_deriv, out=self.a)
        np.add(self.dvref, self.a, out=self.dvref)
        np.copyto(self.vref_prev, self.vref)
        # kinematic acceleration b = a_x + r*v_y - g*sin(grade)   (eq. (1))
        np.multiply(r, self.vy, out=self.b)
        np.add(self.b, inp.ax, out=self.b)
        np.multiply(self.sin_grade, G, out=self.c)
        np.subtract(self.b, self.c, out=self.b)
        # slip detection
        np.subtract(self.vref, self.vx, out=self.a)           # residual
        np.abs(self.a, out=self.c)
        np.abs(self.vx, out=self.vmin)                        # reuse vmin as |v_x|
        np.multiply(self.vmin, g.slip_ratio, out=self.vmin)
        np.add(self.vmin, g.slip_speed, out=self.vmin)
        np.greater(self.c, self.vmin, out=self.slip)
        np.add(self.resid_time, dt, out=self.resid_time)     # a residual that persists for
        np.logical_not(self.slip, out=self.mask)              # RESYNC s with steady wheels
        np.copyto(self.resid_time, 0.0, where=self.mask)      # is an estimate error, not slip:
        np.greater(self.resid_time, RESYNC, out=self.mask)    # re-synchronise to the wheels
        np.logical_not(self.mask, out=self.mask)
        np.logical_and(self.slip, self.mask, out=self.slip)
        np.subtract(self.dvref, self.b, out=self.c)
        np.abs(self.c, out=self.c)
        np.greater(self.c, g.slip_accel, out=self.mask)
        np.logical_or(self.slip, self.mask, out=self.slip)
        np.subtract(self.hold, dt, out=self.hold)
        np.maximum(self.hold, 0.0, out=self.hold)
        np.copyto(self.hold, max(g.slip_hold, dt), where=self.slip)
        np.greater(self.hold, 0.0, out=self.mask)              # mask: correction off
        # v_x update
        np.multiply(self.b, dt, out=self.c)
        np.add(self.vx, self.c, out=self.vx)
        np.multiply(self.a, g.k_wheel * dt, out=self.a)
        np.logical_not(self.mask, out=self.mask2)
        np.add(self.vx, self.a, out=self.vx, where=self.mask2)
        # standstill: all wheels stopped -> v_x = v_y = 0, no slip (zero-velocity update)
        np.abs(self.omega, out=self.w4)
        np.max(self.w4, axis=0, out=self.c)
        np.less(self.c, OMEGA_STOP, out=self.mask)
        np.abs(self.vx, out=self.c)                   # four locked wheels at speed: a slide
        np.less(self.c, V_STOP, out=self.slip)
        np.logical_and(self.mask, self.slip, out=self.mask)
        np.abs(inp.ax, out=self.c)
        np.less(self.c, A_STOP, out=self.slip)
        np.logical_and(self.mask, self.slip, out=self.mask)
        np.copyto(self.vx, 0.0, where=self.mask)
        np.copyto(self.vy, 0.0, where=self.mask)
        np.copyto(self.hold, 0.0, where=self.mask)
        np.logical_or(self.mask2, self.mask, out=self.mask2)
        # road grade while not slipping: sin = (a_x - dvref + r v_y)/g, low-pass tau_road
        np.multiply(r, self.vy, out=self.c)
        np.add(self.c, inp.ax, out=self.c)
        np.subtract(self.c, self.dvref, out=self.c)
        np.divide(self.c, G, out=self.c)
        np.clip(self.c, -0.5, 0.5, out=self.c)
        np.subtract(self.c, self.sin_grade, out=self.c)
        np.multiply(self.c, dt / g.tau_road, out=self.c)
        np.add(self.sin_grade, self.c, out=self.sin_grade, where=self.mask2)
        # roll: phi += dt*(roll_rate + (gain*a_y - phi)/tau_roll)   (eq. (13) steady state)
        np.multiply(inp.ay, self.roll_gain, out=self.c)
        np.subtract(self.c, self.roll, out=self.c)
        np.divide(self.c, g.tau_roll, out=self.c)
        np.add(self.c, inp.roll_rate, out=self.c)
        np.multiply(self.c, dt, out=self.c)
        np.add(self.roll, self.c, out=self.roll)
        # bank: sin = (a_y - r v_x)/g - sin(phi), low-pass tau_road
        np.sin(self.roll, out=self.a)                          # a = sin(phi)
        np.multiply(r, self.vx, out=self.c)
        np.subtract(inp.ay, self.c, out=self.c)
        np.divide(self.c, G, out=self.c)
        np.subtract(self.c, self.a, out=self.c)
        np.clip(self.c, -0.5, 0.5, out=self.c)
        np.subtract(self.c, self.sin_bank, out=self.c)
        np.multiply(self.c, dt / g.tau_road, out=self.c)
        np.add(self.sin_bank, self.c, out=self.sin_bank)
        # v_y += dt*(a_y - r v_x - g sin(phi) - g sin(bank) - v_y/tau_vy)
        np.multiply(r, self.vx, out=self.c)
        np.subtract(inp.ay, self.c, out=self.c)
        np.add(self.a, self.sin_bank, out=self.b)
        np.multiply(self.b, G, out=self.b)
        np.subtract(self.c, self.b, out=self.c)
        np.divide(self.vy, g.tau_vy, out=self.b)
        np.subtract(self.c, self.b, out=self.c)
        np.multiply(self.c, dt, out=self.c)
        np.add(self.vy, self.c, out=self.vy)
        # F_x from eq. (7): (T - J_R*domega/dt)/R, derivative low-passed with tau_force
        np.subtract(self.omega, self.omega_prev, out=self.w4)
        np.divide(self.w4, dt, out=self.w4)
        np.subtract(self.w4, self.domega, out=self.w4)
        np.multiply(self.w4, dt / g.tau_force, out=self.w4)
        np.add(self.domega, self.w4, out=self.domega)
        np.copyto(self.omega_prev, self.omega)
        out = self.out
        np.multiply(self.domega, p.wheel_inertia, out=self.w4)
        np.subtract(self.torque, self.w4, out=self.w4)
        np.divide(self.w4, p.effective_radius, out=self.out_fx)
        # F_y: static axle split of m*(a_y - g sin(phi))
        np.multiply(self.a, G, out=self.c)
        np.subtract(inp.ay, self.c, out=self.c)
        np.multiply(self.c, self.fy_share, out=self.out_fy)
        # outputs
        np.copyto(out.vx, self.vx)
        np.copyto(out.vy, self.vy)
        sideslip(self.vx, self.vy, V_MIN, out.beta)
        np.copyto(out.yaw_rate, r)
        np.copyto(out.roll, self.roll)
        np.arcsin(self.sin_grade, out=out.grade)
        np.arcsin(self.sin_bank, out=out.bank)
