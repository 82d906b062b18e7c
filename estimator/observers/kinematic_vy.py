"""Kinematic anchor of v_y: v_y -> l_R r where the tires carry (almost) no lateral force.

With |a_y - g sin(phi_hat)| < KIN_ALAT (m/s^2) the rear slip angle is about 0, and the rear
axle's lateral velocity v_y - l_R r (notes item 6) is then 0, so v_y relaxes to l_R r with the
time constant KIN_TIME:
    v_y += (l_R r - v_y) dt / KIN_TIME.
Where eq. (12) has lost its slip sensitivity (spinning or locked wheels) this is the only
anchor left against the yaw gyro's bias times v_x, which v_y would otherwise integrate.
"""

from __future__ import annotations

import math

import numpy as np

from estimator.conventions import G
from estimator.jit import kernel
from estimator.observers.block import record

KIN_ALAT = 0.3
"""m/s^2: below this lateral specific force (body roll taken out) the anchor acts."""
KIN_TIME = 2.0
"""s: time constant of the anchor (slow against eq. (12)'s loop where that works)."""

PARAMS = np.dtype([("l_rear", "f8"), ("k", "f8")])


def kinematic_vy_params(l_rear: float, dt: float) -> np.ndarray:
    return record(PARAMS, l_rear=l_rear, k=dt / KIN_TIME)


@kernel
def anchor_vy(params, velocity, phi, ay, r):
    """v_y (row 1 of ``velocity`` (3, n)) towards l_R r where |a_y - g sin(phi)| < KIN_ALAT;
    ``phi`` rad, ``ay`` m/s^2, ``r`` rad/s (measured), all (n,)."""
    p = params[0]
    for k in range(ay.shape[0]):
        ay_level = math.sin(phi[k]) * -G + ay[k]
        if abs(ay_level) < KIN_ALAT:
            velocity[1, k] = velocity[1, k] + (r[k] * p.l_rear - velocity[1, k]) * p.k
