"""The estimate recorder's one-call read of the facade's output and validity blocks gives the
rows the element-by-element read gives (same floats, same 0/1 flags), for any vehicle index."""

from __future__ import annotations

import numpy as np
from canbus_frames import estimator

from estimator.service.estimates import COLUMNS, EstimateRecorder


def test_block_read_equals_element_read():
    est = estimator(3)
    rng = np.random.default_rng(1)
    est.outputs.rows[:] = rng.normal(size=est.outputs.rows.shape) * 1e3
    est.valid.rows[:] = rng.random(est.valid.rows.shape) > 0.5
    for i in range(3):
        fast, slow = EstimateRecorder(est, i), EstimateRecorder(est, i)
        assert fast._out_col is not None
        slow._out_col = None                    # the element-by-element path
        fast(0.25)
        slow(0.25)
        assert len(fast.rows[0]) == len(COLUMNS)
        assert [(type(v), v) for v in fast.rows[0]] == [(type(v), v) for v in slow.rows[0]]
