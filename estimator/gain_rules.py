"""Gains derived from the vehicle and the step: what ``auto`` (or a missing key) means in
config/observer.yaml.

Each rule sets a loop's bandwidth relative to one of the vehicle's own rates (below, from the
vehicle file; SI units), caps it for the explicit Euler step, and rounds the result to three
significant digits.  Every dimensionless factor was calibrated once so that the saloon
(config/vehicle.yaml) at 100 Hz gets the gains it was tuned with; no factor depends on a
manoeuvre.  A value written in the file overrides the rule and is checked as before by the
variant's ``parse_gains`` (the checks of notes item 8 and eqs. (10), (25)).

Vehicle rates (``V_REF`` = 30 m/s, the top of the design speed range, where the slip and yaw
poles, which fall as 1/v, are slowest):
  wheel slip rate    lambda_w = R_eff^2 min(C_sigma) / (J_R V_REF), 1/s: the pole of a
                     wheel's rotation against its tire, J_R omega' = T - R_eff C_sigma sigma;
  wheel force floor  rho_0 = R_eff (m g/2) / J_R, rad/s^2: eq. (10) at zero error;
  roll frequency     omega_phi = sqrt(K_roll/J_x), rad/s: the undamped roll mode of eq. (13);
  yaw pole           lambda_r = (C_F l_F^2 + C_R l_R^2) / (J_z V_REF), 1/s, axle stiffnesses
                     C_F, C_R (two tires each): the single-track yaw damping;
  lateral pole       sum(C_alpha) / (m v), 1/s: the single-track sideslip pole at speed v;
                     eq. (12)'s slip sensitivity saturates at 1/v_min, so the lateral loop's
                     gain is largest at v <= v_min.
Rules (key: equation; the saloon at 100 Hz in brackets):
  wheel_force  rho = 1.327 rho_0 [3000];  l = min(10, (10/85) EULER_CAP/dt) 1/s [10];
               eta = max(40 rad/s, rho/(EULER_CAP/dt - l)) [40], so that the bandwidth
               K_w = l + rho/eta follows eq. (10)'s floor (rho_0/eta: the wheel's deceleration
               under half the weight over a fixed wheel-speed error width) [85 1/s];
               filter_time = n_f / K_w, n_f = 0.85 paper, 1.7 fused [0.01 s, 0.02 s]
  roll         poles = (-8, -10) 1/s, each |p| <= EULER_CAP/dt: the roll observer's error is
               driven by the gyro's noise and eq. (13)'s model error, not by the roll mode
               (measured: poles -(0.601, 0.751) omega_phi give the softer compact 16 %
               more roll RMS on the slalom, the sudden steer and the banked turn)
  velocity     K_y = l_y + rho_y/eta_y = min(k_y, EULER_CAP m v_min/(sum(C_alpha) dt)), the
               correction rate relative to the lateral pole, k_y = 0.1 paper, 1.2 fused;
               l_y = s K_y, rho_y = (1 - s) K_y eta_y, s = 0.5 paper, 1/1.2 fused;
               k_r = l_r + rho_r/eta_r = min(c_r lambda_r, EULER_CAP/dt), c_r = 10.83 paper
               [71], 15.4 fused [101]: l_r = k_r - rho_r/eta_r
  wheel        tau_force = max(9.53/lambda_w, dt) [0.05 s]; tau_roll = max(0.5 s, dt)
  ekf          q_fx = 1.114 (m g/4), q_fy = 1.114 (m g/2), N/sqrt(s): 1/sqrt(s) times the
               static wheel and axle load [5000, 10000]
The other keys (slip thresholds, friction coefficients, boundary layers eta_x, eta_y, eta_r,
noise levels) do not scale with the vehicle and stay numbers in the file.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass

from estimator.conventions import G
from estimator.errors import ConfigError
from estimator.vehicle_config import VehicleParams

AUTO = "auto"
"""The value that asks for the rule (a missing key does too)."""
V_REF = 30.0
"""m/s, the speed of the slip and yaw poles the rules use."""
EULER_CAP = 1.9
"""Largest derived gain*dt (explicit Euler of e' = -k e is stable for k dt < 2; the saloon's
fused lateral loop at v_min has always run at 1.90)."""

WHEEL_L = 10.0                 # 1/s, the Luenberger gain of the wheel observer
WHEEL_SHARE = 10.0 / 85.0      # l / K_w where the Euler cap binds
WHEEL_SWITCH = 1.327           # rho / rho_0
WHEEL_ETA = 40.0               # rad/s, the boundary layer: a wheel-speed error width
WHEEL_FILTER = {"paper": 0.85, "fused": 1.7}   # filter_time K_w
ROLL_POLES = (8.0, 10.0)       # 1/s, -p
LATERAL_GAIN = {"paper": 0.1, "fused": 1.2}    # K_y, dimensionless
LATERAL_SHARE = {"paper": 0.5, "fused": 1.0 / 1.2}   # l_y / K_y
YAW_GAIN = {"paper": 10.83, "fused": 15.4}     # k_r / lambda_r
WHEEL_TAU_ROLL = 0.5           # s, the roll complementary filter (as the roll poles: sensors)
WHEEL_TAU_FORCE = 9.53         # tau_force lambda_w
EKF_FORCE_WALK = 1.114         # q / static load, 1/sqrt(s)


def wheel_slip_rate(v: VehicleParams) -> float:
    """lambda_w = R_eff^2 min(C_sigma)/(J_R V_REF), 1/s."""
    return v.effective_radius ** 2 * float(min(v.long_stiffness)) / (v.wheel_inertia * V_REF)


def wheel_force_floor(v: VehicleParams) -> float:
    """rho_0 = R_eff (m g/2)/J_R, rad/s^2 (eq. (10) at zero error)."""
    return v.effective_radius * v.mass * G / 2.0 / v.wheel_inertia


def roll_frequency(v: VehicleParams) -> float:
    """omega_phi = sqrt(K_roll/J_x), rad/s."""
    return math.sqrt(v.roll_stiffness / v.roll_inertia)


def yaw_pole(v: VehicleParams) -> float:
    """lambda_r = (C_F l_F^2 + C_R l_R^2)/(J_z V_REF), 1/s, C_F, C_R per axle."""
    c = v.cornering_stiffness
    return float((c[0] + c[1]) * v.l_front ** 2 + (c[2] + c[3]) * v.l_rear ** 2) / (
        v.yaw_inertia * V_REF)


def lateral_pole(v: VehicleParams, speed: float) -> float:
    """sum(C_alpha)/(m v), 1/s, at ``speed`` m/s."""
    return float(sum(v.cornering_stiffness)) / (v.mass * speed)


def sig3(x: float) -> float:
    """``x`` to three significant digits."""
    return float(f"{x:.3g}")


@dataclass(frozen=True)
class Bound:
    """A stability or validity condition: ``value < limit`` (``value > limit`` if ``lower``)."""

    what: str
    value: float
    limit: float
    lower: bool = False

    @property
    def margin(self) -> float:
        """Relative distance to the bound, > 0 while it holds: 1 - value/limit (upper) or
        value/limit - 1 (lower)."""
        return self.value / self.limit - 1.0 if self.lower else 1.0 - self.value / self.limit


@dataclass(frozen=True)
class Rule:
    """One gain: its dotted ``key`` in the mode's section, the ``value`` used, whether it was
    ``derived`` (False: given in the file, an override), the rule's equation with its figures,
    and the bounds its loop is checked against."""

    key: str
    value: float | tuple[float, ...]
    unit: str
    derived: bool
    equation: str
    bounds: tuple[Bound, ...] = ()


class _Context:
    """The vehicle, the step and the section being filled (a copy of the file's mapping)."""

    def __init__(self, vehicle: VehicleParams, dt: float, file: str, mode: str) -> None:
        self.vehicle, self.dt, self.file, self.mode = vehicle, dt, file, mode
        self.rules: list[Rule] = []

    def take(self, sec: dict, prefix: str, key: str, value, unit: str, equation: str):
        """``sec[key]`` if the file gives it, else ``value`` written into ``sec``."""
        derived = sec.get(key, AUTO) == AUTO
        if derived:
            sec[key] = value
        self.rules.append(Rule(f"{prefix}{key}", sec[key], unit, derived, equation))
        return sec[key]

    def bound(self, *bounds: Bound) -> None:
        """Attach ``bounds`` to the last rule taken."""
        last = self.rules[-1]
        self.rules[-1] = Rule(last.key, last.value, last.unit, last.derived, last.equation,
                              last.bounds + bounds)


def _num(sec: dict, key: str, fallback: float) -> float:
    """A number >= 0 the file gives (for a rule's input, or a bound), > 0 for the keys that
    divide (``eta*``); ``fallback`` where it is not one (the variant's parser reports it)."""
    x = sec.get(key)
    ok = isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) and (
        x > 0 or (x == 0 and not key.startswith("eta")))
    return float(x) if ok else fallback


