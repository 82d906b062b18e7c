"""Error bounds and thresholds of the HIL scenario (tests/hil/verify.py), in one place.

Units SI (m/s, rad, rad/s, N).  ``rms`` and ``max`` are bounds on the error of the estimates
that the daemon published as valid, against the simulator's truth at the same time, after the
settle time; ``MIN_VALID_SHARE`` of those cycles must be valid.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Bound:
    rms: float
    max: float
    unit: str


BOUNDS: dict[str, Bound] = {
    "vx": Bound(0.5, 1.5, "m/s"),
    "vy": Bound(0.3, 0.8, "m/s"),
    "beta": Bound(0.02, 0.06, "rad"),
    "yaw_rate": Bound(0.02, 0.06, "rad/s"),
    "roll": Bound(0.01, 0.03, "rad"),
    "grade": Bound(0.02, 0.05, "rad"),
    "bank": Bound(0.02, 0.05, "rad"),
    "fx": Bound(400.0, 1500.0, "N"),
    "fy": Bound(800.0, 2500.0, "N"),
}
"""Per estimate: error bounds (all four wheels together for fx and fy)."""

SETTLE_S = 1.0
"""s of the drive left out of every error (the observers start from the first frames)."""
SETTLE_ROAD_S = 3.0
"""s left out of the grade and bank errors (their observers converge more slowly)."""
MIN_VALID_SHARE = 0.95
"""Share of the compared cycles whose estimate must be flagged valid."""
MIN_RATE_SHARE = 0.9
"""Share of the cycles due at rate_hz that must show up on the bus in each checked window."""
RECONNECT_S = 6.0
"""s after `ip link set up` by which the outputs must be back (reopen backoff is at most 5 s)."""
