"""Self-calibration of the wheels' relative rolling radii (values ``radius_scale``).

The wheel speeds are corrected before the chain (omega radius_scale, :mod:`.calibration`), so
the wheel-speed residuals eps_i of :mod:`.wheel_speed` (slip-corrected, projected to the CoG)
hold what is left of each wheel's radius error.  The learner reads them with the slip taken
at each wheel's own load,
    e_i = eps_i + R omega_i F_x,i (1/C_sigma,i - 1/C_sigma(F_z,i))
(:mod:`estimator.model.tire_stiffness` at the eq. (6) load of :mod:`.friction_bound`;
C_sigma,i the stiffness eps_i was taken with): load transfer makes a loaded wheel slip less
for the same force (after the drive cycle, eight cars with +-2 % radius errors: relative
errors 0.06-0.26 % left with the constant C_sigma, 0.003-0.023 % at the wheels' loads).

Relative radii, from straight driving: while all four wheels are used, |v_x| >= V_REL,
|r| <= R_STRAIGHT, |f_x| <= A_STRAIGHT, |a_y| <= A_LATERAL, the claimed friction use is below
USE_MAX and wheel speeds, torques and a_x are fresh, each wheel's departure from the four's
mean, d_i = e_i - mean_j e_j, is its radius error relative to the others, d_i / v_x; each
scale moves against it with the time constant T_rel:
    s_i <- s_i (1 - dt/T_rel d_i / v_x)
(sum_i d_i = 0: the step leaves the mean scale alone).  Valid after 2 T_rel of such driving
(e^-2: 14 % of the first error left); their mean stays as restored.

The mean radius is not learnt: none of what the car measures gives it to the 0.3 % it would
need (0.06 m/s at 20 m/s).  Measured on the simulator's drive_cycle and paper_sudden_steer:
  * the force balance sees only R m (F_x = T/R, a = F/m; :mod:`.calibration_longitudinal`
    learns that product as the mass);
  * a fit of the wheels' acceleration on the accelerometer's is confounded by the grade's
    changes, which correlate with a drive's accelerations (paper_sudden_steer's road: a true
    1.000 fitted as 1.028);
  * a fit of the rear wheels' speed difference on r b_R (the unsteered axle's kinematics,
    v_RR - v_RL = r b_R, the radius error scaling it) needs each rear tire's slip to about
    1e-4: with the slip at the wheel's load it reads a true +1.0 % as +0.8 % on seed 0, but
    the inverters' per-wheel torque-scale errors (a few %) put the two wheels' force, and so
    slip, apart by more (seed 3: the learnt mean radius 2.7 % off).
A speed reference the car does not have (GNSS) would be needed.
State: ``rel_time`` s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from estimator.jit import kernel, maximum, minimum, scalar
from estimator.model.tire_stiffness import stiffness_at_load, tire_stiffness_params
from estimator.observers import calibration as cal
from estimator.observers.block import Block, record, row_starts
from estimator.vehicle_config import VehicleParams
from estimator.yamlfile import Section

V_REL = 5.0
"""m/s, slowest speed for the relative radii (a radius error is d_i / v_x)."""
R_STRAIGHT = 0.05
"""rad/s, largest yaw rate of straight driving."""
A_STRAIGHT = 3.0
"""m/s^2, largest |f_x| of the relative radii's samples (the linear slip correction holds)."""
A_LATERAL = 1.5
"""m/s^2, largest |a_y| of straight driving."""
USE_MAX = 0.5
"""-, largest claimed friction use (friction_bound) at which a sample is taken."""
SETTLED = 2.0
"""Time constants of learning before a value is valid."""

LAYOUT = (("rel_time", 1),)
(REL_TIME,) = row_starts(LAYOUT)

PARAMS = np.dtype([("dt", "f8"), ("k_rel", "f8"), ("rel_settled", "f8"), ("radius", "f8"),
                   ("c_sigma0", "f8", (4,)), ("inv_fz0", "f8", (4,)), ("p_sigma", "f8")])


@dataclass(frozen=True)
class RadiusGains:
    relative_time: float   # s, T_rel


