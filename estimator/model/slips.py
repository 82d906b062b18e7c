"""Steering angles, wheel-centre velocities, longitudinal slips and sideslips (notes item 6).

The paper only references its slip definitions; these are the standard ones.

Wheel i sits at (x_i, y_i) from the CoG (``VehicleParams.wheel_x/wheel_y``: l_F or -l_R,
+-b/2) and is steered by delta_i (front: steering-wheel angle / steering ratio; rear: 0).
Its centre moves, in body axes, with
    u_i = v_x - r*y_i,        w_i = v_y + r*x_i,
and in the wheel's own frame (rotated by delta_i) with
    v_wx = cos(delta) u + sin(delta) w,      v_wy = -sin(delta) u + cos(delta) w.
Longitudinal slip (Dugoff form of eq. (4)) and sideslip:
    sigma = (R_eff*omega - v_wx) / max(|v_wx|, v_min)
    alpha = -atan2(v_wy, max(|v_wx|, v_min))      so   tan(alpha) = -v_wy / max(|v_wx|, v_min)
which for v_wx > v_min is the notes' alpha = delta - atan2(w, u) (front) and -atan2(w, u) (rear).

Low-speed guard: the speed in both denominators is bounded below by ``v_min`` (m/s, a gain in
``config/observer.yaml``, 1 m/s by default).  At standstill both slips are then 0 (no wheel
spin) instead of 0/0, and their sensitivity to a velocity error is bounded by 1/v_min, which
is what the discrete-time checks in :mod:`estimator.observers.velocity` use.  Reversing is
handled by the |v_wx|: the lateral force still opposes the lateral sliding.
"""

from __future__ import annotations

import math

import numpy as np

from estimator.jit import kernel, maximum, scalar


def steering_angles(swa: np.ndarray, steering_ratio: float, out_delta_front: np.ndarray,
                    ) -> np.ndarray:
    """Front road-wheel angle, rad, into ``out_delta_front`` ((2, n) rows, or (n, 2) with an
    (n, 1) ``swa``) from the steering-wheel angle ``swa``, rad.  Rear wheels: delta = 0."""
    return np.multiply(swa, 1.0 / steering_ratio, out=out_delta_front)


@kernel
def steering_cos_sin(swa: np.ndarray, steering_ratio: float, out_cos: np.ndarray,
                     out_sin: np.ndarray) -> None:
    """cos and sin of each wheel's steering angle (4, n): the front wheels at
    :func:`steering_angles`' swa / steering_ratio, the rear at 0 (their rows are left as they
    are: 1 and 0 from the caller)."""
    for k in range(swa.shape[0]):
        delta = swa[k] * (1.0 / steering_ratio)
        c, s = math.cos(delta), math.sin(delta)
        out_cos[0, k], out_cos[1, k], out_sin[0, k], out_sin[1, k] = c, c, s, s


def _centre_vx(vx: float, vy: float, r: float, x: float, y: float, cos_d: float,
               sin_d: float) -> float:
    """v_wx = cos(delta) (v_x - r y) + sin(delta) (v_y + r x), m/s (module docstring)."""
    return cos_d * (vx - r * y) + sin_d * (vy + r * x)


def _centre_vy(vx: float, vy: float, r: float, x: float, y: float, cos_d: float,
               sin_d: float) -> float:
    """v_wy = cos(delta) (v_y + r x) - sin(delta) (v_x - r y), m/s (module docstring)."""
    return cos_d * (vy + r * x) - sin_d * (vx - r * y)


def _guarded_speed(vwx: float, v_min: float) -> float:
    """max(|v_wx|, v_min), m/s: the low-speed guard of both slips."""
    return maximum(abs(vwx), v_min)


def _long_slip(omega: float, vwx: float, radius: float, v_min: float) -> float:
    """sigma = (R_eff omega - v_wx) / max(|v_wx|, v_min), -."""
    return (omega * radius - vwx) / guarded_speed(vwx, v_min)


def _tan_slip_angle(vwx: float, vwy: float, v_min: float) -> float:
    """tan(alpha) = -v_wy / max(|v_wx|, v_min), -."""
    return -(vwy / guarded_speed(vwx, v_min))


centre_vx, centre_vy = scalar(_centre_vx), scalar(_centre_vy)
guarded_speed = scalar(_guarded_speed)
long_slip, tan_slip_angle = scalar(_long_slip), scalar(_tan_slip_angle)


@kernel
def wheel_velocities(vx: np.ndarray, vy: np.ndarray, r: np.ndarray, wheel_x: np.ndarray,
                     wheel_y: np.ndarray, cos_d: np.ndarray, sin_d: np.ndarray,
                     out_vwx: np.ndarray, out_vwy: np.ndarray) -> None:
    """Wheel-centre velocity in each wheel's frame, m/s, per wheel (4, n) each.

    ``vx, vy`` (m/s) and ``r`` (rad/s) are (n,); ``wheel_x, wheel_y`` (4,) m; ``cos_d, sin_d``
    (4, n) of the wheel steering angles.
    """
    for i in range(out_vwx.shape[0]):
        for k in range(out_vwx.shape[1]):
            vxk, vyk, rk, x, y = vx[k], vy[k], r[k], wheel_x[i], wheel_y[i]
            out_vwx[i, k] = centre_vx(vxk, vyk, rk, x, y, cos_d[i, k], sin_d[i, k])
            out_vwy[i, k] = centre_vy(vxk, vyk, rk, x, y, cos_d[i, k], sin_d[i, k])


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
