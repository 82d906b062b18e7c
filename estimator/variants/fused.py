"""``fused`` mode: the paper's observer chain plus what the accuracy benchmark shows is missing.

Base: the ``paper`` chain (the observer classes of estimator.observers in the order of
estimator.variants.paper: wheel forces eqs. (9)-(11), lateral forces eq. (12), roll eq. (14),
velocities eqs. (16)-(19)) with its gains in ``fused.base``.  Added inside the chain:

0. Friction bound on eq. (12): |F_y,i| <= sqrt((mu_max F_z,i)^2 - F_x,i^2) (F_z from eq. (6)).
   Eq. (12) divides by the slip; at a locked or spinning wheel, or while F_x and sigma disagree
   in sign (held Dugoff factor over a small 1 + sigma), it returns forces no tire can carry and
   the lateral loop of eq. (16) diverges (measured on braking_downhill, docs/accuracy.md).

Then, as a second (Lie-split) Euler step on the same velocity state, the additions below.  Each
closes an observability gap of eq. (16) that the notes describe and docs/accuracy.md measures:

1. Slip-corrected wheel speeds as a v_x measurement.  Eq. (16) corrects v_x only through drag
   and cornering slip, so on a grade or with an accelerometer bias it drifts.  Per wheel, the
   slip that the estimated force implies (Dugoff eq. (4) in its linear range, f(lambda) = 1:
   F_x = C_sigma sigma/(1 + sigma), so R*omega/(1 + sigma) = R*omega*(1 - F_x/C_sigma)) gives the
   wheel-centre speed, projected to the CoG as in notes item 6:
       v_x,i = (R omega_i (1 - F_xi/C_sigma,i) - (v_y + r x_i) sin d_i) / cos d_i + r y_i.
   A wheel is used only while its friction use |F_i|/(mu_ref F_zi) (F_z from eq. (6)) is below
   ``util_max``, its residual is within ``gate_speed + gate_ratio*|v_x|`` and its acceleration
   R domega/dt within ``gate_accel`` of a_x + r v_y (wheel spin or lock beyond the tire model).
   The mean residual eps of the used wheels drives
       v_x += dt*(k_v*eps - g*sin(theta_hat)),    g*sin(theta_hat) += -dt*k_grade*eps,
   a second-order loop s^2 + k_v s + k_grade (poles ``grade_poles``); with no usable wheel the
   correction is off and v_x integrates a_x with the last grade (as an ESC does while slipping).
2. Road grade from that loop: the integral term is g*sin(theta_r) ("grade from a_x minus
   dv_x/dt", but through the observer instead of a differentiated speed).  The paper's
   reconstruction from u_x (observers.road_angles) cannot work: grade is absent from
   a_x - F_x/m (notes); u_x keeps its job of rejecting accelerometer bias and noise.
3. Road bank by integral action on the lateral sliding term.  In eq. (16) v_y' lacks the
   -g sin(phi_r) of the kinematics (conventions), so on a bank u_y must carry it and e_y stays
   off zero, i.e. F_y_hat and v_y are biased.  With
       g*sin(phi_r_hat) += -dt*k_bank*u_y,    v_y += -dt*g*sin(phi_r_hat)
   the steady state has u_y = 0 and the bank in its own state.
4. Standstill (all |omega| < OMEGA_STOP and |a_x| < A_STOP, and |v_x| < V_STOP or so for
   T_STOP): v_x = v_y = 0 (zero-velocity update; eq. (12)'s slips are 0/0 there and the velocity
   loop has nothing to observe), and the road angles relax with ``rest_time`` to their static
   values sin(theta_r) = a_x/g, sin(phi_r) = a_y/g - sin(phi_hat) (specific force at rest).
5. Four stopped wheels (at rest or locked in a slide): F_x and F_y out of eq. (7)/(12) are
   meaningless (unknown static brake torque, 0/0 slips); the outputs are the specific force
   shared by the eq. (6) loads, F_x,i = a_x F_z,i/g, F_y,i = (a_y - g sin(phi_hat)) F_z,i/g.
6. Rolling resistance: eq. (7) has none, so the wheel observer's F_x holds the tire force plus
   the rolling-resistance force; the offset (sum F_x_hat - m a_x - C_x v_x|v_x|)/4, low-passed
   over RR_TIME, is taken off the F_x outputs (an accelerometer bias enters it too).
7. Kinematic anchor of v_y: with |a_y - g sin(phi_hat)| < KIN_ALAT the rear slip angle is ~0,
   so v_y relaxes to l_R r over KIN_TIME (spinning or locked wheels leave eq. (12) without slip
   sensitivity, and v_y would integrate the gyro bias times v_x).
Outputs: v_x, v_y, beta from the corrected state, grade and bank from 2 and 3, the rest from the
paper chain.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from estimator.conventions import G
from estimator.model.forces import body_forces, force_matrix, total_forces
from estimator.model.loads import normal_load_coefficients, normal_loads
from estimator.model.slips import slips, steering_angles, wheel_velocities
from estimator.observers.lateral_force import LateralForceObserver
from estimator.observers.roll import RollObserver
from estimator.observers.velocity import VelocityObserver, sideslip
from estimator.observers.wheel_force import WheelForceObserver
from estimator.params import VehicleParams
from estimator.variants import paper
from estimator.yamlfile import Section

OMEGA_STOP = 1.0
"""All four |omega| below this (rad/s, 0.3 m/s at the rim; above the sensor noise at rest) ..."""
V_STOP = 1.0
"""... and |v_x| estimated below this, m/s (four locked wheels at speed are a slide) ..."""
A_STOP = 2.0
"""... and |a_x| (low-passed over AX_TIME) below this, m/s^2 (a locked slide decelerates at
mu g; slopes up to 11 deg) ..."""
AX_TIME = 0.3
"""s, low-pass of a_x for the standstill test (the body pitches after stopping)."""
T_STOP = 1.0
"""... and |v_x| < V_STOP or the two above held this long, s: the car is at rest."""
ACCEL_TIME = 0.05
"""s, low-pass of the wheel accelerations for the acceleration gate."""
BOOST, BOOST_TIME = 3.0, 0.6
"""For BOOST_TIME s after a start or reset the grade loop's poles are BOOST times faster (as a
Kalman filter's gain is large while its initial covariance is): the grade starts at 0 and must be
found before the first manoeuvre (measured: braking_downhill, which brakes at 1 s, v_x RMS
0.95 -> 0.64 m/s, grade 1.98 -> 1.53 deg; no other run changes by more than 0.01 m/s)."""
KIN_ALAT, KIN_TIME = 0.3, 2.0
"""m/s^2, s: addition 7 (v_y -> l_R r at small lateral specific force, over KIN_TIME)."""
RR_TIME = 5.0
"""s, low-pass of the rolling-resistance offset of the wheel observer's F_x (addition 6)."""
GATE_GROWTH = 2.0
"""m/s per s without a usable wheel while the four wheels agree with each other: the residual
gate widens so that an estimate that left the wheels (a misjudged slide) is caught again
instead of being locked out forever; spinning or locking wheels disagree and do not widen it."""


