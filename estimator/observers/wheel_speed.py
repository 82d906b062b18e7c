"""Slip-corrected wheel speeds as a v_x measurement: the residual and its gates.

Per wheel, the slip that the estimated force implies in the linear range of Dugoff's eq. (4)
(f(lambda) = 1: F_x = C_sigma sigma/(1 + sigma), so R omega/(1 + sigma) = R omega (1 - F_x/C_sigma))
gives the wheel-centre speed, projected to the CoG (geometry's ``cog_vx``, notes item 6):
    v_x,i = (R omega_i (1 - F_x,i/C_sigma,i) - (v_y + r x_i) sin d_i) / cos d_i + r y_i,
and the residual eps_i = v_x,i - v_x_hat (m/s).  A wheel is used while
  * slip model: the slip the linear correction misses is small.  Dugoff's f is a function of the
    friction use u = |F|/(mu_ref F_z) alone (model.dugoff.dugoff_f_of_use; F_z from eq. (6)),
    and the tire needs 1/f times the linear slip, so R |omega| |F_x|/C_sigma (1/f - 1) < slip_tol
    (and u < 1: a sliding tire's speed says nothing about v_x);
  * acceleration: R domega/dt, low-passed over ACCEL_TIME, within gate_accel of a_x + r v_y
    (spin-up and lock depart at once, before their residual leaves the gate);
  * residual: |eps_i| < gate_speed + gate_ratio |v_x| + widening.
The widening grows at GATE_GROWTH while no wheel is used but two or more rolling candidates
(inside the slip-model and acceleration gates) agree with each other (spread below the gate):
an estimate that left the wheels is caught again instead of being locked out; spinning or
locking wheels fail the acceleration gate or disagree.  Once a wheel is used it shrinks at twice
that rate (not at once: the gate would close before v_x has converged).  eps is the mean over
the used wheels (0 if none), the measurement of :mod:`.grade_loop`.
State: ``eps`` m/s, ``used`` wheels used, ``widening`` m/s, ``residual`` (4, n) m/s,
``omega_before`` (4, n) rad/s, ``wheel_accel`` (4, n) m/s^2 (low-passed R domega/dt).
"""

from __future__ import annotations

import math

import numpy as np

from estimator.jit import kernel, maximum, minimum
from estimator.model.dugoff import dugoff_f_of_use
from estimator.model.geometry import OMEGA_STOP, cog_vx, geometry
from estimator.observers.block import Block, record, row_starts
from estimator.vehicle_config import VehicleParams

ACCEL_TIME = 0.05
"""s, low-pass of the wheel accelerations for the acceleration gate."""
GATE_GROWTH = 2.0
"""m/s per s: growth of the residual gate's widening (the shrinking is twice this)."""
OMEGA_ROLLING = OMEGA_STOP
"""rad/s: a candidate for the widening turns at least this fast (geometry's OMEGA_STOP: below
it a wheel is stopped)."""

LAYOUT = (("eps", 1), ("used", 1), ("widening", 1), ("residual", 4), ("omega_before", 4),
          ("wheel_accel", 4))
EPS, USED, WIDENING, RESIDUAL, OMEGA_BEFORE, WHEEL_ACCEL = row_starts(LAYOUT)

PARAMS = np.dtype([
    ("wheel_x", "f8", (4,)),       # m, wheel positions from the CoG
    ("wheel_y", "f8", (4,)),       # m
    ("radius", "f8"),              # m, R_eff
    ("dt", "f8"),                  # s
    ("accel_k", "f8"),             # -, dt/ACCEL_TIME
    ("inv_mu_ref", "f8"),          # -, 1/mu_ref of the friction use
    ("slip_tol", "f8"),            # m/s
    ("gate_speed", "f8"),          # m/s
    ("gate_ratio", "f8"),          # -
    ("gate_accel", "f8"),          # m/s^2
    ("growth", "f8"),              # m/s^2, GATE_GROWTH
])


def wheel_speed_params(vehicle: VehicleParams, dt: float, mu_ref: float, slip_tol: float,
                       gate_speed: float, gate_ratio: float, gate_accel: float) -> np.ndarray:
    geo = geometry(vehicle)
    return record(PARAMS, wheel_x=geo.x, wheel_y=geo.y,
                  radius=vehicle.effective_radius, dt=dt,
                  accel_k=dt / ACCEL_TIME, inv_mu_ref=1.0 / mu_ref, slip_tol=slip_tol,
                  gate_speed=gate_speed, gate_ratio=gate_ratio, gate_accel=gate_accel,
                  growth=GATE_GROWTH)


