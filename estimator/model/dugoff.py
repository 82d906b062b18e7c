"""Dugoff tire forces, eqs. (4)-(5) of the paper.

    F_x = C_sigma sigma / (1 + sigma) f(lambda),   F_y = C_alpha tan(alpha) / (1 + sigma) f(lambda)
    lambda = mu F_z (1 + sigma) / (2 S),  S = sqrt((C_sigma sigma)^2 + (C_alpha tan(alpha))^2)
    f = 1 for lambda >= 1,  (2 - lambda) lambda otherwise.

Written through the common factor g = f / (1 + sigma), so that F_x = C_sigma sigma g and
F_y = C_alpha tan(alpha) g.  For lambda < 1, g = (2 - lambda) mu F_z / (2 S), which stays finite
when the wheel locks (sigma -> -1, 1 + sigma -> 0) where the textbook form is 0/0.  For
lambda >= 1, g = 1 / (1 + sigma) with 1 + sigma bounded below by ``_MIN_ONE_PLUS_SIGMA``.
S = 0 (no slip at all) gives lambda = inf, f = 1 and zero forces.
"""

from __future__ import annotations

import math

import numpy as np

from estimator.jit import maximum, scalar

_MIN_ONE_PLUS_SIGMA = 1e-6
_MIN_S = 1e-9  # N, floor of S so that zero slip gives lambda = huge instead of 0/0


@scalar
def dugoff_g(sigma: float, tan_alpha: float, fz: float, mu: float, c_sigma: float,
             c_alpha: float) -> float:
    """g = f(lambda) / (1 + sigma) of eqs. (4)-(5), 1/(1 + sigma) units: F_x = C_sigma sigma g,
    F_y = C_alpha tan(alpha) g (N, with F_z in N, C_sigma in N, C_alpha in N/rad)."""
    one_plus = maximum(sigma + 1.0, _MIN_ONE_PLUS_SIGMA)
    a, b = c_sigma * sigma, c_alpha * tan_alpha
    q = mu * fz * 0.5 / maximum(math.sqrt(a * a + b * b), _MIN_S)   # mu F_z / (2 S)
    lam = q * one_plus
    return (2.0 - lam) * q if lam < 1.0 else 1.0 / one_plus


@scalar
def dugoff_f_of_use(use: float) -> float:
    """f(lambda) of eqs. (4)-(5) from the friction use u = |F| / (mu F_z) that the tire carries
    (-): for lambda < 1, |F| = (2 - lambda) mu F_z / 2, so lambda = 2 (1 - u) and
    f = 4 u (1 - u) for 1/2 < u < 1; 1 in the linear range (u <= 1/2); 0 from u = 1 on (the
    tire slides: no slip gives the force)."""
    if use <= 0.5:
        return 1.0
    return 4.0 * use * (1.0 - use) if use < 1.0 else 0.0


_g_array = np.vectorize(dugoff_g, otypes=[float])


def dugoff_forces(sigma: np.ndarray, tan_alpha: np.ndarray, fz: np.ndarray, mu,
                  c_sigma: np.ndarray, c_alpha: np.ndarray, out_fx: np.ndarray,
                  out_fy: np.ndarray) -> None:
    """Eqs. (4)-(5): F_x, F_y per wheel, N, in each wheel's frame (through :func:`dugoff_g`).

    ``sigma`` (-), ``tan_alpha`` (-) and ``fz`` (N) per wheel ((4, n), or (n, 4)); ``mu`` a
    scalar or broadcastable; ``c_sigma`` N and ``c_alpha`` N/rad per wheel ((4, 1), or (4,)).
    A reference for tests and tools: it allocates (the observers call :func:`dugoff_g`).
    """
    g = _g_array(sigma, tan_alpha, fz, mu, c_sigma, c_alpha)
    np.multiply(np.multiply(sigma, c_sigma), g, out=out_fx)
    np.multiply(np.multiply(tan_alpha, c_alpha), g, out=out_fy)
