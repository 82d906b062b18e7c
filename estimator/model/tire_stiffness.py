"""Load-dependent tire stiffness: C_sigma(F_z) and C_alpha(F_z) of each wheel from its eq. (6)
load, for eqs. (4), (5) and (12).

The paper takes one C_sigma and one C_alpha per tire.  A real tire's slip stiffnesses grow less
than its load (the contact patch lengthens but the carcass and the tread saturate; Pacejka,
*Tire and Vehicle Dynamics*, 2006, sec. 4.3), so one constant splits an axle's lateral force
almost evenly between an unloaded inner and a loaded outer wheel.  Here each stiffness is the
degressive quadratic
    C(F_z) = c_1 F_z - c_2 F_z^2 = C_0 u (2p - u) / (2p - 1),   u = F_z / F_z0,
zero at no load, C_0 at the nominal load F_z0, peaking at u = p (held there beyond; 0 below no
load).  C_0 is the vehicle file's ``long_stiffness`` / ``cornering_stiffness`` and F_z0 the
wheel's static load of eq. (6) from the same file (the files give the stiffness at the static
load); p is ``tire_load.long_peak_load`` / ``cornering_peak_load`` (estimator.vehicle_config).
Defaults: a passenger-car tire's cornering stiffness peaks near twice its rated load (p = 2;
its load elasticity at nominal load, d ln C / d ln F_z = (2p - 2)/(2p - 1), is then 2/3), its
slip stiffness is closer to proportional to load (p = 3: elasticity 0.8, C_sigma / F_z 10 %
lower at 1.5 F_z0).
State per vehicle: ``load`` (4, n) N, ``c_sigma`` (4, n) N and ``c_alpha`` (4, n) N/rad.
"""

from __future__ import annotations

import numpy as np

from estimator.jit import kernel, maximum, minimum, scalar
from estimator.model.loads import normal_load, normal_load_coefficients
from estimator.observers.block import record, wheels
from estimator.vehicle_config import VehicleParams

PARAMS = np.dtype([("c0", "f8", (4,)), ("c_ax", "f8", (4,)), ("c_ay", "f8", (4,)),
                   ("inv_fz0", "f8", (4,)), ("c_sigma0", "f8", (4,)), ("c_alpha0", "f8", (4,)),
                   ("p_sigma", "f8"), ("p_alpha", "f8")])
"""Eq. (6) coefficients (N, N s^2/m), 1/F_z0 (1/N), C_0 of each stiffness, the peaks p (-)."""


def tire_stiffness_params(vehicle: VehicleParams) -> np.ndarray:
    c0, c_ax, c_ay = normal_load_coefficients(vehicle)
    return record(PARAMS, c0=c0, c_ax=c_ax, c_ay=c_ay, inv_fz0=1.0 / c0,
                  c_sigma0=wheels(vehicle.long_stiffness),
                  c_alpha0=wheels(vehicle.cornering_stiffness),
                  p_sigma=vehicle.long_peak_load, p_alpha=vehicle.cornering_peak_load)


@scalar
def stiffness_at_load(c_nominal: float, u: float, peak: float) -> float:
    """C_0 u (2p - u) / (2p - 1) for the load ratio u = F_z / F_z0 held in [0, p] (module doc)."""
    u = minimum(maximum(u, 0.0), peak)
    return c_nominal * u * (2.0 * peak - u) / (2.0 * peak - 1.0)


@kernel
def load_stiffness(params, ax, ay, load, c_sigma, c_alpha):
    """Eq. (6) loads from the specific forces ``ax``, ``ay`` (n,) m/s^2 into ``load`` (4, n) N,
    and the stiffnesses of the module doc into ``c_sigma`` (4, n) N and ``c_alpha`` (4, n)
    N/rad."""
    p = params[0]
    for i in range(4):
        for k in range(ax.shape[0]):
            fz = normal_load(ax[k], ay[k], p.c0[i], p.c_ax[i], p.c_ay[i])
            load[i, k] = fz
            u = fz * p.inv_fz0[i]
            c_sigma[i, k] = stiffness_at_load(p.c_sigma0[i], u, p.p_sigma)
            c_alpha[i, k] = stiffness_at_load(p.c_alpha0[i], u, p.p_alpha)


class TireStiffness:
    """The load-dependent stiffnesses of n vehicles (module doc): ``params`` (record of
    PARAMS) and the arrays ``load``, ``c_sigma``, ``c_alpha`` (4, n), at the nominal values
    until the first step."""

    def __init__(self, vehicle: VehicleParams, n: int) -> None:
        self.params = tire_stiffness_params(vehicle)
        self.load, self.c_sigma, self.c_alpha = (np.zeros((4, n)) for _ in range(3))
        self.reset()

    def reset(self) -> None:
        p = self.params
        self.load[:] = p["c0"][0].reshape(4, 1)
        self.c_sigma[:] = p["c_sigma0"][0].reshape(4, 1)
        self.c_alpha[:] = p["c_alpha0"][0].reshape(4, 1)
