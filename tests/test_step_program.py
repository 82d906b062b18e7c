"""The compiled step (estimator.step_program) against the bound calls it replaces: bit for bit
over whole manoeuvres, on the batch axis, through non-finite inputs and restarts; how calls
that cannot be compiled are kept; the generated source shared across batch sizes."""

import dataclasses

import numpy as np
import pytest

from estimator import jit, step_program
from estimator.facade import INPUTS, Estimator
from estimator.observer_config import load_observer_config
from estimator.vehicle_config import load_vehicle
from sim.maneuver import load_maneuver
from sim.run import simulate_batch

VEHICLE = load_vehicle()
SEEDS = (0, 1, 2)

pytestmark = pytest.mark.skipif(not step_program.enabled(),
                                reason="the step program needs numba's JIT")


def arrays_of(obj, depth: int = 3, seen: set | None = None) -> dict[str, np.ndarray]:
    """Every numpy array reachable through attributes of ``obj`` (the variant's whole state)."""
    seen = set() if seen is None else seen
    out = {}
    if depth < 0 or id(obj) in seen or not hasattr(obj, "__dict__"):
        return out
    seen.add(id(obj))
    for name, value in vars(obj).items():
        if isinstance(value, np.ndarray):
            out[name] = value
        elif not isinstance(value, (int, float, str, bool, tuple, list, dict)):
            for sub, arr in arrays_of(value, depth - 1, seen).items():
                out[f"{name}.{sub}"] = arr
    return out


def run(monkeypatch, mode: str, sensors: dict, compiled: bool, load_dependent: bool = False):
    monkeypatch.setenv(step_program.ENV, "1" if compiled else "0")
    config = load_observer_config(vehicle=VEHICLE, mode=mode)
    if load_dependent:
        base = config.mode_gains.base if mode == "fused" else config.mode_gains
        lateral = dataclasses.replace(base.lateral_force, load_dependent=True)
        base = dataclasses.replace(base, lateral_force=lateral)
        gains = (dataclasses.replace(config.mode_gains, base=base) if mode == "fused"
                 else base)
        config = dataclasses.replace(config, gains={**config.gains, mode: gains})
    n, samples = sensors["ax"].shape[:2]
    est = Estimator(VEHICLE, config, n)
    out = np.empty((samples,) + est.outputs.rows.shape)
    valid = np.empty((samples,) + est.valid.rows.shape, dtype=bool)
    for k in range(samples):
        for name, _ in INPUTS:
            getattr(est.inputs, name)[...] = sensors[name][:, k]
        est.step()
        out[k], valid[k] = est.outputs.rows, est.valid.rows
    return est, out, valid


@pytest.fixture(scope="module")
def slalom():
    man = dataclasses.replace(load_maneuver("paper_slalom"), duration=6.0)
    sensors = simulate_batch(man, SEEDS).sensors
    # one vehicle loses its wheel speeds for 0.2 s (the facade holds them) and one gets a NaN
    # in its state's inputs (the facade restarts that vehicle): the rare paths too
    sensors = {k: np.array(v) for k, v in sensors.items()}
    sensors["wheel_speed"][1, 200:220] = np.nan
    sensors["yaw_rate"][2, 300] = np.inf
    sensors["wheel_speed"][0, 400:402] = 1e300     # finite, and overflows the state
    return sensors


@pytest.mark.parametrize(("mode", "load_dependent"), [
    ("fused", False), ("fused", True), ("paper", False), ("paper", True), ("ekf", False),
    ("wheel", False)])
def test_the_compiled_step_is_the_bound_calls_bit_for_bit(monkeypatch, slalom, mode,
                                                          load_dependent):
    est_c, out_c, valid_c = run(monkeypatch, mode, slalom, True, load_dependent)
    est_b, out_b, valid_b = run(monkeypatch, mode, slalom, False, load_dependent)
    assert est_c._program is not None and est_b._program is None
    assert len(est_c.variant.primed_calls()) > (15 if mode in ("fused", "paper") else 0)
    assert np.isfinite(out_c).mean() > 0.99 and valid_c.mean() > 0.5   # it ran for real
    assert est_c.resets == est_b.resets >= (0 if mode == "wheel" else 1)  # wheel bounds it
    np.testing.assert_array_equal(out_c, out_b)
    np.testing.assert_array_equal(valid_c, valid_b)
    state_c, state_b = arrays_of(est_c.variant), arrays_of(est_b.variant)
    assert state_c.keys() == state_b.keys() and len(state_c) > 20
    for name in state_c:
        np.testing.assert_array_equal(state_c[name], state_b[name], err_msg=name)


@jit.kernel
def _add(dst, src, gain):
    for k in range(dst.shape[-1]):
        dst[k] += gain * src[k]


def test_a_call_it_cannot_compile_means_no_program():
    """A plain Python call, or a kernel with an argument that has no address layout (a strided
    view), cannot be compiled: compile_program gives None (the caller makes the calls one by
    one); without them the same calls are one program with the bound calls' results."""
    a, b, c = np.zeros(3), np.arange(3.0), np.zeros((3, 3))
    strided = c[:, 0]                      # neither it nor its transpose is contiguous
    calls = (jit.bind(_add, a, b, 1.0), jit.bind(np.copyto, c[0], a),
             jit.bind(_add, a, b, 0.5), jit.bind(_add, c[1], a, 1.0))
    assert step_program.compile_program(calls + (lambda: None,)) is None
    assert step_program.compile_program(calls + (jit.bind(_add, strided, b, 1.0),)) is None
    program = step_program.compile_program(calls)
    assert program() == -1
    np.testing.assert_array_equal(a, [0.0, 1.5, 3.0])
    np.testing.assert_array_equal(c[0], [0.0, 1.0, 2.0])
    np.testing.assert_array_equal(c[1], [0.0, 1.5, 3.0])
    for call in calls:                     # the bound calls, once more: the same again
        call()
    np.testing.assert_array_equal(a, [0.0, 3.0, 6.0])
    np.testing.assert_array_equal(c[0], [0.0, 2.5, 5.0])
    np.testing.assert_array_equal(c[1], [0.0, 4.5, 9.0])


