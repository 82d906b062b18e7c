"""Road grade and bank reconstructed from the velocity observer's sliding terms.

The paper: "the road grade angle and bank angle can be constructed together with the estimation
of the vehicle velocity".  In eq. (20) the unknown inputs are u_1 = -g sin(theta_r) and
u_2 = -g sin(phi_r) (sign for the roll convention of :mod:`estimator.observers.velocity`); the
sliding terms u_x, u_y of eq. (16) stand in for them, so their equivalent (low-frequency) part is
    theta_r_hat = asin(-LP(u_x) / g),      phi_r_hat = asin(-LP(u_y) / g),
LP a first-order low-pass with time constant ``filter_time`` (F += a (u - F), a = dt/(tau + dt)),
the argument clipped to [-1, 1].  What this gives is measured, not assumed: u_x holds whatever
closes the v_x loop (grade does not appear in a_x - F_x/m, notes), see docs/estimator.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from estimator.conventions import G
from estimator.jit import bind, kernel, maximum, minimum
from estimator.vehicle_config import VehicleParams
from estimator.yamlfile import Section


@dataclass(frozen=True)
class RoadAngleGains:
    filter_time: float   # s, low-pass time constant on the sliding terms


def parse_road_angle_gains(sec: Section, vehicle: VehicleParams, dt: float) -> RoadAngleGains:
    g = RoadAngleGains(filter_time=sec.number("filter_time", lo=0.0, hi=100.0, unit="s"))
    sec.done()
    return g


class RoadAngleObserver:
    """After :meth:`step`, ``grade`` and ``bank`` (n,) hold theta_r_hat and phi_r_hat, rad."""

    def __init__(self, vehicle: VehicleParams, gains: RoadAngleGains, n: int, dt: float):
        a = dt / (gains.filter_time + dt)
        self._keep = 1.0 - a
        self._gain = -a / G
        self._lp = np.zeros((2, n))       # -LP(u) / g, i.e. the sines
        self.angles = np.zeros((2, n))
        self.grade, self.bank = self.angles[0], self.angles[1]

    def reset(self) -> None:
        self._lp.fill(0.0)
        self.angles.fill(0.0)

    def reset_vehicles(self, mask: np.ndarray) -> None:
        """Restart the vehicles where ``mask`` (n,) is True."""
        self._lp[:, mask] = 0.0
        self.angles[:, mask] = 0.0

    def bound_step(self, sliding_xy: np.ndarray):
        """:func:`filter_road_angles` on ``sliding_xy`` (2, n) = [u_x; u_y] of the velocity
        observer, m/s^2, as a call without arguments (estimator.jit.bind)."""
        return bind(filter_road_angles, self._keep, self._gain, sliding_xy, self._lp,
                    self.angles)


@kernel
def filter_road_angles(keep, gain, sliding_xy, lp, angles):
    """The module doc's low-pass and arcsine: lp = keep lp + gain u (gain = -a/g, so lp is
    the sine), angles = asin(lp clipped to [-1, 1]); (2, n) each, rows grade and bank."""
    for j in range(lp.shape[0]):
        for k in range(lp.shape[1]):
            lp[j, k] = lp[j, k] * keep + sliding_xy[j, k] * gain
            angles[j, k] = math.asin(minimum(maximum(lp[j, k], -1.0), 1.0))
