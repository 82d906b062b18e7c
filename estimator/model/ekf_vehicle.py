"""The vehicle model of the ``ekf`` mode: state layout, process, measurements, Jacobians.

State (k = 17 per vehicle; indices below):

    x = [v_x, v_y, r, omega_1..4, F_x1..4, F_yF, F_yR, theta_r, phi_r, phi, dphi/dt]

(F_yF, F_yR: lateral force per axle in the wheel frames, split equally left/right;
theta_r, phi_r: road grade and bank; phi: roll angle.)

Process (explicit Euler of step dt; forces and road angles are random walks):
    dv_x/dt = r*v_y + a_x - g*sin(theta_r)                         eq. (1), line 1
    dv_y/dt = a_y - r*v_x - g*sin(phi) - g*sin(phi_r)              eq. (1), line 2, ISO roll sign
                                                                    (estimator.conventions)
    dr/dt   = M_z(F_x, F_y, delta)/J_z,  dM_z/dF_xi = x_i sin d_i - y_i cos d_i,
             dM_z/dF_yi = x_i cos d_i + y_i sin d_i                 eqs. (1)-(2)
    domega_i/dt = (T_i - R_eff*F_xi)/J_R                           eq. (7)
    dphi/dt = phi_dot; dphi_dot/dt = (-C_roll*phi_dot - K_roll*phi + m_s*h_roll*a_y)/J_x  eq. (13)
A braked wheel turning slower than OMEGA_BRAKE is locked: the static brake torque is unknown, so
its eq. (7) neither predicts nor corrects (its omega state is set to the sensor's).
Measurements, each an innovation e = z - h(x), its Jacobian row and variance:
    omega_i (wheel speed sensors; through eq. (7) they observe F_xi), yaw rate r, roll rate;
    standstill (model.geometry.at_rest): v_x = v_y = 0, std STAND_STD (zero-velocity update);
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
A pseudo-measurement is not used where the tire's friction use |F|/(mu_max F_z) (F_z from
eq. (6)) exceeds ``util_max``, or (slip only) the slip measured against the current estimate
exceeds ``slip_max`` (tire saturation, wheel spin or lock: the linear model is wrong there).

Per-vehicle functions (jit scalars, vehicle v) over the records :class:`Constants` and
:class:`Work`, the filter's :class:`estimator.filters.ekf.Filter` and the facade's buffers
(:mod:`estimator.variants.records`); each measurement function writes its Jacobian row into
``w.h[v]`` and returns (innovation, variance, use).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from estimator.conventions import G
from estimator.filters.ekf import Filter
from estimator.jit import maximum, minimum, scalar
from estimator.model.forces import body_x, body_y
from estimator.model.geometry import centre_vx, geometry, steer_cos_sin
from estimator.model.loads import normal_load, normal_load_coefficients
from estimator.observers.wheel_force import torque
from estimator.variants.records import SensorInputs
from estimator.vehicle_config import VehicleParams

VX, VY, R = 0, 1, 2
W = 3          # omega_1..4 at 3..6
FX = 7         # F_x1..4 at 7..10
FYF, FYR = 11, 12
GRADE, BANK, PHI, PHID = 13, 14, 15, 16
K = 17
V_MIN = 0.5
"""Low-speed guard, m/s (lateral pseudo-measurement and beta)."""
OMEGA_BRAKE = 1.0
"""omega_b of the smoothed brake-torque sign (observers.wheel_force.torque), rad/s."""
STAND_STD = 0.02
"""m/s, std of the zero-velocity measurement at standstill."""
MAX_ROAD = 0.35
"""Bound of the grade and bank states, rad (20 deg; roads are steeper nowhere)."""
MIN_LOAD = 100.0
"""N, lower bound of F_z in the friction use."""


class Constants(NamedTuple):
    """Vehicle and measurement-noise constants of the model, by name."""

    x: np.ndarray           # (4,) m, wheel positions (model.geometry)
    y: np.ndarray           # (4,) m
    steer: np.ndarray       # (4,) rad/rad, road-wheel angle per steering-wheel angle
    brake_gain: np.ndarray  # (4,) N m/Pa
    inv_cs: np.ndarray      # (4,) 1/N, 1/C_sigma,i
    load_c0: np.ndarray     # (4,) N, eq. (6) F_z = c0 + c_ax a_x + c_ay a_y
    load_cax: np.ndarray    # (4,) kg
    load_cay: np.ndarray    # (4,) kg
    inv_caf: float          # 1/(2 C_alpha,F), rad/N
    inv_car: float          # 1/(2 C_alpha,R), rad/N
    radius: float           # R_eff, m
    wheel_inertia: float    # J_R, kg m^2
    yaw_inertia: float      # J_z, kg m^2
    mass: float             # m, kg
    drag: float             # C_x, N s^2/m^2
    roll_stiffness: float   # K_roll, N m/rad
    roll_damping: float     # C_roll, N m s/rad
    roll_inertia: float     # J_x, kg m^2
    roll_drive: float       # m_s h_roll, kg m
    l_front: float          # l_F, m
    l_rear: float           # l_R, m
    dt: float               # s
    r_omega2: float         # (rad/s)^2, wheel-speed noise variance
    r_accel2: float         # (m/s^2)^2, accelerometer noise variance
    r_yaw2: float           # (rad/s)^2
    r_roll_rate2: float     # (rad/s)^2
    slip_std: float         # m/s
    slip_rel: float         # -
    lat_std: float          # m/s
    lat_rel: float          # -
    gate2: float            # -, squared innovation gate of the pseudo-measurements
    util_max: float         # -
    slip_max: float         # -
    inv_mu: float           # 1/mu_max
    axle_cap: float         # mu_max util_max, -


def constants(vehicle: VehicleParams, gains, dt: float) -> Constants:
    """The :class:`Constants` of ``vehicle`` with the ``ekf`` mode's ``gains`` at ``dt``."""
    p, g, geo = vehicle, gains, geometry(vehicle)
    c0, cax, cay = normal_load_coefficients(p)
    return Constants(
        x=geo.x, y=geo.y, steer=geo.steer,
        brake_gain=np.ascontiguousarray(p.brake_gain, dtype=float),
        inv_cs=1.0 / p.long_stiffness.astype(float), load_c0=c0, load_cax=cax, load_cay=cay,
        inv_caf=1.0 / (2.0 * p.cornering_stiffness[0]),
        inv_car=1.0 / (2.0 * p.cornering_stiffness[2]),
        radius=p.effective_radius, wheel_inertia=p.wheel_inertia, yaw_inertia=p.yaw_inertia,
        mass=p.mass, drag=p.drag_coefficient, roll_stiffness=p.roll_stiffness,
        roll_damping=p.roll_damping, roll_inertia=p.roll_inertia,
        roll_drive=p.sprung_mass * p.roll_arm, l_front=p.l_front, l_rear=p.l_rear, dt=dt,
        r_omega2=g.r_omega ** 2, r_accel2=g.r_accel ** 2, r_yaw2=g.r_yaw ** 2,
        r_roll_rate2=g.r_roll_rate ** 2, slip_std=g.slip_std, slip_rel=g.slip_rel,
        lat_std=g.lat_std, lat_rel=g.lat_rel, gate2=g.gate ** 2, util_max=g.util_max,
        slip_max=g.slip_max, inv_mu=1.0 / g.mu_max, axle_cap=g.mu_max * g.util_max)


