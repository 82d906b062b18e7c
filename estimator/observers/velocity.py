"""Velocity observer: v_x, v_y and yaw rate r, sliding-mode observer of eqs. (15)-(19).

Kinematics (specific force, ISO roll phi > 0 left side up, bank phi_r > 0 left side up, grade
theta_r > 0 nose up; see :mod:`estimator.conventions`):
    a_x = v_x' - r v_y + g sin(theta_r)     ->  v_x' = r v_y + a_x - g sin(theta_r)
    a_y = v_y' + r v_x + g sin(phi_r) + g sin(phi)
                                            ->  v_y' = a_y - r v_x - g sin(phi) - g sin(phi_r)
Erratum fix: eqs. (1), (15), (16) write "+ g sin(phi_v + phi_r)".  For roll defined as above
the accelerometer, tilted with the body, picks up +g sin(phi) (a car standing on a left-up
bank reads a_y = g sin(phi_r + phi) > 0 while v_y' = 0), so the term enters v_y' with a minus.
The tires measure specific force too: F_y / m = a_y - g sin(phi) (the road reaction tilted by
the body roll is the only other force with a lateral component in body axes) and
F_x / m = a_x (drag included in F_x).  Hence the residuals compare like with like:
    e_x = a_x - F_x_hat / m,    e_y = a_y - g sin(phi_hat) - F_y_hat / m,    e_r = r - r_hat
(without the g sin(phi_hat) in e_y a steady roll would look like a force error).
Observer, eq. (16) with sign -> sign_eq of eq. (17) and the sine of notes item 3:
    v_x_hat' = r v_y_hat + a_x                      - l_x e_x - rho_x sign_eq(e_x, eta_x)
    v_y_hat' = -r v_x_hat + a_y - g sin(phi_hat)    - l_y e_y - rho_y sign_eq(e_y, eta_y)
    r_hat'   = M_z_hat / J_z                        + l_r e_r + rho_r sign_eq(e_r, eta_r)
r in the first two lines and in the slips behind F_x_hat, F_y_hat, M_z_hat is the measured yaw
rate; r_hat is the observer's (filtered) yaw rate.  The sliding terms
    u_x = -l_x e_x - rho_x sign_eq(e_x),  u_y = -l_y e_y - rho_y sign_eq(e_y)
are what stands in for the unknown inputs -g sin(theta_r), -g sin(phi_r) (eq. (20), u_1, u_2;
with this roll convention u_2 = -g sin(phi_r)); :mod:`estimator.observers.road_angles`
reconstructs the angles from them.  In the Lyapunov derivative, eq. (22), the second
disturbance term is u_2 times the *lateral* velocity error v_y~ (notes item 4; the paper
prints v_x~); with that, eqs. (23)-(27) give input-to-state stability with respect to
(u_1, u_2) as the paper states.

Observability (notes): grade is absent from a_x - F_x/m, so v_x is corrected only through the
drag term and, while cornering, through the slip-dependent F_y (coupled by r v_y); in straight
driving on a grade v_x drifts.  Measured figures are in docs/estimator.md.

Gain conditions (eqs. (25)-(26) and notes item 8), checked at load where parameters suffice:
  * each smoothed switch: rho dt / eta < 2 (notes item 8);
  * k_1 = k_x > 0 and k_2 = k_y > 0 (eq. (25), first line and positivity of A): l + rho > 0;
  * yaw loop: (l_r + rho_r/eta_r) dt < 2; here M_z_hat uses the measured r, so the yaw-rate
    coupling c_9 of eq. (24) is 0 and eq. (25)'s k_3 > c_9 + ... reduces to k_r > 0;
  * lateral loop: through eq. (12), dF_y/dv_y is at most sum(C_alpha)/v_min (linear tire,
    f <= 1, guarded speed of :mod:`estimator.model.slips`), so Euler needs
    (l_y + rho_y/eta_y) sum(C_alpha) / (m v_min) dt < 2.
  The remaining constants c_1..c_11 of eqs. (24)-(26) come from bounds on the error dynamics
  at an operating point (r, v_x, the slip sensitivities) that the paper takes from [16] and does
  not give; they cannot be checked from the parameters alone (docs/estimator.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from estimator.conventions import G
from estimator.jit import bind, kernel, maximum, scalar
from estimator.observers.block import record
from estimator.observers.discrete import check_euler_gain, check_switch
from estimator.vehicle_config import VehicleParams
from estimator.yamlfile import Section


@dataclass(frozen=True)
class VelocityGains:
    l_x: float      # -, feedback gain on a_x - F_x/m
    rho_x: float    # m/s^2, sliding gain
    eta_x: float    # m/s^2, sign_eq slope
    l_y: float
    rho_y: float
    eta_y: float
    l_r: float      # 1/s, feedback gain on r - r_hat
    rho_r: float    # rad/s^2
    eta_r: float    # rad/s


def parse_velocity_gains(sec: Section, vehicle: VehicleParams, dt: float,
                         v_min: float) -> VelocityGains:
    """Read and check the gains; ``v_min`` (m/s) is the slip guard of the same variant."""
    units = {"l_x": "", "rho_x": "m/s^2", "eta_x": "m/s^2", "l_y": "", "rho_y": "m/s^2",
             "eta_y": "m/s^2", "l_r": "1/s", "rho_r": "rad/s^2", "eta_r": "rad/s"}
    vals = {key: (sec.positive(key, unit=unit) if key.startswith("eta")
                  else sec.number(key, lo=0.0, unit=unit)) for key, unit in units.items()}
    sec.done()
    g = VelocityGains(**vals)
    for axis in "xyr":
        rho, eta, l = vals[f"rho_{axis}"], vals[f"eta_{axis}"], vals[f"l_{axis}"]
        check_switch(sec, f"rho_{axis}", rho, eta, dt)
        if l + rho <= 0.0:
            raise sec.error(f"l_{axis}", f"l_{axis} + rho_{axis} must be > 0 (eq. (25): k > 0)")
    check_euler_gain(sec, "l_r", g.l_r + g.rho_r / g.eta_r, dt, "l_r + rho_r/eta_r")
    lateral = (g.l_y + g.rho_y / g.eta_y) * float(np.sum(vehicle.cornering_stiffness)) / (
        vehicle.mass * v_min)
    check_euler_gain(sec, "l_y", lateral, dt,
                     "(l_y + rho_y/eta_y) sum(C_alpha)/(m v_min), the lateral loop at v_min,")
    return g


def _sideslip(vx: float, vy: float, v_min: float) -> float:
    """beta = atan2(v_y, max(|v_x|, v_min)), rad: the low-speed guard keeps beta -> 0 at
    standstill instead of atan2(0, 0) jumping with noise; forwards and backwards alike."""
    return math.atan2(vy, maximum(abs(vx), v_min))


beta = scalar(_sideslip)
"""beta(vx, vy, v_min), rad, for kernels."""


@kernel
def sideslip(vx: np.ndarray, vy: np.ndarray, v_min: float, out: np.ndarray) -> np.ndarray:
    """beta, rad, per vehicle (n,): see :func:`_sideslip`."""
    for k in range(out.shape[0]):
        out[k] = beta(vx[k], vy[k], v_min)
    return out


@scalar
def _switch(e: float, l_signed: float, rho_signed: float, eta: float) -> float:
    """Eq. (16)/(17) feedback of one error: e (l + rho / (|e| + eta)), signed as eq. (16)."""
    return (rho_signed / (abs(e) + eta) + l_signed) * e


PARAMS = np.dtype([(name, "f8") for name in (
    "l_x", "rho_x", "eta_x", "l_y", "rho_y", "eta_y", "l_r", "rho_r", "eta_r", "dt")])
"""The gains of :class:`VelocityGains` and the step dt, s, as one record for :func:`_step`."""


def velocity_params(gains: VelocityGains, dt: float) -> np.ndarray:
    return record(PARAMS, dt=dt, **{f.name: getattr(gains, f.name) for f in fields(gains)})


@kernel
def _step(rows, sliding, params, ax, ay, r, phi, accel3):
    """Eqs. (16)-(19), explicit Euler, in place on ``rows`` (3, n) [v_x; v_y; r_hat] and
    ``sliding`` (3, n) [u_x; u_y; u_r]; ``params`` a record of :data:`PARAMS`."""
    p = params[0]
    dt = p.dt
    for k in range(rows.shape[1]):
        vx, vy, r_hat, rk = rows[0, k], rows[1, k], rows[2, k], r[k]
        ay_level = math.sin(phi[k]) * -G + ay[k]             # a_y - g sin(phi_hat)
        u_x = _switch(ax[k] - accel3[0, k], -p.l_x, -p.rho_x, p.eta_x)
        u_y = _switch(ay_level - accel3[1, k], -p.l_y, -p.rho_y, p.eta_y)
        u_r = _switch(rk - r_hat, p.l_r, p.rho_r, p.eta_r)
        sliding[0, k], sliding[1, k], sliding[2, k] = u_x, u_y, u_r
        rows[0, k] = vx + (ax[k] + vy * rk + u_x) * dt      # v_x' = a_x + r v_y + u_x
        rows[1, k] = vy + (ay_level - vx * rk + u_y) * dt   # v_y' = a_y - g sin(phi) - r v_x + u_y
        rows[2, k] = r_hat + (accel3[2, k] + u_r) * dt      # r' = M_z / J_z + u_r


class VelocityObserver:
    """Eqs. (16)-(19) for n vehicles.  State ``rows`` (3, n) = [v_x; v_y; r_hat] (m/s, m/s,
    rad/s) with (n,) views ``vx``, ``vy``, ``r_hat``; ``state`` is the same seen as (n, 3) and
    ``vx_col``, ``vy_col`` as (n, 1).  ``sliding_rows`` (3, n) holds [u_x; u_y; u_r] of the last
    step (m/s^2, m/s^2, rad/s^2), ``sliding`` the same seen as (n, 3)."""

    def __init__(self, vehicle: VehicleParams, gains: VelocityGains, n: int, dt: float):
        self.gains = gains
        self.dt = dt
        self.params = velocity_params(gains, dt)
        self.rows = np.zeros((3, n))
        self.sliding_rows = np.zeros((3, n))
        self.state, self.sliding = self.rows.T, self.sliding_rows.T
        self.vx, self.vy, self.r_hat = self.rows[0], self.rows[1], self.rows[2]
        self.vx_col, self.vy_col = self.state[:, 0:1], self.state[:, 1:2]

    def reset(self) -> None:
        self.rows.fill(0.0)
        self.sliding_rows.fill(0.0)

    def reset_vehicles(self, mask: np.ndarray, vx: np.ndarray, r: np.ndarray) -> None:
        """Restart the vehicles where ``mask`` (n,) is True at v_x = ``vx``, v_y = 0, r = ``r``."""
        self.rows[0, mask] = vx[mask]
        self.rows[1, mask] = 0.0
        self.rows[2, mask] = r[mask]
        self.sliding_rows[:, mask] = 0.0

    def step(self, ax: np.ndarray, ay: np.ndarray, r: np.ndarray, phi: np.ndarray,
             accel3: np.ndarray) -> None:
        """``ax``, ``ay`` (n,) m/s^2 specific force, ``r`` (n,) measured yaw rate, ``phi`` (n,)
        estimated roll, ``accel3`` (3, n) = [F_x/m; F_y/m; M_z/J_z] from the current estimate
        (model.forces with scale (1/m, 1/m, 1/J_z))."""
        _step(self.rows, self.sliding_rows, self.params, ax, ay, r, phi, accel3)

    def bound_step(self, ax: np.ndarray, ay: np.ndarray, r: np.ndarray, phi: np.ndarray,
                   accel3: np.ndarray):
        """:meth:`step` on these arrays as a call without arguments (estimator.jit.bind)."""
        return bind(_step, self.rows, self.sliding_rows, self.params, ax, ay, r, phi, accel3)
