"""Error bounds of the service end to end, and thresholds of the HIL scenario, in one place.

The RMS bounds are those of the service's virtual-bus end-to-end test,
``tests/test_service_loop.py::test_end_to_end_over_a_virtual_bus_matches_the_truth_and_the_estimator``,
which reads them from here, and of the HIL lane's judge (tests/hil/verify.py): RMS after the
first second (SETTLE_S) on the same weave (tests/hil/weave.yaml, seed 3).  Both use this module,
so they cannot drift apart (they had: the loop test's bounds were tightened in 550ef31 and this
copy kept the older ones).

Units SI (m/s, rad, rad/s).
"""

from __future__ import annotations

RMS_BOUNDS: dict[str, float] = {
    "yaw_rate": 0.02,     # rad/s
    "roll": 0.002,        # rad
    "vy": 0.35,           # m/s
    "vx": 1.0,            # m/s
}
"""RMS error bound of each judged estimate against the truth, after SETTLE_S.

About three times the RMS errors measured with the shipped config (paper mode, 2026-12-14) on
the deterministic weave: yaw rate 0.0050 rad/s, roll 0.00065 rad, v_y 0.10 m/s, v_x 0.31 m/s.
They catch a broken chain (units, signs, wheel order, time base, a lost step) and gross
regressions, not the observers' tuning (docs/estimator.md)."""

REPORTED = ("beta", "fx", "fy", "grade", "bank")
"""Estimates whose errors are printed but not judged (the virtual-bus test bounds none)."""

SEED = 3
"""Simulator seed of the weave (as the virtual-bus test)."""

SETTLE_S = 1.0
"""s of the drive left out of every error (the virtual-bus test's ``skip``)."""

VALID_AFTER_SETTLE = ("vx", "vy", "yaw_rate", "roll", "fx", "fy")
"""Estimates that must be flagged valid in every cycle after SETTLE_S when the daemon runs in
real time (as the virtual-bus test); not required in the VM (see MAX_STALE_SHARE_VM)."""

MIN_RATE_SHARE = 0.9
"""Real time: share of the cycles due at rate_hz that must show up in each checked window."""

RECONNECT_S = 6.0
"""s after `ip link set up` by which the outputs must be back (reopen backoff is at most 5 s)."""

# Under QEMU's TCG the daemon's Python runs 15-40x slower than natively (measured: a bare
# Python loop iteration 1.0-2.6 us in the guest against 64 ns on the host, python-can's
# socketcan recv ~220 us per frame), which leaves it short of CPU for 100 Hz with 1000 input
# frames/s on a busy 2-core host: frames reached the decoder 30-180 ms late (median) and went
# stale.  In the VM the lane always judges what a slow machine cannot change (kernel behaviour,
# decoding, recovery, rates that show it goes on) and judges the accuracy only when the
# daemon's inputs were fresh (MAX_STALE_SHARE_VM); HIL_REALTIME=1 (the default off the VM,
# e.g. on a gateway) always judges it, with the strict rates.

MIN_RATE_SHARE_VM = 0.5
"""VM: share of the cycles due that must show up in each checked window ("it goes on")."""

MAX_GAP_VM_S = 0.5
"""VM: longest gap in the outputs allowed around an error frame, s."""

MAX_STALE_SHARE_VM = 0.05
"""VM: the accuracy is judged (with the bounds above) only when at most this share of the
drive's cycles after SETTLE_S had a stale input, i.e. when the daemon kept up as in the
virtual-bus test; otherwise its figures are printed with the stale share, not judged."""
