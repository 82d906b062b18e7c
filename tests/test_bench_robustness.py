"""The robustness bench's perturbations (issue 14's spread), the learnt-vs-truth comparison and
the prelude: driven once per manoeuvre for the variants with a calibration, its snapshot
restored into the estimator of the manoeuvre (small n, short runs)."""

import json

import numpy as np
import pytest

from estimator.bench import calibration_error, robustness
from estimator.cli import main
from estimator.vehicle_config import load_vehicle
from sim.run import OVERRIDES

VEH = load_vehicle()


def test_the_spread_is_issue_14s():
    assert robustness.SPREAD == {
        "mass": 0.15, "mu_scale": 0.20, "cornering_scale": 0.20, "torque_scale_error": 0.02,
        "imu_bias_ax": 0.15, "imu_bias_ay": 0.15, "imu_bias_yaw_rate": 0.005, "radius": 0.02}


def test_perturbations_stay_in_the_spread_and_each_wheel_draws_its_own_radius():
    n = 400
    pert = robustness.perturbations(n, robustness.maneuver_rng(0, "x"), VEH)
    radius = pert.pop("radius")
    assert radius.shape == (n, 4) and np.abs(radius).max() <= 0.02
    assert np.abs(radius).max() > 0.019                         # uniform over the whole width
    assert np.abs(np.corrcoef(radius.T) - np.eye(4)).max() < 0.2   # independent wheels
    assert set(pert) <= set(OVERRIDES)
    assert all(v.shape == (n,) for v in pert.values())
    assert np.abs(pert["mass"] / VEH.mass - 1.0).max() <= 0.15
    assert np.abs(pert["cornering_scale"] - 1.0).max() <= 0.20
    for name in ("imu_bias_ax", "imu_bias_ay"):
        assert 0.14 < np.abs(pert[name]).max() <= 0.15
    again = robustness.perturbations(n, robustness.maneuver_rng(0, "x"), VEH)
    np.testing.assert_array_equal(again["radius"], radius)


def test_each_wheel_speed_is_scaled_by_its_own_radius_error():
    speed = np.ones((2, 3, 4))
    radius = np.array([[0.01, -0.02, 0.0, 0.005], [0.0, 0.0, 0.0, 0.0]])
    out = robustness.with_radius_error({"wheel_speed": speed, "ax": np.zeros((2, 3))}, radius)
    np.testing.assert_allclose(out["wheel_speed"][0, 2], [1.01, 0.98, 1.0, 1.005])
    np.testing.assert_allclose(out["wheel_speed"][1], 1.0)
    assert np.all(speed == 1.0)                                 # the input is left alone


def test_the_truth_a_perfect_learner_holds_and_its_errors():
    pert = {"mass": VEH.mass * np.array([1.1, 0.9]), "cornering_scale": np.array([0.8, 1.2]),
            "imu_bias_ax": np.array([0.1, -0.05]), "imu_bias_ay": np.array([0.0, 0.12]),
            "imu_bias_yaw_rate": np.array([0.004, -0.001])}
    radius = np.array([[0.02, -0.01, 0.0, 0.01], [0.0, 0.0, -0.02, 0.0]])
    truth = calibration_error.calibration_truth(pert, radius, VEH, 2.0)
    # the sensor reads (1 + e_R) omega: the estimator's R_file radius_scale must undo it
    np.testing.assert_allclose(truth["radius_scale"] * (1.0 + radius), 1.0)
    np.testing.assert_allclose(truth["mass_scale"], [1.1, 0.9])
    # the tires of the heavier car are stiffer: sin(2 atan(1.1/2)) / sin(2 atan(1/2)) = 1.0557
    np.testing.assert_allclose(truth["cornering_scale"], [[0.8 * 1.05566, 0.8 * 1.05566],
                                                          [1.2 * 0.93555, 1.2 * 0.93555]],
                               rtol=1e-5)
    assert truth["ay_bias"] is pert["imu_bias_ay"]
    nominal = {k: np.full(v.shape, 0.0 if k.endswith("bias") else 1.0) for k, v in truth.items()}
    valid = {k: np.array([True, False]) for k in truth}
    learnt = dict(truth, mass_scale=truth["mass_scale"] + [0.01, 0.03])
    errors = calibration_error.learnt_errors(learnt, valid, truth, nominal)
    assert set(errors) == set(truth) | {"radius_relative"}
    # the common part of a radius error is out of radius_relative: learnt 1 % too large on
    # all four wheels is 1 % off in radius_scale and exact in radius_relative
    common = dict(learnt, radius_scale=truth["radius_scale"] * 1.01)
    shifted = calibration_error.learnt_errors(common, valid, truth, nominal)
    assert shifted["radius_scale"]["median"] == pytest.approx(0.01, rel=0.05)
    assert shifted["radius_relative"]["p95"] == pytest.approx(0.0, abs=1e-15)
    rel_truth = truth["radius_scale"] / truth["radius_scale"].mean(axis=1, keepdims=True)
    assert shifted["radius_relative"]["nominal_p95"] == pytest.approx(
        np.percentile(np.abs(1.0 - rel_truth), 95))
    assert errors["radius_scale"]["p95"] == 0.0 and errors["radius_scale"]["valid"] == 0.5
    assert errors["mass_scale"]["median"] == pytest.approx(0.02)
    assert errors["mass_scale"]["median_valid"] == pytest.approx(0.01)
    assert errors["mass_scale"]["nominal_median"] == pytest.approx(0.1)
    assert errors["ax_bias"]["nominal_p95"] == pytest.approx(0.0975)
    none_valid = calibration_error.learnt_errors(
        learnt, {k: np.zeros(2, bool) for k in truth}, truth, nominal)
    assert np.isnan(none_valid["ax_bias"]["p95_valid"]) and none_valid["ax_bias"]["valid"] == 0
    rows = calibration_error.table_rows("m", "fused", errors)
    assert len(rows) == 7 and rows[0].startswith("| m | fused | radius_scale | ")
    assert rows[1].startswith("| m | fused | radius_relative | ")


