"""Roll angle observer, eq. (14) as corrected in notes item 2, gains by pole placement.

Plant, eq. (13) (C_roll the roll damping, K_roll the stiffness: notes item 1; J_x as in eq. (1)):
    phi' = varphi,     varphi' = (-C_roll varphi - K_roll phi + m_s h_roll a_y) / J_x
Observer, driven by the measured roll rate varphi (gyro) and lateral acceleration a_y, corrected
by the roll-rate residual (notes item 2):
    phi_hat'    = varphi + k_phi (varphi - varphi_hat)
    varphi_hat' = (-C_roll varphi - K_roll phi_hat + m_s h_roll a_y) / J_x
                  + k_varphi (varphi - varphi_hat)
Errors e1 = phi - phi_hat, e2 = varphi - varphi_hat:
    e' = A e,   A = [[0, -k_phi], [-K_roll/J_x, -k_varphi]],
    det(sI - A) = s^2 + k_varphi s - k_phi K_roll / J_x.
Poles p1, p2 (both in the left half plane) give
    k_varphi = -(p1 + p2) > 0,      k_phi = -p1 p2 J_x / K_roll < 0   (the negative one).
Discrete time: explicit Euler, so the error matrix is I + A dt with eigenvalues 1 + p dt;
stable iff |1 + p dt| < 1, checked at load.  The step is the linear map
x_{k+1} = W @ [varphi, a_y, phi_hat, varphi_hat]_k (one matrix product per step).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from estimator.jit import bind, kernel
from estimator.vehicle_config import VehicleParams
from estimator.yamlfile import Section


def roll_gains_from_poles(p1: complex, p2: complex, vehicle: VehicleParams
                          ) -> tuple[float, float]:
    """(k_phi, k_varphi) placing the continuous error poles of eq. (14) at p1, p2 (1/s).

    p1, p2 real, or a complex-conjugate pair."""
    s, prod = p1 + p2, p1 * p2
    if abs(complex(s).imag) > 1e-12 or abs(complex(prod).imag) > 1e-12:
        raise ValueError("poles must be real or a complex-conjugate pair")
    k_varphi = -complex(s).real
    k_phi = -complex(prod).real * vehicle.roll_inertia / vehicle.roll_stiffness
    return k_phi, k_varphi


def roll_error_matrix(k_phi: float, k_varphi: float, vehicle: VehicleParams) -> np.ndarray:
    """Continuous error matrix A of the observer (14): e' = A e, e = (phi, varphi) errors."""
    return np.array([[0.0, -k_phi],
                     [-vehicle.roll_stiffness / vehicle.roll_inertia, -k_varphi]])


@dataclass(frozen=True)
class RollGains:
    poles: tuple[float, float]   # 1/s, continuous error poles
    k_phi: float                 # -, from the poles
    k_varphi: float              # 1/s, from the poles


def parse_roll_gains(sec: Section, vehicle: VehicleParams, dt: float) -> RollGains:
    raw = sec.items("poles")
    if len(raw) != 2 or any(isinstance(p, bool) or not isinstance(p, (int, float)) for p in raw):
        raise sec.error("poles", f"must be a list of two real numbers (1/s), got {raw!r}")
    p1, p2 = (float(p) for p in raw)
    sec.done()
    for p in (p1, p2):
        if not p < 0.0:
            raise sec.error("poles", f"must be negative (stable), got {p:g} 1/s")
        if abs(1.0 + p * dt) >= 1.0:
            raise sec.error("poles", f"pole {p:g} 1/s is unstable in discrete time at dt = "
                            f"{dt:g} s: |1 + p dt| = {abs(1 + p * dt):.3g} >= 1")
    k_phi, k_varphi = roll_gains_from_poles(p1, p2, vehicle)
    return RollGains(poles=(p1, p2), k_phi=k_phi, k_varphi=k_varphi)


@kernel
def _step(w, roll_rate, ay, phi, varphi):
    """[phi_hat, varphi_hat] <- W @ [varphi, a_y, phi_hat, varphi_hat], in place, per vehicle."""
    for k in range(phi.shape[0]):
        z0, z1, z2, z3 = roll_rate[k], ay[k], phi[k], varphi[k]
        phi[k] = w[0, 0] * z0 + w[0, 1] * z1 + w[0, 2] * z2 + w[0, 3] * z3
        varphi[k] = w[1, 0] * z0 + w[1, 1] * z1 + w[1, 2] * z2 + w[1, 3] * z3


class RollObserver:
    """Eq. (14) for n vehicles.  After :meth:`step`, ``phi`` (n,) is the roll angle, rad, and
    ``roll_rate_hat`` (n,) the observer's roll rate, rad/s."""

    def __init__(self, vehicle: VehicleParams, gains: RollGains, n: int, dt: float):
        self.gains = gains
        kp, kv = gains.k_phi, gains.k_varphi
        c = vehicle.roll_damping / vehicle.roll_inertia
        k = vehicle.roll_stiffness / vehicle.roll_inertia
        b = vehicle.sprung_mass * vehicle.roll_arm / vehicle.roll_inertia
        self.model = (c, k, b)
        """Eq. (13) as varphi' = -c varphi - k phi + b a_y: C_roll/J_x 1/s, K_roll/J_x 1/s^2,
        m_s h_roll/J_x rad/m."""
        # [phi_hat, varphi_hat]_{k+1} = W @ [varphi, a_y, phi_hat, varphi_hat]_k
        self._w = np.array([[dt * (1.0 + kp), 0.0, 1.0, -dt * kp],
                            [dt * (kv - c), dt * b, -dt * k, 1.0 - dt * kv]])
        self._state = np.zeros((2, n))
        self.phi = self._state[0]
        self.roll_rate_hat = self._state[1]

    def reset(self) -> None:
        self._state.fill(0.0)

    def reset_vehicles(self, mask: np.ndarray) -> None:
        """Restart the vehicles where ``mask`` (n,) is True."""
        self._state[:, mask] = 0.0

    def step(self, roll_rate: np.ndarray, ay: np.ndarray) -> None:
        """Measured roll rate (n,) rad/s and lateral specific force (n,) m/s^2."""
        _step(self._w, roll_rate, ay, self.phi, self.roll_rate_hat)

    def bound_step(self, roll_rate: np.ndarray, ay: np.ndarray):
        """:meth:`step` on these arrays as a call without arguments (estimator.jit.bind)."""
        return bind(_step, self._w, roll_rate, ay, self.phi, self.roll_rate_hat)