class Work(NamedTuple):
    """Per-step quantities of the model (scratch) and the start flags."""

    cos_d: np.ndarray       # (4, n) cos of the steering angles
    sin_d: np.ndarray       # (4, n) sin of the steering angles
    torque: np.ndarray      # (4, n) N m, wheel torques (observers.wheel_force.torque)
    fz: np.ndarray          # (4, n) N, eq. (6) loads bounded below by MIN_LOAD
    util: np.ndarray        # (4, n) -, friction use |F_x|/(mu_max F_z)
    locked: np.ndarray      # (4, n) bool, braked and below OMEGA_BRAKE
    started: np.ndarray     # (n,) bool, the vehicle has had its first step
    xd: np.ndarray          # (n, k) dx/dt of the process
    h: np.ndarray           # (n, k) Jacobian row of the current measurement


def new_work(n: int) -> Work:
    """A zeroed :class:`Work` for ``n`` vehicles."""
    z4 = np.zeros((5, 4, n))
    return Work(*z4, np.zeros((4, n), dtype=bool), np.zeros(n, dtype=bool), np.zeros((n, K)),
                np.zeros((n, K)))


def jacobian_constant_part(F: np.ndarray, vehicle: VehicleParams, dt: float) -> None:
    """The state-independent entries of F = I + dt A (n, k, k), in place; :func:`process`
    writes the others at every step."""
    p, idx = vehicle, np.arange(K)
    F[...] = 0.0
    F[:, idx, idx] = 1.0
    F[:, W + np.arange(4), FX + np.arange(4)] = -dt * p.effective_radius / p.wheel_inertia
    F[:, PHI, PHID] = dt
    F[:, PHID, PHI] = -dt * p.roll_stiffness / p.roll_inertia
    F[:, PHID, PHID] = 1.0 - dt * p.roll_damping / p.roll_inertia
    F[:, R, FYR] = -dt * p.l_rear / p.yaw_inertia


def _axle_fy(x: np.ndarray, wheel: int) -> float:
    """F_y of one wheel, N: half its axle's state."""
    return x[FYF] * 0.5 if wheel < 2 else x[FYR] * 0.5


