"""Driver model: a speed controller that adds equal wheel torque to hold a target speed."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from estimator.conventions import G
from estimator.jit import scalar
from sim import layout as L


class SpeedControl(NamedTuple):
    """The controller of :func:`speed_control`: ``target`` (steps,) m/s (unused when
    ``active`` is False), ``gain`` 1/s, per vehicle ``c_drag`` = C_x / m (1/m) and
    ``share`` = m R / 4 (kg m)."""

    active: bool
    target: np.ndarray
    gain: float
    c_drag: np.ndarray
    c_roll: float       # f_r g, m/s^2
    share: np.ndarray


def speed_control(plant, target: np.ndarray | None, gain: float) -> SpeedControl:
    """The :class:`SpeedControl` of ``plant`` for ``target`` (steps,) m/s or None (no
    controller: the drive torque is the manoeuvre's)."""
    active = target is not None
    return SpeedControl(active, np.asarray(target if active else np.zeros(1), dtype=float),
                        float(gain), np.ascontiguousarray(plant.drag / plant.mass),
                        G * plant.plant.tire.rolling_resistance,
                        np.ascontiguousarray(plant.mass * plant.radius / 4.0))


def _drive_torque(c, y, road, drive, k, i, out):
    """Row ``i`` of ``out`` (n, 4) N m: the manoeuvre's drive torque ``drive[k]`` plus, when
    the controller is active, an equal share of m R a_cmd,
    a_cmd = gain (target[k] - v_x) + (C_x v_x |v_x| + m g (sin(theta_r) + f_r)) / m,
    i.e. a proportional driver who also feels drag, grade and rolling resistance."""
    if not c.active:
        for j in range(4):
            out[i, j] = drive[k, j]
        return
    vx = y[i, L.VX]
    a = math.sin(road[i, 0]) * G + abs(vx) * vx * c.c_drag[i] + c.c_roll
    a = a + (c.target[k] - vx) * c.gain                  # commanded acceleration
    tq = a * c.share[i]
    for j in range(4):
        out[i, j] = drive[k, j] + tq


drive_torque = scalar(_drive_torque)
