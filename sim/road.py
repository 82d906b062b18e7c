"""Road: grade and bank as functions of distance travelled, friction mu per wheel as a function
of the distance each wheel has travelled.

All six channels (grade, bank, mu at FL, FR, RL, RR) are piecewise-linear tables held in one
stacked table, each channel shifted by its own offset along the distance axis, so that one
table (:class:`Stacked`) serves every channel of every vehicle in the compiled lookup
(:func:`lookup_row`).  Outside a table's distance range the end value holds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from estimator.jit import bind, kernel, maximum, minimum, scalar

_SPAN = 1.0e6      # m, a channel's table is valid for |distance| < _SPAN
_OFFSET = 4.0e6    # m, shift between channels in the stacked table


@dataclass(frozen=True)
class Table:
    """Piecewise-linear function: ``x`` increasing (m or s), ``y`` values (SI)."""

    x: np.ndarray
    y: np.ndarray

    @classmethod
    def constant(cls, value: float) -> Table:
        return cls(np.array([0.0]), np.array([float(value)]))

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return np.interp(x, self.x, self.y)


class Stacked(NamedTuple):
    """The six channels in one table: channel c at distance s is the table at s + offset[c]
    (offset (6,) m, the channel's shift plus the wheel's distance ahead of the CoG)."""

    x: np.ndarray
    y: np.ndarray
    offset: np.ndarray
    lo: float           # m, distances are clipped to [lo, hi] (inside every channel's span)
    hi: float


def _lookup_row(table, distance, out, i):
    """Row ``i`` of ``out`` (n, 6) at CoG distance ``distance`` m."""
    s = maximum(minimum(distance, table.hi), table.lo)
    for c in range(6):
        out[i, c] = np.interp(s + table.offset[c], table.x, table.y)


lookup_row = scalar(_lookup_row)


@kernel
def lookup_into(table, distance, out):
    """``out`` (n, 6) at the distances ``distance`` (n, 1) m."""
    for i in range(out.shape[0]):
        lookup_row(table, distance[i, 0], out, i)


class Road:
    """Grade (rad, nose up positive), bank (rad, left side up positive) and mu per wheel."""

    def __init__(self, grade: Table, bank: Table, mu: tuple[Table, Table, Table, Table]) -> None:
        self.grade, self.bank, self.mu = grade, bank, mu
        xs, ys = [], []
        for k, tab in enumerate((grade, bank) + tuple(mu)):
            base = k * _OFFSET
            xs += [base - _SPAN, *(base + tab.x), base + _SPAN]
            ys += [tab.y[0], *tab.y, tab.y[-1]]
        self._x = np.array(xs)
        self._y = np.array(ys)
        self._offset = np.arange(6) * _OFFSET

    def stacked(self, wheel_x: np.ndarray) -> Stacked:
        """The stacked table for wheels ``wheel_x`` (4,) m ahead of the CoG."""
        woff = np.concatenate([[0.0, 0.0], np.asarray(wheel_x, dtype=float)])
        return Stacked(self._x, self._y, self._offset + woff, -0.9 * _SPAN, 0.9 * _SPAN)

    def bind(self, distance: np.ndarray, wheel_x: np.ndarray, out: np.ndarray):
        """A no-argument function writing :meth:`lookup` of the view ``distance`` (n, 1) into
        ``out`` (n, 6)."""
        return bind(lookup_into, self.stacked(wheel_x), distance, out)

    def lookup(self, distance: np.ndarray, wheel_x: np.ndarray) -> np.ndarray:
        """(n, 6) [grade, bank, mu_fl, mu_fr, mu_rl, mu_rr] at CoG distance ``distance`` (n,) m;
        each wheel is ``wheel_x`` (4,) m ahead of the CoG."""
        distance = np.asarray(distance, dtype=float)
        out = np.zeros((distance.shape[0], 6))
        self.bind(distance[:, None], np.asarray(wheel_x, dtype=float), out)()
        return out
