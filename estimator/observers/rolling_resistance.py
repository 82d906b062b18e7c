"""Rolling-resistance offset of the wheel observer's F_x, per wheel in proportion to its load.

Eq. (7) has no rolling resistance, so the wheel observer's F_x (eqs. (9)-(11)) holds the tire
force plus the rolling-resistance force f_r F_z,i (the resisting moment f_r R F_z,i over R),
while the body's specific force holds the tire force alone.  The coefficient
    f_hat = LP( (sum_i X_i - m f_x - C_x v_x |v_x|) / (m g) ),   -,
with m the vehicle file's mass times the learnt mass_scale (observers.calibration_longitudinal),
X_i = F_x,i cos(delta_i) - F_y,i sin(delta_i) the wheel's force along the body x axis
(model.forces; the steered wheels' F_y sin(delta) is part of the body's specific force, about
-7 N per front wheel in the paper slalom if left in f_hat), is learnt, and f_hat F_z,i (F_z,i
the wheel's eq. (6) load) is taken off each F_x output: the front wheels carry more of it than
the rear ones, and more when braking.
Start: the low-pass is the running mean of the samples learnt so far until there are
RR_TIME / dt of them, then a first-order filter over RR_TIME; a filter started at 0 would
leave its whole start-up transient in F_x (about 12 N per wheel on average over the first
15 s).
What else enters f_hat: an accelerometer bias b_x (m b_x / (m g) = b_x / g, the same on every
wheel) and the wheel observer's own bias; neither is separable from rolling resistance here.
It learns only while the wheels roll and from fresh inputs: a held wheel speed or torque
makes F_x wrong for the outage, and the slow filter would carry that error long after the
inputs return.
State: ``coefficient`` (n,) -, ``samples`` (n,) (count learnt, held at RR_TIME / dt),
``offset`` (4, n) N.
"""

from __future__ import annotations

import numpy as np

from estimator.conventions import G
from estimator.jit import kernel, maximum
from estimator.observers.block import Block, record, row_starts
from estimator.vehicle_config import VehicleParams

RR_TIME = 5.0
"""s, low-pass of the coefficient (rolling resistance changes with speed and temperature,
slowly)."""

LAYOUT = (("coefficient", 1), ("samples", 1), ("offset", 4))
COEFFICIENT, SAMPLES, OFFSET = row_starts(LAYOUT)

PARAMS = np.dtype([("mass", "f8"), ("drag", "f8"), ("k", "f8"), ("inv_weight", "f8")])


def rolling_resistance_params(vehicle: VehicleParams, dt: float) -> np.ndarray:
    return record(PARAMS, mass=vehicle.mass, drag=vehicle.drag_coefficient, k=dt / RR_TIME,
                  inv_weight=1.0 / (vehicle.mass * G))


@kernel
def learn_offset(state, params, body_xy, velocity, ax, load, stopped, mass_scale, fresh_wheel,
                 fresh_motor, fresh_brake, fresh_ax):
    """The coefficient one step on and the offsets from ``body_xy`` (8, n) N (rows 0-3 X_i of
    model.forces.body_forces), v_x (row 0 of
    ``velocity``), ``ax`` (n,) m/s^2, the eq. (6) ``load`` (4, n) N, ``stopped`` (n,) 1 where
    all wheels are stopped, ``mass_scale`` (n,) the learnt mass / the vehicle file's
    (observers.calibration; 1 without it), and the inputs' freshness (n,)."""
    p = params[0]
    for k in range(ax.shape[0]):
        if (stopped[k] < 0.5 and fresh_wheel[k] and fresh_motor[k] and fresh_brake[k]
                and fresh_ax[k]):
            vx = velocity[0, k]
            total = body_xy[0, k] + body_xy[1, k] + body_xy[2, k] + body_xy[3, k]
            f = ((total - abs(vx) * vx * p.drag) / mass_scale[k] - ax[k] * p.mass) * p.inv_weight
            n = state[SAMPLES, k] + 1.0
            gain = maximum(1.0 / n, p.k)                  # running mean, then the low-pass
            state[SAMPLES, k] = n if gain > p.k else state[SAMPLES, k]
            state[COEFFICIENT, k] = state[COEFFICIENT, k] + (f - state[COEFFICIENT, k]) * gain
        for i in range(4):
            state[OFFSET + i, k] = state[COEFFICIENT, k] * load[i, k]


class RollingResistance:
    """The offsets for n vehicles: ``state`` (Block of LAYOUT), ``params`` (record of
    PARAMS)."""

    def __init__(self, vehicle: VehicleParams, n: int, dt: float) -> None:
        self.state = Block(LAYOUT, n)
        self.params = rolling_resistance_params(vehicle, dt)

    def reset(self) -> None:
        self.state.restart()

    def reset_vehicles(self, mask: np.ndarray) -> None:
        self.state.restart(None, mask)
