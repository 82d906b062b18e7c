"""A straight-line fit y = b x + c over an exponential window, per vehicle, in five state rows.

The self-calibration's slopes (:mod:`.calibration_radius`, :mod:`.calibration_longitudinal`)
are such fits: the intercept c takes what varies slowly (grade, biases), the slope b what
the regressor's variation explains.  Sums over the samples added, each weighted by
lambda^age (lambda = 1 - dt/T_window): S_1, S_x, S_y, S_xx, S_xy; then
    b = (S_1 S_xy - S_x S_y) / (S_1 S_xx - S_x^2),   var(x) = S_xx/S_1 - (S_x/S_1)^2,
the least-squares slope and the regressor's variance over the window.  ``ROWS`` consecutive
rows of a state block from ``row`` hold the sums.
"""

from __future__ import annotations

from estimator.jit import scalar

ROWS = 5
"""Rows of state one fit takes: S_1, S_x, S_y, S_xx, S_xy."""


@scalar
def add_sample(state, row, k, x, y, decay):
    """Age the sums of vehicle ``k`` by ``decay`` (lambda) and add the sample (x, y)."""
    state[row, k] = decay * state[row, k] + 1.0
    state[row + 1, k] = decay * state[row + 1, k] + x
    state[row + 2, k] = decay * state[row + 2, k] + y
    state[row + 3, k] = decay * state[row + 3, k] + x * x
    state[row + 4, k] = decay * state[row + 4, k] + x * y


@scalar
def slope_and_variance(state, row, k):
    """(b, var(x)) of the window; (0, 0) while it holds no spread of x."""
    s1, sx, sy = state[row, k], state[row + 1, k], state[row + 2, k]
    sxx, sxy = state[row + 3, k], state[row + 4, k]
    den = s1 * sxx - sx * sx
    if s1 <= 0.0 or den <= 0.0:
        return 0.0, 0.0
    return (s1 * sxy - sx * sy) / den, den / (s1 * s1)

