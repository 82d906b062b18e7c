"""Lateral tire forces from the longitudinal ones, eq. (12), with a well-posed small-slip rule.

Eq. (12), from Dugoff eqs. (4)-(5):  F_y = C_alpha tan(alpha) / (C_sigma sigma) * F_x.
It divides by the slip: at free rolling it is 0/0 and with noisy slip unbounded (notes item 7).
Rule used here.  The Dugoff factor f(lambda) of eq. (5) lies in (0, 1] and, by eq. (4),
    f = F_x (1 + sigma) / (C_sigma sigma).
Per tire the observer keeps an estimate f_hat in (0, 1]:
  * trusted slip, |sigma| > sigma_min, F_x/(C_sigma sigma) > 0 (force and slip agree in
    sign) and the wheel centre moves faster than ``v_trust`` (below it the slip is dominated by
    the velocity error, and at rest a noisy F_x would drive f_hat to 0):
    f_hat = min(F_x (1 + sigma) / (C_sigma sigma), 1) (eq. (4) inverted, bounded by eq. (5));
  * otherwise f_hat is held and relaxes towards 1 (the linear tire, which is what Dugoff gives
    at small slip when lambda >= 1) with time constant ``relax_time``.
Then, trusted, F_y = C_alpha tan(alpha) f_hat / (1 + sigma) (eq. (4)), which below the bound
is eq. (12) exactly and stays finite at a locked wheel (sigma = -1: F_y = C_alpha tan(alpha)
F_x / (C_sigma sigma)); 1 + sigma is bounded below by ``_MIN_ONE_PLUS_SIGMA``.  Not trusted,
F_y = C_alpha tan(alpha) f_hat, the linear lateral force scaled by the held factor: the
1/(1 + sigma) of eq. (4) is dropped there, since either |sigma| <= sigma_min (a change of at
most sigma_min) or force and slip disagree, and near a locked wheel 1/(1 + sigma) would be
unbounded.  So |F_y| <= C_alpha |tan(alpha)| max(1, |F_x/(C_sigma sigma)|) always.
C_sigma and C_alpha are per wheel and vehicle, (4, n): with ``load_dependent`` the variants
pass the stiffnesses of :mod:`estimator.model.tire_stiffness` at each wheel's eq. (6) load
(the same arrays every other use of the tire in the variant takes); otherwise, and when the
observer is stepped without them, the vehicle file's constants.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from estimator.jit import bind, kernel, maximum, minimum
from estimator.vehicle_config import VehicleParams
from estimator.yamlfile import Section

_MIN_ONE_PLUS_SIGMA = 1e-6


@dataclass(frozen=True)
class LateralForceGains:
    sigma_min: float    # -, smallest |slip| at which eq. (12) is trusted
    v_trust: float      # m/s, smallest wheel-centre speed at which eq. (12) is trusted
    relax_time: float   # s, time constant of f_hat towards 1 while the slip is not trusted
    load_dependent: bool = False  # C_sigma, C_alpha at each wheel's eq. (6) load (else constant)


def parse_lateral_force_gains(sec: Section, vehicle: VehicleParams,
                              dt: float) -> LateralForceGains:
    g = LateralForceGains(
        sigma_min=sec.number("sigma_min", lo=0.0, lo_open=True, hi=0.5),
        v_trust=sec.number("v_trust", lo=0.0, hi=30.0, unit="m/s"),
        relax_time=sec.number("relax_time", lo=dt, unit="s"),
        load_dependent=sec.boolean("load_dependent", False),
    )
    sec.done()
    return g


@kernel
def _step(force, factor, fx, sigma, tan_alpha, speed, c_sigma, c_alpha, sigma_min, v_trust,
          relax):
    """The rule of the module docstring for (4, n) arrays, in place on ``force`` and
    ``factor``.  Branch-free as before: the trust test is a 0/1 weight
    w = sign(max(min(|sigma| - sigma_min, ratio, speed - v_trust), 0)) and the held/updated
    factor a blend f = f_held + w (f_new - f_held)."""
    for i in range(fx.shape[0]):
        for k in range(fx.shape[1]):
            s = sigma[i, k]
            kept = math.copysign(maximum(abs(s), sigma_min), s)    # sigma, kept away from 0
            ratio = fx[i, k] / (kept * c_sigma[i, k])                 # F_x/(C_sigma sigma)
            w = minimum(minimum(abs(s) - sigma_min, ratio), speed[i, k] - v_trust)
            w = maximum(w, 0.0)
            w = w if w != w else (1.0 if w > 0.0 else 0.0)          # sign: 1 all hold, else 0
            one_plus = maximum(s + 1.0, _MIN_ONE_PLUS_SIGMA)
            f_new = minimum(ratio * one_plus, 1.0)                 # F_x (1+sigma)/(C_sigma sigma)
            f = factor[i, k] * (1.0 - relax) + relax               # held: relaxes to 1
            f = f + (f_new - f) * w                                # trusted: f = f_new
            factor[i, k] = f
            g = f / ((one_plus - 1.0) * w + 1.0)                   # f/(1 + sigma) or f_held
            force[i, k] = tan_alpha[i, k] * c_alpha[i, k] * g        # eq. (4): C_a tan(a) g


class LateralForceObserver:
    """Wheel-major.  After :meth:`step`, ``force`` (4, n) holds the lateral force of each tire
    in its own frame, N (``fy``: the same seen as (n, 4)), and ``factor`` (4, n) the Dugoff
    factor estimate f_hat in (0, 1]."""

    def __init__(self, vehicle: VehicleParams, gains: LateralForceGains, n: int, dt: float):
        self.gains = gains
        self.c_sigma = np.asarray(vehicle.long_stiffness, dtype=float).reshape(4)
        self.c_alpha = np.asarray(vehicle.cornering_stiffness, dtype=float).reshape(4)
        """C_sigma, N, and C_alpha, N/rad, per wheel (4,), of the vehicle file."""
        self.c_sigma_wheels = np.repeat(self.c_sigma.reshape(4, 1), n, axis=1)
        self.c_alpha_wheels = np.repeat(self.c_alpha.reshape(4, 1), n, axis=1)
        """The same as (4, n): the stiffnesses :meth:`step` uses when given none."""
        self._relax = dt / gains.relax_time
        self.factor = np.ones((4, n))
        self.force = np.zeros((4, n))
        self.fy = self.force.T

    def reset(self) -> None:
        self.factor.fill(1.0)
        self.force.fill(0.0)

    def reset_vehicles(self, mask: np.ndarray) -> None:
        """Restart the vehicles where ``mask`` (n,) is True."""
        self.factor[:, mask] = 1.0
        self.force[:, mask] = 0.0

    def step(self, fx: np.ndarray, sigma: np.ndarray, tan_alpha: np.ndarray,
             speed: np.ndarray, c_sigma: np.ndarray | None = None,
             c_alpha: np.ndarray | None = None) -> None:
        """``fx`` N (from the wheel observer), ``sigma``, ``tan_alpha`` and ``speed`` (the
        guarded |v_wx| of :func:`estimator.model.slips.slips`, m/s), each (4, n); ``c_sigma``
        N and ``c_alpha`` N/rad (4, n), default the vehicle file's.

        Branch-free: the trust test is a 0/1 weight w = sign(max(min(|sigma| - sigma_min, ratio,
        speed - v_trust), 0)) and the held/updated factor a blend f = f_held + w (f_new - f_held),
        so the cost does not depend on the data."""
        self.bound_step(fx, sigma, tan_alpha, speed, c_sigma, c_alpha)()

    def bound_step(self, fx: np.ndarray, sigma: np.ndarray, tan_alpha: np.ndarray,
                   speed: np.ndarray, c_sigma: np.ndarray | None = None,
                   c_alpha: np.ndarray | None = None):
        """:meth:`step` on these arrays as a call without arguments (estimator.jit.bind)."""
        g = self.gains
        c_sigma = self.c_sigma_wheels if c_sigma is None else c_sigma
        c_alpha = self.c_alpha_wheels if c_alpha is None else c_alpha
        return bind(_step, self.force, self.factor, fx, sigma, tan_alpha, speed, c_sigma,
                    c_alpha, g.sigma_min, g.v_trust, self._relax)
