"""``ekf`` mode: extended Kalman filter with random-walk tire forces (the paper's ref. [6]).

A baseline on the same sensors as the paper's observer: the generic filter of
:mod:`estimator.filters.ekf` (predict with the Jacobian, one scalar measurement at a time) on the
vehicle model of :mod:`estimator.model.ekf_vehicle` (state, process, measurements; its
docstring has the equations).  Per step and vehicle, in this order: steering, torques and
locked wheels; predict; the wheel speeds, the standstill zero-velocity update, yaw rate, roll
rate, a_x, a_y (ungated); the slip pseudo-measurement of each wheel and the lateral one of each
axle, each skipped for the step where its innovation exceeds ``gate`` standard deviations or
the model says it does not hold; grade and bank bounded to +-MAX_ROAD; P symmetrised.
All in one compiled kernel over the batch (:func:`_step`).

Known defect, kept so that the figures stay those of docs/accuracy.md (marked REAR_DVXG in
:func:`_step`): the rear axle's lateral pseudo-measurement uses, as the derivative of the
guarded speed |v_x|_g in v_x, the front axle's innovation variance times gate^2 instead of
sign(v_x) (the filter written as numpy calls reused one scratch array for both).  Its row's
v_x entry is therefore too small by a factor of about 1/(S gate^2).

Noise (section ``ekf:`` of config/observer.yaml): the process noise is diagonal,
Q = q^2 dt per state (roll angle (q_roll dt)^2 dt); the initial covariance is
:data:`P0_VARIANCE`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from estimator.filters import ekf as kf
from estimator.jit import bind, kernel, maximum, scalar
from estimator.model import ekf_vehicle as model
from estimator.model.ekf_vehicle import (
    BANK,
    FX,
    FYF,
    FYR,
    GRADE,
    PHI,
    PHID,
    STAND_STD,
    V_MIN,
    VX,
    VY,
    K,
    R,
    W,
)
from estimator.model.geometry import at_rest, max_abs_wheel_speed
from estimator.observers.velocity import beta
from estimator.variants.records import Estimates, SensorInputs, estimates, sensor_inputs
from estimator.vehicle_config import VehicleParams
from estimator.yamlfile import Section

P0_VARIANCE = {VX: 4.0, VY: 1.0, R: 0.01, W: 0.01, FX: 1000.0 ** 2, FYF: 3000.0 ** 2,
               GRADE: 0.05 ** 2, PHI: 0.02 ** 2}
"""Initial variance per state (W, FX: each wheel; FYF: both axles; GRADE: grade and bank;
PHI: roll angle and rate), in the state's unit squared."""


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


def process_noise(g: Gains, dt: float) -> np.ndarray:
    """Diagonal of Q, (k,): q^2 dt per state, the roll angle (q_roll dt)^2 dt."""
    q = np.zeros(K)
    q[[VX, VY]] = g.q_accel ** 2 * dt
    q[R] = g.q_yaw ** 2 * dt
    q[W:W + 4] = g.q_omega ** 2 * dt
    q[FX:FX + 4] = g.q_fx ** 2 * dt
    q[[FYF, FYR]] = g.q_fy ** 2 * dt
    q[[GRADE, BANK]] = g.q_road ** 2 * dt
    q[PHID] = g.q_roll ** 2 * dt
    q[PHI] = (g.q_roll * dt) ** 2 * dt
    return q


def initial_variance() -> np.ndarray:
    """Diagonal of the initial P, (k,), from :data:`P0_VARIANCE`."""
    s = P0_VARIANCE
    p0 = np.zeros(K)
    p0[[VX, VY, R]] = [s[VX], s[VY], s[R]]
    p0[W:W + 4] = s[W]
    p0[FX:FX + 4] = s[FX]
    p0[[FYF, FYR]] = s[FYF]
    p0[[GRADE, BANK]] = s[GRADE]
    p0[[PHI, PHID]] = s[PHI]
    return p0


def _write_outputs(x: np.ndarray, o: Estimates, v: int) -> None:
    """The estimates of vehicle v from its state x (k,)."""
    o.vx[v], o.vy[v], o.yaw_rate[v] = x[VX], x[VY], x[R]
    o.beta[v] = beta(x[VX], x[VY], V_MIN)
    o.roll[v], o.grade[v], o.bank[v] = x[PHI], x[GRADE], x[BANK]
    for j in range(4):
        o.fx[j, v] = x[FX + j]
        o.fy[j, v] = model.axle_fy(x, j)


