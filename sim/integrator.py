"""Classic fixed-step fourth-order Runge-Kutta over a :class:`sim.vehicle.Plant` (batched)."""

from __future__ import annotations

import numpy as np

from sim.vehicle import Plant


class RK4:
    """One RK4 step of ``dt`` s on ``plant.y`` per :meth:`step`; buffers allocated once."""

    def __init__(self, plant: Plant, dt: float) -> None:
        self.plant, self.dt = plant, dt
        self._acc = np.zeros_like(plant.y)
        self._tmp = np.zeros_like(plant.y)

    def step(self) -> None:
        p, acc, tmp, h = self.plant, self._acc, self._tmp, self.dt
        y, ys = p.y, p.ys
        np.copyto(ys, y)
        k = p.derivative()                       # k1
        np.copyto(acc, k)
        np.multiply(k, 0.5 * h, out=tmp)
        np.add(y, tmp, out=ys)
        k = p.derivative()                       # k2
        np.multiply(k, 2.0, out=tmp)
        np.add(acc, tmp, out=acc)
        np.multiply(k, 0.5 * h, out=tmp)
        np.add(y, tmp, out=ys)
        k = p.derivative()                       # k3
        np.multiply(k, 2.0, out=tmp)
        np.add(acc, tmp, out=acc)
        np.multiply(k, h, out=tmp)
        np.add(y, tmp, out=ys)
        k = p.derivative()                       # k4
        np.add(acc, k, out=acc)
        np.multiply(acc, h / 6.0, out=acc)
        np.add(y, acc, out=y)
        p.project()
