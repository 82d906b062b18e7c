"""Road bank: integral action on eq. (16)'s lateral sliding term, and its rate from the roll gyro.

In eq. (16) v_y' lacks the -g sin(phi_r) of the kinematics (conventions), so on a bank u_y
carries it and the lateral loop stays biased.  The bank gets its own state, g sin(phi_r):
    g sin(phi_r) += -dt k_bank (1 - hold) u_y  +  dt g cos(phi_r) bank_rate,
    v_y += -dt g sin(phi_r)
(not at rest; hold from :mod:`.friction_fade`), so the steady state has u_y = 0.  The bank
rate comes from the roll gyro, which measures the body's absolute roll rate: the suspension's
roll relative to the road, plus the road's bank rate, plus the road's turn about the vertical
seen in a frame pitched by the grade, r tan(theta_r)/cos(phi_r) (sim/sensors.py):
    bank_rate = varphi_gyro - varphi_s - r sin(theta_r)/(cos(theta_r) cos(phi_r)),
with the suspension's roll from eq. (13) driven by a_y alone, open loop (the specific force the
body feels, whatever the bank; semi-implicit Euler, stable for this lightly damped pair at
dt = 1-10 ms).  The integral then only removes the gyro's bias (a steady error bias/k_bank),
which is why k_bank is small, and takes in little of eq. (12)'s force error; while the fade
holds the integral the bank still follows the road.  |sin(phi_r)| <= 0.5.
State: ``sin_bank`` -, ``roll`` rad and ``roll_rate`` rad/s of the suspension model,
``bank_rate`` rad/s.
"""

from __future__ import annotations

import math

import numpy as np

from estimator.conventions import G
from estimator.jit import kernel, maximum, minimum
from estimator.observers.block import Block, record, row_starts

SIN_MAX = 0.5
"""Bound of |sin(phi_r)| (30 deg)."""

LAYOUT = (("sin_bank", 1), ("roll", 1), ("roll_rate", 1), ("bank_rate", 1))
SIN_BANK, ROLL, ROLL_RATE, BANK_RATE = row_starts(LAYOUT)

PARAMS = np.dtype([
    ("dt", "f8"),
    ("k_bank_g", "f8"),      # s/m, k_bank / g
    ("c", "f8"),             # 1/s, C_roll/J_x (eq. (13))
    ("k_s", "f8"),           # 1/s^2, K_roll/J_x
    ("b", "f8"),             # rad/m, m_s h_roll/J_x
    ("static_gain", "f8"),   # rad s^2/m, roll per a_y at rest, m_s h_roll/K_roll
])


def road_bank_params(k_bank: float, roll_model: tuple[float, float, float],
                     dt: float) -> np.ndarray:
    """``roll_model`` = (c, k_s, b) of eq. (13) (observers.roll.RollObserver.model)."""
    c, k_s, b = roll_model
    return record(PARAMS, dt=dt, k_bank_g=k_bank / G, c=c, k_s=k_s, b=b, static_gain=b / k_s)


@kernel
def gyro_bank_rate(state, params, roll_rate, ay, yaw_rate, sin_grade):
    """The suspension model one step on, and the bank rate the roll gyro leaves, from the
    gyros (n,) rad/s, ``ay`` (n,) m/s^2 and the last step's ``sin_grade`` and bank."""
    p = params[0]
    for k in range(ay.shape[0]):
        rate = state[ROLL_RATE, k] + p.dt * (-p.c * state[ROLL_RATE, k] - p.k_s * state[ROLL, k]
                                             + p.b * ay[k])
        state[ROLL_RATE, k] = rate
        state[ROLL, k] = state[ROLL, k] + p.dt * rate
        cos_grade = math.sqrt(maximum(1.0 - sin_grade[k] * sin_grade[k], 1e-6))
        sin_bank = state[SIN_BANK, k]
        cos_bank = math.sqrt(maximum(1.0 - sin_bank * sin_bank, 1e-6))
        turn = yaw_rate[k] * sin_grade[k] / (cos_grade * cos_bank)
        state[BANK_RATE, k] = roll_rate[k] - rate - turn


@kernel
def integrate_bank(state, params, u_y, hold, rest, velocity):
    """The bank one step on, and v_y (row 1 of ``velocity``) less dt g sin(phi_r); ``u_y``
    m/s^2, ``hold`` 0..1, ``rest`` 1 at standstill (the last step's test), all (n,)."""
    p = params[0]
    dt = p.dt
    for k in range(u_y.shape[0]):
        sin_bank = state[SIN_BANK, k]
        if rest[k] < 0.5:
            sin_bank = sin_bank + u_y[k] * (1.0 - hold[k]) * (-dt * p.k_bank_g)
            cos_bank = math.sqrt(maximum(1.0 - sin_bank * sin_bank, 0.0))
            sin_bank = sin_bank + state[BANK_RATE, k] * cos_bank * dt
        sin_bank = minimum(maximum(sin_bank, -SIN_MAX), SIN_MAX)
        state[SIN_BANK, k] = sin_bank
        velocity[1, k] = velocity[1, k] + sin_bank * (-dt * G)


@kernel
def static_roll(state, params, ay, mask):
    """The suspension model at rest under ``ay`` where ``mask`` (n,): roll = static_gain a_y."""
    p = params[0]
    for k in range(ay.shape[0]):
        if mask[k]:
            state[ROLL, k] = p.static_gain * ay[k]
            state[ROLL_RATE, k] = 0.0


class RoadBank:
    """The bank for n vehicles: ``state`` (Block of LAYOUT), ``params`` (record of PARAMS)."""

    def __init__(self, k_bank: float, roll_model: tuple[float, float, float], n: int,
                 dt: float) -> None:
        self.state = Block(LAYOUT, n)
        self.params = road_bank_params(k_bank, roll_model, dt)
        self._all = np.ones(n, dtype=bool)

    def reset(self) -> None:
        self.state.restart()

    def start(self, ay: np.ndarray, mask: np.ndarray | None = None) -> None:
        """The suspension model at rest under the first step's ``ay``."""
        static_roll(self.state.rows, self.params, ay, self._all if mask is None else mask)

    def reset_vehicles(self, mask: np.ndarray, ay: np.ndarray) -> None:
        self.state.restart(("sin_bank", "bank_rate"), mask)
        self.start(ay, mask)
