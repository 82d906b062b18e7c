"""Road grade and the v_x correction from the wheel-speed residual (the grade loop).

Eq. (16) corrects v_x only through drag and cornering slip, and grade is absent from
a_x - F_x/m (notes), so the paper's reconstruction of grade from u_x (:mod:`.road_angles`)
cannot see it.  Here the mean residual eps of the usable wheels (:mod:`.wheel_speed`, m/s)
closes a loop on v_x whose integral is the grade, in g sin(theta_r) (m/s^2), and its rate q:
    v_x     += dt (k_v eps - g sin(theta_r))
    g sin(theta_r) += dt (q - k_grade eps),        q += -dt k_rate eps
the error polynomial s^3 + k_v s^2 + k_grade s + k_rate of three ``grade_poles`` (two: q = 0).
The third pole removes the lag of a two-pole loop behind a grade that changes steadily (about
k_v/k_grade s of grade change).  Rules:
  * start-up boost: for BOOST_TIME s after a start the poles are BOOST times faster (k_v x BOOST,
    k_grade x BOOST^2), as a Kalman gain is large while the initial covariance is: the grade
    starts at 0 and must be found before the first manoeuvre;
  * the wheels teach the grade (and q) only above V_GRADE (at the stop the residual is the
    tire's stop transient), outside a widened gate (a re-acquisition's residual is v_x's drift,
    not grade), from two or more wheels (one wheel slowly locking cannot be told from a grade,
    two that agree can), used for SETTLE_TIME without a break (a wheel back from spin or lock
    still carries slip the linear correction misses); otherwise the grade holds and q = 0;
  * |q| <= RATE_MAX, |sin(theta_r)| <= 0.5;
  * rollback: when the last usable wheel is lost, the grade goes back to its value ROLLBACK_TIME
    before: during the slip onset, before the gates closed, the linear tire model mispredicted
    the wheel speeds and pulled the grade, which v_x now integrates while the wheels slip.
With no usable wheel eps = 0: v_x integrates a_x with the held grade (as an ESC does).
State: ``sin_grade`` -, ``rate`` dq/dt / g 1/s, ``settle`` s, ``used_before`` wheels used at
the last step, ``age`` s since the start (the boost), ``slot`` the ring's oldest row,
``history`` the last ROLLBACK_TIME s of sin_grade (a ring).
"""

from __future__ import annotations

import numpy as np

from estimator.conventions import G
from estimator.jit import kernel, maximum, minimum, scalar
from estimator.observers import wheel_speed as wheels
from estimator.observers.block import Block, record, row_starts

BOOST, BOOST_TIME = 3.0, 1.0
"""Start-up boost: the poles BOOST times faster for BOOST_TIME s after a start or reset."""
V_GRADE = 1.0
"""m/s: below this |v_x| the wheels correct v_x but do not teach the grade."""
SETTLE_TIME = 0.5
"""s: two or more wheels used this long before they teach the grade."""
RATE_MAX = 0.05
"""1/s, bound of the grade rate d(sin(theta_r))/dt: 3 deg/s of grade change."""
ROLLBACK_TIME = 0.25
"""s: how far back the grade goes when the last usable wheel is lost."""
SIN_MAX = 0.5
"""Bound of |sin(theta_r)| (30 deg)."""

_FIXED = (("sin_grade", 1), ("rate", 1), ("settle", 1), ("used_before", 1), ("age", 1),
          ("slot", 1))
SIN_GRADE, RATE, SETTLE, USED_BEFORE, AGE, SLOT = row_starts(_FIXED)
HISTORY = len(_FIXED)
"""First row of the history ring (its length is the block's height less HISTORY)."""

PARAMS = np.dtype([("dt", "f8"), ("k_v", "f8"), ("k_grade", "f8"), ("k_rate_g", "f8")])


def layout(dt: float) -> tuple[tuple[str, int], ...]:
    return _FIXED + (("history", max(1, int(round(ROLLBACK_TIME / dt)))),)


