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

import numpy as np


def steering_angles(swa: np.ndarray, steering_ratio: float, out_delta_front: np.ndarray,
                    ) -> np.ndarray:
    """Front road-wheel angle, rad, into ``out_delta_front`` ((2, n) rows, or (n, 2) with an
    (n, 1) ``swa``) from the steering-wheel angle ``swa``, rad.  Rear wheels: delta = 0."""
    return np.multiply(swa, 1.0 / steering_ratio, out=out_delta_front)


def wheel_velocities(vx: np.ndarray, vy: np.ndarray, r: np.ndarray, wheel_x: np.ndarray,
                     wheel_y: np.ndarray, cos_d: np.ndarray, sin_d: np.ndarray,
                     out_vwx: np.ndarray, out_vwy: np.ndarray,
                     tmp_u: np.ndarray, tmp_w: np.ndarray, tmp: np.ndarray) -> None:
    """Wheel-centre velocity in each wheel's frame, m/s, per wheel (4, n) each.

    ``vx, vy`` (m/s) and ``r`` (rad/s) are (n,); ``wheel_x, wheel_y`` (4, 1) m; ``cos_d, sin_d``
    (4, n) of the wheel steering angles.  (Vehicle-major: (n, 1), (4,) and (n, 4).)
    """
    np.multiply(r, wheel_y, out=tmp_u)
    np.subtract(vx, tmp_u, out=tmp_u)          # u = v_x - r y_i
    np.multiply(r, wheel_x, out=tmp_w)
    np.add(vy, tmp_w, out=tmp_w)               # w = v_y + r x_i
    np.multiply(cos_d, tmp_u, out=out_vwx)
    np.multiply(sin_d, tmp_w, out=tmp)
    np.add(out_vwx, tmp, out=out_vwx)          # v_wx = cos u + sin w
    np.multiply(cos_d, tmp_w, out=out_vwy)
    np.multiply(sin_d, tmp_u, out=tmp)
    np.subtract(out_vwy, tmp, out=out_vwy)     # v_wy = cos w - sin u


def slips(omega: np.ndarray, vwx: np.ndarray, vwy: np.ndarray, radius: float, v_min: float,
          out_sigma: np.ndarray, out_tan_alpha: np.ndarray, tmp_den: np.ndarray) -> None:
    """Longitudinal slip sigma (-) and tan(alpha) of the sideslip, per wheel, with the guard;
    ``tmp_den`` is left holding the guarded speed max(|v_wx|, v_min), m/s.

    ``omega`` wheel speed, rad/s; ``vwx, vwy`` from :func:`wheel_velocities`; ``radius`` R_eff, m.
    """
    np.abs(vwx, out=tmp_den)
    np.maximum(tmp_den, v_min, out=tmp_den)    # max(|v_wx|, v_min)
    np.multiply(omega, radius, out=out_sigma)
    np.subtract(out_sigma, vwx, out=out_sigma)
    np.divide(out_sigma, tmp_den, out=out_sigma)
    np.divide(vwy, tmp_den, out=out_tan_alpha)
    np.negative(out_tan_alpha, out=out_tan_alpha)


def slip_angles(tan_alpha: np.ndarray, out_alpha: np.ndarray) -> np.ndarray:
    """Sideslip alpha, rad, from tan(alpha) (the guarded denominator is positive, so
    atan(tan(alpha)) = -atan2(v_wy, max(|v_wx|, v_min)) exactly)."""
    return np.arctan(tan_alpha, out=out_alpha)
