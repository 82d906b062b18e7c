"""Driver model: a speed controller that adds equal wheel torque to hold a target speed."""

from __future__ import annotations

import numpy as np

from estimator.conventions import G
from sim import vehicle as vm


def bind_speed_control(plant: vm.Plant, target: np.ndarray, gain: float, drive: np.ndarray):
    """``control(k) -> (n, 4)`` N m: the manoeuvre's drive torque ``drive[k]`` plus an equal share
    of m R a_cmd, a_cmd = gain (target[k] - v_x) + (C_x v_x |v_x| + m g (sin(theta_r) + f_r)) / m,
    i.e. a proportional driver who also feels drag, grade and rolling resistance.  ``target``
    (steps,) m/s, ``gain`` 1/s, ``drive`` (steps, 4) N m.  Arrays bound once."""
    y, road, n = plant.y, plant.road, plant.n
    vx, grade = y[:, vm.VX], road[:, 0]
    c_drag, c_grade = plant.drag / plant.mass, np.full(n, G)
    c_roll = np.full(n, G * plant.plant.tire.rolling_resistance)
    k_p, share = np.full(n, gain), (plant.mass * plant.radius / 4.0)[:, None]
    a, t = np.zeros(n), np.zeros(n)
    a2 = a[:, None]
    out, tq = np.zeros((n, 4)), np.zeros((n, 1))
    mul, add, sub, absolute, sin = np.multiply, np.add, np.subtract, np.abs, np.sin

    def control(k: int) -> np.ndarray:
        absolute(vx, t)
        mul(t, vx, t)
        mul(t, c_drag, t)                                # drag / m
        sin(grade, a)
        mul(a, c_grade, a)
        add(a, t, a)
        add(a, c_roll, a)                                # + g sin(theta_r) + f_r g
        sub(target[k], vx, t)
        mul(t, k_p, t)
        add(a, t, a)                                     # commanded acceleration
        mul(a2, share, tq)
        add(drive[k], tq, out)
        return out

    return control
