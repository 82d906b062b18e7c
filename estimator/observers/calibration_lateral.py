"""Self-calibration of the yaw-gyro and lateral accelerometer biases (values
``yaw_rate_bias``, ``ay_bias``).

Yaw gyro, at rest: while :mod:`.standstill` holds the car at rest the true yaw rate is 0, so
the corrected gyro reading is what is left of its bias; b_r moves against it with the time
constant T_yaw.  Valid after 2 T_yaw of rest.  While driving it is not learnt: the other
kinematic yaw rate, (v_RR - v_RL) / b_R from the rear wheels, carries the relative radius
error times v_x / b_R (0.1 % at 20 m/s is 0.012 rad/s, more than the bias).

Lateral accelerometer, by time scale: a_y - (dv_y/dt + r v_x) = g sin(bank) + b_y, and nothing
the car measures tells a bank held for minutes from a bias (the lateral tire forces balance
both alike).  The rule: what the bank loop of :mod:`.road_bank` holds for longer than T_ay of
driving (|v_x| >= V_MIN, fresh a_y, not at the friction limit) is bias,
    b_y <- b_y + dt/T_ay g sin(bank_hat),
and the corrected a_y gives the bank loop the rest.  A bank that lasts longer than T_ay (a
crowned motorway) moves into b_y: the bank output then reads the departure from the road's
usual bank, while v_y and beta, which see only a_y - g sin(bank) - b_y, are unchanged.  Valid
after 2 T_ay of driving.
State: ``rest_time``, ``drive_time`` s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from estimator.conventions import G
from estimator.jit import kernel, maximum, minimum
from estimator.observers import calibration as cal
from estimator.observers.block import Block, record, row_starts
from estimator.yamlfile import Section

V_MIN = 5.0
"""m/s, slowest speed at which the bank loop's slow part is taken as bias."""
SETTLED = 2.0
"""Time constants of learning before a value is valid."""

LAYOUT = (("rest_time", 1), ("drive_time", 1))
REST_TIME, DRIVE_TIME = row_starts(LAYOUT)

PARAMS = np.dtype([("dt", "f8"), ("k_yaw", "f8"), ("k_ay", "f8"), ("yaw_settled", "f8"),
                   ("ay_settled", "f8")])


@dataclass(frozen=True)
class LateralGains:
    yaw_bias_time: float   # s, T_yaw
    ay_bias_time: float    # s, T_ay


def parse_lateral_gains(section: Section, dt: float) -> LateralGains:
    return LateralGains(
        yaw_bias_time=cal.learning_time(section, "yaw_bias_time", dt),
        ay_bias_time=cal.learning_time(section, "ay_bias_time", dt))


@kernel
def learn_lateral_biases(state, params, values, valid, yaw_rate, sin_bank, velocity, rest,
                         hold, fresh_yaw, fresh_ay):
    """One step of the module doc for every vehicle.  ``yaw_rate`` (n,) the corrected gyro,
    rad/s; ``sin_bank`` (n,) of road_bank; ``velocity`` (3, n); ``rest`` (n,) 1 at rest
    (standstill); ``hold`` (n,) > 0 while friction_fade holds the bank loop; ``fresh_*``."""
    p = params[0]
    for k in range(yaw_rate.shape[0]):
        if rest[k] > 0.5 and fresh_yaw[k]:
            bias = values[cal.YAW_BIAS, k] + p.k_yaw * yaw_rate[k]
            values[cal.YAW_BIAS, k] = minimum(maximum(bias, cal.LO[cal.YAW_BIAS]),
                                              cal.HI[cal.YAW_BIAS])
            state[REST_TIME, k] += p.dt
            if state[REST_TIME, k] >= p.yaw_settled:
                valid[cal.V_YAW_BIAS, k] = 1.0
        if abs(velocity[0, k]) >= V_MIN and fresh_ay[k] and hold[k] <= 0.0:
            bias = values[cal.AY_BIAS, k] + p.k_ay * G * sin_bank[k]
            values[cal.AY_BIAS, k] = minimum(maximum(bias, cal.LO[cal.AY_BIAS]),
                                             cal.HI[cal.AY_BIAS])
            state[DRIVE_TIME, k] += p.dt
            if state[DRIVE_TIME, k] >= p.ay_settled:
                valid[cal.V_AY_BIAS, k] = 1.0


class LateralLearner:
    """The learner for n vehicles: ``state`` (Block of LAYOUT), ``params`` (record)."""

    def __init__(self, gains: LateralGains, n: int, dt: float) -> None:
        self.state = Block(LAYOUT, n)
        self.params = record(PARAMS, dt=dt, k_yaw=dt / gains.yaw_bias_time,
                             k_ay=dt / gains.ay_bias_time,
                             yaw_settled=SETTLED * gains.yaw_bias_time,
                             ay_settled=SETTLED * gains.ay_bias_time)

    def reset(self, mask: np.ndarray | None = None) -> None:
        self.state.restart(None, mask)
