"""Self-calibration of the cornering stiffness (values ``cornering_scale``, both axles alike).

The accelerometer and the yaw gyro measure the axles' lateral forces, whatever the road's
bank (gravity is not a specific force): with the body forces of eqs. (2)-(3),
    m a_y = Y_F + Y_R,     J_z dr/dt = l_F Y_F - l_R Y_R - sum_i y_i X_i,
    Y_F = (m l_R a_y + J_z dr/dt + sum_i y_i X_i) / L,   Y_R = (m l_F a_y - ... ) / L,
m and J_z the vehicle file's times mass_scale (:mod:`.calibration_longitudinal`), a_y the
corrected specific force less g sin(phi_hat) (the body's roll tilts the sensor).  In the
linear range each axle's force is its stiffness times its slip angle, Y_F = c C_F alpha_F,
Y_R = c C_R alpha_R (C_F, C_R the vehicle file's axle sums, c the common scale), and the slip
angles' difference needs no v_y:
    alpha_F - alpha_R = delta_F - L r / v_x,
so that  z = delta_F - L r / v_x = (1/c) x + z_0,  x = Y_F / C_F - Y_R / C_R  (rad),
a line (:mod:`.line_fit`, window T_window) whose slope is 1/c; z_0 takes a steering-angle
offset.  The window holds x of the vehicle file's m and J_z (x / mass_scale, the yaw moment
of the wheels' X_i divided by mass_scale), and c = mass_scale / slope with the mass_scale of
the step: a mass learnt while the window fills does not leave its earlier value in it.
x is the understeer part of the steering angle (the understeer gradient times a_y): a car
that steers neutrally (l_R C_R = l_F C_F) gives x = 0 and nothing to learn.
Slope and intercept are told apart only by curves both ways: one steady curve is one point,
and the fit would split it between them (banked_turn, one left turn: a slope of 0.70-0.93
for a true 1.0).  So the scale moves to 1/slope, with the time constant T_c, only while the
window's mean square of x on each side of 0 (``side``: the decayed sums of x^2 for x > 0
and x < 0 over the window's weight) is at least X2_MIN.
Samples while the claimed friction use (at mu_max) is below USE_MAX (eq. (12) linear on a
dry road; on a low-mu road the tire leaves its linear range at a lower use, and the learnt
scale falls: on paper_slalom, mu 0.45, it moves from the true 0.8 / 1.0 / 1.2 to 0.74 /
0.90 / 1.06), |v_x| >= V_MIN, and the yaw rate, a_y, wheel speeds and steering angle are
fresh.  dr/dt is the corrected gyro's difference and a_y is low-passed with it over
RATE_TIME.  Valid after 2 T_c of such samples.
Why one scale for both axles: with one per axle the fit needs the transients of curves
(in steady cornering Y_F / Y_R = l_R / l_F, and the two regressors are one); a set of tires
wears and is inflated alike.  What it takes as right: the steering ratio and v_x; z is a
small difference (on the saloon at 3.5 m/s^2 and 15 m/s, x is 0.4 deg of a 2.4 deg delta_F),
so 1 % of either moves c by about 6 %.
State: ``rate_lp`` rad/s^2, ``ay_lp`` m/s^2, ``r_before`` rad/s, ``primed``, ``time`` s,
``side`` (2, n) rad^2, the fit's sums (``fit``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from estimator.conventions import G
from estimator.jit import kernel, maximum, minimum
from estimator.observers import calibration as cal
from estimator.observers import line_fit
from estimator.observers.block import Block, record, row_starts
from estimator.vehicle_config import VehicleParams
from estimator.yamlfile import Section

RATE_TIME = 0.05
"""s, low-pass of dr/dt (gyro noise) and of a_y (the same lag)."""
USE_MAX = 0.5
"""-, largest claimed friction use (friction_bound, at mu_max) of a sample."""
V_MIN = 5.0
"""m/s, slowest speed of a sample."""
X2_MIN = 1.0e-6
"""rad^2, smallest mean square of x on each side of 0 over the window (x's RMS 0.06 deg: on
the saloon, curves of about 0.5 m/s^2 both ways)."""
SETTLED = 2.0
"""Time constants of learning before a value is valid."""

LAYOUT = (("rate_lp", 1), ("ay_lp", 1), ("r_before", 1), ("primed", 1), ("time", 1),
          ("side", 2), ("fit", line_fit.ROWS))
RATE_LP, AY_LP, R_BEFORE, PRIMED, TIME, SIDE, FIT = row_starts(LAYOUT)

PARAMS = np.dtype([("dt", "f8"), ("k_c", "f8"), ("k_rate", "f8"), ("decay", "f8"),
                   ("mass", "f8"), ("yaw_inertia", "f8"), ("l_front", "f8"), ("l_rear", "f8"),
                   ("wheel_y", "f8", (4,)), ("inv_c_front", "f8"), ("inv_c_rear", "f8"),
                   ("steering_ratio", "f8"), ("settled", "f8")])


@dataclass(frozen=True)
class CorneringGains:
    time: float     # s, T_c
    window: float   # s, T_window


def parse_cornering_gains(section: Section, dt: float) -> CorneringGains:
    return CorneringGains(
        time=cal.learning_time(section, "cornering_time", dt),
        window=cal.learning_time(section, "cornering_window", dt))


@kernel
def learn_cornering(state, params, values, valid, body_xy, yaw_rate, a_y, phi, swa, velocity,
                    use, fresh_yaw, fresh_ay, fresh_wheel, fresh_steer):
    """One step of the module doc for every vehicle.  ``body_xy`` (8, n) N of
    model.forces.body_forces; ``yaw_rate``, ``a_y`` (n,) corrected; ``phi`` (n,) rad, the roll
    estimate; ``swa`` (n,) rad, the steering-wheel angle; ``velocity`` (3, n); ``use`` (n,)
    the claimed friction use; ``fresh_*`` (n,) bool."""
    p = params[0]
    length = p.l_front + p.l_rear
    for k in range(yaw_rate.shape[0]):
        ay = a_y[k] - G * np.sin(phi[k])
        if state[PRIMED, k] < 0.5:
            state[PRIMED, k] = 1.0
            state[R_BEFORE, k] = yaw_rate[k]
            state[AY_LP, k] = ay
        rate = (yaw_rate[k] - state[R_BEFORE, k]) / p.dt
        state[R_BEFORE, k] = yaw_rate[k]
        state[RATE_LP, k] += (rate - state[RATE_LP, k]) * p.k_rate
        state[AY_LP, k] += (ay - state[AY_LP, k]) * p.k_rate
        vx = velocity[0, k]
        if not (fresh_yaw[k] and fresh_ay[k] and fresh_wheel[k] and fresh_steer[k]
                and use[k] < USE_MAX and abs(vx) >= V_MIN):
            continue
        scale = values[cal.MASS, k]
        moment_x = 0.0
        for i in range(4):
            moment_x += p.wheel_y[i] * body_xy[i, k]
        force = p.mass * state[AY_LP, k]                  # the file's mass: x / mass_scale
        moment = p.yaw_inertia * state[RATE_LP, k] + moment_x / scale
        y_front = (p.l_rear * force + moment) / length
        y_rear = (p.l_front * force - moment) / length
        x = y_front * p.inv_c_front - y_rear * p.inv_c_rear
        z = swa[k] / p.steering_ratio - length * yaw_rate[k] / vx
        line_fit.add_sample(state, FIT, k, x, z, p.decay)
        state[SIDE, k] = p.decay * state[SIDE, k] + (x * x if x > 0.0 else 0.0)
        state[SIDE + 1, k] = p.decay * state[SIDE + 1, k] + (x * x if x < 0.0 else 0.0)
        slope, _ = line_fit.slope_and_variance(state, FIT, k)
        weight = state[FIT, k]
        if (minimum(state[SIDE, k], state[SIDE + 1, k]) >= X2_MIN * weight
                and slope > 0.0):
            target = minimum(maximum(scale / slope, cal.LO[cal.CORNERING]),
                             cal.HI[cal.CORNERING])
            for axle in range(2):
                c = values[cal.CORNERING + axle, k]
                values[cal.CORNERING + axle, k] = c + p.k_c * (target - c)
            state[TIME, k] += p.dt
            if state[TIME, k] >= p.settled:
                valid[cal.V_CORNERING, k] = 1.0


class CorneringLearner:
    """The learner for n vehicles: ``state`` (Block of LAYOUT), ``params`` (record)."""

    def __init__(self, gains: CorneringGains, vehicle: VehicleParams, n: int,
                 dt: float) -> None:
        self.state = Block(LAYOUT, n)
        c = vehicle.cornering_stiffness
        self.params = record(PARAMS, dt=dt, k_c=dt / gains.time, k_rate=dt / RATE_TIME,
                             decay=1.0 - dt / gains.window, mass=vehicle.mass,
                             yaw_inertia=vehicle.yaw_inertia, l_front=vehicle.l_front,
                             l_rear=vehicle.l_rear, wheel_y=vehicle.wheel_y,
                             inv_c_front=1.0 / (c[0] + c[1]), inv_c_rear=1.0 / (c[2] + c[3]),
                             steering_ratio=vehicle.steering_ratio,
                             settled=SETTLED * gains.time)

    def reset(self, mask: np.ndarray | None = None) -> None:
        self.state.restart(None, mask)
