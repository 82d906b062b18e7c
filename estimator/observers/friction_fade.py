"""Friction-limit fade: v_y by the kinematics alone where eq. (12) claims the friction limit.

Near the limit the real tire's force flattens long before the Dugoff tire at mu_max does, and
with coasting wheels eq. (12) has no longitudinal slip to learn the road from: the front/rear
split is wrong and the lateral loop of eq. (16) settles at too small a slip angle (and the bank
loop takes the force error for bank).  With the friction use eq. (12) claims
(:mod:`.friction_bound`, before the bound) the lateral sliding term u_y is weighed out of v_y:
    w = clip((use - use_start)/(use_full - use_start), 0, 1),     v_y -= dt w u_y
after eq. (16), so at the limit v_y integrates the kinematics with the bank of
:mod:`.road_bank` (as the EKF skips its cornering pseudo-measurement above a friction use).
The bank loop is held as long, and bank_hold s more: hold = max(w, hold - dt/bank_hold) (when
the lateral feedback returns, v_y must converge before u_y means bank again).  No tire model
without the road's mu sees v_y at a friction use of 0.9-1.0 on all four tires; there the
kinematics are all v_y has.  State: ``hold`` (n,), 0..1.
"""

from __future__ import annotations

import numpy as np

from estimator.jit import kernel, maximum, minimum
from estimator.observers.block import Block, record, row_starts

LAYOUT = (("hold", 1),)
(HOLD,) = row_starts(LAYOUT)

PARAMS = np.dtype([("dt", "f8"), ("use_start", "f8"), ("inv_span", "f8"), ("hold_k", "f8")])


def friction_fade_params(use_start: float, use_full: float, bank_hold: float,
                         dt: float) -> np.ndarray:
    return record(PARAMS, dt=dt, use_start=use_start, inv_span=1.0 / (use_full - use_start),
                  hold_k=dt / bank_hold)


@kernel
def fade_lateral_feedback(state, params, use, u_y, velocity):
    """v_y (row 1 of ``velocity`` (3, n)) less dt w u_y, and the hold, from the friction use
    ``use`` (n,) and the lateral sliding term ``u_y`` (n,), m/s^2."""
    p = params[0]
    for k in range(use.shape[0]):
        w = minimum(maximum((use[k] - p.use_start) * p.inv_span, 0.0), 1.0)
        velocity[1, k] = velocity[1, k] - u_y[k] * w * p.dt
        state[HOLD, k] = maximum(w, state[HOLD, k] - p.hold_k)


class FrictionFade:
    """The fade for n vehicles: ``state`` (Block of LAYOUT), ``params`` (record of PARAMS)."""

    def __init__(self, use_start: float, use_full: float, bank_hold: float, n: int,
                 dt: float) -> None:
        self.state = Block(LAYOUT, n)
        self.params = friction_fade_params(use_start, use_full, bank_hold, dt)

    def reset(self) -> None:
        self.state.restart()

    def reset_vehicles(self, mask: np.ndarray) -> None:
        self.state.restart(None, mask)
