"""Friction use and peak friction coefficient per wheel, from the force observers and eq. (6).

Per wheel i, with the published forces F_x (eqs. (9)-(11) less the rolling-resistance offset),
F_y (eq. (12), bounded and axle-scaled) and the eq. (6) load F_z (floored at LOAD_MIN):
    use_i = |(F_x, F_y)_i| / F_z,i                                   friction use, -
    S_i   = sqrt((C_sigma sigma_i)^2 + (C_alpha tan(alpha_i))^2)     linear tire's force, N
    r_i   = |(F_x, F_y)_i| / S_i                                     linear-tire ratio, -
r is Dugoff's f(lambda) / (1 + sigma) of eqs. (4)-(5): 1 while the tire is linear
(lambda >= 1), falling as the slip passes the peak of the slip-force curve, where the tire
carries the road's friction times its load.  Per wheel:
  * an episode starts where r <= ratio_hi, use >= use_min, |v_x| >= v_min, not all wheels
    stopped and |C_sigma sigma| >= |C_alpha tan(alpha)|; it ends where r > RATIO_END or the
    car is slow or stopped;
  * mu = max over the episode of LP(use) (first order, filter_time), restarted by each episode
    and held outside them (mu_prior before the first);
  * the estimate claims validity inside an episode once it has spent dwell_time with
    ratio_lo <= r <= ratio_hi and plateau_time without a new peak (LP(use) > mu + rise_tol);
    confidence = min(dwell / (2 dwell_time), 1) (0.5..1) then, else 0.
Why: the window of r brackets the peak of a Magic Formula tire (C 1.65, E 0.1: r = 0.42 at the
peak, the force within 5 % of it for 0.25 <= r <= 0.5 when C_sigma is the tire's slip
stiffness); a wheel far past its peak (spinning, locked) carries only the sliding force (MF:
D sin(C pi / 2), half the peak), so the peak must have been crossed within the episode; a pass
through the window faster than dwell_time is one the force observer's lag (read-out filter and
sliding loop, about 30 ms) cannot follow; eq. (12)'s per-wheel F_y is a model split, not a
measurement, so a limit reached by the slip angle is no reading of mu.
State (4, n) each: ``use``, ``use_lp``, ``mu`` (-), ``confidence`` (-), ``episode`` (0/1),
``dwell``, ``plateau`` (s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from estimator.jit import kernel, maximum, minimum
from estimator.observers.block import Block, record, row_starts, wheels
from estimator.observers.friction_bound import LOAD_MIN
from estimator.yamlfile import Section

RATIO_END = 0.8
"""-: an episode ends where r rises above this (the tire back in its linear range; above
ratio_hi, so that noise on r does not end and restart it)."""

LAYOUT = (("use", 4), ("use_lp", 4), ("mu", 4), ("confidence", 4), ("episode", 4),
          ("dwell", 4), ("plateau", 4))
USE, USE_LP, MU, CONFIDENCE, EPISODE, DWELL, PLATEAU = row_starts(LAYOUT)

PARAMS = np.dtype([
    ("c_sigma", "f8", (4,)),         # N, longitudinal stiffness of eq. (4)
    ("c_alpha", "f8", (4,)),         # N/rad, cornering stiffness of eq. (5)
    ("ratio_lo", "f8"),              # -, window of the linear-tire ratio r around the peak
    ("ratio_hi", "f8"),              # -, ... and where an episode starts and ends
    ("use_min", "f8"),               # -, friction use below which no episode starts
    ("v_min", "f8"),                 # m/s, |v_x| below which the slips are not trusted
    ("k_use", "f8"),                 # -, dt / filter_time
    ("dt", "f8"),                    # s
    ("dwell_time", "f8"),            # s, time in the window before a claim
    ("plateau_time", "f8"),          # s, time without a new peak before a claim
    ("rise_tol", "f8"),              # -, a new peak is one above mu + rise_tol
])


@kernel
def estimate_friction(state, params, fx, fy, load, sigma, tan_alpha, velocity, stopped):
    """The module doc's use, mu and confidence one step on, into ``state``, from the force
    outputs ``fx``, ``fy`` (4, n) N, the ``load`` (4, n) N, the slips ``sigma``, ``tan_alpha``
    (4, n), v_x (row 0 of ``velocity``) m/s and ``stopped`` (n,) 1 where all wheels stop."""
    p = params[0]
    for i in range(fx.shape[0]):
        for k in range(fx.shape[1]):
            force = math.sqrt(fx[i, k] * fx[i, k] + fy[i, k] * fy[i, k])
            use = force / maximum(load[i, k], LOAD_MIN)
            state[USE + i, k] = use
            use_lp = state[USE_LP + i, k] + (use - state[USE_LP + i, k]) * p.k_use
            state[USE_LP + i, k] = use_lp
            a, b = p.c_sigma[i] * sigma[i, k], p.c_alpha[i] * tan_alpha[i, k]
            linear = math.sqrt(a * a + b * b)
            ratio = force / linear if linear > 0.0 else math.inf
            rolling = abs(velocity[0, k]) >= p.v_min and stopped[k] < 0.5
            if not rolling or ratio > RATIO_END:
                state[EPISODE + i, k] = 0.0                  # linear tire, or no slips
            elif (state[EPISODE + i, k] < 0.5 and use >= p.use_min and ratio <= p.ratio_hi
                  and abs(a) >= abs(b)):
                state[EPISODE + i, k] = 1.0                  # past the linear range: start
                state[MU + i, k] = use_lp
                state[DWELL + i, k] = 0.0
                state[PLATEAU + i, k] = 0.0
            if state[EPISODE + i, k] > 0.5:
                if p.ratio_lo <= ratio <= p.ratio_hi and abs(a) >= abs(b):
                    state[DWELL + i, k] += p.dt
                if use_lp > state[MU + i, k] + p.rise_tol:
                    state[PLATEAU + i, k] = 0.0              # still climbing to the peak
                else:
                    state[PLATEAU + i, k] += p.dt
                state[MU + i, k] = maximum(state[MU + i, k], use_lp)
            dwell = state[DWELL + i, k]
            claim = (state[EPISODE + i, k] > 0.5 and dwell >= p.dwell_time
                     and state[PLATEAU + i, k] >= p.plateau_time)
            state[CONFIDENCE + i, k] = minimum(dwell / (2.0 * p.dwell_time), 1.0) if claim else 0.0


class FrictionEstimate:
    """The estimate for n vehicles: ``state`` (Block of LAYOUT), ``params`` (record of PARAMS);
    ``mu_prior`` (-) is what mu reads before any excitation."""

    def __init__(self, c_sigma: np.ndarray, c_alpha: np.ndarray, gains, mu_prior: float, n: int,
                 dt: float) -> None:
        self.state = Block(LAYOUT, n, {"mu": mu_prior})
        self.params = record(PARAMS, c_sigma=wheels(c_sigma), c_alpha=wheels(c_alpha),
                             ratio_lo=gains.ratio_lo, ratio_hi=gains.ratio_hi,
                             use_min=gains.use_min, v_min=gains.v_min,
                             k_use=dt / gains.filter_time, dt=dt, dwell_time=gains.dwell_time,
                             plateau_time=gains.plateau_time, rise_tol=gains.rise_tol)

    def reset(self) -> None:
        self.state.restart()

    def reset_vehicles(self, mask: np.ndarray) -> None:
        self.state.restart(None, mask)


@dataclass(frozen=True)
class FrictionGains:
    """Section ``fused.friction`` of config/observer.yaml (module doc)."""

    ratio_lo: float        # -, excitation window of the linear-tire ratio r
    ratio_hi: float        # -
    use_min: float         # -, friction use below which nothing is learnt
    v_min: float           # m/s, speed below which the slips are not trusted
    filter_time: float     # s, low-pass of the friction use before its peak is taken
    dwell_time: float      # s, time in the window before mu claims validity
    plateau_time: float    # s, time without a new peak before mu claims validity
    rise_tol: float        # -, a new peak is one above mu + rise_tol


def parse_friction_gains(section: Section, dt: float) -> FrictionGains:
    """Read ``fused.friction``; the filter times must be at least ``dt`` (Euler-stable)."""
    ratio_lo = section.number("ratio_lo", lo=0.0, lo_open=True, hi=1.0)
    ratio_hi = section.number("ratio_hi", lo=0.0, lo_open=True, hi=1.0)
    if ratio_hi <= ratio_lo:
        raise section.error("ratio_hi", f"must be above ratio_lo ({ratio_lo:g})")
    gains = FrictionGains(ratio_lo=ratio_lo, ratio_hi=ratio_hi,
                          use_min=section.number("use_min", lo=0.0, hi=2.0),
                          v_min=section.positive("v_min", unit="m/s"),
                          filter_time=section.number("filter_time", lo=dt, hi=100.0, unit="s"),
                          dwell_time=section.number("dwell_time", lo=dt, hi=100.0, unit="s"),
                          plateau_time=section.number("plateau_time", lo=dt, hi=100.0,
                                                      unit="s"),
                          rise_tol=section.number("rise_tol", lo=0.0, hi=0.5))
    section.done()
    return gains
