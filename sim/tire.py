"""Magic Formula tire (Pacejka, *Tire and Vehicle Dynamics*, 2006, MF 5.2 without shifts, camber
and turn slip) with combined slip and load dependence, evaluated for all four wheels at once.

Longitudinal and lateral channels are stacked along the last axis (8 = 4 x kappa, 4 x alpha) so
that one numpy call serves both.  Pure slip (Pacejka eq. 4.E9 / 4.E19):

    F0 = D sin(C atan(B s - E (B s - atan(B s)))),   D = mu F_z (p_D1 + p_D2 dfz),
    dfz = F_z / F_z0 - 1,  B = K / (C D),  E = p_E1 + p_E2 dfz  (<= 1)
    K_x = F_z (p_Kx1 + p_Kx2 dfz) exp(p_Kx3 dfz)              (eq. 4.E15)
    K_y = p_Ky1 F_z0 sin(2 atan(F_z / (p_Ky2 F_z0)))          (eq. 4.E25, no camber)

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

The load-dependent factors (B, D, E) are computed by :meth:`MagicFormula.bind_coefficients` and
the curve by :meth:`MagicFormula.bind` (both bound once to fixed buffers), so that the plant
can hold the coefficients over the four RK4 stages of one step (see :mod:`sim.vehicle`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from sim.plant_params import TireParams


class Coefficients(NamedTuple):
    """Load- and friction-dependent factors, each (n, 8) [longitudinal (4), lateral (4)]."""

    b: np.ndarray    # stiffness factor B
    d: np.ndarray    # peak D, N
    e: np.ndarray    # curvature E
    k: np.ndarray    # slip stiffness K = B C D
    g1: np.ndarray   # combined-slip r_B1 / mu
    g2: np.ndarray   # combined-slip r_B2 / mu


SWAP = np.array([4, 5, 6, 7, 0, 1, 2, 3])
"""Column permutation [kappa, alpha] -> [alpha, kappa] of the stacked slip."""


class MagicFormula:
    """Stacked MF coefficients of the four wheels (wheel order of estimator.conventions)."""

    def __init__(self, p: TireParams) -> None:
        self.p = p
        self.fz0 = np.asarray(p.fz0, dtype=float)
        self.inv_fz0 = 1.0 / np.concatenate([self.fz0, self.fz0])
        self.c = np.repeat([p.pcx1, p.pcy1], 4)
        self.pd1 = np.repeat([p.pdx1, p.pdy1], 4)
        self.pd2 = np.repeat([p.pdx2, p.pdy2], 4)
        self.pe1 = np.repeat([p.pex1, p.pey1], 4)
        self.pe2 = np.repeat([p.pex2, p.pey2], 4)
        self.rb1 = np.repeat([p.rbx1, p.rby1], 4)
        self.rb2 = np.repeat([p.rbx2, p.rby2], 4)
        self.rc = np.repeat([p.rcx1, p.rcy1], 4)
        self.pkx1 = np.asarray(p.pkx1, dtype=float)
        self.ky_peak = np.asarray(p.pky1, dtype=float) * self.fz0
        self.ky_load = 1.0 / (p.pky2 * self.fz0)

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
        fz8, mu8 = np.concatenate([fz, fz], axis=1), np.concatenate([mu, mu], axis=1)
        self.bind_coefficients(fz8, mu8, c)()
        return c

    def bind_coefficients(self, fz8: np.ndarray, mu8: np.ndarray, out: Coefficients):
        """A no-argument function writing :meth:`coefficients` into ``out`` (arrays (n, 8)) for
        the loads ``fz8`` and friction ``mu8`` (n, 8), both given twice ([4 wheels, the same 4
        wheels]).  Every array is bound once and every constant is a full (n, 8)
        array (numpy is fastest on equal shapes).  The equations of the module docstring,
        rearranged: with dfz = F_z / F_z0 - 1,
        p_D1 + p_D2 dfz = (p_D1 - p_D2) + (p_D2 / F_z0) F_z, likewise inside K_x, and
        sin(2 atan(x)) = 2 x / (1 + x^2) in K_y."""
        n = fz8.shape[0]
        p = self.p
        b, d, e, k, g1, g2 = out

        def full(value, width=8):
            return np.array(np.broadcast_to(value, (n, width)), dtype=float)

        fz, t, t2 = fz8[:, :4], np.zeros((n, 8)), np.zeros((n, 8))
        tx, kx, ky = t[:, :4], k[:, :4], k[:, 4:]
        fz0x = self.fz0
        d0, d1 = full(self.pd1 - self.pd2), full(self.pd2 * self.inv_fz0)
        kx0, kx1 = full(self.pkx1 - p.pkx2, 4), full(p.pkx2 / fz0x, 4)
        ex0, ex1 = full(-p.pkx3, 4), full(p.pkx3 / fz0x, 4)
        yl, yp2, one = full(self.ky_load, 4), full(2.0 * self.ky_peak, 4), full(1.0, 4)
        c, eps = full(self.c), full(1e-3)
        e0, e1 = full(self.pe1 - self.pe2), full(self.pe2 * self.inv_fz0)
        const_e = not np.any(self.pe2)
        e[:] = np.minimum(e0, 1.0)
        x, xx = t2[:, :4], t2[:, 4:]
        rb1, rb2 = full(self.rb1), full(self.rb2)
        mul, add, exp, div, minimum = np.multiply, np.add, np.exp, np.divide, np.minimum

        def run() -> None:
            mul(fz8, d1, t)
            add(t, d0, t)
            mul(t, fz8, t)
            mul(t, mu8, d)                           # D = mu F_z (p_D1 + p_D2 dfz)
            mul(fz, kx1, tx)
            add(tx, kx0, tx)
            mul(tx, fz, tx)
            mul(fz, ex1, kx)
            add(kx, ex0, kx)
            exp(kx, kx)
            mul(kx, tx, kx)                          # K_x, eq. 4.E15
            mul(fz, yl, x)
            mul(x, x, xx)
            add(xx, one, xx)
            div(x, xx, x)
            mul(x, yp2, ky)                          # K_y, eq. 4.E25
            mul(d, c, t)
            add(t, eps, t)
            div(k, t, b)                             # B = K / (C D)
            div(rb1, mu8, g1)
            div(rb2, mu8, g2)                        # combined-slip factors per unit mu
            if not const_e:
                mul(fz8, e1, e)
                add(e, e0, e)
                minimum(e, 1.0, out=e)

        return run

    def bind(self, slip: np.ndarray, coef: Coefficients, out: np.ndarray):
        """A no-argument function writing [F_x, F_y] (n, 8) N into ``out`` for the slip in
        ``slip`` (n, 8) and the coefficients ``coef``, all fixed buffers.

        The two arctangents of each stage run in one call over (n, 16), and the cosine of the
        weight is the sine of its angle plus pi/2, so the curve and the weight share one sine."""
        n = slip.shape[0]
        w, x = np.zeros((n, 16)), np.zeros((n, 16))
        w1, w2, x1, x2, t = w[:, :8], w[:, 8:], x[:, :8], x[:, 8:], np.zeros((n, 8))
        g = np.zeros((n, 8))
        b, d, e, _, rb1, rb2 = coef
        scale = np.array(np.broadcast_to(np.concatenate([self.c, self.rc]), (n, 16)))
        phase = np.array(np.broadcast_to(np.repeat([0.0, np.pi / 2], 8), (n, 16)))
        mul, sub, add, atan, sin, cos = np.multiply, np.subtract, np.add, np.arctan, np.sin, np.cos
        take, swap = slip.take, SWAP

        def run() -> None:
            mul(b, slip, w1)                         # B s
            mul(rb2, slip, w2)                       # r_B2 s
            atan(w, x)
            sub(w1, x1, t)
            mul(e, t, t)
            sub(w1, t, x1)                           # B s - E (B s - atan(B s))
            cos(x2, t)
            mul(rb1, t, t)                           # B_xa, B_yk
            take(swap, axis=1, out=g)
            mul(t, g, x2)                            # B_xa alpha, B_yk kappa
            atan(x, x)
            mul(x, scale, x)
            add(x, phase, x)
            sin(x, x)                                # sin(C atan(..)), cos(r_C atan(..))
            mul(d, x1, out)                          # pure slip F0, eq. 4.E9 / 4.E19
            mul(out, x2, out)                        # times G, eq. 4.E50 / 4.E58

        return run

    def forces(self, slip: np.ndarray, fz: np.ndarray, mu: np.ndarray) -> np.ndarray:
        """[F_x (4), F_y (4)] (n, 8) N for slip (n, 8) = [kappa, tan alpha], fz, mu (n, 4)."""
        slip = np.array(np.atleast_2d(slip), dtype=float)
        coef = self.coefficients(np.broadcast_to(fz, slip.shape[:1] + (4,)), mu)
        out = np.zeros(slip.shape)
        self.bind(slip, coef, out)()
        return out
