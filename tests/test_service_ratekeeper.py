"""The rate keeper: absolute deadlines (no drift), late and missed cycles, lateness statistics."""

import time

import pytest

from estimator.service.ratekeeper import RateKeeper


class ScriptedClock:
    """A clock the test sets by hand (time that the test, not the machine, decides)."""

    def __init__(self, t=0.0):
        self.t = t

    def __call__(self):
        return self.t


def test_deadlines_are_absolute_so_late_cycles_do_not_shift_the_grid():
    clock = ScriptedClock(10.0)
    rk = RateKeeper(100.0, clock=clock)
    assert rk.deadline == pytest.approx(10.01)
    for k in range(1, 1001):
        clock.t = 10.0 + k * 0.01 + (0.004 if k % 7 == 0 else 0.0001)  # jittery wake-ups
        rk.start_cycle()
        clock.t += 0.001
        rk.end_cycle()
    # deadline 1001 is t0 + 1001 periods, computed, not accumulated
    assert rk.deadline == 10.0 + 0.01 + 1000 * 0.01
    assert rk.cycles == 1000 and rk.missed == 0 and rk.overruns == 0
    assert rk.late == 0  # 4 ms late at 100 Hz is under half a period
    assert rk.max_lateness == pytest.approx(0.004)
    assert rk.percentile(50) == pytest.approx(0.0001)


def test_a_stall_skips_the_deadlines_it_missed_and_counts_them():
    clock = ScriptedClock(0.0)
    rk = RateKeeper(1000.0, clock=clock)
    clock.t = 0.001
    rk.start_cycle()
    clock.t = 0.0056            # the work of this cycle stalls 4.6 ms: overrun
    rk.end_cycle()
    assert rk.overruns == 1
    rk.start_cycle()            # due at 0.002; deadlines 0.002..0.005 have passed
    assert rk.missed == 3
    assert rk.last_lateness == pytest.approx(0.0006)  # now runs as the 0.005 cycle
    clock.t = 0.0057
    rk.end_cycle()
    assert rk.deadline == pytest.approx(0.006)
    assert rk.missed_fraction == pytest.approx(3 / 5)


def test_late_but_not_missed():
    clock = ScriptedClock(0.0)
    rk = RateKeeper(100.0, clock=clock)
    clock.t = 0.0175            # 7.5 ms late: more than half a period, less than one
    rk.start_cycle()
    rk.end_cycle()
    assert (rk.late, rk.missed, rk.overruns) == (1, 0, 0)


def test_ring_buffer_keeps_the_latest_samples():
    clock = ScriptedClock(0.0)
    rk = RateKeeper(100.0, clock=clock, history=4)
    for k in range(1, 11):
        clock.t = k * 0.01 + k * 1e-4
        rk.start_cycle()
        rk.end_cycle()
    assert rk.samples == 4
    assert rk.percentile(0) == pytest.approx(7e-4)
    assert rk.percentile(100) == pytest.approx(1e-3)


def test_on_the_real_monotonic_clock_the_loop_does_not_drift():
    rk = RateKeeper(200.0)
    start = rk.t0 - rk.period
    for _ in range(40):
        remaining = rk.remaining()
        if remaining > 0:
            time.sleep(remaining)
        rk.start_cycle()
        rk.end_cycle()
    # the next deadline is on the grid: 1 + cycles + missed periods after the start, however
    # late the machine woke us (missed is 0 on an idle machine; a busy one may skip some)
    assert rk.cycles == 40
    assert rk.deadline == pytest.approx(start + (41 + rk.missed) * rk.period, abs=1e-9)


def test_rate_must_be_positive():
    with pytest.raises(ValueError):
        RateKeeper(0.0)