def parse_radius_gains(section: Section, dt: float) -> RadiusGains:
    return RadiusGains(
        relative_time=cal.learning_time(section, "radius_relative_time", dt))


@scalar
def load_slip_speed(p, i, rim, fx, c_sigma, load):
    """m/s: R omega F_x (1/C_sigma - 1/C_sigma(F_z)) of wheel i, the speed its slip at its own
    load differs by from the slip taken with ``c_sigma``."""
    c_load = stiffness_at_load(p.c_sigma0[i], load * p.inv_fz0[i], p.p_sigma)
    return rim * fx * (1.0 / c_sigma - 1.0 / maximum(c_load, 1.0))


@kernel
def learn_radii(state, params, values, valid, residual, used, velocity, omega, fx, c_sigma,
                load, yaw_rate, f_x, a_y, use, fresh_wheel, fresh_motor, fresh_ax):
    """One step of the module doc for every vehicle.  ``values``, ``valid``:
    the calibration blocks (:mod:`.calibration`); ``residual`` (4, n), ``used`` (n,) of
    :mod:`.wheel_speed`; ``velocity`` (3, n); ``omega`` (4, n) rad/s, the corrected wheel
    speeds; ``fx`` (4, n) N, the wheel observer's forces; ``c_sigma`` (4, n) N, the
    stiffnesses the residuals were taken with; ``load`` (4, n) N, eq. (6); ``yaw_rate``,
    ``f_x``, ``a_y`` (n,) corrected inputs; ``use`` (n,) the claimed friction use;
    ``fresh_*`` (n,) bool."""
    p = params[0]
    for k in range(used.shape[0]):
        vx = velocity[0, k]
        if not (fresh_wheel[k] and fresh_motor[k] and used[k] > 3.5 and abs(vx) >= V_REL):
            continue
        e0 = residual[0, k] + load_slip_speed(p, 0, omega[0, k] * p.radius, fx[0, k],
                                              c_sigma[0, k], load[0, k])
        e1 = residual[1, k] + load_slip_speed(p, 1, omega[1, k] * p.radius, fx[1, k],
                                              c_sigma[1, k], load[1, k])
        e2 = residual[2, k] + load_slip_speed(p, 2, omega[2, k] * p.radius, fx[2, k],
                                              c_sigma[2, k], load[2, k])
        e3 = residual[3, k] + load_slip_speed(p, 3, omega[3, k] * p.radius, fx[3, k],
                                              c_sigma[3, k], load[3, k])
        if (fresh_ax[k] and use[k] < USE_MAX and abs(yaw_rate[k]) <= R_STRAIGHT
                and abs(f_x[k]) <= A_STRAIGHT and abs(a_y[k]) <= A_LATERAL):
            mean = 0.25 * (e0 + e1 + e2 + e3)
            for i in range(4):
                e = e0 if i == 0 else e1 if i == 1 else e2 if i == 2 else e3
                s = values[cal.RADIUS + i, k] * (1.0 - p.k_rel * (e - mean) / vx)
                values[cal.RADIUS + i, k] = minimum(maximum(s, cal.LO[cal.RADIUS]),
                                                    cal.HI[cal.RADIUS])
            state[REL_TIME, k] += p.dt
            if state[REL_TIME, k] >= p.rel_settled:
                valid[cal.V_RADIUS, k] = 1.0


class RadiusLearner:
    """The learner for n vehicles: ``state`` (Block of LAYOUT), ``params`` (record)."""

    def __init__(self, gains: RadiusGains, vehicle: VehicleParams, n: int, dt: float) -> None:
        self.state = Block(LAYOUT, n)
        tire = tire_stiffness_params(vehicle)[0]
        self.params = record(PARAMS, dt=dt, k_rel=dt / gains.relative_time,
                             rel_settled=SETTLED * gains.relative_time,
                             radius=vehicle.effective_radius, c_sigma0=tire["c_sigma0"],
                             inv_fz0=tire["inv_fz0"], p_sigma=tire["p_sigma"])

    def reset(self, mask: np.ndarray | None = None) -> None:
        self.state.restart(None, mask)
