"""Vehicle geometry shared by every variant: wheel positions, steering, the wheel-centre
projection both ways, and the standstill test (notes item 6).

Wheel i sits at (x_i, y_i) from the CoG, m (ISO 8855, wheels 0 FL, 1 FR, 2 RL, 3 RR):
    x = (l_F, l_F, -l_R, -l_R),      y = (b_F, -b_F, b_R, -b_R) / 2.
Steering: the front wheels turn by delta = swa / steering_ratio (swa the steering-wheel angle,
rad), the rear wheels by 0.
Wheel-centre velocity, CoG -> wheel, in body axes and in the wheel's frame (rotated by delta):
    u_i = v_x - r y_i,   w_i = v_y + r x_i
    v_wx = cos(delta) u + sin(delta) w,      v_wy = -sin(delta) u + cos(delta) w.
The inverse, wheel -> CoG: a wheel's speed along its own axis, v_wx (m/s, e.g. R_eff omega for a
free-rolling wheel), with v_y and r known, gives the CoG's
    v_x = (v_wx - (v_y + r x_i) sin(delta)) / cos(delta) + r y_i.
Standstill: the car is at rest when all four |omega| < OMEGA_STOP, |a_x| < A_STOP and
|v_x| < V_STOP (the last two tell four locked wheels in a slide from a car at rest).  The three
parts are separate scalars, so that a variant can filter a_x first or excuse the |v_x| part after
a time (``fused``); :func:`at_rest` is the instantaneous test.

Scalars (:func:`estimator.jit.scalar`) are for kernels; the kernels here are over a batch,
wheel-major: per-wheel (4, n), per-vehicle (n,), per-wheel constants (4,).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from estimator.conventions import IS_FRONT
from estimator.jit import kernel, maximum, scalar
from estimator.vehicle_config import VehicleParams

OMEGA_STOP = 1.0
"""All four |omega| below this (rad/s, 0.3 m/s at the rim; above the sensor noise at rest) ..."""
V_STOP = 1.0
"""... and |v_x| estimated below this, m/s (four locked wheels at speed are a slide) ..."""
A_STOP = 2.0
"""... and |a_x| below this, m/s^2 (a locked slide decelerates at mu g): the car is at rest."""


class Geometry(NamedTuple):
    """Wheel positions and steering of one vehicle model, a record the kernels take whole."""

    x: np.ndarray        # (4,) m, x_i from the CoG, forward positive
    y: np.ndarray        # (4,) m, y_i from the CoG, left positive
    steer: np.ndarray    # (4,) rad/rad, delta_i per rad of steering-wheel angle (rear: 0)


def geometry(vehicle: VehicleParams) -> Geometry:
    """The :class:`Geometry` of ``vehicle`` (float64 arrays, C-contiguous)."""
    return Geometry(x=np.ascontiguousarray(vehicle.wheel_x, dtype=float),
                    y=np.ascontiguousarray(vehicle.wheel_y, dtype=float),
                    steer=IS_FRONT.astype(float) * (1.0 / vehicle.steering_ratio))


# -- steering --------------------------------------------------------------------------------


def steering_angles(swa: np.ndarray, steering_ratio: float, out_delta_front: np.ndarray,
                    ) -> np.ndarray:
    """Front road-wheel angle, rad, into ``out_delta_front`` ((2, n) rows, or (n, 2) with an
    (n, 1) ``swa``) from the steering-wheel angle ``swa``, rad.  Rear wheels: delta = 0."""
    return np.multiply(swa, 1.0 / steering_ratio, out=out_delta_front)


def _steer_cos_sin(swa: float, gain: float) -> tuple[float, float]:
    """cos and sin of a wheel's steering angle delta = swa * gain (``swa`` rad, ``gain`` the
    wheel's :attr:`Geometry.steer`)."""
    delta = swa * gain
    return math.cos(delta), math.sin(delta)


steer_cos_sin = scalar(_steer_cos_sin)


@kernel
def steering_cos_sin(swa: np.ndarray, steering_ratio: float, out_cos: np.ndarray,
                     out_sin: np.ndarray) -> None:
    """cos and sin of each wheel's steering angle (4, n): the front wheels at
    delta = swa * (1 / steering_ratio), the rear at 0 (their rows are left as they are: 1 and 0
    from the caller)."""
    for k in range(swa.shape[0]):
        c, s = steer_cos_sin(swa[k], 1.0 / steering_ratio)
        out_cos[0, k], out_cos[1, k], out_sin[0, k], out_sin[1, k] = c, c, s, s


