"""The self-calibration's learnt values and how the chain uses them (the learners are
:mod:`.calibration_radius`, :mod:`.calibration_longitudinal` and :mod:`.calibration_lateral`).

Values (estimator.calibration.schema, per vehicle): ``radius_scale`` (4, n), ``ax_bias``,
``ay_bias``, ``yaw_rate_bias``, ``mass_scale`` (n,), ``cornering_scale`` (2, n: front, rear),
each with a validity row (1: the learner has seen enough to stand by it, or it was restored
valid).  How the chain uses them, every step:

  * inputs (:func:`correct_inputs`, before the chain): each wheel speed times its
    radius_scale (the chain's v = omega R_eff then holds the wheel's effective radius), the
    accelerometer and yaw-gyro biases taken off a_x, a_y and r;
  * eqs. (2)-(3) (:func:`scale_body_accel`, after ``total_forces``): [F_x/m, F_y/m, M_z/J_z]
    divided by mass_scale, J_z taken to scale with the mass (payload spread like the car's);
  * eq. (12) (:func:`scale_cornering`): each tire's C_alpha times its axle's cornering_scale;
  * eq. (14) (:func:`sprung_lateral_accel`): the roll moment m_s h_roll a_y of the sprung
    mass with the learnt payload, m_s + (mass_scale - 1) m (a payload rides on the springs).

A learnt value persists across the observers' restarts (a reset of the estimator restarts the
learners' windows, not what they learnt); :meth:`SelfCalibration.clear` forgets it.
"""

from __future__ import annotations

import numpy as np

from estimator.calibration.schema import QUANTITIES
from estimator.jit import kernel
from estimator.observers.block import Block, row_starts

LAYOUT = tuple((q.name, q.width) for q in QUANTITIES)
RADIUS, AX_BIAS, AY_BIAS, YAW_BIAS, MASS, CORNERING = row_starts(LAYOUT)
VALID_LAYOUT = tuple((q.name, 1) for q in QUANTITIES)
V_RADIUS, V_AX_BIAS, V_AY_BIAS, V_YAW_BIAS, V_MASS, V_CORNERING = row_starts(VALID_LAYOUT)
TIME_MAX = 3600.0
"""s: the longest time constant or window a learner takes (an hour of driving)."""


def learning_time(section, key: str, dt: float) -> float:
    """A learner's time constant or window ``key`` of ``fused.calibration`` (``section``, a
    yamlfile.Section), s: at least 10 steps of ``dt``, at most TIME_MAX."""
    return section.number(key, lo=10 * dt, hi=TIME_MAX, unit="s")


LO = np.concatenate([np.full(q.width, q.lo) for q in QUANTITIES])
HI = np.concatenate([np.full(q.width, q.hi) for q in QUANTITIES])
"""(rows,) bounds of every row of the values block."""


@kernel
def correct_inputs(values, omega_in, ax_in, ay_in, yaw_in, omega, ax, ay, yaw):
    """omega (4, n) = omega_in radius_scale; ax, ay, yaw (n,) = the inputs less their biases."""
    for k in range(omega.shape[1]):
        for i in range(4):
            omega[i, k] = omega_in[i, k] * values[RADIUS + i, k]
        ax[k] = ax_in[k] - values[AX_BIAS, k]
        ay[k] = ay_in[k] - values[AY_BIAS, k]
        yaw[k] = yaw_in[k] - values[YAW_BIAS, k]


@kernel
def scale_body_accel(values, accel3):
    """accel3 (3, n) [F_x/m, F_y/m, M_z/J_z] of the vehicle file's m, J_z, divided by
    mass_scale."""
    for k in range(accel3.shape[1]):
        inv = 1.0 / values[MASS, k]
        for j in range(3):
            accel3[j, k] *= inv


@kernel
def scale_cornering(values, c_alpha_nominal, c_alpha):
    """c_alpha (4, n) N/rad = c_alpha_nominal (4, n) times the axle's cornering_scale (wheels
    1, 2 front, 3, 4 rear)."""
    for k in range(c_alpha.shape[1]):
        for i in range(4):
            c_alpha[i, k] = c_alpha_nominal[i, k] * values[CORNERING + i // 2, k]


@kernel
def sprung_lateral_accel(values, ay, mass_over_sprung, out):
    """out (n,) m/s^2 = ay (1 + (mass_scale - 1) m / m_s): eq. (14)'s m_s a_y for the sprung
    mass with the learnt payload, in the units of the vehicle file's m_s."""
    for k in range(ay.shape[0]):
        out[k] = ay[k] * (1.0 + (values[MASS, k] - 1.0) * mass_over_sprung)


class SelfCalibration:
    """The learnt values of n vehicles: ``values`` (Block of LAYOUT), ``valid`` (Block of
    VALID_LAYOUT, 0/1).  ``enabled`` False: the values stay nominal and nothing learns."""

    def __init__(self, n: int, enabled: bool) -> None:
        nominal = {q.name: q.nominal for q in QUANTITIES}
        self.values = Block(LAYOUT, n, nominal)
        self.valid = Block(VALID_LAYOUT, n)
        self.enabled = enabled
        self.n = n

    def clear(self, mask: np.ndarray | None = None) -> None:
        """Forget what was learnt (every vehicle, or where ``mask`` (n,) is True)."""
        self.values.restart(None, mask)
        self.valid.restart(None, mask)

    def snapshot(self) -> dict[str, np.ndarray]:
        """Copies of the values: (n,) per vehicle, (n, width) per wheel or axle."""
        return {q.name: np.array(getattr(self.values, q.name).T) for q in QUANTITIES}

    def valid_snapshot(self) -> dict[str, np.ndarray]:
        """Copies of the validity rows as bool (n,)."""
        return {q.name: getattr(self.valid, q.name) > 0.5 for q in QUANTITIES}

    def restore(self, values: dict[str, np.ndarray], valid: dict[str, np.ndarray]) -> None:
        """Load a snapshot (shapes as :meth:`snapshot`; a quantity left out stays as it is),
        each value clipped to its bounds."""
        for q in QUANTITIES:
            shape = (self.n, q.width) if q.width > 1 else (self.n,)
            if q.name in values:
                arr = np.clip(np.broadcast_to(np.asarray(values[q.name], dtype=float), shape),
                              q.lo, q.hi)
                getattr(self.values, q.name)[...] = arr.T
            if q.name in valid:
                getattr(self.valid, q.name)[...] = np.broadcast_to(
                    np.asarray(valid[q.name], dtype=float), (self.n,))
