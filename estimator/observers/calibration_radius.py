"""Self-calibration of the wheels' relative rolling radii (values ``radius_scale``).

The wheel speeds are corrected before the chain (omega radius_scale, :mod:`.calibration`), so
the wheel-speed residuals eps_i of :mod:`.wheel_speed` (slip-corrected, projected to the CoG)
hold what is left of each wheel's radius error.  While driving straight (all four wheels used,
|v_x| >= V_REL, |r| <= R_STRAIGHT, |f_x| and |a_y| <= A_STRAIGHT, the claimed friction use
below USE_MAX, wheel speeds and a_x fresh) each wheel's departure from the four's mean,
d_i = eps_i - mean_j eps_j, is its radius error relative to the others, d_i / v_x; each scale
moves against it with the time constant T_rel:
    s_i <- s_i (1 - dt/T_rel d_i / v_x)
(sum_i d_i = 0: the step leaves the mean scale alone).  Valid after 2 T_rel of such driving
(e^-2: 14 % of the first error left): the relative radii; their mean stays as restored.

The mean radius is not learnt: none of what the car measures gives it to the 0.3 % it would
need (0.06 m/s at 20 m/s), measured on the simulator:
  * the force balance sees only R m (F_x = T/R, a = F/m; :mod:`.calibration_longitudinal`
    learns that product as the mass);
  * a fit of the wheels' acceleration on the accelerometer's is confounded by the grade's
    changes, which correlate with a drive's accelerations over any window long enough to fit
    (paper_sudden_steer's road: a true 1.000 fitted as 1.028);
  * a fit of the rear wheels' speed difference on r b_R (the yaw rate's kinematics) is
    confounded by the curve's load transfer, which moves each rear tire's slip by more than
    the radius error (drive_cycle: a true +1.0 % read as -1.1 to -4.8 %).
A speed reference the car does not have (GNSS) would be needed.
State: ``rel_time`` s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from estimator.jit import kernel, maximum, minimum
from estimator.observers import calibration as cal
from estimator.observers.block import Block, record, row_starts
from estimator.yamlfile import Section

V_REL = 5.0
"""m/s, slowest speed for the relative radii (a radius error is d_i / v_x)."""
R_STRAIGHT = 0.05
"""rad/s, largest yaw rate of straight driving."""
A_STRAIGHT = 1.5
"""m/s^2, largest |f_x| and |a_y| of straight driving (the linear slip correction holds)."""
USE_MAX = 0.5
"""-, largest claimed friction use (friction_bound) at which a sample is taken."""
SETTLED = 2.0
"""Time constants of learning before a value is valid."""

LAYOUT = (("rel_time", 1),)
(REL_TIME,) = row_starts(LAYOUT)

PARAMS = np.dtype([("dt", "f8"), ("k_rel", "f8"), ("rel_settled", "f8")])


@dataclass(frozen=True)
class RadiusGains:
    relative_time: float   # s, T_rel


def parse_radius_gains(section: Section, dt: float) -> RadiusGains:
    return RadiusGains(
        relative_time=section.number("radius_relative_time", lo=10 * dt, hi=3600.0, unit="s"))


@kernel
def learn_radii(state, params, values, valid, residual, used, velocity, yaw_rate, f_x, a_y,
                use, fresh_wheel, fresh_ax):
    """One step of the module doc for every vehicle.  ``values``, ``valid``: the calibration
    blocks (:mod:`.calibration`); ``residual`` (4, n), ``used`` (n,) of :mod:`.wheel_speed`;
    ``velocity`` (3, n); ``yaw_rate``, ``f_x``, ``a_y`` (n,) corrected inputs; ``use`` (n,)
    the claimed friction use; ``fresh_*`` (n,) bool."""
    p = params[0]
    for k in range(used.shape[0]):
        vx = velocity[0, k]
        if (fresh_wheel[k] and fresh_ax[k] and use[k] < USE_MAX and used[k] > 3.5
                and abs(vx) >= V_REL and abs(yaw_rate[k]) <= R_STRAIGHT
                and abs(f_x[k]) <= A_STRAIGHT and abs(a_y[k]) <= A_STRAIGHT):
            mean = 0.25 * (residual[0, k] + residual[1, k] + residual[2, k] + residual[3, k])
            for i in range(4):
                s = values[cal.RADIUS + i, k] * (1.0 - p.k_rel * (residual[i, k] - mean) / vx)
                values[cal.RADIUS + i, k] = minimum(maximum(s, cal.LO[cal.RADIUS]),
                                                    cal.HI[cal.RADIUS])
            state[REL_TIME, k] += p.dt
            if state[REL_TIME, k] >= p.rel_settled:
                valid[cal.V_RADIUS, k] = 1.0


class RadiusLearner:
    """The learner for n vehicles: ``state`` (Block of LAYOUT), ``params`` (record)."""

    def __init__(self, gains: RadiusGains, n: int, dt: float) -> None:
        self.state = Block(LAYOUT, n)
        self.params = record(PARAMS, dt=dt, k_rel=dt / gains.relative_time,
                             rel_settled=SETTLED * gains.relative_time)

    def reset(self, mask: np.ndarray | None = None) -> None:
        self.state.restart(None, mask)
