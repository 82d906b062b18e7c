"""Truth sampling: the plant's state and forces written into arrays (n, samples[, 4]) at every
sensor sample.  Keys and units are listed in :data:`sim.truth.UNITS` and docs/simulator.md."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from estimator.conventions import G
from sim import layout as L

if TYPE_CHECKING:
    from sim.vehicle import Plant

SLIP_GUARD = 0.5
"""m/s: truth slip and sideslip divide by max(|u|, SLIP_GUARD), u the wheel-centre speed along
the wheel; beta divides by max(|v_x|, SLIP_GUARD)."""

WHEEL_KEYS = ("mu", "fx", "fy", "fz", "slip", "sideslip", "wheel_speed", "motor_torque",
              "brake_torque", "brake_pressure", "steer")
SCALAR_KEYS = ("vx", "vy", "beta", "yaw_rate", "roll", "roll_rate", "pitch", "grade", "bank",
               "distance", "steering_wheel_angle")


class TruthRecorder:
    """Truth arrays of n vehicles over ``nsamp`` samples, and the road-frame specific force
    ``spec`` (n, nsamp, 3) m/s^2 from which :mod:`sim.sensors` makes the IMU readings."""

    def __init__(self, n: int, nsamp: int) -> None:
        self.truth = {k: np.zeros((n, nsamp)) for k in SCALAR_KEYS}
        self.truth.update({k: np.zeros((n, nsamp, 4)) for k in WHEEL_KEYS})
        self.spec = np.zeros((n, nsamp, 3))

    def record(self, pl: Plant, j: int, swa: float, delta: np.ndarray) -> None:
        """Sample j from the plant at the start of a step (after ``prepare``): state, and the
        forces of one derivative evaluation at that state."""
        y, f, tr = pl.y, pl.feat, self.truth
        np.copyto(pl.ys, y)
        pl.derivative()
        u, v = pl.u, -pl.sv[:, 4:8]
        den = np.maximum(np.abs(u), SLIP_GUARD)
        tr["vx"][:, j] = y[:, L.VX]
        tr["vy"][:, j] = y[:, L.VY]
        tr["beta"][:, j] = np.arctan2(y[:, L.VY], np.maximum(np.abs(y[:, L.VX]), SLIP_GUARD))
        tr["yaw_rate"][:, j] = y[:, L.R]
        tr["roll"][:, j] = y[:, L.PHI]
        tr["roll_rate"][:, j] = y[:, L.PHID]
        tr["pitch"][:, j] = pl.pitch_gain * y[:, L.AXF]
        tr["grade"][:, j] = pl.road[:, 0]
        tr["bank"][:, j] = pl.road[:, 1]
        tr["distance"][:, j] = y[:, L.S]
        tr["steering_wheel_angle"][:, j] = swa
        tr["mu"][:, j] = pl.mu
        tr["fx"][:, j] = f[:, L.FXW]
        tr["fy"][:, j] = f[:, L.FXW.stop:L.F8.stop]
        tr["fz"][:, j] = pl.fz
        tr["slip"][:, j] = (pl.radius * y[:, L.OMEGA] - u) / den
        tr["sideslip"][:, j] = -np.arctan2(v, den)        # alpha = delta - atan2(v_wy, v_wx)
        tr["wheel_speed"][:, j] = y[:, L.OMEGA]
        tr["motor_torque"][:, j] = y[:, L.TM]
        tr["brake_torque"][:, j] = f[:, L.TB]
        tr["brake_pressure"][:, j] = y[:, L.P]
        tr["steer"][:, j] = delta
        self.spec[:, j, 0] = (f[:, L.SFX] - pl.drag * f[:, L.DRAG]) / pl.mass
        self.spec[:, j, 1] = f[:, L.SFY] / pl.mass
        self.spec[:, j, 2] = G * np.cos(pl.road[:, 0]) * np.cos(pl.road[:, 1])
