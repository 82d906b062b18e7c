"""Rolling-resistance offset of the wheel observer's F_x.

Eq. (7) has no rolling resistance, so the wheel observer's F_x (eqs. (9)-(11)) holds the tire
force plus the rolling-resistance force, while the body's specific force holds the tire force
alone.  Their mean difference per wheel,
    b = LP( (sum_i F_x,i - m a_x - C_x v_x |v_x|) / 4 ),   N (low-pass over RR_TIME),
is taken off the F_x outputs (an accelerometer bias enters it as well).  It learns only while
the wheels roll and from fresh inputs: a held wheel speed or torque makes F_x wrong for the
outage, and the slow filter would carry that error long after the inputs return.
State: ``offset`` (n,), N.
"""

from __future__ import annotations

import numpy as np

from estimator.jit import kernel
from estimator.observers.block import Block, record, row_starts
from estimator.vehicle_config import VehicleParams

RR_TIME = 5.0
"""s, low-pass of the offset (rolling resistance changes with speed and temperature, slowly)."""

LAYOUT = (("offset", 1),)
(OFFSET,) = row_starts(LAYOUT)

PARAMS = np.dtype([("mass", "f8"), ("drag", "f8"), ("k", "f8")])


def rolling_resistance_params(vehicle: VehicleParams, dt: float) -> np.ndarray:
    return record(PARAMS, mass=vehicle.mass, drag=vehicle.drag_coefficient, k=dt / RR_TIME)


@kernel
def learn_offset(state, params, fx, velocity, ax, stopped, fresh_wheel, fresh_motor,
                 fresh_brake, fresh_ax):
    """The offset one step on from ``fx`` (4, n) N, v_x (row 0 of ``velocity``), ``ax`` (n,)
    m/s^2, ``stopped`` (n,) 1 where all wheels are stopped, and the inputs' freshness (n,)."""
    p = params[0]
    for k in range(ax.shape[0]):
        if (stopped[k] < 0.5 and fresh_wheel[k] and fresh_motor[k] and fresh_brake[k]
                and fresh_ax[k]):
            vx = velocity[0, k]
            total = fx[0, k] + fx[1, k] + fx[2, k] + fx[3, k]
            b = (total - abs(vx) * vx * p.drag - ax[k] * p.mass) * 0.25
            state[OFFSET, k] = state[OFFSET, k] + (b - state[OFFSET, k]) * p.k


class RollingResistance:
    """The offset for n vehicles: ``state`` (Block of LAYOUT), ``params`` (record of PARAMS)."""

    def __init__(self, vehicle: VehicleParams, n: int, dt: float) -> None:
        self.state = Block(LAYOUT, n)
        self.params = rolling_resistance_params(vehicle, dt)

    def reset(self) -> None:
        self.state.restart()

    def reset_vehicles(self, mask: np.ndarray) -> None:
        self.state.restart(None, mask)
