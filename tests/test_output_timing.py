"""Output timing against the plant: each motion estimate is for its cycle's own time.

The simulator's frames reach the service up to 4 ms after their sample, so a cycle reads the
IMU frame of the sample 10 ms before it; the velocity observer's step by the model (eq. 16)
carries the yaw rate forward to the cycle's time (dbc/estimator.dbc, EST_VELOCITY).  Measured
as the shift of whole cycles that best aligns the estimated with the true yaw rate (least RMS
difference: the product correlation is flat under the gyro noise): it must be 0 through the
limit cornering of paper_sudden_steer (9 s), fused.  (``paper``'s r_hat is a filter driven by
its M_z_hat, whose error there, 1.3 deg/s RMS, is no timing.)"""

import numpy as np
import pytest

from estimator.bench.accuracy import SETTLE_S, evaluate
from estimator.service_config import load_service_config

SHIFTS = range(-3, 4)
"""Whole cycles the estimate is tried shifted by (positive: the estimate late)."""


def _lag_cycles(est: np.ndarray, truth: np.ndarray) -> int:
    """The shift (cycles) of ``est`` against ``truth`` with the least RMS difference."""
    n, m = len(est), max(abs(s) for s in SHIFTS)
    rms = {s: float(np.sqrt(np.mean((est[m + s:n - m + s] - truth[m:n - m]) ** 2)))
           for s in SHIFTS}
    return min(rms, key=rms.get)


@pytest.fixture(scope="module")
def run():
    _, t, truth, est = evaluate("paper_sudden_steer", ("fused",), load_service_config(), 0, 9.0)
    return t >= SETTLE_S, truth, est


def test_the_yaw_rate_is_for_the_cycles_own_time(run):
    keep, truth, est = run
    yaw = est["fused"]["yaw_rate"][keep]
    assert _lag_cycles(yaw, truth["yaw_rate"][keep]) == 0
    held = np.concatenate([[yaw[0]], yaw[:-1]])      # the same estimate published a cycle late
    assert _lag_cycles(held, truth["yaw_rate"][keep]) == 1


def test_the_lag_measure_sees_one_cycle():
    """The measure itself, under gyro-like noise: a yaw rate held one cycle is one cycle late."""
    t = np.arange(800) * 0.01
    truth = 0.3 * np.sin(2 * np.pi * 0.7 * t) * (t > 2)
    noisy = truth + 0.002 * np.random.default_rng(0).standard_normal(t.size)
    assert _lag_cycles(np.concatenate([[0.0], noisy[:-1]]), truth) == 1
    assert _lag_cycles(noisy, truth) == 0
