"""Lateral tire forces from the longitudinal ones, eq. (12), with a well-posed small-slip rule.

Eq. (12), from Dugoff eqs. (4)-(5):  F_y = C_alpha tan(alpha) / (C_sigma sigma) * F_x.
It divides by the slip: at free rolling it is 0/0 and with noisy slip unbounded (notes item 7).
Rule used here.  The Dugoff factor f(lambda) of eq. (5) lies in (0, 1] and, by eq. (4),
    f = F_x (1 + sigma) / (C_sigma sigma).
Per tire the observer keeps an estimate f_hat in (0, 1]:
  * trusted slip, |sigma| >= sigma_min and F_x/(C_sigma sigma) > 0 (force and slip agree in
    sign): f_hat = min(F_x (1 + sigma) / (C_sigma sigma), 1) (eq. (4) inverted, bounded by eq. (5));
  * otherwise f_hat is held and relaxes towards 1 (the linear tire, which is what Dugoff gives
    at small slip when lambda >= 1) with time constant ``relax_time``.
Then F_y = C_alpha tan(alpha) f_hat / (1 + sigma) (eq. (4)), which for a trusted slip below the
bound equals eq. (12) exactly, and elsewhere is the linear lateral force scaled by the last
trusted f.  1 + sigma is bounded below by ``_MIN_ONE_PLUS_SIGMA``; at a locked wheel
(sigma = -1) the trusted branch gives F_y = C_alpha tan(alpha) F_x / (C_sigma sigma), finite.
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
    relax_time: float   # s, time constant of f_hat towards 1 while the slip is not trusted


def parse_lateral_force_gains(sec: Section, vehicle: VehicleParams,
                              dt: float) -> LateralForceGains:
    g = LateralForceGains(
        sigma_min=sec.number("sigma_min", lo=0.0, lo_open=True, hi=0.5),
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
        self._ratio = np.zeros((4, n))     # F_x / (C_sigma sigma) where trusted
        self._one_plus = np.ones((4, n))
        self._tmp = np.zeros((4, n))
        self._trusted = np.zeros((4, n), dtype=bool)
        self._positive = np.zeros((4, n), dtype=bool)

    def reset(self) -> None:
        self.factor.fill(1.0)
        self.force.fill(0.0)

    def reset_vehicles(self, mask: np.ndarray) -> None:
        """Restart the vehicles where ``mask`` (n,) is True."""
        self.factor[:, mask] = 1.0
        self.force[:, mask] = 0.0

    def step(self, fx: np.ndarray, sigma: np.ndarray, tan_alpha: np.ndarray) -> None:
        """``fx`` N (from the wheel observer), ``sigma``, ``tan_alpha``, each (4, n)."""
        t, ratio, ok, pos = self._tmp, self._ratio, self._trusted, self._positive
        np.abs(sigma, out=t)
        np.greater_equal(t, self.gains.sigma_min, out=ok)
        np.multiply(sigma, self._c_sigma, out=t)
        np.divide(fx, t, out=ratio, where=ok)              # F_x / (C_sigma sigma)
        np.greater(ratio, 0.0, out=pos)
        np.logical_and(ok, pos, out=ok)
        np.add(sigma, 1.0, out=self._one_plus)
        np.maximum(self._one_plus, _MIN_ONE_PLUS_SIGMA, out=self._one_plus)
        np.multiply(ratio, self._one_plus, out=t)          # f = F_x (1+sigma)/(C_sigma sigma)
        np.minimum(t, 1.0, out=t)
        np.multiply(self.factor, 1.0 - self._relax, out=self.factor)   # held: relax to 1
        np.add(self.factor, self._relax, out=self.factor)
        np.copyto(self.factor, t, where=ok)
        np.divide(self.factor, self._one_plus, out=t)      # g = f / (1 + sigma)
        np.multiply(tan_alpha, self._c_alpha, out=self.force)
        np.multiply(self.force, t, out=self.force)         # eq. (4): C_alpha tan(alpha) g
