"""Pitch compensation of the longitudinal accelerometer: f_x from the body-fixed a_x.

The accelerometer is fixed to the body, which pitches nose up by theta_p = k_p f_x under the
longitudinal specific force f_x (quasi-static suspension; k_p = ``pitch_gradient`` of
config/vehicle.yaml, rad per m/s^2), so it reads (sim/sensors.py)
    a_x = f_x + g sin(k_p f_x).
The paper takes a_x as the body-frame acceleration of eqs. (6) and (16); uncompensated, the
extra g sin(theta_p) (0.28 m/s^2 at 0.9 g braking with 1.8 deg/g) is integrated into v_x
wherever the wheels cannot correct it and is read as grade.  ``fused`` takes f_x for every use
of a_x.  Solved by two fixed-point steps f <- a_x - g sin(k_p f) from f = a_x; the error left
is about (k_p g)^2 of the correction (4e-4 m/s^2 at 12 m/s^2).
"""

from __future__ import annotations

import math

from estimator.conventions import G
from estimator.jit import kernel


@kernel
def pitch_compensated(ax, pitch_gradient, out):
    """f_x, m/s^2, into ``out`` (n,) from the accelerometer's ``ax`` (n,), m/s^2, and k_p,
    rad s^2/m."""
    for k in range(ax.shape[0]):
        f = ax[k] - G * math.sin(pitch_gradient * ax[k])
        out[k] = ax[k] - G * math.sin(pitch_gradient * f)
