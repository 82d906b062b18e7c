"""Normal loads, eq. (6): they sum to m g and transfer the right way."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from estimator.conventions import FL, FR, RL, RR, G
from estimator.model.loads import normal_load_coefficients, normal_loads
from estimator.vehicle_config import load_vehicle

P = load_vehicle()
COEF = normal_load_coefficients(P)


def _loads(ax, ay):
    """Loads (n, 4) of n vehicles (the kernel is wheel-major: it writes a (4, n) array)."""
    ax, ay = np.atleast_1d(ax).astype(float), np.atleast_1d(ay).astype(float)
    out = np.zeros((4, ax.size))
    return normal_loads(COEF, ax, ay, out).T


def test_a_batch_gives_the_loads_of_each_vehicle_alone():
    ax, ay = np.array([-2.0, 0.5, 3.0]), np.array([4.0, -1.0, 0.0])
    batch = _loads(ax, ay)
    for k in range(3):
        np.testing.assert_array_equal(batch[k], _loads(ax[k], ay[k])[0])


@settings(max_examples=50, deadline=None)
@given(st.floats(-10, 10), st.floats(-10, 10))
def test_loads_sum_to_weight(ax, ay):
    np.testing.assert_allclose(np.sum(_loads(ax, ay)), P.mass * G, rtol=1e-12)


def test_loads_match_eq6_written_out():
    ax, ay = -3.0, 4.0
    m, h, L, lf, lr, bf, br = (P.mass, P.cog_height, P.wheelbase, P.l_front, P.l_rear,
                               P.track_front, P.track_rear)
    expected = [
        (m * G * lr - m * ax * h) / (2 * L) - m * ay * lr * h / (L * bf),
        (m * G * lr - m * ax * h) / (2 * L) + m * ay * lr * h / (L * bf),
        (m * G * lf + m * ax * h) / (2 * L) - m * ay * lf * h / (L * br),
        (m * G * lf + m * ax * h) / (2 * L) + m * ay * lf * h / (L * br),
    ]
    np.testing.assert_allclose(_loads(ax, ay)[0], expected, rtol=1e-12)


def test_transfer_directions():
    still = _loads(0.0, 0.0)[0]
    np.testing.assert_allclose(still[[FL, FR]].sum() * P.wheelbase, P.mass * G * P.l_rear)
    left = _loads(0.0, 5.0)[0]          # left turn: a_y > 0 unloads the left wheels
    assert left[FL] < still[FL] and left[RL] < still[RL]
    assert left[FR] > still[FR] and left[RR] > still[RR]
    braking = _loads(-6.0, 0.0)[0]      # braking loads the front axle
    assert braking[FL] > still[FL] and braking[RL] < still[RL]
    # roll moment balance: (right - left) * b/2 summed over the axles = m a_y h
    moment = ((left[FR] - left[FL]) * P.track_front + (left[RR] - left[RL]) * P.track_rear) / 2
    np.testing.assert_allclose(moment, P.mass * 5.0 * P.cog_height)
