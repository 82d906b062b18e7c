"""Standstill: zero-velocity update and the road angles of a car at rest.

At rest eq. (12)'s slips are 0/0 and the velocity loop has nothing to observe, so v_x and v_y
would drift with the accelerometer bias.  The car is taken to be at rest when
    max_i |omega_i| < OMEGA_STOP,  |mean_i omega_i| < OMEGA_CREEP,  |LP(a_x)| < A_STOP
    and  (|v_x| < V_STOP  or  all held T_STOP)
(OMEGA_STOP, A_STOP, V_STOP and their tests are :mod:`estimator.model.geometry`'s; the mean
test, the low-pass and the time rule are this observer's.  LP: first-order low-pass over
AX_TIME; four wheels stopped at speed with a decelerating body are a locked slide, not rest).
The mean test sees a car pull away.  OMEGA_STOP (0.3 m/s at the rim) tells stopped wheels from
rolling ones, but a car pulling away at 0.5-1 m/s^2 needs 0.3-0.6 s to reach it, and rest held
v_x at 0 and relaxed the grade to a_x/g, the pull-away's acceleration, all that time
(drive_cycle: rest ended 0.45 s after the car started, v_x 0.3 m/s low, the grade 2.6 deg
off).  R mean_i omega_i is the car's speed (at creep the slip R omega F_x/C_sigma is below a
mm/s) and averages the wheels' noise.  To enter rest the mean must be below OMEGA_CREEP/2
(hysteresis: as the car pulls away the noisy mean crosses OMEGA_CREEP back and forth for a few
steps, and each return to rest set v_x to 0 again).  At rest v_x = v_y = 0, the grade rate is
0, and the road angles relax with ``rest_time`` to the specific force at rest (the body's roll
phi_hat taken out):
    sin(theta_r) -> a_x/g,      sin(phi_r) -> a_y/g - sin(phi_hat).
The test sees the motion R OMEGA_CREEP / a after it began (0.1 s at 0.5 m/s^2), and over that
time the relaxation took the acceleration for a slope: by up to R OMEGA_CREEP / (g rest_time)
(0.6 deg at 0.5 s, whatever a is).  So when rest ends sin(theta_r) goes back to its value
grade_loop's ROLLBACK_TIME before (0.25 s: all of it for a >= 0.2 m/s^2), the grade loop's own
rollback (:func:`.grade_loop.grade_before`).
With four stopped wheels (at rest or locked) v_x is not allowed below 0: locked wheels do not
reverse.  Wheels that turn backwards together below OMEGA_STOP (mean_i omega_i <= -OMEGA_CREEP)
are not locked but rolling back (a hill start before the torque builds, or reversing), and v_x
follows them below 0 (the clamp held it at 0 while the car rolled back at up to 0.3 m/s).
State: ``ax_lp`` m/s^2, ``stopped`` s that the wheel and a_x tests have held, ``rest``
and ``wheels_stopped`` (0 or 1) the last step's tests (the bank loop reads ``rest``, the outputs
``wheels_stopped``).  f_x of :mod:`.pitch` stands in for a_x.
"""

from __future__ import annotations

import math

import numpy as np

from estimator.conventions import G
from estimator.jit import kernel, maximum, scalar
from estimator.model.geometry import accel_quiet, max_abs_wheel_speed, speed_low, wheels_stopped
from estimator.observers import grade_loop as grade
from estimator.observers import road_bank as bank
from estimator.observers.block import Block, record, row_starts

T_STOP = 1.0
"""s: the |v_x| < V_STOP part of the test is excused once the wheel and a_x tests have held
this long (the slopes a car parks on, up to 11 deg, keep the low-passed |a_x| below A_STOP)."""
AX_TIME = 0.3
"""s, low-pass of a_x for the test (the body pitches back after stopping)."""
OMEGA_CREEP = 0.15
"""rad/s, bound of |mean_i omega_i| at rest (0.05 m/s at a 0.33 m rim): six standard deviations
of the four wheels' mean at 0.05 rad/s of noise per wheel (the simulator's tone-wheel jitter,
ekf's r_omega), so a car standing still does not leave rest."""

LAYOUT = (("ax_lp", 1), ("stopped", 1), ("rest", 1), ("wheels_stopped", 1))
AX_LP, STOPPED, REST, WHEELS_STOPPED = row_starts(LAYOUT)

PARAMS = np.dtype([("dt", "f8"), ("ax_k", "f8"), ("rest_k", "f8")])


def standstill_params(rest_time: float, dt: float) -> np.ndarray:
    return record(PARAMS, dt=dt, ax_k=dt / AX_TIME, rest_k=dt / rest_time)


def _mean_wheel_speed(omega: np.ndarray, k: int) -> float:
    """mean_i omega_i of vehicle k, rad/s, from ``omega`` (4, n) (NaN if any is NaN)."""
    w = 0.0
    for i in range(omega.shape[0]):
        w += omega[i, k]
    return w / omega.shape[0]


mean_wheel_speed = scalar(_mean_wheel_speed)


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
        w_mean = mean_wheel_speed(omega, k)
        if still and w_mean > -OMEGA_CREEP:                   # locked wheels do not reverse
            velocity[0, k] = maximum(velocity[0, k], 0.0)
        was_rest = state[REST, k] > 0.5
        creep = OMEGA_CREEP if was_rest else 0.5 * OMEGA_CREEP     # hysteresis
        state[AX_LP, k] = state[AX_LP, k] + (ax[k] - state[AX_LP, k]) * p.ax_k
        still = still and abs(w_mean) < creep and accel_quiet(state[AX_LP, k])
        state[STOPPED, k] = state[STOPPED, k] + p.dt if still else 0.0
        still = still and (speed_low(velocity[0, k]) or state[STOPPED, k] > T_STOP)
        state[REST, k] = 1.0 if still else 0.0
        if was_rest and not still:             # what the relaxation took from a pull-away, out
            grade_state[grade.SIN_GRADE, k] = grade.grade_before(grade_state, k)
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
