"""Axle lateral forces from the specific force and the yaw moment (rescaling eq. (12)'s F_y).

Where eq. (12)'s front/rear split is off (near the friction limit, where the fade of
:mod:`.friction_fade` no longer closes the lateral force balance), the F_y outputs disagree with
what the IMU measures.  Two balances give the axles' lateral forces without a tire model,
eq. (3) and the yaw line of eq. (1):
    F_f + F_r = m (a_y - g sin(phi)) - sum_i F_x,i sin(d_i)
    l_F F_f - l_R F_r = (l_F A_f - l_R A_r) + J_z LP(u_r)
with A_f, A_r eq. (12)'s axle forces (sum of F_y,i cos(d_i)) and u_r the yaw sliding term of
eq. (16), the yaw moment the model misses (r_hat' = M_z_hat/J_z + u_r follows the gyro),
low-passed over U_R_TIME (J_z u_r carries the gyro noise times l_r).  Each axle's F_y is scaled
by F_f/A_f, F_r/A_r, bounded to [SCALE_MIN, SCALE_MAX] (one common factor if an axle carries
less than FY_MIN), with the weight max(hold, |a_y - g sin(phi)|/FY_ALAT) so that straight
running keeps eq. (12)'s forces; the left/right share within an axle stays eq. (12)'s.
State: ``u_r_lp`` rad/s^2, ``front_scale``, ``rear_scale`` - (weighted, applied by
:mod:`.estimate_outputs`).
"""

from __future__ import annotations

import math

import numpy as np

from estimator.conventions import G
from estimator.jit import kernel, maximum, minimum
from estimator.observers.block import Block, record, row_starts
from estimator.vehicle_config import VehicleParams

FY_ALAT = 4.0
"""m/s^2: full rescaling from this lateral specific force up (and at the friction limit)."""
U_R_TIME = 0.05
"""s, low-pass of u_r before it is read as a yaw-moment error."""
FY_MIN = 100.0
"""N: an axle whose eq. (12) force is below this is not rescaled on its own."""
SCALE_MIN, SCALE_MAX = 0.3, 3.0
"""Bounds of the scale factors (eq. (12)'s split is off, not its order of magnitude)."""

LAYOUT = (("u_r_lp", 1), ("front_scale", 1), ("rear_scale", 1))
U_R_LP, FRONT_SCALE, REAR_SCALE = row_starts(LAYOUT)

PARAMS = np.dtype([("mass", "f8"), ("l_front", "f8"), ("l_rear", "f8"), ("yaw_inertia", "f8"),
                   ("u_r_k", "f8")])


def axle_force_params(vehicle: VehicleParams, dt: float) -> np.ndarray:
    return record(PARAMS, mass=vehicle.mass, l_front=vehicle.l_front, l_rear=vehicle.l_rear,
                  yaw_inertia=vehicle.yaw_inertia, u_r_k=dt / (U_R_TIME + dt))


@kernel
def axle_scales(state, params, fx, fy, cos_d, sin_d, phi, ay, u_r, hold):
    """The weighted scale factors of each axle into ``state`` from ``fx``, ``fy`` (4, n) N, the
    steering ``cos_d``, ``sin_d`` (4, n), ``phi`` rad, ``ay`` m/s^2, ``u_r`` rad/s^2 and the
    fade's ``hold`` (n,)."""
    p = params[0]
    for k in range(ay.shape[0]):
        ay_level = math.sin(phi[k]) * -G + ay[k]
        front, rear, side = 0.0, 0.0, 0.0
        for i in range(4):
            if i < 2:
                front += fy[i, k] * cos_d[i, k]
            else:
                rear += fy[i, k] * cos_d[i, k]
            side += fx[i, k] * sin_d[i, k]
        u_r_lp = state[U_R_LP, k] + (u_r[k] - state[U_R_LP, k]) * p.u_r_k
        state[U_R_LP, k] = u_r_lp
        weight = maximum(hold[k], minimum(abs(ay_level) * (1.0 / FY_ALAT), 1.0))
        total = ay_level * p.mass - side
        s_f, s_r = 1.0, 1.0
        if abs(front) > FY_MIN and abs(rear) > FY_MIN:
            new_front = (total * p.l_rear + front * p.l_front - rear * p.l_rear
                         + p.yaw_inertia * u_r_lp) / (p.l_front + p.l_rear)
            s_f = minimum(maximum(new_front / front, SCALE_MIN), SCALE_MAX)
            s_r = minimum(maximum((total - new_front) / rear, SCALE_MIN), SCALE_MAX)
        elif abs(front + rear) > FY_MIN:
            s_f = minimum(maximum(total / (front + rear), SCALE_MIN), SCALE_MAX)
            s_r = s_f
        state[FRONT_SCALE, k] = (s_f - 1.0) * weight + 1.0
        state[REAR_SCALE, k] = (s_r - 1.0) * weight + 1.0


class AxleForces:
    """The rescaling for n vehicles: ``state`` (Block of LAYOUT), ``params`` (PARAMS)."""

    def __init__(self, vehicle: VehicleParams, n: int, dt: float) -> None:
        self.state = Block(LAYOUT, n, initial={"front_scale": 1.0, "rear_scale": 1.0})
        self.params = axle_force_params(vehicle, dt)

    def reset(self) -> None:
        self.state.restart()

    def reset_vehicles(self, mask: np.ndarray) -> None:
        self.state.restart(None, mask)