def _sub(sec: dict, key: str) -> dict | None:
    """The sub-mapping ``key`` (made if missing); None if the file gives something else."""
    if key not in sec or sec[key] is None:
        sec[key] = {}
    return sec[key] if isinstance(sec[key], dict) else None


def _wheel_force(c: _Context, sec: dict, p: str) -> None:
    v, dt = c.vehicle, c.dt
    rho0, cap = wheel_force_floor(v), EULER_CAP / dt
    l, rho = sig3(min(WHEEL_L, WHEEL_SHARE * cap)), sig3(WHEEL_SWITCH * rho0)
    c.take(sec, p, "l", l, "1/s", f"l = min({WHEEL_L:g} 1/s, (10/85) {EULER_CAP}/dt)")
    c.take(sec, p, "rho", rho, "rad/s^2",
           f"rho = {WHEEL_SWITCH} R (m g/2)/J_R = {WHEEL_SWITCH} x {rho0:.0f}")
    rho, l = _num(sec, "rho", rho), _num(sec, "l", l)
    c.bound(Bound("rho > R (m g/2)/J_R (eq. (10))", rho, rho0, lower=True))
    eta = sig3(max(WHEEL_ETA, rho / (cap - l)))
    c.take(sec, p, "eta", eta, "rad/s", f"eta = max({WHEEL_ETA:g} rad/s, rho/({EULER_CAP}/dt - l))")
    eta = _num(sec, "eta", eta)
    k_w = l + rho / eta
    c.bound(Bound("rho dt/eta < 2 (notes 8)", rho * dt / eta, 2.0),
            Bound("(l + rho/eta) dt < 2 (notes 8)", k_w * dt, 2.0))
    n_f = WHEEL_FILTER[c.mode]
    c.take(sec, p, "filter_time", sig3(n_f / k_w), "s",
           f"filter_time = {n_f:g}/K_w, K_w = l + rho/eta = {k_w:.3g} 1/s")


