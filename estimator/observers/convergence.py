"""How fast each estimate of ``fused`` converges now, and whether it is observable now.

For :mod:`estimator.validity` (the settling clocks of the facade's validity flags): per output
and vehicle, ``rate`` (1/s) is the decay rate of that estimate's error at this step, read off
the gains and the state, and ``observable`` False where its observability condition fails (the
clock restarts).  Rules, per output (k_y = l_y + rho_y/eta_y, the lateral loop's gain near
e = 0; the rate of an observer with error poles of magnitudes p1 < p2 < .. (1/s) is
:func:`poles_rate`: p1 N/(N + ln(p2/(p2 - p1))), N = validity.N_TAU, as the slow mode of a unit
initial error starts at p2/(p2 - p1) times it):
  * yaw_rate: l_r + rho_r/eta_r (eq. (16), r_hat follows the gyro);
  * roll: the roll poles (eq. (14));
  * vx: k_v, the wheel-speed residual's gain on v_x (:mod:`.grade_loop`), while a wheel is used
    (0 without one: nothing corrects v_x); observable while a wheel is used, or for at most
    DRIFT_BUDGET s without one (v_x integrates a_x meanwhile);
  * vy, beta, fy: k_y sum(C_alpha) / (m max(|v_x|, v_min)): eq. (16)'s lateral residual
    a_y - sum F_y/m moves by sum(C_alpha)/m per rad of slip, and a v_y error e is e/|v_x| rad of
    slip at every wheel (eq. (12) linearised); at most 1/dt, and at most roll's rate (e_y
    holds g sin(phi_hat): a roll error is a v_y error at the lateral loop's input).  Scaled
    by the share of the tire feedback left at the claimed friction use (:mod:`.friction_fade`:
    1 below use_start, 0 from use_full): a saturated tire's F_y does not move with the slip,
    the clock holds.
    By the residual: not converged (the clock restarts) while eq. (16)'s lateral correction
    |u_y| exceeds the unscaled rate times VY_TARGET, the u_y a v_y error of the target makes
    (a bank error left by a dropout shows there too).  beta also needs v_x observable;
  * grade: the grade loop's poles (x BOOST during its start-up boost) while the
    wheels teach the grade (two or more used SETTLE_TIME s, |v_x| > V_GRADE), 1/rest_time at
    rest, else 0 (the grade is held: its clock holds); observable as v_x;
  * bank: k_bank k_y (road_bank's integral pole), 1/rest_time at rest;
  * fx: min(l + rho/eta, 1/filter_time) of the wheel force observer (eqs. (9)-(11));
  * friction_use, mu_peak, mu_confidence (:mod:`.friction_estimate`, made of F_x and F_y):
    the slower of fx's and fy's rates, observable as fy; whether mu_peak is a reading of the
    road is its own mu_confidence (> 0), not this flag.
DRIFT_BUDGET is the time v_x's error grows to the v_x target (0.15 m/s) at an a_x error of
AX_ERROR (an accelerometer bias and a grade the loop holds): 0.15/0.1 = 1.5 s.
State: ``no_wheel`` s without a usable wheel.
"""

from __future__ import annotations

import numpy as np

from estimator.jit import bind, kernel, maximum, minimum
from estimator.observers import friction_bound, grade_loop, standstill, wheel_speed
from estimator.observers.block import Block, record, row_starts
from estimator.signals import OUTPUTS

AX_ERROR = 0.1
"""m/s^2: a_x error assumed while v_x integrates it without a wheel (bias, held grade)."""
VX_TARGET = 0.15
"""m/s: the v_x accuracy target (docs/accuracy.md)."""
VY_TARGET = 0.1
"""m/s: the v_y accuracy target (docs/accuracy.md)."""
DRIFT_BUDGET = VX_TARGET / AX_ERROR
"""s: v_x stays observable this long without a usable wheel."""

LAYOUT = (("no_wheel", 1),)
(NO_WHEEL,) = row_starts(LAYOUT)

ROWS = {o.name: j for j, o in enumerate(OUTPUTS)}
"""Output name -> its row in ``rate`` and ``observable`` (the facade's valid rows)."""
VX, VY, BETA, YAW, ROLL, GRADE, BANK, FX, FY = (ROWS[k] for k in (
    "vx", "vy", "beta", "yaw_rate", "roll", "grade", "bank", "fx", "fy"))
FRICTION_ROWS = np.array([ROWS[k] for k in ("friction_use", "mu_peak", "mu_confidence")])
"""Rows of the friction estimate's outputs (made of F_x and F_y)."""

PARAMS = np.dtype([
    ("dt", "f8"),             # s
    ("k_yaw", "f8"),          # 1/s, l_r + rho_r/eta_r
    ("p_roll", "f8"),         # 1/s, poles_rate of the roll poles
    ("k_v", "f8"),            # 1/s
    ("p_grade", "f8"),        # 1/s, poles_rate of the grade-loop poles
    ("boost", "f8"),          # -, grade_loop.BOOST
    ("boost_time", "f8"),     # s
    ("v_grade", "f8"),        # m/s, grade_loop.V_GRADE
    ("settle_time", "f8"),    # s, grade_loop.SETTLE_TIME
    ("p_bank", "f8"),         # 1/s, k_bank k_y
    ("inv_rest", "f8"),       # 1/s, 1/rest_time
    ("p_force", "f8"),        # 1/s
    ("lat_gain", "f8"),       # m/s, k_y sum(C_alpha)/m (the lateral rate times |v_x|)
    ("v_min", "f8"),          # m/s
    ("use_start", "f8"),      # -, friction use where the lateral feedback starts to fade
    ("use_full", "f8"),       # -, ... and is gone
    ("vy_target", "f8"),      # m/s
    ("drift_budget", "f8"),   # s
])


