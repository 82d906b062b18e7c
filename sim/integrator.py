"""Classic fixed-step fourth-order Runge-Kutta over a :class:`sim.vehicle.Plant` (batched)."""

from __future__ import annotations

import numpy as np

from sim.vehicle import Plant


class RK4:
    """One RK4 step of ``dt`` s on ``plant.y`` per :meth:`step`; buffers allocated once.

    y_{k+1} = y_k + dt/6 (k1 + 2 k2 + 2 k3 + k4), k_i = f(y_k + c_i dt k_{i-1}), c = 0, 1/2, 1/2, 1;
    after the step :meth:`sim.vehicle.Plant.project` applies the brake-stiction bound.
    """

    def __init__(self, plant: Plant, dt: float) -> None:
        self.plant, self.dt = plant, dt
        self.step = self._make_step()

    def _make_step(self):
        p, h = self.plant, self.dt
        y, ys, f, project = p.y, p.ys, p.derivative, p.project
        acc, tmp = np.zeros_like(y), np.zeros_like(y)
        copyto, mul, add = np.copyto, np.multiply, np.add
        half, sixth = np.full(y.shape, 0.5 * h), np.full(y.shape, h / 6.0)
        two, whole = np.full(y.shape, 2.0), np.full(y.shape, h)

        def step() -> None:
            copyto(ys, y)
            k = f()                                  # k1 at y
            copyto(acc, k)
            mul(k, half, tmp)
            add(y, tmp, ys)
            k = f()                                  # k2 at y + dt/2 k1
            mul(k, two, tmp)
            add(acc, tmp, acc)
            mul(k, half, tmp)
            add(y, tmp, ys)
            k = f()                                  # k3 at y + dt/2 k2
            mul(k, two, tmp)
            add(acc, tmp, acc)
            mul(k, whole, tmp)
            add(y, tmp, ys)
            k = f()                                  # k4 at y + dt k3
            add(acc, k, acc)
            mul(acc, sixth, acc)
            add(y, acc, y)
            project()

        return step