def _roll(c: _Context, sec: dict, p: str) -> None:
    poles = [-sig3(min(x, EULER_CAP / c.dt)) for x in ROLL_POLES]
    given = c.take(sec, p, "poles", poles, "1/s",
                   f"poles = -({ROLL_POLES[0]:g}, {ROLL_POLES[1]:g}) 1/s, each |p| dt <= "
                   f"{EULER_CAP} (sqrt(K_roll/J_x) = {roll_frequency(c.vehicle):.2f} rad/s)")
    if isinstance(given, list) and all(isinstance(x, (int, float)) for x in given):
        c.bound(*(Bound(f"|1 + p dt| < 1, p = {x:g}", abs(1.0 + x * c.dt), 1.0) for x in given))


def _velocity(c: _Context, sec: dict, p: str, v_min: float) -> None:
    v, dt, mode = c.vehicle, c.dt, c.mode
    pole_min = lateral_pole(v, v_min)
    k_y = sig3(min(LATERAL_GAIN[mode], EULER_CAP / (pole_min * dt)))
    share = LATERAL_SHARE[mode]
    eq = (f"K_y = l_y + rho_y/eta_y = min({LATERAL_GAIN[mode]}, {EULER_CAP}/(dt sum(C_alpha)/"
          f"(m v_min))) = {k_y:g}, sum(C_alpha)/(m v_min) = {pole_min:.1f} 1/s")
    l_y, eta_y = sig3(share * k_y), _num(sec, "eta_y", 1.0)
    rho_y = sig3((1.0 - share) * k_y * eta_y)
    c.take(sec, p, "l_y", l_y, "-", f"l_y = {share:.3g} K_y; {eq}")
    c.take(sec, p, "rho_y", rho_y, "m/s^2", f"rho_y = {1 - share:.3g} K_y eta_y")
    k_lat = (_num(sec, "l_y", l_y) + _num(sec, "rho_y", rho_y) / eta_y) * pole_min
    c.bound(Bound("(l_y + rho_y/eta_y) sum(C_alpha)/(m v_min) dt < 2", k_lat * dt, 2.0))
    lam = yaw_pole(v)
    k_r = sig3(min(YAW_GAIN[mode] * lam, EULER_CAP / dt))
    switch = _num(sec, "rho_r", 1.0) / _num(sec, "eta_r", 1.0)
    l_r = sig3(max(k_r - switch, 0.0))
    c.take(sec, p, "l_r", l_r, "1/s",
           f"l_r = k_r - rho_r/eta_r, k_r = min({YAW_GAIN[mode]} lambda_r, {EULER_CAP}/dt) "
           f"= {k_r:g} 1/s, lambda_r = (C_F l_F^2 + C_R l_R^2)/(J_z {V_REF:g} m/s) = "
           f"{lam:.2f} 1/s")
    c.bound(Bound("(l_r + rho_r/eta_r) dt < 2", (_num(sec, "l_r", l_r) + switch) * dt, 2.0))