def test_one_source_for_every_batch_size_and_off_by_the_environment(monkeypatch):
    """The generated source does not depend on n (sizes are data), so numba caches one
    compiled program for a daemon's batch of one and a bench's ten thousand; with
    ESTIMATOR_STEP_PROGRAM=0 the step is the bound calls."""
    config = load_observer_config(vehicle=VEHICLE, mode="fused")
    sources = {n: Estimator(VEHICLE, config, n)._program.source for n in (1, 7)}
    assert sources[1] == sources[7]
    assert "def program(addresses, sizes, floats, flags, ints):" in sources[1]
    assert "def cycles(addresses, sizes, floats, flags, ints, rows," in sources[1]
    monkeypatch.setenv(step_program.ENV, "0")
    assert not step_program.enabled()
    est = Estimator(VEHICLE, config, 1)
    assert est._program is None and len(est.variant.primed_calls()) > 30


@jit.kernel
def _positive(x) -> bool:
    return x[0] > 0.0


def test_a_guard_that_fails_stops_the_program_and_says_where():
    """compile_program: a guard call returning False ends the program there (the calls after
    it are not made) and the program returns its position; -1 when every guard passed."""
    a, b = np.zeros(1), np.ones(1)
    calls = (jit.bind(_add, a, b, 1.0), jit.bind(_positive, a), jit.bind(_add, a, b, -2.0),
             jit.bind(_positive, a), jit.bind(_add, a, b, 10.0))
    program = step_program.compile_program(calls, guards=frozenset({1, 3}))
    assert program() == 3 and a[0] == -1.0         # +1, passes, -2, fails: the +10 not made
    assert program() == 1 and a[0] == -1.0 + 1.0   # 0 is not > 0
    a[0] = 5.0
    assert program() == -1 and a[0] == 5.0 + 1.0 - 2.0 + 10.0
    assert step_program.compile_program(calls + (lambda: None,)) is None


@pytest.mark.parametrize("mode", ["fused", "paper", "ekf", "wheel"])
def test_the_cycles_loop_is_the_step_loop(slalom, mode):
    """Estimator.run_cycles (the facade program's loop over a replay's cycles) against
    est.step() per cycle: the same outputs and flags bit for bit, through a NaN input (the loop
    stops at the check, inputs not all finite), an overflow (at the check too, outputs not
    finite: the vehicle restarts) and a chunk that fills every 97 rows."""
    config = load_observer_config(vehicle=VEHICLE, mode=mode)
    ref, fast = Estimator(VEHICLE, config, 1), Estimator(VEHICLE, config, 1)
    samples = slalom["ax"].shape[1]
    rows = np.empty((samples,) + ref.inputs.rows.shape)
    for k in range(samples):
        for name, _ in INPUTS:
            getattr(ref.inputs, name)[...] = slalom[name][1, k]      # NaN at 200-219
        rows[k] = ref.inputs.rows
    rows[400:402, :4] = 1e300                                        # the wheel speeds
    stamps = np.arange(samples) * 0.01
    want = np.empty((samples,) + ref.outputs.rows.shape[:1])
    want_valid = np.empty((samples,) + ref.valid.rows.shape[:1], dtype=bool)
    for k in range(samples):
        ref.inputs.rows[:] = rows[k]
        ref.step()
        want[k], want_valid[k] = ref.outputs.rows[:, 0], ref.valid.rows[:, 0]
    got = np.full_like(want, np.nan)
    got_valid = np.zeros_like(want_valid)
    t_out = np.zeros(97)
    values, flags = np.zeros((97, want.shape[1])), np.zeros((97, want_valid.shape[1]), bool)
    progress = np.zeros(4, np.int64)
    k, row, stops, runs = 0, 0, set(), 0
    while k < samples:
        if not fast.primed:                                           # the first step
            fast.inputs.rows[:] = rows[k]
            fast.step()
            got[k], got_valid[k] = fast.outputs.rows[:, 0], fast.valid.rows[:, 0]
            k += 1
            continue
        progress[:] = (k, -1, row, 1)
        assert fast.run_cycles(rows, stamps, k, samples, t_out, values, flags, progress)
        runs += 1
        reached, stopped, end = (int(x) for x in progress[:3])
        done = np.rint(t_out[row:end] / 0.01).astype(int)
        np.testing.assert_array_equal(done, np.arange(k, reached))
        got[k:reached], got_valid[k:reached] = values[row:end], flags[row:end]
        row = 0 if end == len(t_out) else end
        k = reached
        if stopped >= 0:
            stops.add((bool(fast._ok[0]), bool(fast._ok[1])))
            fast.finish_stopped(stopped)
            got[k], got_valid[k] = fast.outputs.rows[:, 0], fast.valid.rows[:, 0]
            k += 1
    assert (False, True) in stops and runs > samples // 97
    assert ((True, False) in stops) == (fast.resets == ref.resets >= 1) == (mode != "wheel")
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(got_valid, want_valid)
