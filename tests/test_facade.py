"""The estimator facade: buffers, sanitising of bad inputs, validity flags, batch behaviour."""

import dataclasses

import numpy as np
import pytest

from estimator.facade import INPUTS, OUTPUTS, Estimator
from estimator.observer_config import load_observer_config
from estimator.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
# the facade over the paper chain, without the warm-up so that flags are judged from the first step
CONFIG = dataclasses.replace(load_observer_config(vehicle=VEHICLE, mode="paper"), warmup=0.0)


def _cruise(est: Estimator, speed: float = 20.0) -> None:
    """Steady straight driving on a flat road: wheels free rolling, torque balancing drag."""
    drag = VEHICLE.drag_coefficient * speed**2
    est.inputs.wheel_speed[:] = speed / VEHICLE.effective_radius
    est.inputs.motor_torque[:] = drag / 4 * VEHICLE.effective_radius
    est.inputs.brake_pressure[:] = 0.0
    est.inputs.ax[:] = 0.0      # specific force: tires push drag/m forward, drag pulls back
    est.inputs.ay[:] = 0.0
    est.inputs.yaw_rate[:] = 0.0
    est.inputs.roll_rate[:] = 0.0
    est.inputs.steering_wheel_angle[:] = 0.0


def test_buffers_have_documented_shapes_and_cannot_be_rebound():
    est = Estimator(VEHICLE, CONFIG, n=3)
    for name, width in INPUTS:
        assert getattr(est.inputs, name).shape == ((3,) if width == 1 else (3, 4))
        assert getattr(est.input_fresh, name).shape == (3,)
    for name, width in OUTPUTS:
        assert getattr(est.outputs, name).shape == ((3,) if width == 1 else (3, 4))
        assert getattr(est.valid, name).dtype == bool
    with pytest.raises(AttributeError):
        est.inputs.ax = np.zeros(3)


def test_steady_cruise_holds_speed_and_reads_valid():
    est = Estimator(VEHICLE, CONFIG, n=1)
    _cruise(est)
    for _ in range(300):
        est.step()
    assert est.outputs.vx[0] == pytest.approx(20.0, abs=0.05)
    assert abs(est.outputs.vy[0]) < 1e-6
    assert all(getattr(est.valid, name)[0] for name, _ in OUTPUTS)


def _turning(est: Estimator, rng=None) -> None:
    """Inputs of a moderate left turn (not exactly consistent; enough to excite every path)."""
    _cruise(est, 15.0)
    est.inputs.steering_wheel_angle[:] = np.radians(45)
    est.inputs.yaw_rate[:] = 0.26
    est.inputs.ay[:] = 4.0
    est.inputs.motor_torque[:] = 30.0
    if rng is not None:
        est.inputs.wheel_speed[:] += rng.normal(0, 0.05, est.inputs.wheel_speed.shape)
        est.inputs.ay[:] += rng.normal(0, 0.1, est.inputs.ay.shape)


def test_nan_input_is_flagged_held_and_the_estimate_recovers():
    ref, est = Estimator(VEHICLE, CONFIG, 1), Estimator(VEHICLE, CONFIG, 1)
    for e in (ref, est):
        _turning(e)
    for k in range(400):
        for e in (ref, est):
            e.step()
        if k == 199:                                   # 1 s of NaN yaw rate, inf a_x
            est.inputs.yaw_rate[0] = np.nan
            est.inputs.ax[0] = np.inf
        if 200 <= k < 300:
            assert not est.input_fresh.yaw_rate[0] and not est.input_fresh.ax[0]
            assert est.input_fresh.wheel_speed[0] and est.input_fresh.roll_rate[0]
            assert not est.valid.vx[0] and not est.valid.beta[0] and not est.valid.fy[0]
            assert est.valid.fx[0] and est.valid.roll[0]   # they do not read r or a_x
            assert np.all(np.isfinite(est.outputs.block))
        if k == 299:
            est.inputs.yaw_rate[0] = 0.26
            est.inputs.ax[0] = 0.0
    assert all(getattr(est.valid, name)[0] for name, _ in OUTPUTS)
    # the held values equal the true constant inputs here, so the state never left
    np.testing.assert_allclose(est.outputs.block, ref.outputs.block, rtol=1e-12, atol=1e-12)
    assert est.stale_count[0, [n for n, _ in INPUTS].index("yaw_rate")] == 100