write_outputs = scalar(_write_outputs)


@kernel
def _step(f: kf.Filter, F: np.ndarray, Q: np.ndarray, i: SensorInputs, c: model.Constants,
          w: model.Work, o: Estimates) -> None:
    """One step of every vehicle, in place on ``f``, ``F``, ``w`` and ``o``."""
    stand2 = STAND_STD * STAND_STD
    for v in range(f.x.shape[0]):
        x, h = f.x[v], w.h[v]
        model.wheel_inputs(f, i, c, w, v)
        model.process(f, F, i, c, w, v)
        kf.predict_one(f, F, Q, v)
        for j in range(4):                  # eq. (7) through the process
            if not w.locked[j, v]:
                kf.update_state_one(f, v, W + j, i.omega[j, v] - x[W + j], c.r_omega2,
                                    math.inf)
        if at_rest(max_abs_wheel_speed(i.omega, v), x[VX], i.ax[v]):   # zero-velocity update
            kf.update_state_one(f, v, VX, -x[VX], stand2, math.inf)
            kf.update_state_one(f, v, VY, -x[VY], stand2, math.inf)
        kf.update_state_one(f, v, R, i.yaw_rate[v] - x[R], c.r_yaw2, math.inf)
        kf.update_state_one(f, v, PHID, i.roll_rate[v] - x[PHID], c.r_roll_rate2, math.inf)
        kf.update_one(f, v, h, model.accel_x(f, i, c, w, v), c.r_accel2, math.inf)
        kf.update_one(f, v, h, model.accel_y(f, i, c, w, v), c.r_accel2, math.inf)
        model.friction_use(f, i, c, w, v)
        for j in range(4):
            e, var, use = model.slip(f, c, w, v, j)
            if use:
                kf.update_one(f, v, h, e, var, c.gate2)
        vxg = maximum(abs(x[VX]), V_MIN)
        dvxg = 0.0 if vxg <= V_MIN else model.sign(x[VX])
        e, var, use = model.lateral(f, c, w, v, True, i.swa[v] * c.steer[0], vxg, dvxg)
        s = kf.innovation_variance(f, v, h, var)
        if use:
            kf.correct(f, v, e, s, c.gate2)
        # REAR_DVXG: the rear axle's row takes S gate^2 of the front's update as d|v_x|_g/dv_x
        e, var, use = model.lateral(f, c, w, v, False, 0.0, vxg, s * c.gate2)
        if use:
            kf.update_one(f, v, h, e, var, c.gate2)
        model.bound_road(f, v)
        kf.symmetrize_one(f, v)
        write_outputs(x, o, v)


class Variant:
    """EKF for a batch of ``n`` vehicles; covariances and Jacobians are (n, k, k) arrays."""

    def __init__(self, vehicle: VehicleParams, gains: Gains, n: int, dt: float, inputs,
                 outputs) -> None:
        self.vehicle, self.gains, self.n, self.dt = vehicle, gains, n, dt
        self.constants = model.constants(vehicle, gains, dt)
        self.filter = kf.new_filter(n, K)
        self.F = np.zeros((n, K, K))
        self.Q = process_noise(gains, dt)
        self.work = model.new_work(n)
        self.inputs, self.outputs = inputs, outputs
        self.sensor_inputs, self.estimates = sensor_inputs(inputs), estimates(outputs)
        self._step = bind(_step, self.filter, self.F, self.Q, self.sensor_inputs, self.constants,
                          self.work, self.estimates)
        self.reset()

    @property
    def x(self) -> np.ndarray:
        """State estimates (n, k), indices in :mod:`estimator.model.ekf_vehicle`."""
        return self.filter.x

    @property
    def P(self) -> np.ndarray:
        """Their covariances (n, k, k)."""
        return self.filter.P

    def reset(self) -> None:
        for arr in (*self.filter, *self.work):
            arr[...] = 0
        idx = np.arange(K)
        self.filter.P[:, idx, idx] = initial_variance()
        model.jacobian_constant_part(self.F, self.vehicle, self.dt)

    primed = True
    """A step is :meth:`primed_calls` from the first on (the kernel starts the state)."""

    def primed_calls(self) -> tuple:
        """The bound calls of a step (the facade compiles them with its own,
        estimator.step_program)."""
        return (self._step,)

    def step(self) -> None:
        self._step()