def poles_rate(poles) -> float:
    """1/s: the settling rate of an error with these (negative or complex) poles, by the rule of
    the module doc (one pole: its magnitude)."""
    mags = sorted(abs(complex(p).real) for p in poles)
    p1 = mags[0]
    if len(mags) == 1:
        return p1
    from estimator.validity import N_TAU
    p2 = mags[1]
    lead = p2 / max(p2 - p1, 1e-3 * p2)
    return p1 * N_TAU / (N_TAU + np.log(lead))


def convergence_params(vehicle, gains, dt: float) -> np.ndarray:
    """The record of PARAMS from the vehicle and ``fused``'s Gains."""
    base = gains.base
    vel, wf = base.velocity, base.wheel_force
    k_y = vel.l_y + vel.rho_y / vel.eta_y
    poles = np.roots([1.0, gains.k_v, gains.k_grade, gains.k_rate])
    p_force = wf.l + wf.rho / wf.eta
    if wf.filter_time > 0:
        p_force = min(p_force, 1.0 / wf.filter_time)
    c_alpha = float(np.sum(vehicle.cornering_stiffness))
    return record(PARAMS, dt=dt, k_yaw=vel.l_r + vel.rho_r / vel.eta_r,
                  p_roll=poles_rate(base.roll.poles), k_v=gains.k_v,
                  p_grade=poles_rate(poles), boost=grade_loop.BOOST,
                  boost_time=grade_loop.BOOST_TIME, v_grade=grade_loop.V_GRADE,
                  settle_time=grade_loop.SETTLE_TIME, p_bank=gains.k_bank * k_y,
                  inv_rest=1.0 / gains.rest_time, p_force=p_force,
                  lat_gain=k_y * c_alpha / vehicle.mass, v_min=base.v_min,
                  use_start=gains.use_start, use_full=gains.use_full, vy_target=VY_TARGET,
                  drift_budget=DRIFT_BUDGET)


@kernel
def convergence_rates(state, params, rate, observable, velocity, velocity_u_y, wheel_state,
                      rest_state, grade_state, friction_state):
    """rate (outputs, n) 1/s and observable (outputs, n) by the rules of the module doc."""
    p = params[0]
    for k in range(rate.shape[1]):
        used = wheel_state[wheel_speed.USED, k]
        if used >= 1.0:
            state[NO_WHEEL, k] = 0.0
        else:
            state[NO_WHEEL, k] += p.dt
        vx_ok = state[NO_WHEEL, k] <= p.drift_budget + 0.5 * p.dt
        at_rest = rest_state[standstill.REST, k] > 0.5
        speed = abs(velocity[0, k])
        left = (p.use_full - friction_state[friction_bound.USE, k]) / (p.use_full - p.use_start)
        linear = minimum(p.lat_gain / maximum(speed, p.v_min), 1.0 / p.dt)
        lateral = minimum(linear, p.p_roll) * minimum(maximum(left, 0.0), 1.0)
        settled_y = abs(velocity_u_y[k]) <= linear * p.vy_target
        grade = 0.0
        if at_rest:
            grade = p.inv_rest
        elif (speed > p.v_grade and grade_state[grade_loop.SETTLE, k] >= p.settle_time):
            grade = p.p_grade
            if grade_state[grade_loop.AGE, k] < p.boost_time:
                grade *= p.boost
        rate[YAW, k] = p.k_yaw
        rate[ROLL, k] = p.p_roll
        rate[VX, k] = p.k_v if used >= 1.0 else 0.0
        rate[VY, k] = lateral
        rate[BETA, k] = lateral
        rate[FY, k] = lateral
        rate[GRADE, k] = grade
        rate[BANK, k] = p.inv_rest if at_rest else p.p_bank
        rate[FX, k] = p.p_force
        for j in range(observable.shape[0]):
            observable[j, k] = True
        observable[VX, k] = vx_ok
        observable[VY, k] = settled_y
        observable[FY, k] = settled_y
        observable[BETA, k] = vx_ok and settled_y
        observable[GRADE, k] = vx_ok
        for j in FRICTION_ROWS:
            rate[j, k] = minimum(p.p_force, lateral)
            observable[j, k] = settled_y


class Convergence:
    """``fused``'s rates for n vehicles: reads the variant's velocity, wheel-speed, standstill,
    grade-loop and friction-bound states (read-only); ``step`` fills ``rate`` and ``observable``."""

    def __init__(self, variant, rate: np.ndarray, observable: np.ndarray) -> None:
        if rate.shape != observable.shape or rate.shape[0] != len(OUTPUTS):
            raise ValueError(f"rate and observable must be (outputs = {len(OUTPUTS)}, n), "
                             f"got {rate.shape} and {observable.shape}")  # kernel writes rows
        self.state = Block(LAYOUT, variant.n)
        self.params = convergence_params(variant.vehicle, variant.fused_gains, variant.dt)
        self.step = bind(convergence_rates, self.state.rows, self.params, rate, observable,
                         variant.velocity.rows, variant.velocity.sliding_rows[1],
                         variant.wheel_speed.state.rows, variant.standstill.state.rows,
                         variant.grade.state.rows, variant.friction.state.rows)
        """Fill ``rate`` and ``observable`` for this step (a bound call, estimator.jit.bind)."""
        self.calls = (self.step,)
        """The bound calls of a step (the facade's compiled step makes them)."""

    def reset(self, mask: np.ndarray | None = None) -> None:
        self.state.restart(mask=mask)
