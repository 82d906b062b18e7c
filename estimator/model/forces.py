"""Total tire forces and yaw moment, eqs. (2)-(3) of the paper, drag as notes item 5.

Wheel i's force (F_xi, F_yi) in its own frame, steered by delta_i, is in body axes
    X_i = F_xi cos(delta_i) - F_yi sin(delta_i),     Y_i = F_xi sin(delta_i) + F_yi cos(delta_i)
and, with the wheel at (x_i, y_i) from the CoG,
    F_x = sum X_i - C_x v_x |v_x|                       (eq. (3); drag opposes motion, notes 5)
    F_y = sum Y_i                                       (eq. (3))
    M_z = sum (x_i Y_i - y_i X_i)                       (eq. (2))
With delta_3 = delta_4 = 0, delta_1 = delta_2 = delta, x = (l_F, l_F, -l_R, -l_R) and
y = (b_F, -b_F, b_R, -b_R)/2 this is term by term the paper's eq. (2)-(3).

Wheel-major layout: the body forces are one (8, n) block [X_1..X_4; Y_1..Y_4], and the three
sums are one matrix product with the (3, 8) matrix of :func:`force_matrix`, which can also
scale the rows (for example by 1/m, 1/m, 1/J_z to give accelerations directly).
"""

from __future__ import annotations

import numpy as np


def force_matrix(wheel_x: np.ndarray, wheel_y: np.ndarray,
                 scale: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> np.ndarray:
    """(3, 8) matrix W with W @ [X_1..X_4, Y_1..Y_4] = [F_x, F_y, M_z] * scale (no drag)."""
    x, y = np.ravel(wheel_x), np.ravel(wheel_y)
    w = np.zeros((3, 8))
    w[0, :4] = 1.0
    w[1, 4:] = 1.0
    w[2, :4] = -y
    w[2, 4:] = x
    w *= np.asarray(scale, dtype=float)[:, None]
    return w


def body_forces(fx: np.ndarray, fy: np.ndarray, cos_d: np.ndarray, sin_d: np.ndarray,
                out_xy: np.ndarray, tmp: np.ndarray) -> np.ndarray:
    """Per-wheel forces (4, n) in body axes into ``out_xy`` (8, n): rows 0-3 X_i, 4-7 Y_i, N."""
    x, y = out_xy[:4], out_xy[4:]
    np.multiply(fx, cos_d, out=x)
    np.multiply(fy, sin_d, out=tmp)
    np.subtract(x, tmp, out=x)
    np.multiply(fx, sin_d, out=y)
    np.multiply(fy, cos_d, out=tmp)
    np.add(y, tmp, out=y)
    return out_xy


def total_forces(body_xy: np.ndarray, w: np.ndarray, vx: np.ndarray, drag_scaled: float,
                 out3: np.ndarray, tmp: np.ndarray) -> np.ndarray:
    """Eqs. (2)-(3): ``out3`` (3, n) = [F_x, F_y, M_z] * scale, drag included in row 0.

    ``body_xy`` (8, n) from :func:`body_forces`; ``w`` from :func:`force_matrix`; ``vx`` (n,)
    m/s; ``drag_scaled`` = C_x * scale[0]; ``tmp`` (n,).
    """
    np.matmul(w, body_xy, out=out3)
    np.abs(vx, out=tmp)
    np.multiply(tmp, vx, out=tmp)
    np.multiply(tmp, drag_scaled, out=tmp)
    np.subtract(out3[0], tmp, out=out3[0])
    return out3
