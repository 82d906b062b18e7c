"""Self-calibration of the mass and the longitudinal accelerometer bias, from the force balance
(values ``mass_scale``, ``ax_bias``).

The wheel observer's forces (eqs. (9)-(11)) hold each tire's force plus its rolling
resistance f_r F_z; the accelerometer reads the specific force, in which the grade does not
appear (gravity is not a specific force):
    f_x,meas = (sum_i X_i - f_r m g - C_x v_x |v_x|) / m + b_x,
X_i the wheels' forces along the body x axis (eqs. (2)-(3)).  With x = (sum_i X_i -
C_x v_x |v_x|) / (m_file mean_i s_i) (the forces of the learnt radii, :mod:`.calibration_radius`:
F_x = T / R) and y = f_x (a_x corrected by the learnt bias and for the body pitch):
  * mass: y = x / mass_scale + c is a line (:mod:`.line_fit`, window T_window); while the
    window holds both driving and braking force (the mean square of x on each side of 0,
    ``side``, at least SIDE_MIN), mass_scale moves to 1/slope with the time constant T_mass.
    One kind alone is one step of x, and the fit splits it between slope and intercept by
    the lags of its two sides (a fresh estimator's first acceleration on the compact's
    paper_sudden_steer: slope 0.88, a mass 13 % high, for a true 1.00).
    What it learns is m times the inverters' mean torque-scale error (the balance sees only
    T / m): what eq. (16) needs, F / m;
  * bias: b_x moves with the time constant T_bias to make y - x / mass_scale + f_r g zero,
    with the vehicle file's ``rolling_resistance`` f_r (the tire's data-sheet coefficient; an
    error of 0.002 in it is 0.02 m/s^2 of bias, 0.1 deg of grade).
Neither needs the grade: it is why the bias can be told from the grade at all (the wheel-speed
reference of :mod:`.grade_loop` sees g sin(grade) + b_x as one).
Samples are taken while the wheels roll (|v_x| >= V_MIN, two or more used), no friction brake
acts (every pressure below P_BRAKE: the pads' torque is known only to the brake gain's
accuracy), the claimed friction use is below USE_MAX and the wheel speeds, motor torques,
brake pressures and a_x are fresh.  Valid after 2 time constants of samples (the mass: of
excitation).
State: ``mass_time``, ``bias_time`` s, ``side`` (2, n) m^2/s^4 (the decayed sums of x^2 for
x > 0 and x < 0), the fit's sums (``fit``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from estimator.conventions import G
from estimator.jit import kernel, maximum, minimum
from estimator.observers import calibration as cal
from estimator.observers import line_fit
from estimator.observers.block import Block, record, row_starts
from estimator.yamlfile import Section

V_MIN = 3.0
"""m/s, slowest speed of a sample (rolling resistance is fully developed above walking pace)."""
P_BRAKE = 5.0e4
"""Pa, largest brake pressure of a sample (0.5 bar: the pads do not touch)."""
USE_MAX = 0.5
"""-, largest claimed friction use (friction_bound) at which a sample is taken."""
SIDE_MIN = 0.1
"""m^2/s^4, smallest mean square of x over the window on each side of 0 (0.3 m/s^2 RMS of
driving and of braking force)."""
SETTLED = 2.0
"""Time constants of learning before a value is valid."""

LAYOUT = (("mass_time", 1), ("bias_time", 1), ("side", 2), ("fit", line_fit.ROWS))
MASS_TIME, BIAS_TIME, SIDE, FIT = row_starts(LAYOUT)

PARAMS = np.dtype([("dt", "f8"), ("k_mass", "f8"), ("k_bias", "f8"), ("decay", "f8"),
                   ("rolling_g", "f8"), ("mass_settled", "f8"), ("bias_settled", "f8")])


@dataclass(frozen=True)
class LongitudinalGains:
    mass_time: float   # s, T_mass
    bias_time: float   # s, T_bias
    window: float      # s, T_window of the fit


def parse_longitudinal_gains(section: Section, dt: float) -> LongitudinalGains:
    return LongitudinalGains(
        mass_time=cal.learning_time(section, "mass_time", dt),
        bias_time=cal.learning_time(section, "ax_bias_time", dt),
        window=cal.learning_time(section, "mass_window", dt))


@kernel
def learn_mass_and_bias(state, params, values, valid, accel3, f_x, velocity, brake, used, use,
                        stopped, fresh_wheel, fresh_motor, fresh_brake, fresh_ax):
    """One step of the module doc for every vehicle.  ``accel3`` (3, n): eqs. (2)-(3) of the
    step, already divided by mass_scale (:func:`.calibration.scale_body_accel`); ``f_x`` (n,)
    m/s^2; ``brake`` (4, n) Pa; ``used``, ``use``, ``stopped`` (n,) of wheel_speed,
    friction_bound and standstill; ``fresh_*`` (n,) bool."""
    p = params[0]
    for k in range(f_x.shape[0]):
        fresh = fresh_wheel[k] and fresh_motor[k] and fresh_brake[k] and fresh_ax[k]
        pressure = maximum(maximum(brake[0, k], brake[1, k]), maximum(brake[2, k], brake[3, k]))
        if (not fresh or pressure >= P_BRAKE or use[k] >= USE_MAX or used[k] < 1.5
                or stopped[k] > 0.5 or abs(velocity[0, k]) < V_MIN):
            continue
        mean_scale = 0.25 * (values[cal.RADIUS, k] + values[cal.RADIUS + 1, k]
                             + values[cal.RADIUS + 2, k] + values[cal.RADIUS + 3, k])
        mass = values[cal.MASS, k]
        model = accel3[0, k] / mean_scale                 # x / mass_scale
        x = model * mass
        bias = values[cal.AX_BIAS, k] + p.k_bias * (f_x[k] - model + p.rolling_g)
        values[cal.AX_BIAS, k] = minimum(maximum(bias, cal.LO[cal.AX_BIAS]),
                                         cal.HI[cal.AX_BIAS])
        state[BIAS_TIME, k] += p.dt
        line_fit.add_sample(state, FIT, k, x, f_x[k], p.decay)
        state[SIDE, k] = p.decay * state[SIDE, k] + (x * x if x > 0.0 else 0.0)
        state[SIDE + 1, k] = p.decay * state[SIDE + 1, k] + (x * x if x < 0.0 else 0.0)
        slope, _ = line_fit.slope_and_variance(state, FIT, k)
        if (minimum(state[SIDE, k], state[SIDE + 1, k]) >= SIDE_MIN * state[FIT, k]
                and slope > 0.0):
            target = minimum(maximum(1.0 / slope, cal.LO[cal.MASS]), cal.HI[cal.MASS])
            values[cal.MASS, k] = mass + p.k_mass * (target - mass)
            state[MASS_TIME, k] += p.dt
        if state[MASS_TIME, k] >= p.mass_settled:
            valid[cal.V_MASS, k] = 1.0
        if state[BIAS_TIME, k] >= p.bias_settled:
            valid[cal.V_AX_BIAS, k] = 1.0


class LongitudinalLearner:
    """The learner for n vehicles: ``state`` (Block of LAYOUT), ``params`` (record);
    ``rolling_resistance`` (-) the vehicle file's f_r."""

    def __init__(self, gains: LongitudinalGains, rolling_resistance: float, n: int,
                 dt: float) -> None:
        self.state = Block(LAYOUT, n)
        self.params = record(PARAMS, dt=dt, k_mass=dt / gains.mass_time,
                             k_bias=dt / gains.bias_time, decay=1.0 - dt / gains.window,
                             rolling_g=rolling_resistance * G,
                             mass_settled=SETTLED * gains.mass_time,
                             bias_settled=SETTLED * gains.bias_time)

    def reset(self, mask: np.ndarray | None = None) -> None:
        self.state.restart(None, mask)