def _sign(a: float) -> float:
    """np.sign on a float (NaN for NaN)."""
    if a > 0.0:
        return 1.0
    if a < 0.0:
        return -1.0
    return a


axle_fy, sign = scalar(_axle_fy), scalar(_sign)


def _wheel_inputs(f: Filter, i: SensorInputs, c: Constants, w: Work, v: int) -> None:
    """Steering cos/sin, wheel torques and locked wheels of vehicle v; on its first step v_x
    from the mean wheel speed and omega from the sensors; a locked wheel's omega state is the
    sensor's."""
    x = f.x[v]
    for j in range(4):
        w.cos_d[j, v], w.sin_d[j, v] = steer_cos_sin(i.swa[v], c.steer[j])
        w.torque[j, v] = torque(i.motor[j, v], i.brake[j, v], i.omega[j, v], c.brake_gain[j],
                                OMEGA_BRAKE)
        w.locked[j, v] = abs(i.omega[j, v]) < OMEGA_BRAKE and i.brake[j, v] > 0.0
    if not w.started[v]:
        total = ((i.omega[0, v] + i.omega[1, v]) + i.omega[2, v]) + i.omega[3, v]
        x[VX] = (total / 4.0) * c.radius
        for j in range(4):
            x[W + j] = i.omega[j, v]
        w.started[v] = True
    for j in range(4):
        if w.locked[j, v]:
            x[W + j] = i.omega[j, v]


def _process(f: Filter, F: np.ndarray, i: SensorInputs, c: Constants, w: Work, v: int) -> None:
    """x <- x + dt f(x) (module doc) and the state-dependent entries of F[v]."""
    x, xd, Fv, dt = f.x[v], w.xd[v], F[v], c.dt
    vx, vy, r = x[VX], x[VY], x[R]
    mz, dfy_front = 0.0, 0.0
    for j in range(4):
        cd, sd = w.cos_d[j, v], w.sin_d[j, v]
        dmz_fx = sd * c.x[j] - cd * c.y[j]          # dM_z/dF_x,j  (eq. (2))
        dmz_fy = cd * c.x[j] + sd * c.y[j]          # dM_z/dF_y,j
        term = x[FX + j] * dmz_fx + axle_fy(x, j) * dmz_fy
        mz = term if j == 0 else mz + term
        if j == 0:
            dfy_front = dmz_fy
        elif j == 1:
            dfy_front = dfy_front + dmz_fy
        Fv[R, FX + j] = dmz_fx * (dt / c.yaw_inertia)
        xd[W + j] = 0.0 if w.locked[j, v] else (
            (w.torque[j, v] - x[FX + j] * c.radius) / c.wheel_inertia)      # eq. (7)
    xd[VX] = (r * vy + i.ax[v]) - math.sin(x[GRADE]) * G
    xd[VY] = (i.ay[v] - r * vx) - (math.sin(x[PHI]) + math.sin(x[BANK])) * G
    xd[R] = mz / c.yaw_inertia
    xd[PHI] = x[PHID]
    xd[PHID] = ((x[PHID] * -c.roll_damping - x[PHI] * c.roll_stiffness)
                + i.ay[v] * c.roll_drive) / c.roll_inertia                  # eq. (13)
    Fv[VX, VY], Fv[VX, R] = r * dt, vy * dt
    Fv[VX, GRADE] = math.cos(x[GRADE]) * (-G * dt)
    Fv[VY, VX], Fv[VY, R] = r * -dt, vx * -dt
    Fv[VY, PHI] = math.cos(x[PHI]) * (-G * dt)
    Fv[VY, BANK] = math.cos(x[BANK]) * (-G * dt)
    Fv[R, FYF] = dfy_front * (0.5 * dt / c.yaw_inertia)
    for j in range(K):
        x[j] = x[j] + xd[j] * dt


def _clear(h: np.ndarray) -> None:
    for j in range(h.shape[0]):
        h[j] = 0.0


wheel_inputs, process, clear = scalar(_wheel_inputs), scalar(_process), scalar(_clear)


def _body_force(x: np.ndarray, w: Work, v: int, lateral: bool) -> float:
    """sum_i X_i (or Y_i if ``lateral``) of eqs. (2)-(3), N: the tire forces of state x (k,)
    in body axes (model.forces.body_x / body_y)."""
    total = 0.0
    for j in range(4):
        cd, sd = w.cos_d[j, v], w.sin_d[j, v]
        fx, fy = x[FX + j], axle_fy(x, j)
        term = body_y(fx, fy, cd, sd) if lateral else body_x(fx, fy, cd, sd)
        total = term if j == 0 else total + term
    return total


body_force = scalar(_body_force)


