"""The plant's compiled kernels (estimator.jit, over the batch axis): the per-step refresh of
what is held over one RK4 step (:func:`prepare_into`), the right-hand side
(:func:`derivative_into`) and the RK4 step with the brake-stiction bound (:func:`rk4_into`).

The equations are those of :mod:`sim.vehicle` (its docstring) and :mod:`sim.tire`; every array
lives in one :class:`PlantArrays` record built by :class:`sim.vehicle.Plant`, and a kernel
writes it in place.  The right-hand side is linear in the feature vector (the state and the
nonlinear terms of :mod:`sim.layout`): d(state)/dt = features @ A, A (NF, NS) per vehicle.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from estimator.jit import kernel, maximum, minimum, scalar
from sim import layout as L
from sim.tire import Coefficients, Constants, channel_coefficients, channel_force

_OM, _SL, _TM, _P, _Z = L.OMEGA.start, L.SLIP.start, L.TM.start, L.P.start, L.Z.start
_TCMD, _PCMD, _F8, _TB, _RR, _CSLIP = (L.TCMD.start, L.PCMD.start, L.F8.start, L.TB.start,
                                       L.RR.start, L.CSLIP.start)
_NS, _NF = L.NS, L.NF

TINY = 1e-6
"""N (and slip^2 N): keeps the relaxation-length secant sigma0 F / (K s) finite at zero slip."""
OMEGA_EPS = 1e-3
"""rad/s: the power limit P / (|omega| + eps) stays finite at standstill."""


class PlantArrays(NamedTuple):
    """Every array the plant's kernels touch (n vehicles), and its constants."""

    y: np.ndarray          # (n, NS) state
    feat: np.ndarray       # (n, NF) features; the RK4 stage state is feat[:, :NS]
    dy: np.ndarray         # (n, NS) derivative of the stage state
    acc: np.ndarray        # (n, NS) RK4 accumulator
    A: np.ndarray          # (n, NF, NS) features -> derivative (slip columns set per step)
    lin: np.ndarray        # (n, 12) [R omega - u (4), -v (4), raw pad torque k z + c omega (4)]
    u: np.ndarray          # (n, 4) wheel-centre speed along the wheel, m/s
    seff: np.ndarray       # (n, 8) slip with low-speed contact damping
    c8: np.ndarray         # (n, 8) |u| / sigma, 1/s
    dampc: np.ndarray      # (n, 8) low-speed damping, slip per (m/s)
    inv_sig: np.ndarray    # (n, 8) 1 / relaxation length, 1/m
    fz8: np.ndarray        # (n, 8) wheel loads, twice (the tire's stacked layout), N
    mu8: np.ndarray        # (n, 8) road friction at the wheels, twice
    road: np.ndarray       # (n, 6) grade, bank (rad), mu x 4 at the wheels
    cos_gb: np.ndarray     # (n,) cos(grade) cos(bank)
    tcap: np.ndarray       # (n, 4) brake capacity brake_gain p, N m
    ntcap: np.ndarray      # (n, 4) its negative
    coef: Coefficients     # tire coefficients, (n, 8) each
    kin: np.ndarray        # (3, 12) this step's [v_x, v_y, r] -> [-u (4), -v (4), u (4)]
    force: np.ndarray      # (8, 3) this step's [F_x, F_y] -> [sum F_xb, sum F_yb, M_z]
    tcmd: np.ndarray       # (n, 4) this step's motor torque command, N m
    pcmd: np.ndarray       # (n, 4) this step's brake pressure command, Pa
    fzm: np.ndarray        # (n, NS, 8) state -> dynamic wheel load, twice
    fz_static: np.ndarray  # (n, 8) static wheel loads on the level, twice, N
    mu_scale: np.ndarray   # (n,) per-vehicle friction scale
    cornering_scale: np.ndarray  # (n,) per-vehicle scale of the tires' cornering stiffness K_y
    tire: Constants
    damp8: np.ndarray      # (8,) contact damping, slip per (m/s) times K
    sigma0: np.ndarray     # (8,) relaxation lengths in the linear range, m
    radius: float          # m
    brake_k: float         # pad stiffness, N m/rad
    brake_c: float         # pad damping, N m s/rad
    brake_gain: np.ndarray  # (4,) N m/Pa
    inv_vlow: float        # -1 / low-speed damping fade speed, s/m
    sig_floor: float       # relaxation length floor, m
    inv_rate: float        # 1 / relaxation rate limit, s
    rr_gain: float         # f_r R, m
    rr_omega: float        # R / v_rr, s
    tmax: np.ndarray       # (4,) motor torque limit, N m
    pmax: np.ndarray       # (4,) motor power limit, W


