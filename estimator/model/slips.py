"""Longitudinal slips and sideslips (notes item 6), with the low-speed guard.

The paper only references its slip definitions; these are the standard ones.  The wheel-centre
velocity v_wx, v_wy in each wheel's frame and the steering angles are
:mod:`estimator.model.geometry`'s (re-exported here: ``steering_angles``,
``steering_cos_sin``, ``wheel_velocities``, ``centre_vx``, ``centre_vy``).

Longitudinal slip (Dugoff form of eq. (4)) and sideslip:
    sigma = (R_eff*omega - v_wx) / max(|v_wx|, v_min)
    alpha = -atan2(v_wy, max(|v_wx|, v_min))      so   tan(alpha) = -v_wy / max(|v_wx|, v_min)
which for v_wx > v_min is the notes' alpha = delta - atan2(w, u) (front) and -atan2(w, u) (rear),
with u, w the wheel centre's body-axis velocity (geometry).

Low-speed guard: the speed in both denominators is bounded below by ``v_min`` (m/s, a gain in
``config/observer.yaml``, 1 m/s by default).  At standstill both slips are then 0 (no wheel
spin) instead of 0/0, and their sensitivity to a velocity error is bounded by 1/v_min, which
is what the discrete-time checks in :mod:`estimator.observers.velocity` use.  Reversing is
handled by the |v_wx|: the lateral force still opposes the lateral sliding.
"""

from __future__ import annotations

import numpy as np

from estimator.jit import kernel, maximum, scalar
from estimator.model.geometry import (
    centre_vx,
    centre_vy,
    steering_angles,
    steering_cos_sin,
    wheel_velocities,
)

__all__ = ["centre_vx", "centre_vy", "guarded_speed", "long_slip", "slip_angles", "slips",
           "steering_angles", "steering_cos_sin", "tan_slip_angle", "wheel_velocities"]


def _guarded_speed(vwx: float, v_min: float) -> float:
    """max(|v_wx|, v_min), m/s: the low-speed guard of both slips."""
    return maximum(abs(vwx), v_min)


def _long_slip(omega: float, vwx: float, radius: float, v_min: float) -> float:
    """sigma = (R_eff omega - v_wx) / max(|v_wx|, v_min), -."""
    return (omega * radius - vwx) / guarded_speed(vwx, v_min)


def _tan_slip_angle(vwx: float, vwy: float, v_min: float) -> float:
    """tan(alpha) = -v_wy / max(|v_wx|, v_min), -."""
    return -(vwy / guarded_speed(vwx, v_min))


guarded_speed = scalar(_guarded_speed)
long_slip, tan_slip_angle = scalar(_long_slip), scalar(_tan_slip_angle)


@kernel
def slips(omega: np.ndarray, vwx: np.ndarray, vwy: np.ndarray, radius: float, v_min: float,
          out_sigma: np.ndarray, out_tan_alpha: np.ndarray, out_den: np.ndarray) -> None:
    """Longitudinal slip sigma (-) and tan(alpha) of the sideslip, per wheel (4, n), with the
    guard; ``out_den`` gets the guarded speed max(|v_wx|, v_min), m/s.

    ``omega`` wheel speed, rad/s; ``vwx, vwy`` from :func:`wheel_velocities`; ``radius`` R_eff, m.
    """
    for i in range(vwx.shape[0]):
        for k in range(vwx.shape[1]):
            out_den[i, k] = guarded_speed(vwx[i, k], v_min)
            out_sigma[i, k] = long_slip(omega[i, k], vwx[i, k], radius, v_min)
            out_tan_alpha[i, k] = tan_slip_angle(vwx[i, k], vwy[i, k], v_min)


def slip_angles(tan_alpha: np.ndarray, out_alpha: np.ndarray) -> np.ndarray:
    """Sideslip alpha, rad, from tan(alpha) (the guarded denominator is positive, so
    atan(tan(alpha)) = -atan2(v_wy, max(|v_wx|, v_min)) exactly)."""
    return np.arctan(tan_alpha, out=out_alpha)
