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

from estimator.jit import kernel, scalar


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


def _body_x(fx: float, fy: float, cos_d: float, sin_d: float) -> float:
    """X_i = F_xi cos(delta_i) - F_yi sin(delta_i), N."""
    return fx * cos_d - fy * sin_d


def _body_y(fx: float, fy: float, cos_d: float, sin_d: float) -> float:
    """Y_i = F_xi sin(delta_i) + F_yi cos(delta_i), N."""
    return fx * sin_d + fy * cos_d


body_x, body_y = scalar(_body_x), scalar(_body_y)


@kernel
def body_forces(fx: np.ndarray, fy: np.ndarray, cos_d: np.ndarray, sin_d: np.ndarray,
                out_xy: np.ndarray) -> np.ndarray:
    """Per-wheel forces (4, n) in body axes into ``out_xy`` (8, n): rows 0-3 X_i, 4-7 Y_i, N."""
    for i in range(4):
        for k in range(fx.shape[1]):
            out_xy[i, k] = body_x(fx[i, k], fy[i, k], cos_d[i, k], sin_d[i, k])
            out_xy[4 + i, k] = body_y(fx[i, k], fy[i, k], cos_d[i, k], sin_d[i, k])
    return out_xy


@kernel
def total_forces(body_xy: np.ndarray, w: np.ndarray, vx: np.ndarray, drag_scaled: float,
                 out3: np.ndarray) -> np.ndarray:
    """Eqs. (2)-(3): ``out3`` (3, n) = [F_x, F_y, M_z] * scale, drag included in row 0.

    ``body_xy`` (8, n) from :func:`body_forces`; ``w`` from :func:`force_matrix`; ``vx`` (n,)
    m/s; ``drag_scaled`` = C_x * scale[0].
    """
    for k in range(body_xy.shape[1]):
        for j in range(3):
            acc = 0.0
            for m in range(8):
                acc += w[j, m] * body_xy[m, k]
            out3[j, k] = acc
        out3[0, k] -= abs(vx[k]) * vx[k] * drag_scaled
    return out3
