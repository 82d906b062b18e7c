"""observers.estimate_outputs: the outputs from the observers' states; four stopped wheels
share the lateral specific force by the eq. (6) loads (their F_x: test_observer_locked_wheels)."""

import numpy as np
import pytest

from estimator.conventions import G
from estimator.observers import axle_forces
from estimator.observers.block import Block
from estimator.observers.estimate_outputs import force_outputs, motion_outputs


def _forces(stopped):
    fx = np.array([[100.0], [200.0], [300.0], [400.0]])
    fy = np.array([[1000.0], [1000.0], [500.0], [500.0]])
    load = np.array([[4000.0], [3000.0], [3500.0], [2500.0]])
    scales = Block(axle_forces.LAYOUT, 1)
    scales.front_scale[0], scales.rear_scale[0] = 0.5, 2.0
    out_fx, out_fy = np.zeros((4, 1)), np.zeros((4, 1))
    ay, phi = np.array([1.5]), np.array([0.02])
    offsets = np.array([[30.0], [20.0], [10.0], [0.0]])
    force_outputs(fx, fy, offsets, scales.rows, np.array([stopped]), load, ay, phi, out_fx,
                  out_fy)
    return out_fx[:, 0], out_fy[:, 0], load[:, 0], ay[0] - G * np.sin(phi[0])


def test_rolling_wheels_output_the_observers_forces_corrected():
    out_fx, out_fy, *_ = _forces(0.0)
    np.testing.assert_array_equal(out_fx, [70.0, 180.0, 290.0, 400.0])     # less the offsets
    np.testing.assert_array_equal(out_fy, [500.0, 500.0, 1000.0, 1000.0])  # axle scales


def test_four_stopped_wheels_share_the_lateral_specific_force():
    out_fx, out_fy, load, ay_level = _forces(1.0)
    np.testing.assert_allclose(out_fy, load * ay_level / G, rtol=1e-15)
    assert out_fy.sum() == pytest.approx(load.sum() * ay_level / G)
    np.testing.assert_array_equal(out_fx, [70.0, 180.0, 290.0, 400.0])     # locked_wheels' job


def test_motion_outputs():
    velocity = np.array([[10.0], [0.5], [0.1]])
    outs = [np.zeros(1) for _ in range(7)]
    motion_outputs(velocity, np.array([0.01]), np.array([0.05]), np.array([-0.02]), 1.0, *outs)
    vx, vy, beta, r, roll, grade, bank = (o[0] for o in outs)
    assert (vx, vy, r, roll) == (10.0, 0.5, 0.1, 0.01)
    assert beta == pytest.approx(np.arctan2(0.5, 10.0))
    assert grade == pytest.approx(np.arcsin(0.05)) and bank == pytest.approx(np.arcsin(-0.02))
    velocity[0, 0] = 0.1                            # below v_min: beta guarded
    motion_outputs(velocity, np.zeros(1), np.zeros(1), np.zeros(1), 1.0, *outs)
    assert outs[2][0] == pytest.approx(np.arctan2(0.5, 1.0))