# -- wheel-centre projection -----------------------------------------------------------------


def _centre_vx(vx: float, vy: float, r: float, x: float, y: float, cos_d: float,
               sin_d: float) -> float:
    """CoG -> wheel: v_wx = cos(delta) (v_x - r y) + sin(delta) (v_y + r x), m/s."""
    return cos_d * (vx - r * y) + sin_d * (vy + r * x)


def _centre_vy(vx: float, vy: float, r: float, x: float, y: float, cos_d: float,
               sin_d: float) -> float:
    """CoG -> wheel: v_wy = cos(delta) (v_y + r x) - sin(delta) (v_x - r y), m/s."""
    return cos_d * (vy + r * x) - sin_d * (vx - r * y)


def _cog_vx(vwx: float, vy: float, r: float, x: float, y: float, cos_d: float,
            sin_d: float) -> float:
    """Wheel -> CoG: v_x = (v_wx - (v_y + r x) sin(delta)) / cos(delta) + r y, m/s, from the
    wheel's speed along its own axis v_wx (m/s), v_y (m/s), r (rad/s), its position x, y (m)
    and steering cos, sin (the inverse of :func:`centre_vx` in v_x; |delta| < pi/2)."""
    return (vwx - (r * x + vy) * sin_d) / cos_d + r * y


centre_vx, centre_vy, cog_vx = scalar(_centre_vx), scalar(_centre_vy), scalar(_cog_vx)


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
def cog_speeds(wheel_speed: np.ndarray, vy: np.ndarray, r: np.ndarray, wheel_x: np.ndarray,
               wheel_y: np.ndarray, cos_d: np.ndarray, sin_d: np.ndarray,
               out_vx: np.ndarray) -> None:
    """Each wheel's speed along its axis ``wheel_speed`` (4, n), m/s, projected to the CoG's
    v_x (4, n), m/s, with :func:`cog_vx`; ``vy`` (m/s) and ``r`` (rad/s) are (n,)."""
    for i in range(out_vx.shape[0]):
        for k in range(out_vx.shape[1]):
            out_vx[i, k] = cog_vx(wheel_speed[i, k], vy[k], r[k], wheel_x[i], wheel_y[i],
                                  cos_d[i, k], sin_d[i, k])


# -- standstill ------------------------------------------------------------------------------


def _max_abs_wheel_speed(omega: np.ndarray, k: int) -> float:
    """max_i |omega_i| of vehicle k, rad/s (NaN if any is NaN), from ``omega`` (4, n)."""
    w = 0.0
    for i in range(omega.shape[0]):
        w = maximum(w, abs(omega[i, k]))
    return w


def _wheels_stopped(w_max: float) -> bool:
    """All four wheels still: max_i |omega_i| < OMEGA_STOP (``w_max`` rad/s)."""
    return w_max < OMEGA_STOP


def _accel_quiet(ax: float) -> bool:
    """|a_x| < A_STOP (``ax`` m/s^2): no locked-wheel slide decelerating at mu g."""
    return abs(ax) < A_STOP


def _speed_low(vx: float) -> bool:
    """|v_x| < V_STOP (``vx`` m/s, estimated)."""
    return abs(vx) < V_STOP


max_abs_wheel_speed = scalar(_max_abs_wheel_speed)
wheels_stopped, accel_quiet, speed_low = (scalar(_wheels_stopped), scalar(_accel_quiet),
                                          scalar(_speed_low))


def _at_rest(w_max: float, vx: float, ax: float) -> bool:
    """The instantaneous standstill test: wheels stopped, |a_x| and |v_x| low."""
    return wheels_stopped(w_max) and speed_low(vx) and accel_quiet(ax)


at_rest = scalar(_at_rest)


@kernel
def standstill(omega: np.ndarray, vx: np.ndarray, ax: np.ndarray, out: np.ndarray) -> None:
    """:func:`at_rest` per vehicle into the (n,) bools ``out``: ``omega`` (4, n) rad/s,
    ``vx`` (n,) m/s, ``ax`` (n,) m/s^2."""
    for k in range(out.shape[0]):
        out[k] = at_rest(max_abs_wheel_speed(omega, k), vx[k], ax[k])
