"""Total tire forces and yaw moment, eqs. (2)-(3) of the paper, drag as notes item 5.

Wheel i's force (F_xi, F_yi) in its own frame, steered by delta_i, is in body axes
    X_i = F_xi cos(delta_i) - F_yi sin(delta_i),     Y_i = F_xi sin(delta_i) + F_yi cos(delta_i)
and, with the wheel at (x_i, y_i) from the CoG,
    F_x = sum X_i - C_x v_x |v_x|                       (eq. (3); drag opposes motion, notes 5)
    F_y = sum Y_i                                       (eq. (3))
    M_z = sum (x_i Y_i - y_i X_i)                       (eq. (2))
With delta_3 = delta_4 = 0, delta_1 = delta_2 = delta, x = (l_F, l_F, -l_R, -l_R) and
y = (b_F, -b_F, b_R, -b_R)/2 this is term by term the paper's eq. (2)-(3).

The three sums are one matrix product: the body forces are stored as an (n, 2, 4) block
[X; Y] seen as (n, 8), times the (8, 3) matrix of :func:`force_matrix`, which can also scale
the columns (for example by 1/m, 1/m, 1/J_z to give accelerations directly).
"""

from __future__ import annotations

import numpy as np


def force_matrix(wheel_x: np.ndarray, wheel_y: np.ndarray,
                 scale: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> np.ndarray:
    """(8, 3) matrix W with [X_1..X_4, Y_1..Y_4] @ W = [F_x, F_y, M_z] * scale (no drag)."""
    w = np.zeros((8, 3))
    w[:4, 0] = 1.0
    w[4:, 1] = 1.0
    w[:4, 2] = -np.asarray(wheel_y)
    w[4:, 2] = np.asarray(wheel_x)
    w *= np.asarray(scale)
    return w


def body_forces(fx: np.ndarray, fy: np.ndarray, cos_d: np.ndarray, sin_d: np.ndarray,
                out_xy: np.ndarray, tmp: np.ndarray) -> np.ndarray:
    """Per-wheel forces in body axes into ``out_xy`` (n, 2, 4): [:, 0] = X_i, [:, 1] = Y_i, N."""
    x, y = out_xy[:, 0, :], out_xy[:, 1, :]
    np.multiply(fx, cos_d, out=x)
    np.multiply(fy, sin_d, out=tmp)
    np.subtract(x, tmp, out=x)
    np.multiply(fx, sin_d, out=y)
    np.multiply(fy, cos_d, out=tmp)
    np.add(y, tmp, out=y)
    return out_xy


def total_forces(body_xy8: np.ndarray, w: np.ndarray, vx: np.ndarray, drag_scaled: float,
                 out3: np.ndarray, tmp: np.ndarray) -> np.ndarray:
    """Eqs. (2)-(3): ``out3`` (n, 3) = [F_x, F_y, M_z] * scale, drag included in column 0.

    ``body_xy8`` is the (n, 8) view of :func:`body_forces`' output; ``w`` from
    :func:`force_matrix`; ``vx`` (n,) m/s; ``drag_scaled`` = C_x * scale[0]; ``tmp`` (n,).
    """
    np.matmul(body_xy8, w, out=out3)
    np.abs(vx, out=tmp)
    np.multiply(tmp, vx, out=tmp)
    np.multiply(tmp, drag_scaled, out=tmp)
    fx_total = out3[:, 0]
    np.subtract(fx_total, tmp, out=fx_total)
    return out3
