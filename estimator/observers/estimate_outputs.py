"""The ``fused`` estimate's outputs from its observers' states.

Motion: v_x, v_y, r_hat as the velocity observer holds them after the corrections, beta by
velocity.sideslip's equation, the roll phi_hat of eq. (14), grade and bank as asin of the
:mod:`.grade_loop` and :mod:`.road_bank` states.
Forces, per wheel: F_x of eqs. (9)-(11) less its rolling-resistance offset
(:mod:`.rolling_resistance`), F_y of eq. (12) (bounded) times its axle's scale
(:mod:`.axle_forces`).  With all four wheels stopped (at rest, or locked in a slide) the
slips are 0/0, so eq. (12) says nothing; F_y is then the lateral specific force shared by the
eq. (6) loads (eq. (3)):
    F_y,i = (a_y - g sin(phi_hat)) F_z,i / g.
The F_x of a wheel that does not turn is :mod:`.locked_wheels`' (it runs after these).
"""

from __future__ import annotations

import math

from estimator.conventions import G
from estimator.jit import kernel
from estimator.observers import axle_forces as axle
from estimator.observers.velocity import beta


@kernel
def motion_outputs(velocity, phi, sin_grade, sin_bank, v_min, out_vx, out_vy, out_beta,
                   out_r, out_roll, out_grade, out_bank):
    """``velocity`` (3, n) [v_x; v_y; r_hat], ``phi``, ``sin_grade``, ``sin_bank`` (n,) and
    the beta guard ``v_min``, m/s, into the output rows (n,), SI."""
    for k in range(phi.shape[0]):
        vx, vy = velocity[0, k], velocity[1, k]
        out_vx[k], out_vy[k], out_r[k], out_roll[k] = vx, vy, velocity[2, k], phi[k]
        out_beta[k] = beta(vx, vy, v_min)
        out_grade[k] = math.asin(sin_grade[k])
        out_bank[k] = math.asin(sin_bank[k])


@kernel
def force_outputs(fx, fy, offset, scales, stopped, load, ay, phi, out_fx, out_fy):
    """F_x, F_y (4, n), N, into ``out_fx``, ``out_fy`` (4, n) from the observers' ``fx``,
    ``fy`` (4, n), the rolling-resistance ``offset`` (4, n), the axle ``scales`` (its Block rows),
    ``stopped`` (n,) 1 where all wheels are stopped, the eq. (6) ``load`` (4, n) N and the
    lateral specific force ``ay`` (n,) m/s^2 with the roll ``phi`` (n,) rad."""
    for k in range(ay.shape[0]):
        for i in range(4):
            out_fx[i, k] = fx[i, k] - offset[i, k]
        if stopped[k] > 0.5:
            ay_level = math.sin(phi[k]) * -G + ay[k]
            for i in range(4):
                out_fy[i, k] = load[i, k] * ay_level * (1.0 / G)
        else:
            s_f, s_r = scales[axle.FRONT_SCALE, k], scales[axle.REAR_SCALE, k]
            for i in range(4):
                out_fy[i, k] = fy[i, k] * (s_f if i < 2 else s_r)
