"""Standstill: zero-velocity update and the road angles of a car at rest.

At rest eq. (12)'s slips are 0/0 and the velocity loop has nothing to observe, so v_x and v_y
would drift with the accelerometer bias.  The car is taken to be at rest when
    max_i |omega_i| < OMEGA_STOP,  |LP(a_x)| < A_STOP  and  (|v_x| < V_STOP  or  both held T_STOP)
(the three thresholds and tests are :mod:`estimator.model.geometry`'s; the low-pass and the
time rule are this observer's.  LP: first-order low-pass over AX_TIME; four wheels stopped at
speed with a decelerating body are a locked slide, not rest).  Then v_x = v_y = 0, the grade
rate is 0, and the road angles relax with ``rest_time`` to the specific force at rest (the
body's roll phi_hat taken out):
    sin(theta_r) -> a_x/g,      sin(phi_r) -> a_y/g - sin(phi_hat).
With four stopped wheels (at rest or locked) v_x is not allowed below 0: locked wheels do not
reverse.  State: ``ax_lp`` m/s^2, ``stopped`` s that the wheel and a_x tests have held, ``rest``
and ``wheels_stopped`` (0 or 1) the last step's tests (the bank loop reads ``rest``, the outputs
``wheels_stopped``).  f_x of :mod:`.pitch` stands in for a_x.
"""

from __future__ import annotations

import math

import numpy as np

from estimator.conventions import G
from estimator.jit import kernel, maximum
from estimator.model.geometry import accel_quiet, max_abs_wheel_speed, speed_low, wheels_stopped
from estimator.observers import grade_loop as grade
from estimator.observers import road_bank as bank
from estimator.observers.block import Block, record, row_starts

T_STOP = 1.0
"""s: the |v_x| < V_STOP part of the test is excused once the wheel and a_x tests have held
this long (the slopes a car parks on, up to 11 deg, keep the low-passed |a_x| below A_STOP)."""
AX_TIME = 0.3
"""s, low-pass of a_x for the test (the body pitches back after stopping)."""

LAYOUT = (("ax_lp", 1), ("stopped", 1), ("rest", 1), ("wheels_stopped", 1))
AX_LP, STOPPED, REST, WHEELS_STOPPED = row_starts(LAYOUT)

PARAMS = np.dtype([("dt", "f8"), ("ax_k", "f8"), ("rest_k", "f8")])


def standstill_params(rest_time: float, dt: float) -> np.ndarray:
    return record(PARAMS, dt=dt, ax_k=dt / AX_TIME, rest_k=dt / rest_time)


@kernel
def zero_velocity_update(state, params, omega, ax, ay, phi, velocity, grade_state,
                         bank_state):
    """The test and, at rest, the updates of the module doc, in place on ``velocity`` (3, n)
    [v_x; v_y; r_hat], the grade loop's and the bank's states.  ``omega`` (4, n) rad/s,
    ``ax``, ``ay`` (n,) m/s^2, ``phi`` (n,) the roll angle, rad."""
    p = params[0]
    for k in range(ax.shape[0]):
        still = wheels_stopped(max_abs_wheel_speed(omega, k))
        state[WHEELS_STOPPED, k] = 1.0 if still else 0.0
        if still:
            velocity[0, k] = maximum(velocity[0, k], 0.0)      # locked wheels do not reverse
        state[AX_LP, k] = state[AX_LP, k] + (ax[k] - state[AX_LP, k]) * p.ax_k
        still = still and accel_quiet(state[AX_LP, k])
        state[STOPPED, k] = state[STOPPED, k] + p.dt if still else 0.0
        still = still and (speed_low(velocity[0, k]) or state[STOPPED, k] > T_STOP)
        state[REST, k] = 1.0 if still else 0.0
        if still:
            velocity[0, k] = 0.0
            velocity[1, k] = 0.0
            grade_state[grade.RATE, k] = 0.0
            s = grade_state[grade.SIN_GRADE, k]
            grade_state[grade.SIN_GRADE, k] = s + (ax[k] * (1.0 / G) - s) * p.rest_k
            s = bank_state[bank.SIN_BANK, k]
            bank_state[bank.SIN_BANK, k] = s + (ay[k] * (1.0 / G) - math.sin(phi[k]) - s) * p.rest_k


class Standstill:
    """The test for n vehicles: ``state`` (Block of LAYOUT), ``params`` (record of PARAMS)."""

    def __init__(self, rest_time: float, n: int, dt: float) -> None:
        self.state = Block(LAYOUT, n)
        self.params = standstill_params(rest_time, dt)

    def reset(self) -> None:
        self.state.restart()

    def reset_vehicles(self, mask: np.ndarray) -> None:
        """The low-pass and the timer restart; the last step's tests are kept (the next step
        sets them again)."""
        self.state.restart(("ax_lp", "stopped"), mask)