def test_state_recovers_after_held_inputs_went_wrong():
    """A NaN wheel speed held while the car brakes: the wheel-force estimate is wrong during
    the outage and returns to the reference within 0.5 s of fresh data."""
    ref, est = Estimator(VEHICLE, CONFIG, 1), Estimator(VEHICLE, CONFIG, 1)
    for e in (ref, est):
        _cruise(e)
    for k in range(500):
        for e in (ref, est):
            e.inputs.motor_torque[:] = -200.0 if 100 <= k < 220 else 30.0
            e.inputs.wheel_speed[:] -= 0.3 if 100 <= k < 220 else 0.0     # -30 rad/s^2
        if 120 <= k < 200:
            est.inputs.wheel_speed[0] = np.nan
        elif k == 200:
            est.inputs.wheel_speed[0] = ref.inputs.wheel_speed[0]
        for e in (ref, est):
            e.step()
        if k == 199:
            assert not est.valid.fx[0]
            assert np.max(np.abs(est.outputs.fx - ref.outputs.fx)) > 100.0
    assert est.valid.fx[0] and est.valid.vx[0]
    np.testing.assert_allclose(est.outputs.fx, ref.outputs.fx, atol=1.0)


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")   # vehicle 3's garbage
def test_batch_rows_equal_a_batch_of_one_and_do_not_interact():
    """Identical vehicles give bitwise identical columns; they equal a batch of one to rounding
    (BLAS picks a different kernel for the (3, 8) x (8, n) product at n = 1, last-bit level);
    garbage in one vehicle leaves the others bitwise unchanged."""
    n = 6
    rng = np.random.default_rng(7)
    one, clean, dirty = (Estimator(VEHICLE, CONFIG, k) for k in (1, n, n))
    _turning(one, rng)
    for name, _ in INPUTS:
        for e in (clean, dirty):
            getattr(e.inputs, name)[:] = getattr(one.inputs, name)[0]
    for k in range(300):
        if k == 50:                                    # vehicle 3 gets garbage from now on
            dirty.inputs.ay[3] = np.nan
            dirty.inputs.wheel_speed[3, 1] = np.inf
            dirty.inputs.yaw_rate[3] = 1e3
        for e in (one, clean, dirty):
            e.step()
    out = clean.outputs.block                          # (vehicle, signal)
    assert np.array_equal(out, np.repeat(out[:1], n, axis=0))
    np.testing.assert_allclose(out, np.repeat(one.outputs.block, n, axis=0), rtol=1e-12,
                               atol=1e-9)
    others = [i for i in range(n) if i != 3]
    assert np.array_equal(dirty.outputs.block[others], out[others])
    assert np.array_equal(dirty.valid.block[others], clean.valid.block[others])
    assert not dirty.valid.vx[3] and dirty.valid.vx[0]
    assert not np.array_equal(dirty.outputs.block[3], out[3])


def test_one_kilohertz_gives_the_same_cruise():
    fast = load_observer_config(vehicle=VEHICLE, dt=0.001)
    est = Estimator(VEHICLE, fast, 1)
    assert est.dt == 0.001
    _cruise(est)
    for _ in range(10000):                  # 10 s: the bank's clock settles in 6.5 s
        est.step()
    assert est.outputs.vx[0] == pytest.approx(20.0, abs=0.05)
    assert all(getattr(est.valid, name)[0] for name, _ in OUTPUTS)


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")   # intended overflow
def test_absurd_finite_input_cannot_poison_the_state():
    est = Estimator(VEHICLE, CONFIG, 1)
    _cruise(est)
    est.inputs.yaw_rate[0] = 1e300                     # finite, overflows r*v
    for _ in range(5):
        est.step()
    assert est.resets >= 1
    _cruise(est)
    for _ in range(300):
        est.step()
    assert np.all(np.isfinite(est.outputs.block))
    assert est.outputs.vx[0] == pytest.approx(20.0, abs=0.1)


def test_reset_restarts_from_the_inputs():
    est = Estimator(VEHICLE, CONFIG, 1)
    _cruise(est)
    for _ in range(10):
        est.step()
    est.reset()
    assert not est.valid.vx[0]
    _cruise(est, 10.0)
    est.step()
    assert est.outputs.vx[0] == pytest.approx(10.0, abs=0.01)


def _peak_over_100_steps(est: Estimator) -> int:
    import tracemalloc

    est.step()                                         # first step primes the observers
    tracemalloc.start()
    try:
        before, _ = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        for _ in range(100):
            est.step()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return peak - before


def test_steps_allocate_nothing_at_ten_thousand_vehicles():
    est = Estimator(VEHICLE, CONFIG, 10_000)
    _turning(est, np.random.default_rng(0))
    assert _peak_over_100_steps(est) < 4096