def _chain(c: _Context, sec: dict, p: str) -> None:
    """The paper chain's sections (``paper:`` or ``fused.base:``)."""
    slip = sec.get("slip")
    v_min = _num(slip, "v_min", 1.0) if isinstance(slip, dict) else 1.0
    for key, fill in (("wheel_force", _wheel_force), ("roll", _roll)):
        sub = _sub(sec, key)
        if sub is not None:
            fill(c, sub, f"{p}{key}.")
    sub = _sub(sec, "velocity")
    if sub is not None:
        _velocity(c, sub, f"{p}velocity.", v_min)


def _paper(c: _Context, sec: dict) -> None:
    _chain(c, sec, "")


def _fused(c: _Context, sec: dict) -> None:
    base = _sub(sec, "base")
    if base is not None:
        _chain(c, base, "base.")


def _wheel(c: _Context, sec: dict) -> None:
    v, dt = c.vehicle, c.dt
    w, lam = roll_frequency(v), wheel_slip_rate(v)
    rules = (("tau_roll", WHEEL_TAU_ROLL,
              f"tau_roll = max({WHEEL_TAU_ROLL:g} s, dt) (sqrt(K_roll/J_x) = {w:.2f} rad/s)"),
             ("tau_force", WHEEL_TAU_FORCE / lam,
              f"tau_force = max({WHEEL_TAU_FORCE}/lambda_w, dt), lambda_w = {lam:.1f} 1/s"))
    for key, tau, equation in rules:
        c.take(sec, "", key, sig3(max(tau, dt)), "s", equation)
        c.bound(Bound(f"dt/{key} <= 1 (Euler)", dt / _num(sec, key, 1.0), 1.0 + 1e-12))


def _ekf(c: _Context, sec: dict) -> None:
    w = c.vehicle.mass * G
    c.take(sec, "", "q_fx", sig3(EKF_FORCE_WALK * w / 4.0), "N/sqrt(s)",
           f"q_fx = {EKF_FORCE_WALK} m g/4 (static wheel load {w / 4:.0f} N)")
    c.take(sec, "", "q_fy", sig3(EKF_FORCE_WALK * w / 2.0), "N/sqrt(s)",
           f"q_fy = {EKF_FORCE_WALK} m g/2 (static axle load {w / 2:.0f} N)")


MODE_RULES: dict[str, Callable[[_Context, dict], None]] = {
    "paper": _paper, "fused": _fused, "wheel": _wheel, "ekf": _ekf}
"""Mode -> the function filling its section."""


def resolve(mode: str, section: dict, vehicle: VehicleParams, dt: float,
            file: str = "") -> tuple[dict, tuple[Rule, ...]]:
    """A copy of ``section`` (the mode's mapping from the observer file) with every ``auto``
    or missing gain that has a rule filled in for ``vehicle`` at ``dt``, and the rules applied
    (overrides included).  ``auto`` on a key without a rule raises ConfigError."""
    filled = copy.deepcopy(section)
    ctx = _Context(vehicle, dt, file, mode)
    MODE_RULES[mode](ctx, filled)
    _refuse_auto(filled, file, mode)
    return filled, tuple(ctx.rules)


def _refuse_auto(sec: dict, file: str, prefix: str) -> None:
    for key, value in sec.items():
        if isinstance(value, dict):
            _refuse_auto(value, file, f"{prefix}.{key}")
        elif value == AUTO:
            raise ConfigError(file, f"{prefix}.{key}", "auto: no rule derives this key "
                              "(docs/tuning.md lists the rules); give a value")
