"""The persisted self-calibration's file (estimator.calibration.store), its lock and the service
config's ``calibration`` section: round trip, the vehicle fingerprint, every kind of unusable
file refused with its reason, the atomic write when the rename fails."""

import dataclasses
import json
import os

import numpy as np
import pytest

from estimator.calibration import store
from estimator.calibration.lock import StateLock
from estimator.calibration.schema import QUANTITIES
from estimator.calibration.settings import parse_persistence
from estimator.errors import ConfigError
from estimator.observers.calibration import SelfCalibration
from estimator.vehicle_config import load_vehicle
from estimator.yamlfile import Section

VEHICLE = load_vehicle()


def learnt() -> SelfCalibration:
    cal = SelfCalibration(1, True)
    cal.restore({"radius_scale": [[1.01, 0.99, 1.002, 0.998]], "ax_bias": [0.04],
                 "yaw_rate_bias": [-0.002], "mass_scale": [1.12],
                 "cornering_scale": [[0.9, 1.1]]},
                {"radius_scale": [True], "yaw_rate_bias": [True]})
    return cal


def saved(path, cal=None, vehicle=VEHICLE) -> bytes:
    cal = learnt() if cal is None else cal
    data = store.encode(cal.snapshot(), cal.valid_snapshot(), vehicle_file=vehicle.source,
                        vehicle_fingerprint=store.fingerprint(vehicle), mode="fused", dt=0.01,
                        since="2026-12-20T17:02:11.455+00:00", saved_at=store.now_text())
    store.write_atomic(path, data)
    return data


def test_a_saved_calibration_loads_back_bit_for_bit(tmp_path):
    path = tmp_path / store.FILE_NAME
    cal = learnt()
    saved(path, cal)
    got = store.load(path)
    assert got.matches(VEHICLE) and got.mode == "fused" and got.dt == 0.01
    assert got.since == "2026-12-20T17:02:11.455+00:00" and got.vehicle_file == VEHICLE.source
    fresh = SelfCalibration(1, True)
    fresh.restore(got.values, got.valid)
    for q in QUANTITIES:
        assert np.array_equal(fresh.snapshot()[q.name], cal.snapshot()[q.name]), q.name
        assert np.array_equal(fresh.valid_snapshot()[q.name], cal.valid_snapshot()[q.name])
    assert got.n_valid() == 2
    doc = json.loads(path.read_text())
    assert doc["format"] == store.FORMAT and doc["version"] == store.VERSION
    assert doc["quantities"]["radius_scale"] == {"unit": "-", "value": [1.01, 0.99, 1.002, 0.998],
                                                 "valid": True}
    assert doc["quantities"]["ax_bias"]["unit"] == "m/s^2"
    assert not (tmp_path / store.TEMP_NAME).exists()


def test_the_fingerprint_follows_the_parameters_not_the_file(tmp_path):
    moved = dataclasses.replace(VEHICLE, source=str(tmp_path / "elsewhere.yaml"))
    assert store.fingerprint(moved) == store.fingerprint(VEHICLE)
    heavier = dataclasses.replace(VEHICLE, mass=VEHICLE.mass + 1.0)
    assert store.fingerprint(heavier) != store.fingerprint(VEHICLE)
    stiffer = dataclasses.replace(VEHICLE, cornering_stiffness=VEHICLE.cornering_stiffness * 1.01)
    assert store.fingerprint(stiffer) != store.fingerprint(VEHICLE)
    path = tmp_path / store.FILE_NAME
    saved(path)
    assert not store.load(path).matches(heavier)


def test_no_file_is_none(tmp_path):
    assert store.load(tmp_path / store.FILE_NAME) is None


def _edit(doc, how):
    q = doc["quantities"]
    if how == "version":
        doc["version"] = 2
    elif how == "format":
        doc["format"] = "something-else"
    elif how == "missing":
        del q["mass_scale"]
    elif how == "unknown":
        q["tire_pressure"] = {"unit": "Pa", "value": 2.4e5, "valid": True}
    elif how == "unit":
        q["yaw_rate_bias"]["unit"] = "deg/s"
    elif how == "width":
        q["radius_scale"]["value"] = [1.0, 1.0]
    elif how == "bound":
        q["radius_scale"]["value"][2] = 1.2
    elif how == "nan":
        q["ax_bias"]["value"] = float("nan")
    elif how == "bool":
        q["mass_scale"]["value"] = True
    elif how == "valid":
        q["ax_bias"]["valid"] = 1
    elif how == "vehicle":
        del doc["vehicle"]
    return doc


