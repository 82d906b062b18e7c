"""Accuracy regression guard: the benchmark's quick subset (``estimator bench accuracy --quick``:
short runs of six manoeuvres, seed 0, through the simulator's CAN frames, the real CAN edge and
the service's frame-time loop) must not get worse for any variant.

LIMITS are the RMS errors measured on 2026-12-15 at 01:55 UTC (``estimator bench accuracy --quick
--json``) times 1.25 (1.5 for ``paper``, whose figures are kept as measured: it is the reference,
good or bad) plus a small floor per signal; units as the benchmark (m/s, N, deg, deg/s).  All
rows were re-measured then because the simulator's gyros gained the turn-on-a-grade term
(sim/sensors.py), which every variant reads through its roll-rate input; ``paper_sudden_steer``
(9 s: through its friction limit) joined the set with ``fused``'s additions 12-14 (without them
``fused`` read v_y 0.369, beta 1.0, F_y 473, bank 1.98 there).  A change that makes an
estimate better passes; re-measure and lower the limits when it does.
"""

import pytest

from estimator.bench.accuracy import QUICK, SIGNALS, evaluate
from estimator.service_config import load_service_config
from estimator.variants import VARIANTS

SIGNAL_ORDER = ("vx", "vy", "beta", "yaw_rate", "roll", "fx", "fy", "grade", "bank")
LIMITS = {
    'paper_slalom': {
        'paper': (1.05, 1.09, 3.28, 1.14, 0.127, 64.3, 4.12e+03, 2.7, 2.61),
        'ekf': (0.0372, 0.118, 0.337, 0.229, 0.335, 34.3, 270, 1.23, 1.36),
        'wheel': (0.0423, 0.269, 0.773, 0.231, 0.35, 52.7, 302, 0.479, 1.65),
        'fused': (0.0195, 0.103, 0.297, 0.149, 0.106, 25.8, 249, 0.162, 0.352),
    },
    'paper_sudden_steer': {
        'paper': (1.87, 1.25, 3.09, 1.92, 0.315, 75.9, 6.94e+03, 3.75, 3.36),
        'ekf': (0.0922, 0.217, 0.613, 0.206, 0.733, 86.2, 1.48e+03, 1.25, 1.66),
        'wheel': (0.205, 0.838, 2.32, 0.208, 0.76, 59.3, 1.43e+03, 2.3, 2.88),
        'fused': (0.0266, 0.0762, 0.211, 0.143, 0.263, 56.6, 177, 0.579, 0.53),
    },
    'banked_turn': {
        'paper': (0.369, 1.57, 5.72, 2.18, 0.376, 63.1, 4.03e+03, 0.283, 5.86),
        'ekf': (0.01, 0.0504, 0.181, 0.139, 0.928, 32.2, 160, 0.0237, 3.06),
        'wheel': (0.0116, 0.294, 1.06, 0.141, 0.856, 52.5, 161, 0.367, 2.07),
        'fused': (0.0101, 0.01, 0.02, 0.125, 0.313, 27.2, 139, 0.0395, 0.176),
    },
    'ice_acceleration': {
        'paper': (0.542, 0.0284, 0.182, 0.12, 0.01, 74.9, 5.11, 0.557, 0.02),
        'ekf': (0.344, 0.01, 0.02, 0.133, 0.01, 52.4, 32.4, 0.339, 0.0387),
        'wheel': (0.0398, 0.01, 0.0246, 0.136, 0.01, 73.6, 27.8, 0.385, 0.0537),
        'fused': (0.0859, 0.01, 0.02, 0.132, 0.01, 51.5, 16, 0.09, 0.02),
    },
    'braking_downhill': {
        'paper': (19.1, 0.0546, 0.137, 0.161, 0.01, 3.97e+03, 10.3, 36.5, 0.02),
        'ekf': (0.621, 0.01, 0.02, 0.133, 0.01, 1.72e+03, 32.1, 0.0541, 0.0612),
        'wheel': (1.67, 0.01, 0.0959, 0.136, 0.01, 3.41e+03, 27.8, 1.57, 0.0621),
        'fused': (0.0378, 0.01, 0.0202, 0.147, 0.01, 972, 27, 0.109, 0.0261),
    },
    'standstill_banked': {
        'paper': (0.182, 0.0364, 6.94, 2.37, 0.01, 596, 9.32e+03, 0.763, 1.13),
        'ekf': (0.01, 0.01, 0.0675, 0.131, 0.0125, 129, 46.9, 0.159, 0.103),
        'wheel': (0.01, 0.01, 0.156, 0.137, 0.0116, 508, 37.2, 0.0643, 0.203),
        'fused': (0.01, 0.01, 0.02, 0.128, 0.01, 26.9, 28.7, 0.0355, 0.0543),
    },
}
"""manoeuvre -> variant -> RMS limits in SIGNAL_ORDER."""


@pytest.fixture(scope="module")
def results():
    service = load_service_config()
    return {man: evaluate(man, tuple(VARIANTS), service, 0, seconds)[0]
            for man, seconds in QUICK.items()}


def test_limits_cover_every_quick_case_variant_and_signal():
    assert set(SIGNAL_ORDER) == set(SIGNALS)
    assert set(LIMITS) == set(QUICK)
    for by_variant in LIMITS.values():
        assert set(by_variant) == set(VARIANTS)


@pytest.mark.parametrize("maneuver", tuple(QUICK))
def test_no_variant_gets_worse(results, maneuver):
    worse = []
    for variant, limits in LIMITS[maneuver].items():
        for signal, limit in zip(SIGNAL_ORDER, limits, strict=True):
            rms = results[maneuver][variant][signal]["rms"]
            if not rms <= limit:
                worse.append(f"{variant} {signal}: rms {rms:.4g} > limit {limit:.4g}")
    assert not worse, f"{maneuver}: " + "; ".join(worse)
