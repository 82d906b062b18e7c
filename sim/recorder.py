"""Truth sampling: the plant's state and forces written into arrays (n, samples[, 4]) at every
sensor sample.  Keys and units are listed in :data:`sim.truth.UNITS` and docs/simulator.md."""

from __future__ import annotations

import numpy as np

from estimator.conventions import G
from sim import vehicle as vm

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

    def record(self, pl: vm.Plant, j: int, swa: float, delta: np.ndarray) -> None:
        """Sample j from the plant at the start of a step (after ``prepare``): state, and the
        forces of one derivative evaluation at that state."""
        y, f, tr = pl.y, pl.feat, self.truth
        np.copyto(pl.ys, y)
        pl.derivative()
        u, v = pl.u, -pl.sv[:, 4:8]
        den = np.maximum(np.abs(u), SLIP_GUARD)
        tr["vx"][:, j] = y[:, vm.VX]
        tr["vy"][:, j] = y[:, vm.VY]
        tr["beta"][:, j] = np.arctan2(y[:, vm.VY], np.maximum(np.abs(y[:, vm.VX]), SLIP_GUARD))
        tr["yaw_rate"][:, j] = y[:, vm.R]
        tr["roll"][:, j] = y[:, vm.PHI]
        tr["roll_rate"][:, j] = y[:, vm.PHID]
        tr["pitch"][:, j] = pl.pitch_gain * y[:, vm.AXF]
        tr["grade"][:, j] = pl.road[:, 0]
        tr["bank"][:, j] = pl.road[:, 1]
        tr["distance"][:, j] = y[:, vm.S]
        tr["steering_wheel_angle"][:, j] = swa
        tr["mu"][:, j] = pl.mu
        tr["fx"][:, j] = f[:, vm.FXW]
        tr["fy"][:, j] = f[:, vm.FXW.stop:vm.F8.stop]
        tr["fz"][:, j] = pl.fz
        tr["slip"][:, j] = (pl.radius * y[:, vm.OMEGA] - u) / den
        tr["sideslip"][:, j] = -np.arctan2(v, den)        # alpha = delta - atan2(v_wy, v_wx)
        tr["wheel_speed"][:, j] = y[:, vm.OMEGA]
        tr["motor_torque"][:, j] = y[:, vm.TM]
        tr["brake_torque"][:, j] = f[:, vm.TB]
        tr["brake_pressure"][:, j] = y[:, vm.P]
        tr["steer"][:, j] = delta
        self.spec[:, j, 0] = (f[:, vm.SFX] - pl.drag * f[:, vm.DRAG]) / pl.mass
        self.spec[:, j, 1] = f[:, vm.SFY] / pl.mass
        self.spec[:, j, 2] = G * np.cos(pl.road[:, 0]) * np.cos(pl.road[:, 1])