def loop_coefficients(poles: tuple[float, ...]) -> tuple[float, float, float]:
    """(k_v 1/s, k_grade 1/s^2, k_rate 1/s^3) of prod (s - p) over two or three poles."""
    p1, p2 = poles[0], poles[1]
    if len(poles) == 2:                          # s^2 + k_v s + k_grade = (s - p1)(s - p2)
        return -(p1 + p2), p1 * p2, 0.0
    p3 = poles[2]                                # s^3 + k_v s^2 + k_grade s + k_rate
    return -(p1 + p2 + p3), p1 * p2 + p1 * p3 + p2 * p3, -p1 * p2 * p3


def grade_loop_params(k_v: float, k_grade: float, k_rate: float, dt: float) -> np.ndarray:
    return record(PARAMS, dt=dt, k_v=k_v, k_grade=k_grade, k_rate_g=k_rate / G)


def _grade_before(state, k: int) -> float:
    """sin(theta_r) of vehicle k ROLLBACK_TIME s ago: the history ring's oldest row (each
    step's final value, :func:`remember`), where a rollback returns to."""
    return state[HISTORY + int(state[SLOT, k]), k]


grade_before = scalar(_grade_before)


@kernel
def correct_and_learn(state, params, wheel_state, velocity):
    """One step of the loop, in place on ``state`` and v_x (``velocity`` (3, n)), from the
    wheel-speed residual's state (:mod:`.wheel_speed`: eps, used, widening)."""
    p = params[0]
    dt = p.dt
    for k in range(velocity.shape[1]):
        used = wheel_state[wheels.USED, k]
        if state[USED_BEFORE, k] > 0.5 and used < 0.5:             # rollback
            state[SIN_GRADE, k] = grade_before(state, k)
        state[USED_BEFORE, k] = used
        boost = BOOST if state[AGE, k] < BOOST_TIME else 1.0
        state[AGE, k] += dt
        k_v, k_grade_g = p.k_v * boost, p.k_grade * boost * boost / G
        eps, sin_grade = wheel_state[wheels.EPS, k], state[SIN_GRADE, k]
        velocity[0, k] = velocity[0, k] + (sin_grade * -G + eps * k_v) * dt
        state[SETTLE, k] = state[SETTLE, k] + dt if used > 1.5 else 0.0
        if (abs(velocity[0, k]) >= V_GRADE and wheel_state[wheels.WIDENING, k] <= 0.0
                and state[SETTLE, k] >= SETTLE_TIME):
            rate = minimum(maximum(state[RATE, k] + eps * (-dt * p.k_rate_g), -RATE_MAX),
                           RATE_MAX)
            state[RATE, k] = rate
            sin_grade = sin_grade + eps * (-dt * k_grade_g) + rate * dt
        else:
            state[RATE, k] = 0.0
        state[SIN_GRADE, k] = minimum(maximum(sin_grade, -SIN_MAX), SIN_MAX)


@kernel
def remember(state):
    """The step's final sin_grade into the history ring (after the standstill's update)."""
    size = state.shape[0] - HISTORY
    for k in range(state.shape[1]):
        slot = int(state[SLOT, k])
        state[HISTORY + slot, k] = state[SIN_GRADE, k]
        state[SLOT, k] = (slot + 1) % size


class GradeLoop:
    """The loop for n vehicles: ``state`` (Block of :func:`layout`), ``params`` (PARAMS)."""

    def __init__(self, k_v: float, k_grade: float, k_rate: float, n: int, dt: float) -> None:
        self.state = Block(layout(dt), n, initial={"settle": SETTLE_TIME})
        self.params = grade_loop_params(k_v, k_grade, k_rate, dt)

    def reset(self) -> None:
        self.state.restart()

    def reset_vehicles(self, mask: np.ndarray) -> None:
        """Restart the grade where ``mask``; the boost's clock runs on (it times the batch's
        start)."""
        self.state.restart(("sin_grade", "rate", "settle", "used_before", "history"), mask)
