"""Normal (vertical) tire loads from the measured accelerations, eq. (6) of the paper."""

from __future__ import annotations

import numpy as np

from estimator.conventions import G
from estimator.params import VehicleParams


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


def normal_loads(coef: tuple[np.ndarray, np.ndarray, np.ndarray], ax: np.ndarray,
                 ay: np.ndarray, out: np.ndarray, tmp: np.ndarray) -> np.ndarray:
    """Eq. (6): F_z, N, from a_x, a_y in m/s^2 (specific force), by broadcasting: (4, n) from
    (n,) accelerations and (4, 1) coefficients, or (n, 4) from (n, 1) and (4,)."""
    c0, c_ax, c_ay = coef
    np.multiply(ax, c_ax, out=out)
    np.multiply(ay, c_ay, out=tmp)
    np.add(out, tmp, out=out)
    np.add(out, c0, out=out)
    return out
