"""``wheel`` mode: what a production ESC estimates without a tire-force model (a baseline).

Velocity (longitudinal), per vehicle and step:
    Each wheel's rolling speed R_eff*omega_i is projected to the centre of gravity by inverting the
    wheel-centre kinematics of notes item 6 with the current v_y (model.geometry.cog_vx):
    v_x,i = (R*omega_i - (v_y + r*x_i) sin(delta_i)) / cos(delta_i) + r*y_i.
    Reference: all four wheels are driven, so there is no free-rolling wheel; the least-slipping
    wheel is the slowest while driving (sum of wheel torques > +torque_band), the fastest while
    braking (< -torque_band), else the mean of the middle two.
    Prediction: v_x <- v_x + dt*(a_x + r*v_y - g*sin(grade_hat))  (eq. (1), first line).
    Correction: v_x <- v_x + k_wheel*dt*(v_ref - v_x), unless the wheels slip: the residual
    exceeds slip_speed + slip_ratio*|v_x|, or the reference's acceleration differs from the
    kinematic one by more than slip_accel.  While slipping (and for slip_hold seconds after) the
    correction is off and v_x is the integral of a_x alone.
Standstill (model.geometry.at_rest: all |omega| < OMEGA_STOP, |v_x| < V_STOP, |a_x| < A_STOP):
v_x = v_y = 0 (zero-velocity update).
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
Wheel torque: observers.wheel_force.torque (brake torque opposing the rotation).

Code: one kernel per step (:func:`_step`) running the four stages above, each a loop over the
batch; state as named rows of one block (:class:`State`), constants as one record
(:class:`Constants`), the facade's buffers as the records of :mod:`estimator.variants.records`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from estimator.conventions import G
from estimator.jit import bind, kernel, maximum, minimum, scalar
from estimator.model.geometry import at_rest, cog_vx, geometry, max_abs_wheel_speed, steer_cos_sin
from estimator.observers.velocity import beta
from estimator.observers.wheel_force import torque
from estimator.variants.records import Estimates, SensorInputs, estimates, sensor_inputs
from estimator.vehicle_config import VehicleParams
from estimator.yamlfile import Section

V_MIN = 0.5
"""Low-speed guard for beta = atan2(v_y, max(|v_x|, V_MIN)), m/s."""
RESYNC = 2.0
"""s: a residual beyond the slip threshold for this long, with wheel accelerations that match
a_x, re-synchronises v_x to the wheels (an ESC's reference re-initialisation)."""
OMEGA_BRAKE = 1.0
"""omega_b of the smoothed brake-torque sign (observers.wheel_force.torque), rad/s."""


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


class Constants(NamedTuple):
    """Everything :func:`_step` needs besides state and buffers, by name."""

    x: np.ndarray           # (4,) m, wheel positions from the CoG (model.geometry)
    y: np.ndarray           # (4,) m
    steer: np.ndarray       # (4,) rad/rad, road-wheel angle per steering-wheel angle
    brake_gain: np.ndarray  # (4,) N m/Pa
    fy_share: np.ndarray    # (4,) kg, m l_R/(2L) front, m l_F/(2L) rear
    radius: float           # R_eff, m
    wheel_inertia: float    # J_R, kg m^2
    roll_gain: float        # m_s h_roll / K_roll, rad per m/s^2
    dt: float               # s
    k_dt: float             # k_wheel dt, -
    slip_speed: float       # m/s
    slip_ratio: float       # -
    slip_accel: float       # m/s^2
    hold_time: float        # max(slip_hold, dt), s
    torque_band: float      # N m
    tau_vy: float           # s
    tau_roll: float         # s
    road_k: float           # dt / tau_road, -
    force_k: float          # dt / tau_force, -
    deriv_k: float          # dt / tau_deriv, -


def constants(vehicle: VehicleParams, g: Gains, dt: float) -> Constants:
    """The :class:`Constants` of ``vehicle`` with gains ``g`` at step ``dt``."""
    geo, L = geometry(vehicle), vehicle.wheelbase
    share = np.array([vehicle.l_rear, vehicle.l_rear, vehicle.l_front, vehicle.l_front])
    return Constants(
        x=geo.x, y=geo.y, steer=geo.steer,
        brake_gain=np.ascontiguousarray(vehicle.brake_gain, dtype=float),
        fy_share=share / L * vehicle.mass / 2.0,
        radius=vehicle.effective_radius, wheel_inertia=vehicle.wheel_inertia,
        roll_gain=vehicle.sprung_mass * vehicle.roll_arm / vehicle.roll_stiffness,
        dt=dt, k_dt=g.k_wheel * dt, slip_speed=g.slip_speed, slip_ratio=g.slip_ratio,
        slip_accel=g.slip_accel, hold_time=max(g.slip_hold, dt), torque_band=g.torque_band,
        tau_vy=g.tau_vy, tau_roll=g.tau_roll, road_k=dt / g.tau_road,
        force_k=dt / g.tau_force, deriv_k=dt / g.tau_deriv)


STATE_ROWS = ("vx", "vy", "roll", "sin_grade", "sin_bank", "vref_prev", "dvref", "hold",
              "resid_time", "vref", "sin_phi")


class State(NamedTuple):
    """Per-vehicle state rows (n,) of one block, per-wheel rows (4, n), and the start flags."""

    vx: np.ndarray          # m/s, v_x at the CoG
    vy: np.ndarray          # m/s, v_y at the CoG
    roll: np.ndarray        # rad, phi
    sin_grade: np.ndarray   # -, sin(theta_r)
    sin_bank: np.ndarray    # -, sin(phi_r)
    vref_prev: np.ndarray   # m/s, last reference speed
    dvref: np.ndarray       # m/s^2, low-passed reference acceleration
    hold: np.ndarray        # s left with the wheel correction off
    resid_time: np.ndarray  # s the residual alone has flagged slip
    vref: np.ndarray        # m/s, this step's reference speed (scratch)
    sin_phi: np.ndarray     # -, this step's sin(phi) (scratch)
    omega_prev: np.ndarray  # (4, n) rad/s, last wheel speeds
    domega: np.ndarray      # (4, n) rad/s^2, low-passed wheel acceleration
    torque: np.ndarray      # (4, n) N m, this step's wheel torque (scratch)
    started: np.ndarray     # (n,) bool, the vehicle has had its first step


def new_state(n: int) -> State:
    """A zeroed :class:`State` for ``n`` vehicles: rows of one (11, n) and one (3, 4, n) block."""
    rows, wheels = np.zeros((len(STATE_ROWS), n)), np.zeros((3, 4, n))
    return State(*rows, *wheels, np.zeros(n, dtype=bool))


def _reference(s: State, i: SensorInputs, c: Constants) -> None:
    """Wheel speeds projected to the CoG, wheel torques and the reference speed v_ref, m/s
    (module doc); the first step of a vehicle starts v_x from the mean of the middle two."""
    for k in range(s.vx.shape[0]):
        r, vy = i.yaw_rate[k], s.vy[k]
        lo, hi, total, tsum = math.inf, -math.inf, 0.0, 0.0
        for w in range(4):
            cos_d, sin_d = steer_cos_sin(i.swa[k], c.steer[w])
            v = cog_vx(i.omega[w, k] * c.radius, vy, r, c.x[w], c.y[w], cos_d, sin_d)
            lo = v if w == 0 else minimum(lo, v)
            hi = v if w == 0 else maximum(hi, v)
            total = v if w == 0 else total + v
            t = torque(i.motor[w, k], i.brake[w, k], i.omega[w, k], c.brake_gain[w],
                       OMEGA_BRAKE)
            s.torque[w, k] = t
            tsum = t if w == 0 else tsum + t
        mid = ((total - lo) - hi) * 0.5
        vref = mid
        if tsum > c.torque_band:            # driving: the slowest wheel slips least
            vref = lo
        if tsum < -c.torque_band:           # braking: the fastest
            vref = hi
        s.vref[k] = vref
        if not s.started[k]:
            s.vx[k], s.vref_prev[k] = mid, vref
            for w in range(4):
                s.omega_prev[w, k] = i.omega[w, k]
            s.started[k] = True


def _longitudinal(s: State, i: SensorInputs, c: Constants) -> None:
    """v_x: prediction by eq. (1), wheel correction unless slipping, standstill, grade."""
    dt = c.dt
    for k in range(s.vx.shape[0]):
        r, ax, vref = i.yaw_rate[k], i.ax[k], s.vref[k]
        s.dvref[k] = s.dvref[k] + (((vref - s.vref_prev[k]) / dt - s.dvref[k]) * c.deriv_k)
        s.vref_prev[k] = vref
        accel = (r * s.vy[k] + ax) - s.sin_grade[k] * G   # a_x + r v_y - g sin(grade), eq. (1)
        resid = vref - s.vx[k]
        slip = abs(resid) > abs(s.vx[k]) * c.slip_ratio + c.slip_speed
        s.resid_time[k] = s.resid_time[k] + dt if slip else 0.0
        slip = slip and not s.resid_time[k] > RESYNC     # a lasting residual: re-synchronise
        slip = slip or abs(s.dvref[k] - accel) > c.slip_accel
        s.hold[k] = c.hold_time if slip else maximum(s.hold[k] - dt, 0.0)
        correct = not s.hold[k] > 0.0
        s.vx[k] = s.vx[k] + accel * dt
        if correct:
            s.vx[k] = s.vx[k] + resid * c.k_dt
        if at_rest(max_abs_wheel_speed(i.omega, k), s.vx[k], ax):   # zero-velocity update
            s.vx[k], s.vy[k], s.hold[k] = 0.0, 0.0, 0.0
            correct = True
        if correct:   # grade from the steady residual: sin = (a_x - dv_ref/dt + r v_y)/g
            sin_grade = minimum(maximum((((r * s.vy[k] + ax) - s.dvref[k]) / G), -0.5), 0.5)
            s.sin_grade[k] = s.sin_grade[k] + (sin_grade - s.sin_grade[k]) * c.road_k


def _lateral(s: State, i: SensorInputs, c: Constants) -> None:
    """Roll (complementary filter, eq. (13) steady state), bank, v_y (eq. (1))."""
    dt = c.dt
    for k in range(s.vx.shape[0]):
        r, ay = i.yaw_rate[k], i.ay[k]
        s.roll[k] = s.roll[k] + (((ay * c.roll_gain - s.roll[k]) / c.tau_roll
                                  + i.roll_rate[k]) * dt)
        sin_phi = math.sin(s.roll[k])
        s.sin_phi[k] = sin_phi
        level = ay - r * s.vx[k]                               # a_y - r v_x
        sin_bank = minimum(maximum(level / G - sin_phi, -0.5), 0.5)
        s.sin_bank[k] = s.sin_bank[k] + (sin_bank - s.sin_bank[k]) * c.road_k
        s.vy[k] = s.vy[k] + ((level - (sin_phi + s.sin_bank[k]) * G) - s.vy[k] / c.tau_vy) * dt


def _outputs(s: State, i: SensorInputs, c: Constants, o: Estimates) -> None:
    """F_x by eq. (7) with a filtered d omega/dt, F_y by the static axle split, the rest."""
    for k in range(s.vx.shape[0]):
        for w in range(4):
            rate = (i.omega[w, k] - s.omega_prev[w, k]) / c.dt
            s.domega[w, k] = s.domega[w, k] + (rate - s.domega[w, k]) * c.force_k
            s.omega_prev[w, k] = i.omega[w, k]
            o.fx[w, k] = (s.torque[w, k] - s.domega[w, k] * c.wheel_inertia) / c.radius
            o.fy[w, k] = (i.ay[k] - s.sin_phi[k] * G) * c.fy_share[w]
        o.vx[k], o.vy[k] = s.vx[k], s.vy[k]
        o.beta[k] = beta(s.vx[k], s.vy[k], V_MIN)
        o.yaw_rate[k], o.roll[k] = i.yaw_rate[k], s.roll[k]
        o.grade[k], o.bank[k] = math.asin(s.sin_grade[k]), math.asin(s.sin_bank[k])


reference, longitudinal = scalar(_reference), scalar(_longitudinal)
lateral, outputs = scalar(_lateral), scalar(_outputs)


@kernel
def _step(s: State, i: SensorInputs, c: Constants, o: Estimates) -> None:
    """One step of every vehicle, in place on ``s`` and ``o``: the four stages in order, each
    over the batch (a record passed into an inlined function costs a reference count per
    array it holds, so the stages are called once per step, not once per vehicle)."""
    reference(s, i, c)
    longitudinal(s, i, c)
    lateral(s, i, c)
    outputs(s, i, c, o)


class Variant:
    """Production-style velocity estimator for a batch of ``n`` vehicles (see module doc)."""

    def __init__(self, vehicle: VehicleParams, gains: Gains, n: int, dt: float, inputs,
                 outputs) -> None:
        self.vehicle, self.gains, self.n, self.dt = vehicle, gains, n, dt
        self.constants = constants(vehicle, gains, dt)
        self.state = new_state(n)
        self.inputs, self.outputs = inputs, outputs
        self.sensor_inputs, self.estimates = sensor_inputs(inputs), estimates(outputs)
        self._step = bind(_step, self.state, self.sensor_inputs, self.constants, self.estimates)

    def reset(self) -> None:
        for arr in self.state:
            arr[...] = 0

    primed = True
    """A step is :meth:`primed_calls` from the first on (the kernel starts the state)."""

    def primed_calls(self) -> tuple:
        """The bound calls of a step (the facade compiles them with its own,
        estimator.step_program)."""
        return (self._step,)

    def step(self) -> None:
        self._step()
