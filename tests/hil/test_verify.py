"""The HIL lane's judge (tests/hil/verify.py) on a recording it must pass and ones it must fail.

The recording is made natively, where the service keeps real time: the weave of the virtual-bus
test through the service (``run_demo``, simulated time) with its output frames written as a
candump log, merged with the input frames and shifted to a unix-like time base, as candump -l
would have recorded them on vcan0.
"""

import importlib.util
import sys
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from estimator.service.demo import run_demo
from estimator.service_config import load_service_config
from sim.run import simulate

HERE = Path(__file__).resolve().parent
T0 = 1_797_000_000.0          # s, where the recording starts (a unix time, as candump's)


def _load(name):
    spec = importlib.util.spec_from_file_location(f"hil_{name}", HERE / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    sys.path.insert(0, str(HERE))
    try:
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(HERE))
    return module


verify = _load("verify")


@lru_cache(maxsize=1)
def recording(tmp: str):
    """(drive frames, recorded frames, truth) of the weave through the real service."""
    tmp = Path(tmp)
    sim = simulate(str(HERE / "weave.yaml"), seed=verify.bounds.SEED)
    run_demo(load_service_config(), sim.frames, sim.truth, log_path=tmp / "out.log")
    lines = [f"({m.timestamp:.6f}) vcan0 {m.arbitration_id:03X}#{bytes(m.data).hex().upper()}"
             for m in sim.frames]
    lines += (tmp / "out.log").read_text().splitlines()
    (tmp / "drive.log").write_text("\n".join(lines[:len(sim.frames)]) + "\n")
    shifted = []
    for line in lines:
        stamp, rest = line.split(")", 1)
        shifted.append(f"({float(stamp[1:]) + T0:.6f}){rest}")
    (tmp / "rec.log").write_text("\n".join(sorted(shifted)) + "\n")
    return (verify.read_candump(tmp / "drive.log"), verify.read_candump(tmp / "rec.log"),
            sim.truth)


@pytest.fixture(scope="module")
def rec(tmp_path_factory):
    return recording(str(tmp_path_factory.mktemp("hil")))


def judge(rec, shift=0.0, realtime=True):
    drive, frames, truth = rec
    decoded, counts = verify.decode_outputs(frames, list(verify.CLASSIC_OUT))
    est = verify.estimates_table(decoded, fd=False)
    t0 = next(f.t for f in frames if f.can_id == drive[0].can_id and f.data == drive[0].data)
    t_end = t0 + drive[-1].t - drive[0].t
    during = (est["t"] >= t0) & (est["t"] <= t_end)
    t_sim = est["t"] - t0 + drive[0].t + shift
    verify.results.clear()
    verify.accuracy("test", {k: v[during] for k, v in est.items()}, truth, t_sim[during],
                    realtime)
    return counts, {name: ok for name, ok, _ in verify.results}


def test_a_real_time_recording_of_the_service_passes_every_check(rec):
    counts, checks = judge(rec)
    assert counts["frames"] > 0 and counts["checksum"] == 0 and counts["decode"] == 0
    assert counts["counter_jumps"] == 0
    assert len(checks) == len(verify.bounds.VALID_AFTER_SETTLE) + len(verify.bounds.RMS_BOUNDS)
    assert all(checks.values()), checks


def test_a_time_base_off_by_a_quarter_second_fails_the_yaw_rate_bound(rec):
    _, checks = judge(rec, shift=0.25)
    assert not checks["test: yaw_rate error of the valid estimates"]


def test_stale_cycles_fail_in_real_time_and_leave_the_accuracy_unjudged_in_the_vm(rec):
    drive, frames, truth = rec
    decoded, _ = verify.decode_outputs(frames, list(verify.CLASSIC_OUT))
    est = verify.estimates_table(decoded, fd=False)
    t0 = next(f.t for f in frames if f.can_id == drive[0].can_id and f.data == drive[0].data)
    t_sim = est["t"] - t0 + drive[0].t
    est["stale"][:] = True                      # every cycle with a stale input ...
    est["vy"][t_sim > 3.0] = np.nan             # ... and v_y invalid in the second half
    verify.results.clear()
    verify.accuracy("rt", est, truth, t_sim, realtime=True)
    assert not dict((n, ok) for n, ok, _ in verify.results)["rt: vy flagged valid in every "
                                                            "cycle after 1 s"]
    verify.results.clear()
    verify.accuracy("vm", est, truth, t_sim, realtime=False)
    assert verify.results == []                 # printed as figures, nothing judged
