"""The plant's integration steps as compiled kernels (estimator.jit): at each step of ``h`` s
the road at each wheel (:mod:`sim.road`), the drive torque (:mod:`sim.driver`), what is held
over the step (:func:`sim.plant_rhs.prepare_row`) and one RK4 step (:func:`sim.plant_rhs.rk4_into`).

:func:`begin_step` runs the first part of step ``k`` (a sensor sample is recorded after it,
before the RK4 step, by :class:`sim.recorder.TruthRecorder`); :func:`run_steps` runs whole steps
up to the next sample.  The step index is ``schedule.k[0]`` (written by the caller), so the
kernels are bound once to their arguments.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from estimator.jit import kernel, scalar
from sim import layout as L
from sim.driver import SpeedControl, drive_torque
from sim.plant_rhs import prepare_row, rk4_into
from sim.road import Stacked, lookup_row


class Schedule(NamedTuple):
    """The manoeuvre's inputs per step (index 0..steps) and the step counter."""

    kin: np.ndarray        # (steps + 1, 3, 12) wheel kinematics of the steering (wheel_matrices)
    force: np.ndarray      # (steps + 1, 8, 3) wheel force projection of the steering
    drive: np.ndarray      # (steps + 1, 4) drive torque, N m
    brake: np.ndarray      # (steps + 1, 4) brake pressure, Pa
    control: SpeedControl
    road: Stacked
    h: float               # s, the step
    k: np.ndarray          # (1,) int64: the step :func:`begin_step` / :func:`run_steps` start at


@scalar
def _begin(a, s, k, slow):
    """Road, commands and held quantities of step ``k`` for every vehicle."""
    a.kin[:] = s.kin[k]
    a.force[:] = s.force[k]
    for i in range(a.y.shape[0]):
        lookup_row(s.road, a.y[i, L.S], a.road, i)
        drive_torque(s.control, a.y, a.road, s.drive, k, i, a.tcmd)
        for j in range(4):
            a.pcmd[i, j] = s.brake[k, j]
        prepare_row(a, i, slow)


@kernel
def begin_step(a, s):
    """Step ``s.k[0]`` up to its RK4 step, with the slowly varying terms (a sensor sample)."""
    _begin(a, s, s.k[0], True)


@kernel
def run_steps(a, s, count):
    """The RK4 step of step ``s.k[0]`` (begun by :func:`begin_step`), then ``count - 1`` whole
    steps after it."""
    k = s.k[0]
    rk4_into(a, s.h)
    for m in range(1, count):
        _begin(a, s, k + m, False)
        rk4_into(a, s.h)


__all__ = ["Schedule", "begin_step", "run_steps"]
