"""Accuracy regression guard: the benchmark's quick subset (``estimator bench accuracy --quick``:
short runs of six manoeuvres, seed 0, through the simulator's CAN frames, the real CAN edge and
the service's frame-time loop) must not get worse for any variant.

LIMITS are the RMS errors measured on 2026-12-14 (``estimator bench accuracy --quick --json``)
times 1.25 (1.5 for ``paper``, whose figures are kept as measured: it is the reference, good or
bad) plus a small floor per signal; units as the benchmark (m/s, N, deg, deg/s).
``fused`` re-measured at 23:30 UTC after additions 8-10 (pitch compensation, grade boost and
rollback) and the third grade pole.  ``paper_sudden_steer`` (9 s: through its friction limit)
added on 2026-12-15 with additions 12 and 13 and the Dugoff bound of addition 0 (without them
``fused`` read v_y 0.369, beta 1.0, F_y 473, bank 1.98 there: over these limits).  Every
``fused`` row re-measured after addition 14 (bank rate from the roll gyro, k_bank 2 -> 0.5).
A change that makes an estimate better passes; re-measure and lower the limits when it does.
"""

import pytest

from estimator.bench.accuracy import QUICK, SIGNALS, evaluate
from estimator.config import load_service_config
from estimator.variants import VARIANTS

SIGNAL_ORDER = ("vx", "vy", "beta", "yaw_rate", "roll", "fx", "fy", "grade", "bank")
LIMITS = {
    'paper_slalom': {
        'paper': (1.06, 1.1, 3.28, 1.16, 0.155, 74.3, 4.11e+03, 2.72, 2.64),
        'ekf': (0.0472, 0.128, 0.358, 0.25, 0.371, 44.3, 280, 1.25, 1.39),
        'wheel': (0.0523, 0.274, 0.78, 0.251, 0.393, 62.7, 312, 0.498, 1.68),
        'fused': (0.0239, 0.103, 0.297, 0.15, 0.121, 25.8, 249, 0.252, 0.351),
    },
    'paper_sudden_steer': {
        'paper': (1.88, 1.21, 2.98, 1.75, 0.216, 75.9, 6.85e+03, 3.75, 3.33),
        'ekf': (0.0921, 0.239, 0.676, 0.211, 0.501, 85.7, 1.48e+03, 1.26, 1.66),
        'wheel': (0.205, 0.851, 2.36, 0.213, 0.494, 59.3, 1.43e+03, 2.34, 2.61),
        'fused': (0.063, 0.0941, 0.252, 0.164, 0.18, 56.7, 197, 1.27, 0.139),
    },
    'banked_turn': {
        'paper': (0.376, 1.57, 5.72, 2.21, 0.386, 73.1, 4.03e+03, 0.303, 5.89),
        'ekf': (0.018, 0.0602, 0.2, 0.158, 0.938, 42.2, 170, 0.0436, 3.1),
        'wheel': (0.0216, 0.303, 1.07, 0.16, 0.866, 62.5, 171, 0.385, 2.11),
        'fused': (0.01, 0.01, 0.02, 0.122, 0.313, 27.2, 139, 0.039, 0.198),
    },
    'ice_acceleration': {
        'paper': (0.552, 0.0384, 0.202, 0.14, 0.0142, 84.4, 15.2, 0.577, 0.0232),
        'ekf': (0.414, 0.0105, 0.0237, 0.153, 0.0171, 62.2, 42.4, 0.454, 0.0588),
        'wheel': (0.0592, 0.0129, 0.0446, 0.156, 0.0174, 82.7, 37.8, 0.375, 0.0738),
        'fused': (0.0641, 0.01, 0.02, 0.132, 0.01, 51.5, 15.9, 0.0593, 0.02),
    },
    'braking_downhill': {
        'paper': (18.9, 0.0644, 0.157, 0.182, 0.0142, 3.93e+03, 20.3, 36.4, 0.0254),
        'ekf': (0.621, 0.0112, 0.0345, 0.153, 0.0179, 3.25e+03, 42.2, 0.058, 0.0812),
        'wheel': (1.69, 0.0138, 0.115, 0.156, 0.0174, 3.39e+03, 37.8, 1.6, 0.0821),
        'fused': (0.0366, 0.01, 0.0272, 0.147, 0.01, 972, 27, 0.087, 0.0305),
    },
    'standstill_banked': {
        'paper': (0.193, 0.0464, 6.96, 2.39, 0.0131, 606, 9.33e+03, 0.783, 1.15),
        'ekf': (0.0106, 0.0106, 0.0875, 0.151, 0.0225, 138, 57, 0.179, 0.123),
        'wheel': (0.01, 0.0114, 0.176, 0.157, 0.0216, 518, 47.2, 0.0843, 0.223),
        'fused': (0.01, 0.01, 0.02, 0.128, 0.01, 26.9, 28.7, 0.189, 0.0543),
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
