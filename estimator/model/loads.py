"""Normal (vertical) tire loads from the measured accelerations, eq. (6) of the paper."""

from __future__ import annotations

import numpy as np

from estimator.conventions import G
from estimator.jit import kernel, scalar
from estimator.vehicle_config import VehicleParams


def normal_load_coefficients(p: VehicleParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Coefficients (c0, c_ax, c_ay), each shape (4,), of F_z = c0 + c_ax*a_x + c_ay*a_y, N
    (reshape to (4, 1) for the wheel-major layout).

    Eq. (6), with L = l_F + l_R and h the CoG height:
        F_z1,2 = (m g l_R - m a_x h) / (2L)  -+  m a_y l_R h / (L b_F)
        F_z3,4 = (m g l_F + m a_x h) / (2L)  -+  m a_y l_F h / (L b_R)
    A positive a_y (left turn) unloads the left wheels 1, 3 (index 0, 2); braking (a_x < 0)
    loads the front axle.  The four loads sum to m g for every a_x, a_y.
    """
    m, h, L = p.mass, p.cog_height, p.wheelbase
    c0 = np.array([m * G * p.l_rear / (2 * L)] * 2 + [m * G * p.l_front / (2 * L)] * 2)
    c_ax = np.array([-1.0, -1.0, 1.0, 1.0]) * m * h / (2 * L)
    lat_f = m * p.l_rear * h / (L * p.track_front)
    lat_r = m * p.l_front * h / (L * p.track_rear)
    c_ay = np.array([-lat_f, lat_f, -lat_r, lat_r])
    return c0, c_ax, c_ay


def _normal_load(ax: float, ay: float, c0: float, c_ax: float, c_ay: float) -> float:
    """Eq. (6) for one wheel: F_z = c0 + c_ax a_x + c_ay a_y, N."""
    return ax * c_ax + ay * c_ay + c0


normal_load = scalar(_normal_load)


@kernel
def _normal_loads(c0, c_ax, c_ay, ax, ay, out):
    for i in range(out.shape[0]):
        for k in range(out.shape[1]):
            out[i, k] = normal_load(ax[k], ay[k], c0[i], c_ax[i], c_ay[i])


def normal_loads(coef: tuple[np.ndarray, np.ndarray, np.ndarray], ax: np.ndarray,
                 ay: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Eq. (6): F_z, N, per wheel (4, n) from a_x, a_y (n,) in m/s^2 (specific force) and the
    coefficients of :func:`normal_load_coefficients`."""
    _normal_loads(coef[0], coef[1], coef[2], ax, ay, out)
    return out