@pytest.mark.parametrize("how, why", [
    ("version", "format version 2; this estimator reads version 1"),
    ("format", "not a vse4wid-calibration file"),
    ("missing", "quantities.mass_scale: missing"),
    ("unknown", "quantities: unknown tire_pressure"),
    ("unit", "quantities.yaw_rate_bias.unit: 'deg/s', not 'rad/s'"),
    ("width", "quantities.radius_scale.value: must be a list of 4 numbers"),
    ("bound", "quantities.radius_scale.value: 1.2 is outside [0.95, 1.05]"),
    ("nan", "quantities.ax_bias.value: nan is not a finite number"),
    ("bool", "quantities.mass_scale.value: True is not a finite number"),
    ("valid", "quantities.ax_bias.valid: must be true or false"),
    ("vehicle", "vehicle: missing or not a mapping"),
])
def test_an_unusable_file_is_refused_saying_why(tmp_path, how, why):
    path = tmp_path / store.FILE_NAME
    saved(path)
    doc = _edit(json.loads(path.read_text()), how)
    path.write_text(json.dumps(doc))
    with pytest.raises(store.Unusable) as err:
        store.load(path)
    assert str(err.value) == why


@pytest.mark.parametrize("damage", ["truncated", "empty", "binary", "huge", "list"])
def test_a_damaged_file_is_refused(tmp_path, damage):
    path = tmp_path / store.FILE_NAME
    data = saved(path)
    path.write_bytes({"truncated": data[:len(data) // 2], "empty": b"",
                      "binary": b"\xff\xfe\x00garbage", "huge": b" " * (store.MAX_BYTES + 1),
                      "list": b"[1, 2, 3]"}[damage])
    with pytest.raises(store.Unusable) as err:
        store.load(path)
    assert str(err.value).startswith({"truncated": "not JSON", "empty": "not JSON",
                                      "binary": "not UTF-8", "huge": "larger than",
                                      "list": "not a vse4wid"}[damage])


def test_a_write_that_fails_before_the_rename_leaves_the_old_file_and_no_partial_one(
        tmp_path, monkeypatch):
    path = tmp_path / store.FILE_NAME
    old = saved(path)

    def crash(src, dst):
        raise OSError(5, "simulated crash between write and replace")

    monkeypatch.setattr(os, "replace", crash)
    other = SelfCalibration(1, True)
    with pytest.raises(OSError, match="simulated crash"):
        saved(path, other)
    assert path.read_bytes() == old                       # the old file, whole
    assert sorted(p.name for p in tmp_path.iterdir()) == [store.FILE_NAME]   # no temp file
    assert store.load(path).matches(VEHICLE)


def test_a_crash_after_the_temp_file_is_written_is_harmless(tmp_path):
    # a power cut between the temp file's fsync and the rename leaves the temp file: the next
    # load reads the old file, and the next save writes over the leftover
    path = tmp_path / store.FILE_NAME
    old = saved(path)
    (tmp_path / store.TEMP_NAME).write_bytes(b'{"format": "vse4wid-calib')
    assert store.load(path).fingerprint == json.loads(old)["vehicle"]["fingerprint"]
    saved(path)
    assert not (tmp_path / store.TEMP_NAME).exists()
    assert store.remove(path) and not path.exists() and not store.remove(path)


def test_the_lock_admits_one_holder(tmp_path):
    first, second = StateLock(tmp_path), StateLock(tmp_path)
    assert first.acquire()
    assert not second.acquire() and second.holder() == str(os.getpid())
    first.release()
    assert second.acquire()
    second.release()


def _settings(tmp_path, data, env=None):
    return parse_persistence(Section(data, str(tmp_path / "service.yaml"), "calibration"),
                             tmp_path, {} if env is None else env)


def test_the_state_directory_setting(tmp_path):
    off = _settings(tmp_path, {})
    assert off.file is None and off.save_every == 60.0 and "STATE_DIRECTORY" in off.why
    auto = _settings(tmp_path, {}, {"STATE_DIRECTORY": f"{tmp_path}:/var/lib/other"})
    assert auto.file == tmp_path / store.FILE_NAME
    (tmp_path / "state").mkdir()
    rel = _settings(tmp_path, {"state_dir": "state", "save_every": 5})
    assert rel.state_dir == tmp_path / "state" and rel.save_every == 5.0
    assert _settings(tmp_path, {"state_dir": "none"}, {"STATE_DIRECTORY": "/x"}).file is None
    with pytest.raises(ConfigError, match="calibration.state_dir: directory not found"):
        _settings(tmp_path, {"state_dir": "absent"})
    with pytest.raises(ConfigError, match="calibration.save_every: must be >= 1"):
        _settings(tmp_path, {"save_every": 0.1})
    with pytest.raises(ConfigError, match="calibration.statedir: unknown key"):
        _settings(tmp_path, {"statedir": "state"})