def _derivative_row(a, i):
    """d(stage state)/dt of vehicle ``i`` into ``a.dy[i]`` (features refreshed first)."""
    f, kin, lin = a.feat[i], a.kin, a.lin[i]
    vx, vy, r = f[L.VX], f[L.VY], f[L.R]
    for j in range(4):
        om = f[_OM + j]
        lin[j] = vx * kin[0, j] + vy * kin[1, j] + r * kin[2, j] + om * a.radius
        lin[4 + j] = vx * kin[0, 4 + j] + vy * kin[1, 4 + j] + r * kin[2, 4 + j]
        lin[8 + j] = om * a.brake_c + f[_Z + j] * a.brake_k
    for j in range(8):
        slip = f[_SL + j]
        a.seff[i, j] = lin[j] * a.dampc[i, j] + slip     # slip with contact damping
        f[_CSLIP + j] = a.c8[i, j] * slip                 # |u| slip / sigma (relaxation)
    for j in range(8):                                    # MF forces in the wheel frames
        f[_F8 + j] = channel_force(j, a.seff[i, j], a.seff[i, (j + 4) % 8], a.coef, i, a.tire)
    for c in range(3):                                    # sum F_xb, sum F_yb, M_z
        total = 0.0
        for j in range(8):
            total += f[_F8 + j] * a.force[j, c]
        f[L.SFX + c] = total
    f[L.RVX] = r * vx
    f[L.RVY] = r * vy
    f[L.SINROLL] = math.sin(f[L.PHI] + a.road[i, 1])     # sin(phi + phi_r)
    for j in range(4):                                    # elasto-plastic pad friction
        f[_TB + j] = maximum(minimum(lin[8 + j], a.tcap[i, j]), a.ntcap[i, j])
    dy, A = a.dy[i], a.A[i]
    for m in range(_NS):
        dy[m] = 0.0
    for k in range(_NF):                                  # the right-hand side, linear in f
        fk = f[k]
        for m in range(_NS):
            dy[m] += fk * A[k, m]


derivative_row = scalar(_derivative_row)


@kernel
def derivative_into(a):
    """``a.dy`` for the stage state in ``a.feat[:, :NS]``, every vehicle."""
    for i in range(a.y.shape[0]):
        derivative_row(a, i)


@kernel
def rk4_into(a, h):
    """One RK4 step of ``h`` s on ``a.y``: y += h/6 (k1 + 2 k2 + 2 k3 + k4),
    k_i = f(y + c_i h k_{i-1}), c = 0, 1/2, 1/2, 1; then |z| <= T_brake / k_pad."""
    half, sixth = 0.5 * h, h / 6.0
    for i in range(a.y.shape[0]):
        y, ys, dy, acc = a.y[i], a.feat[i], a.dy[i], a.acc[i]
        for m in range(_NS):
            ys[m] = y[m]
        for stage in range(4):
            derivative_row(a, i)
            for m in range(_NS):
                k = dy[m]
                if stage == 0:
                    acc[m] = k
                    ys[m] = y[m] + k * half
                elif stage == 1:
                    acc[m] = acc[m] + k * 2.0
                    ys[m] = y[m] + k * half
                elif stage == 2:
                    acc[m] = acc[m] + k * 2.0
                    ys[m] = y[m] + k * h
                else:
                    acc[m] = (acc[m] + k) * sixth
                    y[m] = y[m] + acc[m]
        inv_k = 1.0 / a.brake_k
        for j in range(4):                               # stiction within the capacity
            y[_Z + j] = maximum(minimum(y[_Z + j], a.tcap[i, j] * inv_k), a.ntcap[i, j] * inv_k)


