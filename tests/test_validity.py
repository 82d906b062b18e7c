"""Validity that means "trustworthy now" (estimator.validity, observers.convergence): after a
start and after every input's dropout, at the first valid sample, every output with an
accuracy target (docs/accuracy.md, issue 5: v_x 0.15 m/s, v_y 0.1 m/s, beta 0.5 deg, roll
0.2 deg, grade and bank 0.5 deg) is within it.  On the simulator's sensors (seeds 0 and 1,
the facade's batch axis: vehicle 0 undisturbed, vehicle 1 + j with input j stale for 1 s)."""

import dataclasses
import math

import numpy as np
import pytest

from estimator.facade import DEPENDS, INPUTS, Estimator
from estimator.observer_config import load_observer_config
from estimator.vehicle_config import load_vehicle
from sim.maneuver import Sine, load_maneuver
from sim.run import simulate

VEHICLE = load_vehicle()
CONFIG = load_observer_config(vehicle=VEHICLE)
NAMES = tuple(name for name, _ in INPUTS)
TARGETS = {"vx": 0.15, "vy": 0.1, "beta": math.radians(0.5), "roll": math.radians(0.2),
           "grade": math.radians(0.5), "bank": math.radians(0.5)}
DROP = (3.0, 4.0)


def _weave():
    """The fault matrix's drive (estimator.bench.fault_context): 20 m/s, 40 deg sine steer."""
    return dataclasses.replace(load_maneuver("coast_down"), name="weave", duration=8.0,
                               initial_speed=20.0,
                               steering_wheel=Sine(math.radians(40.0), 1.0, 1.0, 7.0))


MANOEUVRES = {"weave": _weave,
              "paper_slalom": lambda: dataclasses.replace(load_maneuver("paper_slalom"),
                                                          duration=8.0)}


def _drive(man, seed):
    res = simulate(man, seed=seed, frames=False)
    n = 1 + len(NAMES)
    est = Estimator(VEHICLE, CONFIG, n)
    t = res.truth["t"]
    err = {k: np.zeros((len(t), n)) for k in TARGETS}
    valid = {k: np.zeros((len(t), n), dtype=bool) for k in TARGETS}
    for k, tk in enumerate(t):
        for name in NAMES:
            getattr(est.inputs, name)[:] = res.sensors[name][k]
        if DROP[0] <= tk < DROP[1]:
            for j, name in enumerate(NAMES):
                getattr(est.inputs, name)[1 + j] = np.nan
        est.step()
        for o in TARGETS:
            err[o][k] = getattr(est.outputs, o) - res.truth[o][k]
            valid[o][k] = getattr(est.valid, o)
    return t, err, valid


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("maneuver", tuple(MANOEUVRES))
def test_first_valid_sample_after_every_recovery_is_within_its_target(maneuver, seed):
    t, err, valid = _drive(MANOEUVRES[maneuver](), seed)
    misses, checked = [], 0
    for j, case in enumerate(("start",) + NAMES):
        after = 0.0 if j == 0 else DROP[1]
        for o, target in TARGETS.items():
            if j and NAMES[j - 1] in DEPENDS[o]:
                assert not valid[o][(t >= DROP[0]) & (t < DROP[1]), j].any(), (case, o)
            idx = np.nonzero(valid[o][:, j] & (t >= after))[0]
            if len(idx) == 0:
                continue                         # never valid again in the run: not wrong
            checked += 1
            e = err[o][idx[0], j]
            if not abs(e) <= target:
                misses.append(f"{case}: {o} {e:+.4f} at {t[idx[0]] - after:.2f} s")
    assert not misses, misses
    assert checked >= 30                         # most outputs come back within the run


def test_an_input_back_is_not_trusted_at_once():
    """The issue's case: v_y was flagged valid one cycle after a stale steering angle came
    back, 0.47 m/s off.  Now v_y waits for its lateral loop (and roll) to settle."""
    t, err, valid = _drive(MANOEUVRES["paper_slalom"](), 0)
    j = 1 + NAMES.index("steering_wheel_angle")
    back = t >= DROP[1]
    assert abs(err["vy"][back, j][0]) > 0.3          # the held steering's error, at the return
    assert not valid["vy"][back, j][:40].any()       # 0.4 s at least (roll's rate 5.7 1/s)
