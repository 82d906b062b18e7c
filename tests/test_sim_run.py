"""Runs: every shipped manoeuvre works, seeds reproduce bit for bit, batches match single runs,
overrides act, truth files round-trip, manoeuvre files are checked strictly."""

import dataclasses

import numpy as np
import pytest

from estimator.errors import ConfigError
from sim.maneuver import list_maneuvers, load_maneuver
from sim.run import OVERRIDES, simulate, simulate_batch
from sim.sensors import SENSOR_KEYS
from sim.truth import UNITS, read_truth, write_truth

SHORT = dataclasses.replace(load_maneuver("paper_slalom"), duration=3.0)
TRUTH_KEYS = {"t", "vx", "vy", "beta", "yaw_rate", "roll", "roll_rate", "pitch", "grade", "bank",
              "distance", "mu", "fx", "fy", "fz", "slip", "sideslip", "wheel_speed",
              "motor_torque", "brake_torque", "steer"}


def test_shipped_manoeuvres_include_the_issue_list():
    names = set(list_maneuvers())
    assert {"paper_sudden_steer", "paper_slalom", "braking_downhill", "ice_acceleration",
            "split_mu_braking", "banked_turn", "coast_down", "standstill_banked"} <= names
    for name in names:
        man = load_maneuver(name)
        longest = 60.0 if name == "drive_cycle" else 30.0   # issue 14: a minute of driving
        assert 10.0 <= man.duration <= longest, name


@pytest.mark.parametrize("name", list_maneuvers())
def test_every_manoeuvre_starts_cleanly(name):
    man = dataclasses.replace(load_maneuver(name), duration=1.5)
    res = simulate(man, seed=1)
    assert TRUTH_KEYS <= set(res.truth) and set(res.sensors) == set(SENSOR_KEYS)
    n = len(res.truth["t"])
    assert n == 151 and np.allclose(np.diff(res.truth["t"]), 0.01)
    for key, arr in {**res.truth, **res.sensors}.items():
        assert arr.shape[0] == n and np.all(np.isfinite(arr)), key
        if key in ("wheel_speed", "motor_torque", "brake_pressure", "fx", "fz", "mu"):
            assert arr.shape == (n, 4), key
    assert np.all(res.truth["fz"] > 0)
    assert len(res.frames) == 10 * n


def test_same_seed_is_bit_identical_and_seeds_differ_only_in_sensors():
    a, b, c = simulate(SHORT, seed=7), simulate(SHORT, seed=7), simulate(SHORT, seed=8)
    for key in a.truth:
        assert np.array_equal(a.truth[key], b.truth[key]) and np.array_equal(a.truth[key],
                                                                              c.truth[key])
    for key in a.sensors:
        assert np.array_equal(a.sensors[key], b.sensors[key])
        assert not np.array_equal(a.sensors[key], c.sensors[key])
    assert [bytes(m.data) for m in a.frames] == [bytes(m.data) for m in b.frames]
    assert [m.timestamp for m in a.frames] == [m.timestamp for m in b.frames]


def test_batch_matches_single_runs_and_overrides_act():
    one = simulate(SHORT, seed=4, frames=False)
    batch = simulate_batch(SHORT, [3, 4])
    for key in one.truth:
        np.testing.assert_allclose(batch.truth[key][1], one.truth[key], rtol=1e-9, atol=1e-9)
    for key in one.sensors:
        np.testing.assert_allclose(batch.sensors[key][1], one.sensors[key], rtol=1e-9, atol=1e-9)
    ov = {"mass": [1830.0, 2230.0], "mu_scale": [1.0, 0.5], "imu_bias_ax": [0.0, 0.3]}
    res = simulate_batch(SHORT, [0, 0], ov)
    assert res.truth["mu"][1].max() == pytest.approx(0.5 * res.truth["mu"][0].max())
    assert res.truth["fz"][1].sum(axis=-1).mean() > res.truth["fz"][0].sum(axis=-1).mean() + 3000
    bias = (res.sensors["ax"] - res.truth["ax"]).mean(axis=-1)
    assert bias[0] == pytest.approx(0.0, abs=0.02) and bias[1] == pytest.approx(0.3, abs=0.02)
    with pytest.raises(ValueError, match="unknown override"):
        simulate_batch(SHORT, [0], {"nonsense": [1.0]})
    with pytest.raises(ValueError, match="2 finite values"):
        simulate_batch(SHORT, [0, 1], {"mass": [1.0]})
    assert {"mass", "yaw_inertia", "mu_scale", "imu_bias_ax"} <= set(OVERRIDES)


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_truth_file_round_trip(tmp_path, suffix):
    res = simulate(SHORT, seed=0, frames=False)
    path = write_truth(tmp_path / f"truth{suffix}", res.truth)
    back = read_truth(path)
    assert set(back) == set(res.truth)
    for key, arr in res.truth.items():
        assert back[key].shape == arr.shape, key
        np.testing.assert_allclose(back[key], arr, rtol=1e-8, atol=1e-12)
    assert set(res.truth) <= set(UNITS)
    if suffix == ".csv":
        header = path.read_text().splitlines()[0].split(",")
        assert header[0] == "t [s]" and "fx_fl [N]" in header and "vx [m/s]" in header


def test_bad_manoeuvre_files_name_file_and_key(tmp_path):
    with pytest.raises(ConfigError, match="unknown manoeuvre"):
        load_maneuver("no_such_manoeuvre")
    good = (tmp_path / "ok.yaml")
    good.write_text("description: x\nduration: 2\ninitial_speed: 1\nroad: {mu: 0.5}\ninputs: {}\n")
    assert load_maneuver(good).duration == 2.0
    cases = {
        "road: {mu: 0.5, grip: 1}": "road.grip",
        "road: {mu: [[0, 0.5], [0, 0.6]]}": "road.mu",
        "road: {mu: {left: 0.5}}": "road.mu",
        "road: {mu: 'icy'}": "road.mu",
    }
    for road, key in cases.items():
        bad = tmp_path / "bad.yaml"
        bad.write_text(f"description: x\nduration: 2\ninitial_speed: 1\n{road}\ninputs: {{}}\n")
        with pytest.raises(ConfigError) as err:
            load_maneuver(bad)
        assert str(bad) in str(err.value) and key in str(err.value)


def test_paper_manoeuvres_reach_their_peaks_and_stay_in_control():
    steer = simulate_batch("paper_sudden_steer", [0], ideal_sensors=True).truth
    assert steer["ay"].max() > 7.5                                  # near mu g = 8.8 m/s^2
    assert np.abs(steer["beta"]).max() < np.radians(6.0)            # no spin
    assert np.ptp(steer["vx"]) > 8.0                                # accelerating and braking
    assert 0.04 < np.abs(steer["grade"]).max() < 0.08 and 0.04 < np.abs(steer["bank"]).max()
    split = simulate_batch("split_mu_braking", [0], ideal_sensors=True).truth
    psi = np.cumsum(split["yaw_rate"][0]) * 0.01
    assert np.radians(5) < psi[-1] < np.radians(45)                 # yaws left, no spin
    locked = split["t"][0] > 2.0
    assert np.all(split["slip"][0][locked & (split["vx"][0] > 3), 1] < -0.9)   # FR on ice
    assert np.all(split["slip"][0][locked & (split["vx"][0] > 3), 0] > -0.2)   # FL on asphalt