@scalar
def _slow_terms(a, i):
    """Once per sensor sample: gravity components of grade and bank, drag v_x |v_x|."""
    f, grade, bank = a.feat[i], a.road[i, 0], a.road[i, 1]
    f[L.SINGRADE] = math.sin(grade)
    c1 = math.cos(grade)
    f[L.GLAT] = c1 * math.sin(bank)                      # cos(theta_r) sin(phi_r)
    a.cos_gb[i] = c1 * math.cos(bank)                    # cos(theta_r) cos(phi_r)
    vx = a.y[i, L.VX]
    f[L.DRAG] = abs(vx) * vx                             # v_x |v_x| (erratum 5)


@scalar
def _relaxation(a, i):
    """Once per sensor sample: relaxation lengths sigma0 F / (K s) (the secant of the force
    curve: 1 in the linear range, small when sliding), floored by sigma_min and
    |u| / rate_max, and the low-speed damping fade."""
    f, y, k8, u = a.feat[i], a.y[i], a.coef.k, a.u[i]
    for j in range(8):
        s = y[_SL + j]
        fs = f[_F8 + j] * s + TINY
        ks = s * s * k8[i, j] + TINY
        fs = minimum(fs / ks, 1.0) * a.sigma0[j]
        fs = maximum(fs, maximum(abs(u[j % 4]) * a.inv_rate, a.sig_floor))
        a.inv_sig[i, j] = 1.0 / fs
    for j in range(8):
        fade = maximum(abs(u[j % 4]) * a.inv_vlow + 1.0, 0.0)
        a.dampc[i, j] = a.damp8[j] / k8[i, j] * fade


def _prepare_row(a, i, slow):
    """What is held over one step for vehicle ``i`` (:func:`prepare_into`)."""
    f, y, kin = a.feat[i], a.y[i], a.kin
    if slow:
        _slow_terms(a, i)
    for j in range(4):
        mu = a.road[i, 2 + j] * a.mu_scale[i]
        a.mu8[i, j] = mu
        a.mu8[i, 4 + j] = mu
    for m in range(8):                                    # static load plus load transfer
        total = 0.0
        for k in range(_NS):
            total += y[k] * a.fzm[i, k, m]
        a.fz8[i, m] = maximum(a.fz_static[i, m] * a.cos_gb[i] + total, 0.0)
    for j in range(8):
        channel_coefficients(j, a.fz8[i, j % 4], a.mu8[i, j], a.cornering_scale[i], a.tire,
                             a.coef, i)
    for j in range(4):                                    # wheel-centre speed u
        u = y[L.VX] * kin[0, 8 + j] + y[L.VY] * kin[1, 8 + j] + y[L.R] * kin[2, 8 + j]
        a.u[i, j] = u
    if slow:
        _relaxation(a, i)
    A, inv_sig = a.A[i], a.inv_sig[i]
    for j in range(8):
        a.c8[i, j] = abs(a.u[i, j % 4]) * inv_sig[j]               # |u| / sigma
        for c in range(3):
            A[c, _SL + j] = kin[c, j] * inv_sig[j]        # (-u, -v) / sigma in the slip rows
    for j in range(4):
        A[_OM + j, _SL + j] = inv_sig[j] * a.radius       # R omega / sigma
        om = y[_OM + j]
        f[_RR + j] = math.tanh(om * a.rr_omega) * a.fz8[i, j] * a.rr_gain  # f_r R F_z tanh(.)
        lim = minimum(a.pmax[j] / (abs(om) + OMEGA_EPS), a.tmax[j])  # torque and power limit
        f[_TCMD + j] = maximum(minimum(a.tcmd[i, j], lim), -lim)
        f[_PCMD + j] = a.pcmd[i, j]
        cap = y[_P + j] * a.brake_gain[j]                    # brake capacity brake_gain p
        a.tcap[i, j] = cap
        a.ntcap[i, j] = -cap


prepare_row = scalar(_prepare_row)


@kernel
def prepare_into(a, slow):
    """Refresh what is held over one step from ``a.road``, ``a.kin``, ``a.force``, ``a.tcmd``
    and ``a.pcmd`` (written by the caller); with ``slow`` also the slowly varying terms."""
    for i in range(a.y.shape[0]):
        prepare_row(a, i, slow)


__all__ = ["PlantArrays", "derivative_into", "prepare_into", "rk4_into"]
