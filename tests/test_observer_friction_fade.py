"""observers.friction_fade: the weight of the lateral feedback and the bank hold."""

import numpy as np
import pytest

from estimator.observers.friction_fade import FrictionFade, fade_lateral_feedback

DT = 0.01


@pytest.mark.parametrize(("use", "weight"), [(0.5, 0.0), (0.7, 0.0), (0.9, 0.5), (1.1, 1.0),
                                             (2.0, 1.0)])
def test_the_weight_is_linear_between_use_start_and_use_full(use, weight):
    """use_start 0.7, use_full 1.1: v_y -= dt w u_y with w = (use - 0.7)/0.4 clipped; hold = w."""
    fade = FrictionFade(0.7, 1.1, 1.0, 1, DT)
    velocity = np.array([[20.0], [0.5], [0.0]])
    u_y = np.array([0.4])
    fade_lateral_feedback(fade.state.rows, fade.params, np.array([use]), u_y, velocity)
    assert velocity[1, 0] == pytest.approx(0.5 - DT * weight * 0.4, rel=1e-12)
    assert fade.state.hold[0] == pytest.approx(weight, abs=1e-12)


def test_the_hold_falls_over_bank_hold_after_the_limit():
    fade = FrictionFade(0.7, 1.1, 1.0, 1, DT)
    velocity = np.zeros((3, 1))
    fade_lateral_feedback(fade.state.rows, fade.params, np.array([1.5]), np.zeros(1), velocity)
    assert fade.state.hold[0] == 1.0
    for k in range(1, 101):
        fade_lateral_feedback(fade.state.rows, fade.params, np.array([0.3]), np.zeros(1),
                              velocity)
        assert fade.state.hold[0] == pytest.approx(max(1.0 - k * DT / 1.0, 0.0), abs=1e-9)
    fade_lateral_feedback(fade.state.rows, fade.params, np.array([0.3]), np.zeros(1), velocity)
    assert fade.state.hold[0] == 0.0
