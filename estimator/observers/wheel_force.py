"""Longitudinal tire forces from the wheel dynamics: sliding-mode observer, eqs. (7)-(11).

Wheel i (eq. (7)):  J_R omega' = -R_eff F_x + T.   Observer (eq. (9)) with the smoothed switch
of eq. (17), e = omega_hat - omega (rad/s):
    omega_hat' = T / J_R - u,        u = l e + rho e / (|e| + eta)          (rad/s^2)
The error x~ = omega - omega_hat obeys x~' = -R_eff F_x / J_R + u, so wherever it has settled
(x~' = 0, the equivalent control) u = R_eff F_x / J_R exactly, and
    F_x_raw = (J_R / R_eff) u = (J_R / R_eff) (l e + rho e / (|e| + eta)).
Departure from eq. (11): eq. (11) keeps only the rho term because it assumes x~ -> 0 in the
sliding mode.  With the boundary layer eta (forced by notes item 8: rho*dt/eta < 2) x~ stays of
order eta and dropping l*e would bias F_x by the factor l / (l + rho/eta).  Keeping it makes the
read-out the exact equivalent injection.

Filter (notes item 8: the equivalent control is the low-frequency part of the switching term):
F_x = first-order low-pass of F_x_raw with time constant ``filter_time`` tau, discretised as
F += a (F_raw - F), a = dt / (tau + dt).  The whole chain from the true force to F_x is then a
first-order lag 1/(1 + s/K) (K = l + rho/eta near e = 0) followed by 1/(1 + tau s).

Wheel torque (the paper assumes T known):  T = T_motor - k_b p sign_s(omega), the friction brake
(gain k_b N m/Pa per wheel from the vehicle file, caliper pressure p) opposing the rotation, with
sign_s(omega) = omega / (|omega| + omega_b) smoothed over ``brake_sign_speed`` omega_b (rad/s).

Discrete-time checks at load: rho dt / eta < 2 and (l + rho/eta) dt < 2 (notes item 8), and the
reaching condition of eq. (10) at x~ = 0, rho > R_eff |F_x|max / J_R, with |F_x|max = m g / 2
(one wheel carrying half the car at mu = 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from estimator.conventions import G
from estimator.jit import bind, kernel, scalar
from estimator.observers.block import Block, record, row_starts, wheels
from estimator.observers.discrete import check_euler_gain, check_switch
from estimator.vehicle_config import VehicleParams
from estimator.yamlfile import Section


@dataclass(frozen=True)
class WheelForceGains:
    l: float                  # 1/s, Luenberger gain of eq. (9)
    rho: float                # rad/s^2, sliding-mode gain of eq. (9)
    eta: float                # rad/s, boundary layer of eq. (11)/(17)
    filter_time: float        # s, time constant of the low-pass on F_x_raw (0: none)
    brake_sign_speed: float   # rad/s, omega_b of the smoothed brake-torque sign


def parse_wheel_force_gains(sec: Section, vehicle: VehicleParams, dt: float) -> WheelForceGains:
    g = WheelForceGains(
        l=sec.number("l", lo=0.0, unit="1/s"),
        rho=sec.positive("rho", unit="rad/s^2"),
        eta=sec.positive("eta", unit="rad/s"),
        filter_time=sec.number("filter_time", lo=0.0, hi=10.0, unit="s"),
        brake_sign_speed=sec.positive("brake_sign_speed", unit="rad/s"),
    )
    sec.done()
    check_switch(sec, "rho", g.rho, g.eta, dt)
    check_euler_gain(sec, "l", g.l + g.rho / g.eta, dt, "l + rho/eta")
    rho_min = vehicle.effective_radius * vehicle.mass * G / 2 / vehicle.wheel_inertia
    if g.rho <= rho_min:
        raise sec.error("rho", f"must exceed R_eff*(m g/2)/J_R = {rho_min:.0f} rad/s^2 "
                        "(eq. (10) at zero error: the switch must dominate the largest force)")
    return g


def _torque(motor: float, pressure: float, omega: float, brake_gain: float,
            sign_speed: float) -> float:
    """Net wheel torque T = T_motor - k_b p sign_s(omega), N m (module docstring)."""
    return motor - brake_gain * (pressure * (omega / (abs(omega) + sign_speed)))


torque = scalar(_torque)


@kernel
def wheel_torque(motor: np.ndarray, brake_pressure: np.ndarray, omega: np.ndarray,
                 brake_gain: np.ndarray, sign_speed: float, out: np.ndarray) -> np.ndarray:
    """Net wheel torque T, N m, per wheel (4, n): motor torque minus the brake torque opposing
    rotation; ``brake_gain`` (4,) N m/Pa, ``sign_speed`` rad/s."""
    for i in range(out.shape[0]):
        for k in range(out.shape[1]):
            out[i, k] = torque(motor[i, k], brake_pressure[i, k], omega[i, k], brake_gain[i],
                               sign_speed)
    return out


LAYOUT = (("omega_hat", 4), ("force", 4), ("torque", 4))
OMEGA_HAT, FORCE, TORQUE = row_starts(LAYOUT)
"""State: omega_hat rad/s, the filtered F_x N, the net torque T N m, each (4, n)."""

PARAMS = np.dtype([
    ("brake_gain", "f8", (4,)),    # N m/Pa, k_b per wheel
    ("sign_speed", "f8"),          # rad/s, omega_b
    ("l", "f8"),                   # 1/s
    ("rho", "f8"),                 # rad/s^2
    ("eta", "f8"),                 # rad/s
    ("keep", "f8"),                # -, 1 - a of the low-pass
    ("a_force", "f8"),             # N s^2, a J_R / R_eff
    ("dt", "f8"),                  # s
    ("dt_over_j", "f8"),           # s/(kg m^2), dt / J_R
])


def wheel_force_params(vehicle: VehicleParams, gains: WheelForceGains, dt: float) -> np.ndarray:
    j, radius = vehicle.wheel_inertia, vehicle.effective_radius
    a = dt / (gains.filter_time + dt)
    return record(PARAMS, brake_gain=wheels(vehicle.brake_gain),
                  sign_speed=gains.brake_sign_speed, l=gains.l, rho=gains.rho, eta=gains.eta,
                  keep=1.0 - a, a_force=a * j / radius, dt=dt, dt_over_j=dt / j)


@kernel
def _step(state, params, omega, motor, pressure):
    """Eqs. (9) and (11) (with the l e term and the low-pass of the module docstring), in
    place on ``state`` (Block of :data:`LAYOUT`); ``omega`` rad/s, ``motor`` N m,
    ``pressure`` Pa, each (4, n); ``params`` a record of :data:`PARAMS`."""
    p = params[0]
    for i in range(omega.shape[0]):
        for k in range(omega.shape[1]):
            t = torque(motor[i, k], pressure[i, k], omega[i, k], p.brake_gain[i], p.sign_speed)
            state[TORQUE + i, k] = t
            e = state[OMEGA_HAT + i, k] - omega[i, k]             # e = omega_hat - omega
            u = (p.rho / (abs(e) + p.eta) + p.l) * e               # u = l e + rho e/(|e| + eta)
            state[FORCE + i, k] = state[FORCE + i, k] * p.keep + u * p.a_force  # F += a (J/R u - F)
            state[OMEGA_HAT + i, k] += u * -p.dt + t * p.dt_over_j  # omega_hat += dt (T/J - u)


class WheelForceObserver:
    """Eqs. (9)-(11) for n vehicles x 4 wheels, wheel-major.  After :meth:`step`, ``force``
    (4, n) holds the filtered longitudinal force of each tire in its own frame, N; ``fx`` is
    the same array seen as (n, 4)."""

    def __init__(self, vehicle: VehicleParams, gains: WheelForceGains, n: int, dt: float):
        self.gains = gains
        self.dt = dt
        self.params = wheel_force_params(vehicle, gains, dt)
        self.state = Block(LAYOUT, n)
        self.omega_hat, self.force, self.torque = (self.state.omega_hat, self.state.force,
                                                   self.state.torque)
        self.fx = self.force.T
        self._primed = False

    def reset(self) -> None:
        self.omega_hat.fill(0.0)
        self.force.fill(0.0)
        self._primed = False

    def reset_vehicles(self, mask: np.ndarray, omega: np.ndarray) -> None:
        """Restart the vehicles where ``mask`` (n,) is True at omega_hat = ``omega`` (4, n)."""
        self.omega_hat[:, mask] = omega[:, mask]
        self.force[:, mask] = 0.0

    def step(self, omega: np.ndarray, motor: np.ndarray, brake_pressure: np.ndarray) -> None:
        """One step of dt: wheel speeds omega rad/s, motor torque N m, brake pressure Pa, each
        (4, n).  The first step after construction or reset starts at omega_hat = omega."""
        if not self._primed:
            self.start(omega)
        _step(self.state.rows, self.params, omega, motor, brake_pressure)

    def start(self, omega: np.ndarray) -> None:
        """The first step from omega_hat = ``omega`` (4, n) rad/s."""
        np.copyto(self.omega_hat, omega)
        self._primed = True

    def bound_step(self, omega: np.ndarray, motor: np.ndarray, brake_pressure: np.ndarray):
        """:meth:`step` on these arrays as a call without arguments (:func:`estimator.jit.bind`)
        that does not start the observer: the caller calls :meth:`start` first."""
        return bind(_step, self.state.rows, self.params, omega, motor, brake_pressure)
