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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from estimator.params import VehicleParams
from estimator.yamlfile import Section

_MIN_ONE_PLUS_SIGMA = 1e-6


@dataclass(frozen=True)
class LateralForceGains:
    sigma_min: float    # -, smallest |slip| at which eq. (12) is trusted
    v_trust: float      # m/s, smallest wheel-centre speed at which eq. (12) is trusted
    relax_time: float   # s, time constant of f_hat towards 1 while the slip is not trusted


def parse_lateral_force_gains(sec: Section, vehicle: VehicleParams,
                              dt: float) -> LateralForceGains:
    g = LateralForceGains(
        sigma_min=sec.number("sigma_min", lo=0.0, lo_open=True, hi=0.5),
        v_trust=sec.number("v_trust", lo=0.0, hi=30.0, unit="m/s"),
        relax_time=sec.number("relax_time", lo=dt, unit="s"),
    )
    sec.done()
    return g


class LateralForceObserver:
    """Wheel-major.  After :meth:`step`, ``force`` (4, n) holds the lateral force of each tire
    in its own frame, N (``fy``: the same seen as (n, 4)), and ``factor`` (4, n) the Dugoff
    factor estimate f_hat in (0, 1]."""

    def __init__(self, vehicle: VehicleParams, gains: LateralForceGains, n: int, dt: float):
        self.gains = gains
        self._c_sigma = np.asarray(vehicle.long_stiffness, dtype=float).reshape(4, 1)
        self._c_alpha = np.asarray(vehicle.cornering_stiffness, dtype=float).reshape(4, 1)
        self._relax = dt / gains.relax_time
        self.factor = np.ones((4, n))
        self.force = np.zeros((4, n))
        self.fy = self.force.T
        self._ratio = np.zeros((4, n))     # F_x / (C_sigma sigma)
        self._weight = np.zeros((4, n))    # 1 where eq. (12) is trusted, else 0
        self._one_plus = np.ones((4, n))
        self._tmp = np.zeros((4, n))

    def reset(self) -> None:
        self.factor.fill(1.0)
        self.force.fill(0.0)

    def reset_vehicles(self, mask: np.ndarray) -> None:
        """Restart the vehicles where ``mask`` (n,) is True."""
        self.factor[:, mask] = 1.0
        self.force[:, mask] = 0.0

    def step(self, fx: np.ndarray, sigma: np.ndarray, tan_alpha: np.ndarray,
             speed: np.ndarray) -> None:
        """``fx`` N (from the wheel observer), ``sigma``, ``tan_alpha`` and ``speed`` (the
        guarded |v_wx| of :func:`estimator.model.slips.slips`, m/s), each (4, n).

        Branch-free: the trust test is a 0/1 weight w = sign(max(min(|sigma| - sigma_min, ratio,
        speed - v_trust), 0)) and the held/updated factor a blend f = f_held + w (f_new - f_held),
        so the cost does not depend on the data."""
        t, ratio, w, op = self._tmp, self._ratio, self._weight, self._one_plus
        np.abs(sigma, out=t)
        np.subtract(t, self.gains.sigma_min, out=w)        # > 0 where |sigma| > sigma_min
        np.maximum(t, self.gains.sigma_min, out=t)
        np.copysign(t, sigma, out=t)                       # sigma, kept away from 0
        np.multiply(t, self._c_sigma, out=t)
        np.divide(fx, t, out=ratio)                        # F_x / (C_sigma sigma): > 0 if agree
        np.minimum(w, ratio, out=w)
        np.subtract(speed, self.gains.v_trust, out=t)      # > 0 where |v_wx| > v_trust
        np.minimum(w, t, out=w)
        np.maximum(w, 0.0, out=w)
        np.sign(w, out=w)                                  # w = 1: all three hold, else 0
        np.add(sigma, 1.0, out=op)
        np.maximum(op, _MIN_ONE_PLUS_SIGMA, out=op)
        np.multiply(ratio, op, out=t)                      # f = F_x (1+sigma)/(C_sigma sigma)
        np.minimum(t, 1.0, out=t)
        f = self.factor
        np.multiply(f, 1.0 - self._relax, out=f)           # held: relaxes to 1
        np.add(f, self._relax, out=f)
        np.subtract(t, f, out=t)
        np.multiply(t, w, out=t)
        np.add(f, t, out=f)                                # trusted: f = f_new
        np.subtract(op, 1.0, out=t)                        # trusted: 1 + sigma, else 1
        np.multiply(t, w, out=t)
        np.add(t, 1.0, out=op)
        np.divide(f, op, out=t)                            # g = f / (1 + sigma) or f_held
        np.multiply(tan_alpha, self._c_alpha, out=self.force)
        np.multiply(self.force, t, out=self.force)         # eq. (4): C_alpha tan(alpha) g