def _accel_x(f: Filter, i: SensorInputs, c: Constants, w: Work, v: int) -> float:
    """a_x = (sum X_i - C_x v_x|v_x|)/m, eq. (3) with drag (notes item 5): innovation;
    Jacobian row in w.h[v]."""
    x, h, m = f.x[v], w.h[v], c.mass
    clear(h)
    for j in range(4):
        h[FX + j] = w.cos_d[j, v] / m
    h[FYF] = (w.sin_d[0, v] + w.sin_d[1, v]) * (-0.5 / m)
    h[VX] = abs(x[VX]) * (-2.0 * c.drag / m)
    return i.ax[v] - (body_force(x, w, v, False) - (abs(x[VX]) * x[VX]) * c.drag) / m


def _accel_y(f: Filter, i: SensorInputs, c: Constants, w: Work, v: int) -> float:
    """a_y = sum Y_i/m + g sin(phi), eq. (3) as a specific force: innovation; row in w.h[v]."""
    x, h, m = f.x[v], w.h[v], c.mass
    clear(h)
    for j in range(4):
        h[FX + j] = w.sin_d[j, v] / m
    h[FYF] = (w.cos_d[0, v] + w.cos_d[1, v]) * (0.5 / m)
    h[FYR] = 1.0 / m
    h[PHI] = math.cos(x[PHI]) * G
    return i.ay[v] - (body_force(x, w, v, True) / m + math.sin(x[PHI]) * G)


def _friction_use(f: Filter, i: SensorInputs, c: Constants, w: Work, v: int) -> None:
    """F_z by eq. (6) (at least MIN_LOAD) and |F_x|/(mu_max F_z) per wheel into w."""
    for j in range(4):
        load = normal_load(i.ax[v], i.ay[v], c.load_c0[j], c.load_cax[j], c.load_cay[j])
        w.fz[j, v] = maximum(load, MIN_LOAD)
        w.util[j, v] = (abs(f.x[v, FX + j]) / w.fz[j, v]) * c.inv_mu


def _slip(f: Filter, c: Constants, w: Work, v: int, j: int) -> tuple[float, float, bool]:
    """Slip pseudo-measurement of wheel j (eq. (4) linear): (innovation, variance, use)."""
    x, h = f.x[v], w.h[v]
    cd, sd = w.cos_d[j, v], w.sin_d[j, v]
    vel = centre_vx(x[VX], x[VY], x[R], c.x[j], c.y[j], cd, sd)      # v_wx (notes item 6)
    speed = abs(vel)
    implied = x[FX + j] * c.inv_cs[j]                                # F_x/C_sigma
    rim = x[W + j] * c.radius
    e = (speed * implied + vel) - rim
    std = (abs(implied) * speed) * c.slip_rel + c.slip_std
    clear(h)
    h[W + j] = c.radius
    slope = sign(vel) * implied + 1.0              # d|v| s/dv taken with sign(v)
    h[VX] = -(slope * cd)
    h[VY] = -(slope * sd)
    h[R] = -((sd * c.x[j] - cd * c.y[j]) * slope)
    h[FX + j] = speed * -c.inv_cs[j]
    use = w.util[j, v] < c.util_max and abs(rim - vel) < maximum(speed, V_MIN) * c.slip_max
    return e, std * std, use


def _lateral(f: Filter, c: Constants, w: Work, v: int, front: bool, delta: float,
             vxg: float, dvxg: float) -> tuple[float, float, bool]:
    """Lateral pseudo-measurement of one axle (eq. (4) linearised, times |v_x|_g ``vxg``,
    whose derivative in v_x is ``dvxg``): (innovation, variance, use)."""
    x, h = f.x[v], w.h[v]
    state = FYF if front else FYR
    inv_c = c.inv_caf if front else c.inv_car
    arm = c.l_front if front else -c.l_rear
    a = x[state] * inv_c - delta if front else x[state] * inv_c
    e = -((a * vxg + x[VY]) + x[R] * arm)
    clear(h)
    h[VX], h[VY], h[R], h[state] = a * dvxg, 1.0, arm, vxg * inv_c
    std = (abs(x[state]) * (inv_c * c.lat_rel)) * vxg + c.lat_std
    wheel = 0 if front else 2
    use = abs(x[state]) < (w.fz[wheel, v] + w.fz[wheel + 1, v]) * c.axle_cap
    return e, std * std, use


def _bound_road(f: Filter, v: int) -> None:
    """Grade and bank within +-MAX_ROAD."""
    for j in (GRADE, BANK):
        f.x[v, j] = minimum(maximum(f.x[v, j], -MAX_ROAD), MAX_ROAD)


accel_x, accel_y, friction_use = scalar(_accel_x), scalar(_accel_y), scalar(_friction_use)
slip, lateral, bound_road = scalar(_slip), scalar(_lateral), scalar(_bound_road)
