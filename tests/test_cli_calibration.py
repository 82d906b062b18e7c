"""``estimator calibration show|reset`` (estimator.cli.calibration): what they print and their
exit codes, on files the service's own store wrote; reset refuses while a service holds the
state directory and the service then starts from nominal values."""

import json
import logging

import pytest

from estimator.calibration import store
from estimator.calibration.schema import QUANTITIES
from estimator.cli import main
from estimator.observers.calibration import SelfCalibration
from estimator.service.loop import Service
from estimator.service_config import load_service_config


@pytest.fixture
def state_dir(tmp_path):
    d = tmp_path / "state"
    d.mkdir()
    return d


@pytest.fixture
def config(service_yaml, state_dir):
    return service_yaml(lambda d: d.update(calibration={"state_dir": str(state_dir)}))


def _store(state_dir, vehicle):
    cal = SelfCalibration(1, True)
    cal.restore({"radius_scale": [[1.0012, 0.9991, 1.0004, 0.9993]], "yaw_rate_bias": [0.00412],
                 "mass_scale": [1.083]}, {"radius_scale": [True], "yaw_rate_bias": [True]})
    path = state_dir / store.FILE_NAME
    store.write_atomic(path, store.encode(
        cal.snapshot(), cal.valid_snapshot(), vehicle_file=vehicle.source,
        vehicle_fingerprint=store.fingerprint(vehicle), mode="fused", dt=0.01,
        since="2026-12-20T17:02:11.455+00:00", saved_at="2026-12-22T08:00:00.000+00:00"))
    return path


def test_show_prints_every_quantity_and_that_the_service_restores_it(config, state_dir,
                                                                      capsys):
    path = _store(state_dir, load_service_config(config).vehicle)
    for how in (["--config", str(config)], ["--state-dir", str(state_dir)]):
        assert main(["calibration", "show", *how]) == 0
        out = capsys.readouterr().out
        assert f"calibration {path}" in out
        assert "saved at  2026-12-22T08:00:00.000+00:00  (learning since 2026-12-20" in out
        assert "the service restores it" in out
        rows = {" ".join(ln.split()[:-4]): ln.split()[-4:] for ln in out.splitlines()
                if ln.startswith("  ") and ln.split()[0] in {q.name for q in QUANTITIES}}
        assert len(rows) == sum(q.width for q in QUANTITIES)
        assert rows["radius_scale fl"] == ["-", "1.0012", "1", "yes"]
        assert rows["yaw_rate_bias"] == ["rad/s", "0.00412", "0", "yes"]
        assert rows["mass_scale"] == ["-", "1.083", "1", "no"]
        assert rows["cornering_scale rear"] == ["-", "1", "1", "no"]


def test_show_says_when_the_service_would_not_use_it(config, state_dir, service_yaml, edited,
                                                     capsys):
    cfg = load_service_config(config)
    path = _store(state_dir, cfg.vehicle)
    heavier = edited(cfg.vehicle.source, "mass: 1830.0", "mass: 1900.0", unique=True)
    other = service_yaml(lambda d: d.update(vehicle=str(heavier),
                                            calibration={"state_dir": str(state_dir)}),
                         name="other.yaml")
    assert main(["calibration", "show", "--config", str(other)]) == 1
    assert "does NOT match" in capsys.readouterr().out
    doc = json.loads(path.read_text())
    doc["version"] = 7
    path.write_text(json.dumps(doc))
    assert main(["calibration", "show", "--state-dir", str(state_dir)]) == 1
    assert "not used (format version 7; this estimator reads version 1)" in \
        capsys.readouterr().out
    path.unlink()
    assert main(["calibration", "show", "--config", str(config)]) == 1
    assert f"no stored calibration in {state_dir}" in capsys.readouterr().out


def test_reset_refuses_while_a_service_holds_the_directory_then_removes_it(config, state_dir,
                                                                          capsys, caplog):
    cfg = load_service_config(config)
    path = _store(state_dir, cfg.vehicle)
    running = Service(cfg, None, persist=True)          # what estimator run holds
    assert main(["calibration", "reset", "--config", str(config)]) == 1
    out = capsys.readouterr().out
    assert "in use by a running estimator" in out and "stop it first" in out
    assert path.exists()
    assert main(["calibration", "show", "--config", str(config)]) == 0
    assert "in use by a running estimator (PID" in capsys.readouterr().out
    running.calibration.close()
    assert main(["calibration", "reset", "--state-dir", str(state_dir)]) == 0
    assert f"removed {path}" in capsys.readouterr().out
    assert not path.exists() and not (state_dir / store.TEMP_NAME).exists()
    caplog.set_level(logging.INFO, "estimator")
    fresh = Service(cfg, None, persist=True)
    assert "no stored calibration in" in caplog.text
    assert not fresh.est.variant.calibration.valid.rows.any()
    fresh.calibration.close()
    assert main(["calibration", "reset", "--state-dir", str(state_dir)]) == 0
    assert "nothing to reset" in capsys.readouterr().out


def test_without_a_state_directory_it_exits_2(tmp_path, service_yaml, caplog, monkeypatch):
    monkeypatch.delenv("STATE_DIRECTORY", raising=False)
    assert main(["calibration", "show"]) == 2
    assert "give --config FILE or --state-dir DIR" in caplog.text
    assert main(["calibration", "reset", "--state-dir", str(tmp_path / "absent")]) == 2
    assert "state directory not found" in caplog.text
    auto = service_yaml()                                # state_dir auto, no $STATE_DIRECTORY
    assert main(["calibration", "show", "--config", str(auto)]) == 2
    assert "calibration.state_dir: names no directory here" in caplog.text