@dataclass(frozen=True)
class Gains:
    base: paper.Gains      # the paper chain's gains (section ``fused.base``, same keys as paper)
    k_v: float             # 1/s, wheel-speed residual into v_x
    k_grade: float         # 1/s^2, wheel-speed residual into g sin(grade)
    k_bank: float          # 1/s, lateral sliding term into g sin(bank)
    util_max: float        # -, friction use above which a wheel is not used
    mu_ref: float          # -, friction coefficient for the friction use
    mu_max: float          # -, friction coefficient of the bound on eq. (12)
    rest_time: float       # s, relaxation of the road angles to their static values at rest
    gate_speed: float      # m/s, residual gate of a wheel
    gate_ratio: float      # -, residual gate relative to |v_x|
    gate_accel: float      # m/s^2, wheel-acceleration gate (spin or lock onset)


def parse_gains(section: Section, vehicle: VehicleParams, dt: float) -> Gains:
    """Read the ``fused:`` section; the added loops are checked for Euler stability at ``dt``."""
    base = paper.parse_gains(section.section("base"), vehicle, dt)
    ws = section.section("wheel_speed")
    poles = ws.items("grade_poles")
    if len(poles) != 2 or not all(isinstance(p, (int, float)) and p < 0 for p in poles):
        raise ws.error("grade_poles", "must be two negative real poles, 1/s")
    p1, p2 = float(poles[0]), float(poles[1])
    k_v, k_grade = -(p1 + p2), p1 * p2           # s^2 + k_v s + k_grade = (s - p1)(s - p2)
    util_max = ws.number("util_max", lo=0.0, lo_open=True, hi=1.0)
    mu_ref = ws.number("mu_ref", lo=0.05, hi=1.5)
    gate_speed = ws.positive("gate_speed", unit="m/s")
    gate_ratio = ws.number("gate_ratio", lo=0.0, hi=1.0)
    gate_accel = ws.positive("gate_accel", unit="m/s^2")
    ws.done()
    road = section.section("road")
    k_bank = road.positive("k_bank", unit="1/s")
    mu_max = road.number("mu_max", lo=0.1, hi=2.0)
    rest_time = road.number("rest_time", lo=dt, hi=100.0, unit="s")
    road.done()
    section.done()
    for p in (p1, p2):                           # Euler: |1 + p dt| < 1
        if abs(1.0 + p * dt) >= 1.0:
            raise ws.error("grade_poles", f"pole {p:g} 1/s is unstable under Euler at dt={dt:g}")
    # bank loop: with the lateral gain k_y = l_y + rho_y/eta_y near e = 0 the integral adds the
    # pole -k_bank*k_y...; bounded by the same Euler condition on k_bank*k_y.
    k_y = base.velocity.l_y + base.velocity.rho_y / base.velocity.eta_y
    if k_bank * k_y * dt >= 1.0:
        raise road.error("k_bank", f"k_bank*(l_y + rho_y/eta_y)*dt = {k_bank * k_y * dt:.3g} "
                         "must be < 1")
    return Gains(base=base, k_v=k_v, k_grade=k_grade, k_bank=k_bank, util_max=util_max,
                 mu_ref=mu_ref, mu_max=mu_max, rest_time=rest_time, gate_speed=gate_speed,
                 gate_ratio=gate_ratio, gate_accel=gate_accel)