class _StubCalibration:
    """A calibration that 'learns' mass_scale 1.1 once its estimator has been driven."""

    def __init__(self, n):
        self.n, self.driven, self.restored = n, False, []

    def snapshot(self):
        return {"mass_scale": np.full(self.n, 1.1 if self.driven else 1.0),
                "ax_bias": np.zeros(self.n)}

    def valid_snapshot(self):
        return {k: np.full(self.n, self.driven) for k in ("mass_scale", "ax_bias")}

    def restore(self, values, valid):
        self.restored.append((values, valid))


def test_the_prelude_is_simulated_once_and_its_calibration_restored(monkeypatch, tmp_path):
    """Two variants with a (stub) calibration and one without: the drive cycle is simulated
    once, with the seeds + 10 000 and the manoeuvre's perturbations; each calibrated variant
    drives it unrecorded in its own estimator and the manoeuvre's fresh estimator gets its
    snapshot; the variant without a calibration runs the manoeuvre alone."""
    import sim.run

    sims, drives, made = [], [], []
    real_sim, real_drive, real_make = (sim.run.simulate_batch, robustness.drive,
                                       robustness.estimator_for)

    def simulate_batch(man, seeds, overrides, **kw):
        sims.append((getattr(man, "name", man), list(seeds), dict(overrides)))
        return real_sim(man, seeds, overrides, **kw)

    def estimator_for(mode, vehicle, observer, n):
        est = real_make("wheel" if mode == "stub" else mode, vehicle, observer, n)
        if mode == "stub":
            est.variant.calibration = _StubCalibration(n)
        made.append((mode, est))
        return est

    def drive(est, sensors, record=True):
        drives.append((sensors["ax"].shape[1], record))
        cal = robustness.calibration_of(est)
        out = real_drive(est, sensors, record)
        if cal is not None:
            cal.driven = True
        return out

    monkeypatch.setattr(sim.run, "simulate_batch", simulate_batch)
    monkeypatch.setattr(robustness, "estimator_for", estimator_for)
    monkeypatch.setattr(robustness, "drive", drive)
    out = tmp_path / "rob.json"
    assert main(["bench", "robustness", "-n", "2", "--seconds", "1", "--maneuver",
                 "coast_down", "--variant", "stub", "--variant", "ekf", "--variant", "stub",
                 "--seed", "5", "--json", str(out)]) == 0
    assert [(name, seeds) for name, seeds, _ in sims] == [("coast_down", [5, 6]),
                                                          ("drive_cycle", [10005, 10006])]
    assert sims[0][2].keys() == sims[1][2].keys() and all(
        np.array_equal(sims[0][2][k], sims[1][2][k]) for k in sims[0][2])
    assert drives == [(6001, False), (101, True), (101, True), (6001, False), (101, True)]
    runs = [est for mode, est in made if mode == "stub"]
    assert len(runs) == 4                     # per stub variant: the prelude's, the manoeuvre's
    assert runs[0].variant.calibration.restored == [] and runs[1] is not runs[0]
    (values, valid), = runs[1].variant.calibration.restored
    np.testing.assert_array_equal(values["mass_scale"], [1.1, 1.1])
    assert valid["mass_scale"].all()
    doc = json.loads(out.read_text())
    assert doc["prelude"] == "drive_cycle" and list(doc["calibration"]["coast_down"]) == ["stub"]
    errors = doc["calibration"]["coast_down"]["stub"]
    assert set(errors) == {"mass_scale", "ax_bias"} and errors["mass_scale"]["valid"] == 1.0
    truth = calibration_error.calibration_truth(
        {**sims[0][2], "cornering_scale": np.ones(2)}, np.zeros((2, 4)), VEH, 2.0)["mass_scale"]
    assert errors["mass_scale"]["median"] == pytest.approx(np.median(np.abs(1.1 - truth)))
    assert errors["mass_scale"]["nominal_median"] == pytest.approx(
        np.median(np.abs(1.0 - truth)))


