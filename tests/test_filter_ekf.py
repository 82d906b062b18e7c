"""The generic batch Kalman filter (estimator.filters.ekf) on linear systems with a known answer."""

import math

import numpy as np
import pytest

from estimator.filters import ekf as kf


def _updates(f, H, z, var, use=None, gate=math.inf):
    n = f.x.shape[0]
    applied = np.zeros(n, dtype=bool)
    e = z - np.einsum("vk,vk->v", H, f.x)
    kf.update(f, np.ascontiguousarray(H), e, np.full(n, var),
              np.ones(n, dtype=bool) if use is None else use, gate, applied)
    return applied


def test_repeated_measurements_of_a_constant_give_the_weighted_mean():
    """x constant, prior x0 with variance P0, N measurements z_m of variance R:
    P = 1/(1/P0 + N/R), x = P (x0/P0 + sum z_m/R)."""
    rng = np.random.default_rng(3)
    n, N, P0, R = 5, 40, 4.0, 0.25
    f = kf.new_filter(n, 1)
    f.x[:, 0] = rng.normal(0.0, 2.0, n)
    f.P[:, 0, 0] = P0
    x0 = f.x[:, 0].copy()
    z = rng.normal(1.5, 0.5, (N, n))
    H = np.ones((n, 1))
    for m in range(N):
        assert _updates(f, H, z[m], R).all()
    post = 1.0 / (1.0 / P0 + N / R)
    np.testing.assert_allclose(f.P[:, 0, 0], post, rtol=1e-12)
    np.testing.assert_allclose(f.x[:, 0], post * (x0 / P0 + z.sum(axis=0) / R), rtol=1e-12)


@pytest.mark.parametrize("sparsity", [0.0, 0.7])
def test_prediction_is_F_P_Ft_plus_Q(sparsity):
    rng = np.random.default_rng(4)
    n, k = 3, 6
    f = kf.new_filter(n, k)
    a = rng.normal(size=(n, k, k))
    f.P[...] = a @ a.transpose(0, 2, 1)
    P = f.P.copy()
    F = rng.normal(size=(n, k, k)) * (rng.uniform(size=(n, k, k)) >= sparsity)
    Q = rng.uniform(0.1, 1.0, k)
    kf.predict(f, F, Q)
    np.testing.assert_allclose(f.P, F @ P @ F.transpose(0, 2, 1) + np.diag(Q), rtol=1e-12,
                               atol=1e-12)


def test_scalar_updates_equal_the_joint_update_of_a_constant_velocity_model():
    """Position and velocity measured together with diagonal R: two scalar updates in a row
    give the textbook joint update K = P H^T (H P H^T + R)^-1."""
    dt, q, r = 0.1, 0.3, np.array([0.5, 0.2])
    F1 = np.array([[1.0, dt], [0.0, 1.0]])
    H = np.array([[1.0, 0.0], [1.0, 2.0]])
    rng = np.random.default_rng(5)
    f = kf.new_filter(1, 2)
    f.P[0] = np.diag([10.0, 10.0])
    x, P = f.x[0].copy(), f.P[0].copy()
    for _ in range(50):
        z = rng.normal(size=2)
        # reference
        x, P = F1 @ x, F1 @ P @ F1.T + np.diag([0.0, q])
        S = H @ P @ H.T + np.diag(r)
        K = P @ H.T @ np.linalg.inv(S)
        x, P = x + K @ (z - H @ x), (np.eye(2) - K @ H) @ P
        # the filter: the caller propagates x, the filter P
        f.x[0] = F1 @ f.x[0]
        kf.predict(f, F1[None], np.array([0.0, q]))
        for m in range(2):
            _updates(f, H[m][None], z[m:m + 1], r[m])
        np.testing.assert_allclose(f.x[0], x, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(f.P[0], P, rtol=1e-10, atol=1e-12)
    # converged: the position variance is below its measurement's variance
    assert f.P[0, 0, 0] < r[0]


def test_a_structural_zero_of_F_does_not_spread_an_infinite_variance():
    """State 1 does not feed state 0 (F[0, 1] = 0): state 0's variance stays finite."""
    f = kf.new_filter(1, 2)
    f.P[0] = [[1.0, 0.0], [0.0, np.inf]]
    kf.predict(f, np.array([[[1.0, 0.0], [0.5, 1.0]]]), np.array([0.1, 0.1]))
    assert f.P[0, 0, 0] == pytest.approx(1.1)
    assert np.isinf(f.P[0, 1, 1])


def test_state_update_equals_the_update_with_a_unit_row():
    rng = np.random.default_rng(6)
    n, k = 4, 5
    a, b = kf.new_filter(n, k), kf.new_filter(n, k)
    m = rng.normal(size=(n, k, k))
    for f in (a, b):
        f.P[...] = m @ m.transpose(0, 2, 1) + np.eye(k)
        f.x[...] = rng.normal(size=(n, k)) if f is a else a.x
    z = rng.normal(size=n)
    kf.update_state(a, 2, z - a.x[:, 2], np.full(n, 0.3), np.ones(n, dtype=bool))
    H = np.zeros((n, k))
    H[:, 2] = 1.0
    _updates(b, H, z, 0.3)
    np.testing.assert_allclose(a.x, b.x, rtol=1e-14)
    np.testing.assert_allclose(a.P, b.P, rtol=1e-14, atol=1e-14)


def test_gated_unused_and_nan_measurements_change_nothing():
    n = 4
    f = kf.new_filter(n, 2)
    f.P[:] = np.eye(2)
    f.x[:] = 0.0
    H = np.tile([1.0, 0.0], (n, 1))
    use = np.array([True, True, False, True])
    # S = 1 + 1 = 2: a gate of 3 sigma admits |e| <= 3 sqrt(2) = 4.24
    z = np.array([4.0, 4.5, 1.0, np.nan])
    applied = _updates(f, H, z, 1.0, use=use, gate=3.0)
    assert applied.tolist() == [True, False, False, False]
    assert f.x[0, 0] == 2.0 and f.P[0, 0, 0] == 0.5
    np.testing.assert_array_equal(f.x[1:], 0.0)
    np.testing.assert_array_equal(f.P[1:], np.broadcast_to(np.eye(2), (3, 2, 2)))


def test_symmetrize_takes_the_mean_of_P_and_its_transpose():
    f = kf.new_filter(2, 3)
    f.P[...] = np.arange(18.0).reshape(2, 3, 3)
    expect = (f.P + f.P.transpose(0, 2, 1)) / 2
    kf.symmetrize(f)
    np.testing.assert_array_equal(f.P, expect)