class Variant:
    """The paper chain with the friction bound, then the corrections of the module docstring.
    Wheel-major like estimator.variants.paper: per-wheel arrays are (4, n)."""

    def __init__(self, vehicle: VehicleParams, gains: Gains, n: int, dt: float, inputs,
                 outputs) -> None:
        self.p, self.g, self.n, self.dt = vehicle, gains, n, dt
        self.inp, self.out = inputs, outputs
        b = gains.base
        self.wheel = WheelForceObserver(vehicle, b.wheel_force, n, dt)
        self.lateral = LateralForceObserver(vehicle, b.lateral_force, n, dt)
        self.roll = RollObserver(vehicle, b.roll, n, dt)
        self.velocity = VelocityObserver(vehicle, b.velocity, n, dt)
        self._xw = np.asarray(vehicle.wheel_x, dtype=float).reshape(4, 1)
        self._yw = np.asarray(vehicle.wheel_y, dtype=float).reshape(4, 1)
        self._w = force_matrix(self._xw, self._yw,
                               (1.0 / vehicle.mass, 1.0 / vehicle.mass, 1.0 / vehicle.yaw_inertia))
        self._drag = vehicle.drag_coefficient / vehicle.mass
        self._mean_speed = np.full(4, vehicle.effective_radius / 4.0)
        self._inv_cs = (1.0 / np.asarray(vehicle.long_stiffness, dtype=float)).reshape(4, 1)
        self._loads = tuple(c.reshape(4, 1) for c in normal_load_coefficients(vehicle))
        z4 = lambda: np.zeros((4, n))  # noqa: E731
        self._c, self._s = np.ones((4, n)), z4()
        self._delta_front = np.zeros((2, n))
        self._c_front, self._s_front = self._c[:2], self._s[:2]
        self._vwx, self._vwy, self._u, self._w4, self._t4 = z4(), z4(), z4(), z4(), z4()
        self._sigma, self._tan_alpha, self._den = z4(), z4(), z4()
        self._vxi, self._fz, self._use4, self._fmax = z4(), z4(), z4(), z4()
        self._ok4 = np.zeros((4, n), dtype=bool)
        self._omega_prev, self._domega = z4(), z4()
        self._body = np.zeros((8, n))
        self._accel3 = np.zeros((3, n))
        i, o = inputs, outputs
        self._omega, self._motor, self._brake = (i.wheel_speed.T, i.motor_torque.T,
                                                 i.brake_pressure.T)
        self._out_fx, self._out_fy = o.fx.T, o.fy.T
        self.sin_grade = np.zeros(n)
        self.sin_bank = np.zeros(n)
        self.eps = np.zeros(n)
        """Mean slip-corrected wheel-speed residual of the used wheels, m/s (0 if none)."""
        self.used = np.zeros(n)
        """Number of wheels used as v_x measurement at the last step."""
        self.unused = np.zeros(n)
        """GATE_GROWTH times the time since a wheel was last usable, m/s."""
        self._a, self._b, self._c1 = np.zeros(n), np.zeros(n), np.zeros(n)
        self._stand = np.zeros(n, dtype=bool)
        self._allstop = np.zeros(n, dtype=bool)
        self.rr_offset = np.zeros(n)
        self._age = 0.0
        """s since construction or reset() (batch-wide; reset_vehicles does not restart it)."""
        """Rolling-resistance offset of F_x_hat per wheel, N (addition 6)."""
        self._ok1 = np.zeros(n, dtype=bool)
        self._ok2 = np.zeros(n, dtype=bool)
        self.ax_lp = np.zeros(n)
        self.stopped = np.zeros(n)
        """Time all wheels have been stopped with a small a_x, s."""
        self._primed = False

    def reset(self) -> None:
        for obs in (self.wheel, self.lateral, self.roll, self.velocity):
            obs.reset()
        self.sin_grade.fill(0.0)
        self.sin_bank.fill(0.0)
        self.eps.fill(0.0)
        self.unused.fill(0.0)
        self.stopped.fill(0.0)
        self.ax_lp.fill(0.0)
        self.rr_offset.fill(0.0)
        self._age = 0.0
        self._primed = False

    def reset_vehicles(self, mask: np.ndarray) -> None:
        """Restart the vehicles where ``mask`` (n,) is True (facade's rare path; allocates)."""
        vx = self._mean_speed @ self._omega
        self.wheel.reset_vehicles(mask, self._omega)
        self.lateral.reset_vehicles(mask)
        self.roll.reset_vehicles(mask)
        self.velocity.reset_vehicles(mask, vx, np.asarray(self.inp.yaw_rate))
        self.sin_grade[mask] = 0.0
        self.sin_bank[mask] = 0.0
        # the additions' own states restart too: an overflowed rr_offset or wheel history
        # would otherwise keep F_x (and the gates) NaN after the facade's reset
        for state in (self.eps, self.used, self.unused, self.stopped, self.ax_lp, self.rr_offset):
            state[mask] = 0.0
        self._omega_prev[:, mask] = self._omega[:, mask]
        self._domega[:, mask] = 0.0

    def _prime(self) -> None:
        """First step: v_x = R_eff mean(omega), v_y = 0, r_hat = measured (as paper)."""
        v = self.velocity
        np.copyto(self._omega_prev, self._omega)
        self._domega.fill(0.0)
        np.matmul(self._mean_speed, self._omega, out=v.vx)
        v.vy.fill(0.0)
        np.copyto(v.r_hat, self.inp.yaw_rate)
        self._primed = True

    def _friction_bound(self) -> None:
        """Addition 0: clip F_y to the friction circle of mu_max F_z (eq. (6) loads)."""
        fx, fy, fmax, t4 = self.wheel.force, self.lateral.force, self._fmax, self._t4
        normal_loads(self._loads, self.inp.ax, self.inp.ay, self._fz, t4)
        np.maximum(self._fz, 0.0, out=self._fz)
        np.multiply(self._fz, self.g.mu_max, out=fmax)
        np.multiply(fmax, fmax, out=fmax)
        np.multiply(fx, fx, out=t4)
        np.subtract(fmax, t4, out=fmax)
        np.maximum(fmax, 0.0, out=fmax)
        np.sqrt(fmax, out=fmax)
        np.minimum(fy, fmax, out=fy)
        np.negative(fmax, out=fmax)
        np.maximum(fy, fmax, out=fy)

    def _wheel_residual(self) -> None:
        """eps (n,): mean over usable wheels of v_x,i - v_x (addition 1 of the module doc)."""
        v, g = self.velocity, self.g
        fx, fy = self.wheel.force, self.lateral.force
        t4, vxi = self._t4, self._vxi
        r = self.inp.yaw_rate
        # slip-corrected wheel-centre speed R omega (1 - F_x/C_sigma), projected to the CoG
        np.multiply(fx, self._inv_cs, out=t4)
        np.subtract(1.0, t4, out=t4)
        np.multiply(t4, self._omega, out=vxi)
        np.multiply(vxi, self.p.effective_radius, out=vxi)
        np.multiply(r, self._xw, out=t4)
        np.add(t4, v.vy, out=t4)
        np.multiply(t4, self._s, out=t4)
        np.subtract(vxi, t4, out=vxi)
        np.divide(vxi, self._c, out=vxi)
        np.multiply(r, self._yw, out=t4)
        np.add(vxi, t4, out=vxi)
        np.subtract(vxi, v.vx, out=vxi)                      # residual per wheel
        # usable: friction use below util_max and residual inside the gate
        np.maximum(self._fz, 100.0, out=self._fz)
        np.hypot(fx, fy, out=t4)
        np.divide(t4, self._fz, out=t4)
        np.less(t4, g.util_max * g.mu_ref, out=self._ok4)
        np.copyto(self._use4, self._ok4)
        np.abs(v.vx, out=self._a)
        np.multiply(self._a, g.gate_ratio, out=self._a)
        np.add(self._a, g.gate_speed, out=self._a)
        np.add(self._a, self.unused, out=self._a)            # + GATE_GROWTH * time unused
        np.abs(vxi, out=t4)
        np.greater_equal(t4, self._a, out=self._ok4)          # outside the gate
        np.copyto(self._use4, 0.0, where=self._ok4)
        # acceleration gate: R domega/dt (low-passed over ACCEL_TIME) against a_x + r v_y (the
        # car's up to g sin(grade): gate_accel covers grades); spin-up or lock departs at once,
        # before its residual leaves the gate, and must not pull the grade integrator meanwhile
        np.subtract(self._omega, self._omega_prev, out=t4)
        np.copyto(self._omega_prev, self._omega)
        np.multiply(t4, self.p.effective_radius / self.dt, out=t4)
        np.subtract(t4, self._domega, out=t4)
        np.multiply(t4, self.dt / ACCEL_TIME, out=t4)
        np.add(self._domega, t4, out=self._domega)
        np.multiply(r, v.vy, out=self._b)                    # a_x + r v_y: without the grade
        np.add(self._b, self.inp.ax, out=self._b)            # estimate, which must not gate
        np.subtract(self._domega, self._b, out=t4)           # its own correction

        np.abs(t4, out=t4)
        np.greater(t4, g.gate_accel, out=self._ok4)
        np.copyto(self._use4, 0.0, where=self._ok4)
        np.sum(self._use4, axis=0, out=self.used)
        np.max(vxi, axis=0, out=self._b)                     # the gate grows only while
        np.min(vxi, axis=0, out=self._c1)                    # the four wheels agree (spread
        np.subtract(self._b, self._c1, out=self._b)          # below the gate): spinning or
        np.subtract(self._a, self.unused, out=self._c1)      # locking wheels disagree
        np.less(self._b, self._c1, out=self._ok1)
        np.add(self.unused, GATE_GROWTH * self.dt, out=self._b)
        np.copyto(self.unused, self._b, where=self._ok1)
        np.greater(self.used, 0.5, out=self._ok1)
        np.copyto(self.unused, 0.0, where=self._ok1)
        np.multiply(vxi, self._use4, out=t4)
        np.sum(t4, axis=0, out=self.eps)
        np.maximum(self.used, 1.0, out=self._a)
        np.divide(self.eps, self._a, out=self.eps)

    def step(self) -> None:
        i, o, v, g, dt = self.inp, self.out, self.velocity, self.g, self.dt
        wheel, lat = self.wheel, self.lateral
        if not self._primed:
            self._prime()
        # the paper chain (order of estimator.variants.paper), with addition 0 after eq. (12)
        steering_angles(i.steering_wheel_angle, self.p.steering_ratio, self._delta_front)
        np.cos(self._delta_front, out=self._c_front)
        np.sin(self._delta_front, out=self._s_front)
        wheel.step(self._omega, self._motor, self._brake)
        wheel_velocities(v.vx, v.vy, i.yaw_rate, self._xw, self._yw, self._c, self._s,
                         self._vwx, self._vwy, self._u, self._w4, self._t4)
        slips(self._omega, self._vwx, self._vwy, self.p.effective_radius, g.base.v_min,
              self._sigma, self._tan_alpha, self._den)
        lat.step(wheel.force, self._sigma, self._tan_alpha, self._den)
        self._friction_bound()
        body_forces(wheel.force, lat.force, self._c, self._s, self._body, self._t4)
        total_forces(self._body, self._w, v.vx, self._drag, self._accel3, self._a)
        self.roll.step(i.roll_rate, i.ay)
        v.step(i.ax, i.ay, i.yaw_rate, self.roll.phi, self._accel3)
        # additions 1-3
        self._wheel_residual()
        np.multiply(self.sin_grade, -G, out=self._a)       # v_x += dt (k_v eps - g sin(grade))
        boost = BOOST if self._age < BOOST_TIME else 1.0
        self._age += dt
        np.multiply(self.eps, g.k_v * boost, out=self._b)
        np.add(self._a, self._b, out=self._a)
        np.multiply(self._a, dt, out=self._a)
        np.add(v.vx, self._a, out=v.vx)
        np.multiply(self.eps, -dt * g.k_grade * boost * boost / G, out=self._a)  # g sin(gr) -=
        np.add(self.sin_grade, self._a, out=self.sin_grade)
        np.clip(self.sin_grade, -0.5, 0.5, out=self.sin_grade)
        u_y = v.sliding_rows[1]
        np.multiply(u_y, -dt * g.k_bank / G, out=self._a)  # g sin(bank) -= dt k_bank u_y
        np.logical_not(self._stand, out=self._ok2)         # (while moving: last step's test)
        np.add(self.sin_bank, self._a, out=self.sin_bank, where=self._ok2)
        np.clip(self.sin_bank, -0.5, 0.5, out=self.sin_bank)
        np.multiply(self.sin_bank, -dt * G, out=self._a)   # v_y -= dt g sin(bank)
        np.add(v.vy, self._a, out=v.vy)
        # addition 7: with (almost) no lateral tire force, |a_y - g sin(phi)| < KIN_ALAT, the rear
        # slip angle is ~0 and v_y = l_R r (kinematics of notes item 6); v_y relaxes to it over
        # KIN_TIME.  Where eq. (12) has lost its slip sensitivity (spinning or locked wheels)
        # this is the only anchor left against the gyro bias times v_x
        np.sin(self.roll.phi, out=self._a)
        np.multiply(self._a, -G, out=self._a)
        np.add(self._a, i.ay, out=self._a)
        np.abs(self._a, out=self._a)
        np.less(self._a, KIN_ALAT, out=self._ok1)
        np.multiply(i.yaw_rate, self.p.l_rear, out=self._a)
        np.subtract(self._a, v.vy, out=self._a)
        np.multiply(self._a, dt / KIN_TIME, out=self._a)
        np.add(v.vy, self._a, out=v.vy, where=self._ok1)
        # addition 4: standstill
        np.abs(self._omega, out=self._t4)
        np.max(self._t4, axis=0, out=self._a)
        np.less(self._a, OMEGA_STOP, out=self._stand)
        np.copyto(self._allstop, self._stand)
        np.maximum(v.vx, 0.0, out=v.vx, where=self._stand)  # locked wheels do not reverse
        np.subtract(i.ax, self.ax_lp, out=self._a)          # a_x low-passed over AX_TIME
        np.multiply(self._a, dt / AX_TIME, out=self._a)
        np.add(self.ax_lp, self._a, out=self.ax_lp)
        np.abs(self.ax_lp, out=self._a)
        np.less(self._a, A_STOP, out=self._ok1)
        np.logical_and(self._stand, self._ok1, out=self._stand)
        np.add(self.stopped, dt, out=self.stopped)         # time the two have held
        np.logical_not(self._stand, out=self._ok2)
        np.copyto(self.stopped, 0.0, where=self._ok2)
        np.abs(v.vx, out=self._a)                          # locked wheels while sliding: no
        np.less(self._a, V_STOP, out=self._ok1)
        np.greater(self.stopped, T_STOP, out=self._ok2)
        np.logical_or(self._ok1, self._ok2, out=self._ok1)
        np.logical_and(self._stand, self._ok1, out=self._stand)
        np.copyto(v.vx, 0.0, where=self._stand)
        np.copyto(v.vy, 0.0, where=self._stand)
        k = dt / g.rest_time
        np.multiply(i.ax, 1.0 / G, out=self._a)            # sin(grade) at rest = a_x/g
        np.subtract(self._a, self.sin_grade, out=self._a)
        np.multiply(self._a, k, out=self._a)
        np.add(self.sin_grade, self._a, out=self.sin_grade, where=self._stand)
        np.sin(self.roll.phi, out=self._b)                 # sin(bank) at rest = a_y/g - sin(phi)
        np.multiply(i.ay, 1.0 / G, out=self._a)
        np.subtract(self._a, self._b, out=self._a)
        np.subtract(self._a, self.sin_bank, out=self._a)
        np.multiply(self._a, k, out=self._a)
        np.add(self.sin_bank, self._a, out=self.sin_bank, where=self._stand)
        # outputs
        np.copyto(o.vx, v.vx)
        np.copyto(o.vy, v.vy)
        np.copyto(o.yaw_rate, v.r_hat)
        np.copyto(o.roll, self.roll.phi)
        # addition 6: the wheel observer's F_x includes the rolling resistance (eq. (7) has
        # none), the body's specific force does not: subtract the mean offset
        # b = LP((sum F_x_hat - m a_x - C_x v_x|v_x|)/4) (low-pass RR_TIME) from the F_x outputs
        np.sum(wheel.force, axis=0, out=self._b)
        np.abs(v.vx, out=self._a)
        np.multiply(self._a, v.vx, out=self._a)
        np.multiply(self._a, self.p.drag_coefficient, out=self._a)
        np.subtract(self._b, self._a, out=self._b)
        np.multiply(i.ax, self.p.mass, out=self._a)
        np.subtract(self._b, self._a, out=self._b)
        np.multiply(self._b, 0.25, out=self._b)
        np.subtract(self._b, self.rr_offset, out=self._b)
        np.multiply(self._b, dt / RR_TIME, out=self._b)
        np.logical_not(self._allstop, out=self._ok2)
        # learn only from fresh inputs: a held wheel speed or torque makes F_x_hat wrong for the
        # outage, and the 5 s filter would carry that error long after the inputs return
        fresh = self.input_fresh
        for name in ("wheel_speed", "motor_torque", "brake_pressure", "ax"):
            np.logical_and(self._ok2, getattr(fresh, name), out=self._ok2)
        np.add(self.rr_offset, self._b, out=self.rr_offset, where=self._ok2)
        np.subtract(wheel.force, self.rr_offset, out=self._out_fx)
        np.copyto(self._out_fy, lat.force)
        # addition 5: four stopped wheels (at rest, or locked in a slide) are held by unknown
        # brake torques, so eq. (7) says nothing; the forces are then the specific force shared
        # by the eq. (6) loads: F_x,i = a_x F_z,i/g, F_y,i = (a_y - g sin(phi)) F_z,i/g (eq. (3))
        np.multiply(self._fz, i.ax, out=self._t4)
        np.multiply(self._t4, 1.0 / G, out=self._t4)
        np.copyto(self._out_fx, self._t4, where=self._allstop)
        np.sin(self.roll.phi, out=self._a)
        np.multiply(self._a, -G, out=self._a)
        np.add(self._a, i.ay, out=self._a)
        np.multiply(self._fz, self._a, out=self._t4)
        np.multiply(self._t4, 1.0 / G, out=self._t4)
        np.copyto(self._out_fy, self._t4, where=self._allstop)
        sideslip(v.vx, v.vy, g.base.v_min, o.beta, self._a)
        np.arcsin(self.sin_grade, out=o.grade)
        np.arcsin(self.sin_bank, out=o.bank)
