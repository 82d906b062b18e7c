"""Friction bound on eq. (12)'s lateral forces, and the friction use eq. (12) claims.

Eq. (12) divides by the slip: with a held Dugoff factor on a coasting wheel it is the linear
tire, which near the friction limit claims up to 3.4 mu F_z, and at a locked or spinning wheel
(1 + sigma -> 0, or F_x and sigma of opposite sign) it returns forces no tire can carry, so the
lateral loop of eq. (16) diverges.  Per wheel, with F_z from eq. (6) (>= 0):
    (a) |F_y| <= |C_alpha tan(alpha)| g(sigma, alpha, F_z, mu_max)   the Dugoff tire, eqs. (4)-(5)
    (b) |F_y| <= sqrt((mu_max F_z)^2 - F_x^2)                        the friction circle
C_sigma, C_alpha are each tire's at its eq. (6) load (:mod:`estimator.model.tire_stiffness`),
as eq. (12) takes them.  mu_max (``fused.road.mu_max``) is an upper bound of the road's
friction (dry asphalt), not its estimate: where the road is below it, a driven wheel's Dugoff
factor learnt from F_x is already lower and the bound does not act.  The friction use before
the bound,
    use = max_i |(F_x, F_y)_i| / max(mu_max F_z,i, 100 N),
is what :mod:`.friction_fade` reads (the 100 N floor keeps a lifted wheel from claiming an
infinite use).  State: ``load`` (4, n) the eq. (6) loads floored at 100 N (N; what the
wheel-speed gate and the stopped-wheel outputs take), ``use`` (n,) -.
"""

from __future__ import annotations

import math

import numpy as np

from estimator.jit import kernel, maximum, minimum
from estimator.model.dugoff import dugoff_g
from estimator.model.loads import normal_load, normal_load_coefficients
from estimator.observers.block import Block, record, row_starts
from estimator.vehicle_config import VehicleParams

LOAD_MIN = 100.0
"""N: floor of a friction use's denominator, and of the loads handed on (a lifted wheel
carries no force to compare)."""

LAYOUT = (("load", 4), ("use", 1))
LOAD, USE = row_starts(LAYOUT)

PARAMS = np.dtype([
    ("mu_max", "f8"),                # -, friction coefficient of the bound
    ("c0", "f8", (4,)),              # N, eq. (6): F_z = c0 + c_ax a_x + c_ay a_y
    ("c_ax", "f8", (4,)),            # kg
    ("c_ay", "f8", (4,)),            # kg
])


def friction_bound_params(vehicle: VehicleParams, mu_max: float) -> np.ndarray:
    c0, c_ax, c_ay = normal_load_coefficients(vehicle)
    return record(PARAMS, mu_max=mu_max, c0=c0, c_ax=c_ax, c_ay=c_ay)


@kernel
def bound_lateral_forces(state, params, fx, fy, sigma, tan_alpha, ax, ay, c_sigma, c_alpha):
    """(a) and (b) of the module doc in place on ``fy`` (4, n), N, from ``fx`` (4, n), N, the
    slips ``sigma``, ``tan_alpha`` (4, n), the specific forces ``ax``, ``ay`` (n,), m/s^2, and
    the stiffnesses ``c_sigma`` N, ``c_alpha`` N/rad (4, n); the loads and the friction use into
    ``state``."""
    p = params[0]
    for k in range(fx.shape[1]):
        state[USE, k] = 0.0
    for i in range(fx.shape[0]):
        for k in range(fx.shape[1]):
            load = maximum(normal_load(ax[k], ay[k], p.c0[i], p.c_ax[i], p.c_ay[i]), 0.0)
            state[LOAD + i, k] = maximum(load, LOAD_MIN)
            cap = load * p.mu_max
            # sqrt, not math.hypot: hypot does not vectorise and costs 10x here
            use = math.sqrt(fx[i, k] * fx[i, k] + fy[i, k] * fy[i, k]) / maximum(cap, LOAD_MIN)
            state[USE, k] = maximum(state[USE, k], use)
            lat = abs(c_alpha[i, k] * tan_alpha[i, k] * dugoff_g(
                sigma[i, k], tan_alpha[i, k], load, p.mu_max, c_sigma[i, k], c_alpha[i, k]))
            fy[i, k] = maximum(minimum(fy[i, k], lat), -lat)
            cap = math.sqrt(maximum(cap * cap - fx[i, k] * fx[i, k], 0.0))
            fy[i, k] = maximum(minimum(fy[i, k], cap), -cap)


class FrictionBound:
    """The bound for n vehicles: ``state`` (Block of LAYOUT), ``params`` (record of PARAMS)."""

    def __init__(self, vehicle: VehicleParams, mu_max: float, n: int) -> None:
        self.state = Block(LAYOUT, n)
        self.params = friction_bound_params(vehicle, mu_max)

    def reset(self) -> None:
        self.state.restart(("use",))

    def reset_vehicles(self, mask: np.ndarray) -> None:
        self.state.restart(("use",), mask)
