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

import numpy as np

_MIN_ONE_PLUS_SIGMA = 1e-6
_MIN_S = 1e-9  # N, floor of S so that zero slip gives lambda = huge instead of 0/0


def dugoff_forces(sigma: np.ndarray, tan_alpha: np.ndarray, fz: np.ndarray, mu,
                  c_sigma: np.ndarray, c_alpha: np.ndarray, out_fx: np.ndarray,
                  out_fy: np.ndarray, tmp_s: np.ndarray, tmp_q: np.ndarray,
                  tmp_lam: np.ndarray, tmp_g: np.ndarray, tmp_mask: np.ndarray) -> None:
    """Eqs. (4)-(5): F_x, F_y per wheel, N, in each wheel's frame.

    ``sigma`` (-), ``tan_alpha`` (-) and ``fz`` (N) per wheel ((4, n), or (n, 4)); ``mu`` a
    scalar or broadcastable; ``c_sigma`` N and ``c_alpha`` N/rad per wheel ((4, 1), or (4,)).
    Scratch arrays have the per-wheel shape (``tmp_mask`` of dtype bool).
    """
    np.multiply(sigma, c_sigma, out=out_fx)            # C_sigma sigma
    np.multiply(tan_alpha, c_alpha, out=out_fy)        # C_alpha tan(alpha)
    np.hypot(out_fx, out_fy, out=tmp_s)
    np.maximum(tmp_s, _MIN_S, out=tmp_s)               # S
    np.multiply(fz, mu, out=tmp_q)
    np.divide(tmp_q, tmp_s, out=tmp_q)
    np.multiply(tmp_q, 0.5, out=tmp_q)                 # q = mu F_z / (2 S)
    np.add(sigma, 1.0, out=tmp_g)
    np.maximum(tmp_g, _MIN_ONE_PLUS_SIGMA, out=tmp_g)  # 1 + sigma
    np.multiply(tmp_q, tmp_g, out=tmp_lam)             # lambda
    np.reciprocal(tmp_g, out=tmp_g)                    # g for lambda >= 1
    np.subtract(2.0, tmp_lam, out=tmp_s)
    np.multiply(tmp_s, tmp_q, out=tmp_s)               # g for lambda < 1
    np.less(tmp_lam, 1.0, out=tmp_mask)
    np.copyto(tmp_g, tmp_s, where=tmp_mask)
    np.multiply(out_fx, tmp_g, out=out_fx)
    np.multiply(out_fy, tmp_g, out=out_fy)
