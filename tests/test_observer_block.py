"""observers.block: named rows of one state block, restarts, and parameter records."""

import numpy as np
import pytest

from estimator.jit import kernel
from estimator.observers.block import Block, record, row_starts

LAYOUT = (("a", 1), ("wheel", 4), ("b", 1))
A, WHEEL, B = row_starts(LAYOUT)
PARAMS = np.dtype([("gain", "f8"), ("per_wheel", "f8", (4,))])


@kernel
def _use(state, params):
    p = params[0]
    for k in range(state.shape[1]):
        state[A, k] = p.gain
        for i in range(4):
            state[WHEEL + i, k] = p.per_wheel[i] * state[B, k]


def test_rows_are_named_views_of_one_block():
    assert (A, WHEEL, B) == (0, 1, 5)
    state = Block(LAYOUT, 3, initial={"b": 2.0})
    assert state.rows.shape == (6, 3)
    assert state.wheel.shape == (4, 3) and np.shares_memory(state.wheel, state.rows)
    np.testing.assert_array_equal(state.b, 2.0)
    with pytest.raises(AttributeError, match="write in place"):
        state.a = np.ones(3)


def test_a_kernel_reads_the_record_and_the_rows_by_name():
    state = Block(LAYOUT, 2, initial={"b": 2.0})
    params = record(PARAMS, gain=0.5, per_wheel=[1.0, 2.0, 3.0, 4.0])
    _use(state.rows, params)
    np.testing.assert_array_equal(state.a, 0.5)
    np.testing.assert_array_equal(state.wheel[:, 1], [2.0, 4.0, 6.0, 8.0])
    params["gain"] = 0.25                       # a record is changed in place, by name
    _use(state.rows, params)
    np.testing.assert_array_equal(state.a, 0.25)


def test_restart_by_name_and_mask():
    state = Block(LAYOUT, 2, initial={"b": 2.0})
    state.rows[...] = 9.0
    state.restart(("b",), np.array([True, False]))
    np.testing.assert_array_equal(state.b, [2.0, 9.0])
    state.restart()
    np.testing.assert_array_equal(state.rows, [[0.0, 0.0]] * 5 + [[2.0, 2.0]])


def test_a_record_needs_every_field():
    with pytest.raises(KeyError, match="per_wheel"):
        record(PARAMS, gain=1.0)
    with pytest.raises(KeyError, match="unknown"):
        record(PARAMS, gain=1.0, per_wheel=np.zeros(4), extra=2.0)
    with pytest.raises(KeyError):
        Block(LAYOUT, 1, initial={"c": 1.0})