def test_no_prelude_runs_the_manoeuvres_alone(tmp_path, capsys):
    out = tmp_path / "rob.json"
    assert main(["bench", "robustness", "-n", "2", "--seconds", "1", "--maneuver", "coast_down",
                 "--variant", "wheel", "--prelude", "none", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["prelude"] is None and doc["calibration"] == {}
    assert "prelude: none" in capsys.readouterr().out


def test_an_unknown_prelude_is_refused(caplog):
    assert main(["bench", "robustness", "-n", "2", "--prelude", "nowhere"]) == 2
    assert "nowhere.yaml: unknown manoeuvre" in caplog.text


def test_fused_learns_on_the_drive_cycle_and_restarts_with_it(monkeypatch, tmp_path):
    """The fused learner itself: the manoeuvre's estimator is restored with exactly what the
    prelude's estimator held at the drive cycle's end, and the gyro bias (learnt in the 4 s
    standing) is far nearer the truth than the untrained zero."""
    from estimator.observers.calibration import SelfCalibration

    made, restored = [], []
    real_make, real_restore = robustness.estimator_for, SelfCalibration.restore

    def estimator_for(mode, vehicle, observer, n):
        made.append(real_make(mode, vehicle, observer, n))
        return made[-1]

    def restore(self, values, valid):
        restored.append((values, valid))
        real_restore(self, values, valid)

    monkeypatch.setattr(robustness, "estimator_for", estimator_for)
    monkeypatch.setattr(SelfCalibration, "restore", restore)
    out = tmp_path / "rob.json"
    assert main(["bench", "robustness", "-n", "2", "--seconds", "2", "--maneuver", "coast_down",
                 "--variant", "fused", "--json", str(out)]) == 0
    assert len(made) == 2 and len(restored) == 1
    (values, valid), = restored
    learnt = made[0].variant.calibration
    for name, value in learnt.snapshot().items():
        np.testing.assert_array_equal(values[name], value)
        np.testing.assert_array_equal(valid[name], learnt.valid_snapshot()[name])
    errors = json.loads(out.read_text())["calibration"]["coast_down"]["fused"]
    assert set(errors) == {"radius_scale", "radius_relative", "ax_bias", "ay_bias",
                           "yaw_rate_bias", "mass_scale", "cornering_scale"}
    assert all(0.0 <= e["valid"] <= 1.0 for e in errors.values())
    gyro = errors["yaw_rate_bias"]
    assert gyro["valid"] == 1.0 and gyro["p95"] < gyro["nominal_p95"] / 3


def test_excluded_perturbations_are_nominal_and_the_others_kept():
    """--exclude: the same draws with the named parts at nominal; radius_mean leaves each
    vehicle's four radius errors about their mean (what the self-calibration learns)."""
    pert = robustness.perturbations(50, robustness.maneuver_rng(0, "x"), VEH)
    out = robustness.exclude(pert, ["imu_bias_ay", "mass", "radius_mean"], VEH)
    assert np.all(out["imu_bias_ay"] == 0.0) and np.all(out["mass"] == VEH.mass)
    np.testing.assert_allclose(out["radius"].mean(axis=1), 0.0, atol=1e-15)
    np.testing.assert_allclose(out["radius"] - pert["radius"],
                               -pert["radius"].mean(axis=1, keepdims=True)
                               * np.ones((1, 4)))
    for name in ("imu_bias_ax", "cornering_scale", "mu_scale", "torque_scale_error"):
        np.testing.assert_array_equal(out[name], pert[name])
    assert np.abs(pert["imu_bias_ay"]).max() > 0.1             # the input is left alone
    assert robustness.EXCLUDABLE == set(robustness.SPREAD) | {"radius_mean"}


def test_exclude_on_the_command_line(tmp_path, capsys):
    out = tmp_path / "rob.json"
    assert main(["bench", "robustness", "-n", "2", "--seconds", "2", "--maneuver",
                 "coast_down", "--variant", "wheel", "--exclude", "imu_bias_ay",
                 "--exclude", "radius_mean", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["excluded"] == ["imu_bias_ay", "radius_mean"]
    assert "at nominal: imu_bias_ay, radius_mean" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        main(["bench", "robustness", "--exclude", "wheel_radius"])
    assert exc.value.code == 2
    assert "invalid choice: 'wheel_radius'" in capsys.readouterr().err
