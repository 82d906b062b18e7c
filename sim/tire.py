"""Magic Formula tire (Pacejka, *Tire and Vehicle Dynamics*, 2006, MF 5.2 without shifts, camber
and turn slip) with combined slip and load dependence, evaluated for all four wheels at once.

Longitudinal and lateral channels are stacked along the last axis (8 = 4 x kappa, 4 x alpha) so
that one numpy call serves both.  Pure slip (Pacejka eq. 4.E9 / 4.E19):

    F0 = D sin(C atan(B s - E (B s - atan(B s)))),   D = mu F_z (p_D1 + p_D2 dfz),
    dfz = F_z / F_z0 - 1,  B = K / (C D),  E = p_E1 + p_E2 dfz  (<= 1)
    K_x = F_z (p_Kx1 + p_Kx2 dfz) exp(p_Kx3 dfz)              (eq. 4.E15)
    K_y = lambda_Ky p_Ky1 F_z0 sin(2 atan(F_z / (p_Ky2 F_z0)))   (eq. 4.E25, no camber)

with lambda_Ky the plant's per-vehicle ``cornering_scale`` (1 by default; MF-Tyre's user
scaling factor of the cornering stiffness).

Combined slip weights (eq. 4.E50-4.E67, no shifts), F_x = G_x F_x0, F_y = G_y F_y0:

    G_x = cos(r_Cx1 atan(B_xa alpha)),  B_xa = (r_Bx1 / mu) cos(atan(r_Bx2 kappa / mu))
    G_y = cos(r_Cy1 atan(B_yk kappa)),  B_yk = (r_By1 / mu) cos(atan(r_By2 alpha / mu))

Departure: the r_B coefficients are divided by the road mu.  MF's slip stiffness does not scale
with mu, so on ice the forces saturate at slips mu times smaller, where the dry-road weights
hardly act: with fixed r_B the resultant reached 1.32 mu F_z on mu 0.2.  Scaling the slips in
the weights by 1/mu (as MF-Tyre's lambda_mu scaling of the combined-slip factors intends) keeps
the weights acting at the same fraction of the peak slip on every road; the resultant then stays
within the friction circle (tests/test_sim_tire.py).

Signs ISO: F_x > 0 for kappa > 0 (driving), F_y > 0 for alpha > 0 with
alpha = delta - atan(v_wy / v_wx) (paper-notes erratum 6).  The slip-angle input is the relaxed
tangent slip of :mod:`sim.vehicle` (tan alpha); it differs from alpha by < 1.5 % up to 0.2 rad,
where the curve already saturates.  Aligning moment is not modelled.

The load-dependent factors (B, D, E) are computed by :func:`coefficients_into` and the curve by
:func:`forces_into`, compiled kernels (estimator.jit) over the batch that write fixed buffers, so
that the plant holds the coefficients over the four RK4 stages of one step (see
:mod:`sim.vehicle`); the plant's compiled right-hand side calls the same per-channel equations
(:func:`channel_coefficients`, :func:`channel_force`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from estimator.jit import kernel, minimum, scalar
from sim.plant_params import TireParams


class Coefficients(NamedTuple):
    """Load- and friction-dependent factors, each (n, 8) [longitudinal (4), lateral (4)]."""

    b: np.ndarray    # stiffness factor B
    d: np.ndarray    # peak D, N
    e: np.ndarray    # curvature E
    k: np.ndarray    # slip stiffness K = B C D
    g1: np.ndarray   # combined-slip r_B1 / mu
    g2: np.ndarray   # combined-slip r_B2 / mu


class Constants(NamedTuple):
    """The curve's constants per channel (8,) or per wheel (4,), rearranged for the kernels
    (with dfz = F_z / F_z0 - 1: p_D1 + p_D2 dfz = d0 + d1 F_z, likewise inside K_x, and
    sin(2 atan(x)) = 2 x / (1 + x^2) in K_y)."""

    c: np.ndarray        # (8,) shape factor C
    rc: np.ndarray       # (8,) combined-slip r_C1
    d0: np.ndarray       # (8,) p_D1 - p_D2
    d1: np.ndarray       # (8,) p_D2 / F_z0, 1/N
    e0: np.ndarray       # (8,) p_E1 - p_E2
    e1: np.ndarray       # (8,) p_E2 / F_z0, 1/N
    rb1: np.ndarray      # (8,) r_B1 (per unit mu)
    rb2: np.ndarray      # (8,) r_B2 (per unit mu)
    kx0: np.ndarray      # (4,) p_Kx1 - p_Kx2
    kx1: np.ndarray      # (4,) p_Kx2 / F_z0, 1/N
    ex0: np.ndarray      # (4,) -p_Kx3
    ex1: np.ndarray      # (4,) p_Kx3 / F_z0, 1/N
    ky_load: np.ndarray  # (4,) 1 / (p_Ky2 F_z0), 1/N
    ky_peak2: np.ndarray  # (4,) 2 p_Ky1 F_z0, N
    const_e: bool        # E does not depend on the load (p_E2 = 0 in both channels)


CD_EPS = 1e-3
"""N: added to C D in B = K / (C D) (no division by zero on an unloaded wheel)."""


def _channel_coefficients(j, fz, mu, ky_scale, q, coef, i):
    """B, D, E, K and the combined-slip factors of channel ``j`` (0-3 longitudinal, 4-7
    lateral, wheel j % 4) at load ``fz`` N and friction ``mu`` into row ``i`` of ``coef``;
    a lateral channel's K_y is multiplied by ``ky_scale`` (-, another tire or inflation
    pressure: B = K / (C D) follows, the peak D does not)."""
    w = j % 4
    d = (fz * q.d1[j] + q.d0[j]) * fz * mu                 # D = mu F_z (p_D1 + p_D2 dfz)
    if j < 4:
        k = math.exp(fz * q.ex1[w] + q.ex0[w]) * ((fz * q.kx1[w] + q.kx0[w]) * fz)  # eq. 4.E15
    else:
        x = fz * q.ky_load[w]
        k = x / (x * x + 1.0) * q.ky_peak2[w] * ky_scale  # K_y, eq. 4.E25, scaled
    coef.d[i, j] = d
    coef.k[i, j] = k
    coef.b[i, j] = k / (d * q.c[j] + CD_EPS)             # B = K / (C D)
    coef.g1[i, j] = q.rb1[j] / mu
    coef.g2[i, j] = q.rb2[j] / mu                        # combined-slip factors per unit mu
    if q.const_e:
        coef.e[i, j] = minimum(q.e0[j], 1.0)
    else:
        coef.e[i, j] = minimum(fz * q.e1[j] + q.e0[j], 1.0)


def _channel_force(j, s, s_other, coef, i, q):
    """F_x (j < 4) or F_y of channel ``j`` at slip ``s`` with the other channel's slip
    ``s_other`` of the same wheel, from row ``i`` of ``coef``: pure slip F0 (eq. 4.E9 / 4.E19)
    times the combined-slip weight G (eq. 4.E50 / 4.E58); cos(r_C atan(..)) is computed as
    sin(r_C atan(..) + pi/2)."""
    w1 = coef.b[i, j] * s                                # B s
    t = w1 - coef.e[i, j] * (w1 - math.atan(w1))         # B s - E (B s - atan(B s))
    bw = coef.g1[i, j] * math.cos(math.atan(coef.g2[i, j] * s))   # B_xa, B_yk
    pure = math.sin(math.atan(t) * q.c[j] + 0.0)         # sin(C atan(..))
    weight = math.sin(math.atan(bw * s_other) * q.rc[j] + math.pi / 2)
    return coef.d[i, j] * pure * weight


channel_coefficients = scalar(_channel_coefficients)
channel_force = scalar(_channel_force)


@kernel
def coefficients_into(fz8, mu8, q, coef):
    """:class:`Coefficients` ``coef`` for loads ``fz8`` and friction ``mu8`` (n, 8), both
    given twice ([4 wheels, the same 4 wheels])."""
    for i in range(fz8.shape[0]):
        for j in range(8):
            channel_coefficients(j, fz8[i, j % 4], mu8[i, j], 1.0, q, coef, i)


@kernel
def forces_into(slip, coef, q, out):
    """[F_x, F_y] (n, 8) N into ``out`` for the stacked slip (n, 8) = [kappa, tan alpha]."""
    for i in range(slip.shape[0]):
        for j in range(8):
            out[i, j] = channel_force(j, slip[i, j], slip[i, (j + 4) % 8], coef, i, q)


class MagicFormula:
    """Stacked MF coefficients of the four wheels (wheel order of estimator.conventions)."""

    def __init__(self, p: TireParams) -> None:
        self.p = p
        fz0 = np.asarray(p.fz0, dtype=float)
        inv_fz0 = 1.0 / np.concatenate([fz0, fz0])

        def per8(x, y):
            return np.repeat([x, y], 4).astype(float)

        def per4(v):
            return np.array(np.broadcast_to(np.asarray(v, dtype=float), (4,)))

        pd1, pd2 = per8(p.pdx1, p.pdy1), per8(p.pdx2, p.pdy2)
        pe1, pe2 = per8(p.pex1, p.pey1), per8(p.pex2, p.pey2)
        self.constants = Constants(
            c=per8(p.pcx1, p.pcy1), rc=per8(p.rcx1, p.rcy1),
            d0=pd1 - pd2, d1=pd2 * inv_fz0, e0=pe1 - pe2, e1=pe2 * inv_fz0,
            rb1=per8(p.rbx1, p.rby1), rb2=per8(p.rbx2, p.rby2),
            kx0=per4(np.asarray(p.pkx1, dtype=float) - p.pkx2), kx1=per4(p.pkx2 / fz0),
            ex0=per4(-p.pkx3), ex1=per4(p.pkx3 / fz0),
            ky_load=per4(1.0 / (p.pky2 * fz0)),
            ky_peak2=per4(2.0 * (np.asarray(p.pky1, dtype=float) * fz0)),
            const_e=not np.any(pe2))

    def stiffness(self, fz: np.ndarray) -> np.ndarray:
        """[K_x (4), K_y (4)] at wheel loads ``fz`` (..., 4) N -> (..., 8), N/unit slip, N/rad."""
        fz = np.asarray(fz, dtype=float)
        k = self.coefficients(fz.reshape(-1, 4), 1.0).k
        return k.reshape(fz.shape[:-1] + (8,))

    def coefficients(self, fz: np.ndarray, mu: np.ndarray) -> Coefficients:
        """:class:`Coefficients` for loads ``fz`` (n, 4) N and road friction ``mu`` (n, 4)."""
        fz = np.array(np.atleast_2d(fz), dtype=float)
        mu = np.array(np.broadcast_to(mu, fz.shape), dtype=float)
        c = Coefficients(*(np.zeros((fz.shape[0], 8)) for _ in range(6)))
        coefficients_into(np.concatenate([fz, fz], axis=1), np.concatenate([mu, mu], axis=1),
                          self.constants, c)
        return c

    def forces(self, slip: np.ndarray, fz: np.ndarray, mu: np.ndarray) -> np.ndarray:
        """[F_x (4), F_y (4)] (n, 8) N for slip (n, 8) = [kappa, tan alpha], fz, mu (n, 4)."""
        slip = np.array(np.atleast_2d(slip), dtype=float)
        coef = self.coefficients(np.broadcast_to(fz, slip.shape[:1] + (4,)), mu)
        out = np.zeros(slip.shape)
        forces_into(slip, coef, self.constants, out)
        return out