@kernel
def wheel_residual(state, params, fx, fy, load, c_sigma, omega, velocity, r, ax, cos_d, sin_d):
    """The residuals, gates and widening of the module doc into ``state``.  ``fx``, ``fy``
    (4, n) N, ``load`` (4, n) N (>= 100), ``c_sigma`` (4, n) N (each tire's at its load,
    model.tire_stiffness), ``omega`` (4, n) rad/s, ``velocity`` (3, n)
    [v_x; v_y; r_hat], ``r`` (n,) the measured yaw rate, rad/s, ``ax`` (n,) m/s^2,
    ``cos_d``, ``sin_d`` (4, n) of the steering angles."""
    p = params[0]
    for k in range(r.shape[0]):
        vx, vy = velocity[0, k], velocity[1, k]
        gate = abs(vx) * p.gate_ratio + p.gate_speed + state[WIDENING, k]
        accel_body = r[k] * vy + ax[k]       # a_x + r v_y: without the grade estimate, which
        n_used, total = 0.0, 0.0             # must not gate its own correction
        n_cand, hi, lo = 0.0, -math.inf, math.inf
        for i in range(4):
            rim = omega[i, k] * p.radius
            slip_speed = fx[i, k] / c_sigma[i, k] * rim   # R omega sigma/(1 + sigma), linear
            v = rim - slip_speed
            v = cog_vx(v, vy, r[k], p.wheel_x[i], p.wheel_y[i], cos_d[i, k], sin_d[i, k]) - vx
            state[RESIDUAL + i, k] = v
            # slip model (not hypot: slower)
            f = dugoff_f_of_use(math.sqrt(fx[i, k] * fx[i, k] + fy[i, k] * fy[i, k])
                                / load[i, k] * p.inv_mu_ref)
            use = 1.0 if f > 0.0 and abs(slip_speed) * (1.0 - f) < p.slip_tol * f else 0.0
            # acceleration (the car's up to g sin(grade): gate_accel covers grades)
            rate = (omega[i, k] - state[OMEGA_BEFORE + i, k]) * (p.radius / p.dt)
            state[OMEGA_BEFORE + i, k] = omega[i, k]
            d = state[WHEEL_ACCEL + i, k] + (rate - state[WHEEL_ACCEL + i, k]) * p.accel_k
            state[WHEEL_ACCEL + i, k] = d
            if abs(d - accel_body) > p.gate_accel:
                use = 0.0
            if use > 0.5 and abs(omega[i, k]) >= OMEGA_ROLLING:   # a candidate for widening
                n_cand += 1.0
                hi, lo = maximum(hi, v), minimum(lo, v)
            if abs(v) >= gate:
                use = 0.0
            n_used += use
            total += v * use
        state[USED, k] = n_used
        widening = state[WIDENING, k]
        if n_cand > 1.5 and hi - lo < gate - widening:
            widening = widening + p.growth * p.dt
        if n_used > 0.5:
            widening = maximum(widening - 2.0 * p.growth * p.dt, 0.0)
        state[WIDENING, k] = widening
        state[EPS, k] = total / maximum(n_used, 1.0)


class WheelSpeedResidual:
    """The residual for n vehicles: ``state`` (Block of LAYOUT), ``params`` (record of PARAMS)."""

    def __init__(self, vehicle: VehicleParams, n: int, dt: float, mu_ref: float,
                 slip_tol: float, gate_speed: float, gate_ratio: float,
                 gate_accel: float) -> None:
        self.state = Block(LAYOUT, n)
        self.params = wheel_speed_params(vehicle, dt, mu_ref, slip_tol, gate_speed, gate_ratio,
                                         gate_accel)

    def reset(self) -> None:
        """Everything but the wheel-acceleration filter (:meth:`start` sets that)."""
        self.state.restart(("eps", "used", "widening"))

    def start(self, omega: np.ndarray, mask: np.ndarray | None = None) -> None:
        """No wheel acceleration at the first step: the last wheel speeds are ``omega``."""
        if mask is None:
            np.copyto(self.state.omega_before, omega)
            self.state.restart(("wheel_accel",))
        else:
            self.state.omega_before[:, mask] = omega[:, mask]
            self.state.restart(("wheel_accel",), mask)

    def reset_vehicles(self, mask: np.ndarray, omega: np.ndarray) -> None:
        self.state.restart(("eps", "used", "widening"), mask)
        self.start(omega, mask)