def test_steps_with_bad_inputs_allocate_nothing_either():
    """The sanitising path (some inputs NaN or inf) is preallocated too."""
    est = Estimator(VEHICLE, CONFIG, 10_000)
    _turning(est, np.random.default_rng(0))
    est.inputs.ax[::7] = np.nan
    est.inputs.wheel_speed[::5, 2] = np.inf
    assert _peak_over_100_steps(est) < 4096
    assert est.resets == 0
    assert not est.valid.vx[0] and est.valid.vx[1] and est.valid.roll[0]


@pytest.mark.parametrize("bad", [name for name, _ in INPUTS])
def test_each_stale_input_invalidates_exactly_its_dependents(bad):
    from estimator.facade import DEPENDS

    est = Estimator(VEHICLE, CONFIG, 1)
    _turning(est)
    est.step()
    arr = getattr(est.inputs, bad)
    arr[...] = np.nan
    est.step()
    for name, _ in OUTPUTS:
        assert getattr(est.valid, name)[0] == (bad not in DEPENDS[name]), name
    assert np.all(np.isfinite(est.outputs.block))


def test_outputs_are_invalid_for_the_warmup_and_until_they_settle_after_a_start_and_a_reset():
    """fused: nothing is valid during config.warmup; then each output once its own settling
    clock (estimator.validity) has run N_TAU time constants: yaw rate and F_x at once (their
    loops settle within the warm-up), roll at its poles' rate, all of them within 10 s of
    cruising; a reset starts it all again."""
    from estimator.validity import N_TAU

    config = load_observer_config(vehicle=VEHICLE)
    assert config.warmup == 0.5
    est = Estimator(VEHICLE, config, n=2)
    steps = est.warmup_steps
    assert steps == 50
    _cruise(est)
    first = {}
    for k in range(1, 1001):
        est.step()
        for name, _ in OUTPUTS:
            if getattr(est.valid, name).all() and name not in first:
                first[name] = k
    assert set(first) == {name for name, _ in OUTPUTS}
    assert min(first.values()) == steps + 1
    assert first["yaw_rate"] == first["fx"] == steps + 1
    roll_rate = est.settling.rate[[name for name, _ in OUTPUTS].index("roll"), 0]
    assert first["roll"] == pytest.approx(N_TAU / roll_rate / config.dt, abs=1.5)
    assert first["roll"] > steps + 1
    assert est.valid.rows.all()
    est.reset()
    _cruise(est)
    est.step()
    assert not est.valid.rows.any()


@pytest.mark.parametrize("mode", ["paper", "ekf", "wheel", "fused"])
def test_reset_gives_the_estimator_a_fresh_one_would_be(mode):
    """The facade compiles by stepping once and resetting (estimator/facade.py), and restarts
    after an outage the same way: after reset() every variant must behave exactly as a new one.
    A used estimator (a slalom-like drive, braking, a standstill) is reset, then it and a new
    one get the same 300 steps: every output equal, bit for bit.  What fused's
    self-calibration learnt is kept by a reset (observers.calibration), so its new one starts
    from the used one's calibration."""
    config = load_observer_config(vehicle=VEHICLE, mode=mode)
    used, fresh = Estimator(VEHICLE, config, 2), Estimator(VEHICLE, config, 2)

    def drive(est: Estimator, k: int, phase: float) -> None:
        t = k * config.dt
        speed = max(0.0, 20.0 - 2.0 * t) if phase else 15.0 + np.sin(t)
        est.inputs.wheel_speed[:] = speed / VEHICLE.effective_radius * (1 + 0.01 * np.sin(3 * t))
        est.inputs.motor_torque[:] = 50.0 * np.cos(t)
        est.inputs.brake_pressure[:] = 20e5 if phase else 0.0
        est.inputs.ax[:] = -2.0 if phase else np.cos(t)
        est.inputs.ay[:] = 3.0 * np.sin(2 * t)
        est.inputs.yaw_rate[:] = 0.2 * np.sin(2 * t)
        est.inputs.roll_rate[:] = 0.05 * np.cos(2 * t)
        est.inputs.steering_wheel_angle[:] = 0.5 * np.sin(2 * t)

    for k in range(1500):                        # 15 s: cornering, then braking to a stop
        drive(used, k, k > 500)
        used.step()
    used.reset()
    calibration = getattr(used.variant, "calibration", None)
    if calibration is not None:
        fresh.variant.calibration.restore(calibration.snapshot(), calibration.valid_snapshot())
    for k in range(300):
        for est in (used, fresh):
            drive(est, k, 0.0)
            est.step()
        np.testing.assert_array_equal(used.outputs.rows, fresh.outputs.rows, err_msg=f"step {k}")
        np.testing.assert_array_equal(used.valid.rows, fresh.valid.rows)
