"""Extended Kalman filter over a batch of n independent systems of k states.

The model is passed in, as in filterpy's ``ExtendedKalmanFilter``: the caller propagates the
state x itself (its process function f) and gives the filter the Jacobian F = df/dx and the
process-noise variances Q (diagonal); for each measurement it gives the innovation
e = z - h(x), the Jacobian row H = dh/dx (or the index j of a state measured directly) and the
measurement variance R.

    predict:  P <- F P F^T + diag(Q)
    update:   S = H P H^T + R,   K = P H^T / S,   x <- x + K e,   P <- P - K (P H^T)^T

Measurements are processed one scalar at a time: with uncorrelated measurement noise
(diagonal R) this equals the joint update and needs no matrix inverse, only the division by
the scalar S.  An update is skipped (x and P unchanged) where its ``use`` flag is False or its
innovation is outside the gate, e^2 > gate^2 S (a NaN innovation is outside every gate).
K is formed as (P H^T) * (1/S).  :func:`symmetrize` restores P = P^T against round-off.

Per-system functions (:func:`estimator.jit.scalar`, system index v) are for model kernels that
interleave their measurement functions with the updates; the batch kernels below apply one
operation to every system.  Arrays: x (n, k), P (n, k, k), F (n, k, k), Q (k,), H (n, k).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from estimator.jit import kernel, scalar


class Filter(NamedTuple):
    """State, covariance and the scratch of the updates, for n systems of k states."""

    x: np.ndarray     # (n, k) state estimate
    P: np.ndarray     # (n, k, k) its covariance
    FP: np.ndarray    # (n, k, k) scratch of the prediction, F P
    pht: np.ndarray   # (n, k) scratch of an update, P H^T
    cols: np.ndarray  # (k, k) int64 scratch of the prediction: the nonzero columns of F's rows
    count: np.ndarray  # (k,) int64 scratch: how many in each row


def new_filter(n: int, k: int) -> Filter:
    """A :class:`Filter` of zeros for ``n`` systems of ``k`` states."""
    return Filter(np.zeros((n, k)), np.zeros((n, k, k)), np.zeros((n, k, k)), np.zeros((n, k)),
                  np.zeros((k, k), dtype=np.int64), np.zeros(k, dtype=np.int64))


def _predict_one(f: Filter, F: np.ndarray, Q: np.ndarray, v: int) -> None:
    """System v: P <- F P F^T + diag(Q), with F the (n, k, k) Jacobians.  Each element is summed
    over m in ascending order; the zero entries of F are skipped (a Jacobian is mostly zeros,
    and a structural zero must not spread a non-finite P)."""
    k = Q.shape[0]
    P, FP, Fv = f.P[v], f.FP[v], F[v]
    for i in range(k):                      # FP = F P, row by row
        for j in range(k):
            FP[i, j] = 0.0
        for m in range(k):
            a = Fv[i, m]
            if a != 0.0:
                for j in range(k):
                    FP[i, j] += a * P[m, j]
    cols, count = f.cols, f.count           # the nonzeros of each row of F
    for j in range(k):
        c = 0
        for m in range(k):
            if Fv[j, m] != 0.0:
                cols[j, c] = m
                c += 1
        count[j] = c
    for i in range(k):                      # P = FP F^T + Q
        for j in range(k):
            acc = 0.0
            for t in range(count[j]):
                m = cols[j, t]
                acc += FP[i, m] * Fv[j, m]
            P[i, j] = acc + Q[i] if i == j else acc


def _correct(f: Filter, v: int, e: float, s: float, gate2: float) -> bool:
    """x += K e, P -= K (P H^T)^T with K = P H^T / s, from ``f.pht[v]``; False (nothing
    changed) where e^2 > gate2 s or e is NaN."""
    if not e * e <= s * gate2:
        return False
    inv_s = 1.0 / s
    x, P, pht = f.x[v], f.P[v], f.pht[v]
    k = x.shape[0]
    for i in range(k):
        gain = pht[i] * inv_s
        x[i] = x[i] + gain * e
        for j in range(k):
            P[i, j] = P[i, j] - gain * pht[j]
    return True


def _innovation_variance(f: Filter, v: int, h: np.ndarray, var: float) -> float:
    """System v: S = H P H^T + var for the Jacobian row ``h`` (k,) (its zeros skipped); leaves
    P H^T in ``f.pht[v]`` for :func:`correct`."""
    P, pht = f.P[v], f.pht[v]
    k = h.shape[0]
    for i in range(k):
        acc = 0.0
        for m in range(k):
            if h[m] != 0.0:
                acc += P[i, m] * h[m]
        pht[i] = acc
    s = 0.0
    for i in range(k):
        if h[i] != 0.0:
            s += h[i] * pht[i]
    return s + var


innovation_variance = scalar(_innovation_variance)


def _update_one(f: Filter, v: int, h: np.ndarray, e: float, var: float, gate2: float) -> bool:
    """System v, one scalar measurement with Jacobian row ``h`` (k,), innovation ``e`` and
    variance ``var``; gated at ``gate2`` (math.inf: no gate).  True if it was applied."""
    return correct(f, v, e, innovation_variance(f, v, h, var), gate2)


def _update_state_one(f: Filter, v: int, j: int, e: float, var: float, gate2: float) -> bool:
    """System v, state j measured directly (H the unit row e_j): P H^T = P[:, j]."""
    P, pht = f.P[v], f.pht[v]
    for i in range(pht.shape[0]):
        pht[i] = P[i, j]
    return correct(f, v, e, P[j, j] + var, gate2)


def _symmetrize_one(f: Filter, v: int) -> None:
    """System v: P <- (P + P^T) / 2."""
    P = f.P[v]
    for i in range(P.shape[0]):
        for j in range(i, P.shape[0]):
            mean = (P[i, j] + P[j, i]) * 0.5
            P[i, j], P[j, i] = mean, mean


predict_one, correct = scalar(_predict_one), scalar(_correct)
update_one, update_state_one = scalar(_update_one), scalar(_update_state_one)
symmetrize_one = scalar(_symmetrize_one)


@kernel
def predict(f: Filter, F: np.ndarray, Q: np.ndarray) -> None:
    """Every system: P <- F P F^T + diag(Q) (the state was propagated by the caller)."""
    for v in range(f.x.shape[0]):
        predict_one(f, F, Q, v)


@kernel
def update(f: Filter, H: np.ndarray, e: np.ndarray, var: np.ndarray, use: np.ndarray,
           gate: float, applied: np.ndarray) -> None:
    """Every system, one scalar measurement: row ``H[v]``, innovation ``e[v]``, variance
    ``var[v]``; skipped where ``use[v]`` is False or outside ``gate`` standard deviations
    (math.inf: no gate).  ``applied[v]``: whether it was applied."""
    gate2 = gate * gate
    for v in range(f.x.shape[0]):
        applied[v] = use[v] and update_one(f, v, H[v], e[v], var[v], gate2)


@kernel
def update_state(f: Filter, j: int, e: np.ndarray, var: np.ndarray, use: np.ndarray) -> None:
    """Every system, state j measured directly (innovation ``e``, variance ``var``), where
    ``use``."""
    for v in range(f.x.shape[0]):
        if use[v]:
            update_state_one(f, v, j, e[v], var[v], math.inf)


@kernel
def symmetrize(f: Filter) -> None:
    """Every system: P <- (P + P^T) / 2."""
    for v in range(f.x.shape[0]):
        symmetrize_one(f, v)
