"""Shared test fixtures: the shipped config copied or edited, one fault-injecting bus, one
frame player for the live loop.

Tests take these as fixtures (``config_dir``, ``service_yaml``, ``flaky_bus``, ``player``) or
import the classes from here through them; no test imports helpers from another test module.
"""

from __future__ import annotations

import dataclasses
import math
import shutil
import sys
from functools import lru_cache
from pathlib import Path

import pytest
import yaml

from estimator.config import load_service_config
from sim.maneuver import Sine, load_maneuver
from sim.run import simulate

sys.path.insert(0, str(Path(__file__).resolve().parent / "hil"))
import bounds  # noqa: E402  (tests/hil/bounds.py: the seed and bounds shared with the HIL lane)

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "config"
SERVICE_YAML = CONFIG / "service.yaml"
VEHICLE_DBC = ROOT / "dbc" / "vehicle.dbc"
WEAVE_SECONDS = 6.0


@lru_cache(maxsize=1)
def _weave():
    man = dataclasses.replace(load_maneuver("coast_down"), name="weave", duration=WEAVE_SECONDS,
                              initial_speed=20.0,
                              steering_wheel=Sine(math.radians(40.0), 1.0, 1.0, 5.0))
    return simulate(man, seed=bounds.SEED)


@pytest.fixture(scope="session")
def weave():
    """The real simulator: 6 s at 20 m/s with a 1 Hz, 40 deg steering-wheel weave from 1 s to
    5 s (flat road); ``.frames`` (dbc/vehicle.dbc, every message each 10 ms), ``.truth``."""
    return _weave()


@pytest.fixture(scope="session")
def service_config():
    """The shipped config/service.yaml, loaded."""
    return load_service_config()


@pytest.fixture
def config_dir(tmp_path) -> Path:
    """A copy of config/ (service, vehicle, observer YAML) beside a link to the real dbc/, so
    the shipped relative paths resolve; edit the copies' text freely."""
    out = tmp_path / "config"
    out.mkdir()
    for f in CONFIG.glob("*.yaml"):
        shutil.copy(f, out / f.name)
    (tmp_path / "dbc").symlink_to(ROOT / "dbc")
    return out


def shipped_service_dict() -> dict:
    """config/service.yaml as a dict with every path absolute."""
    data = yaml.safe_load(SERVICE_YAML.read_text())
    base = SERVICE_YAML.parent
    data["vehicle"] = str(base / data["vehicle"])
    data["observer"] = str(base / data["observer"])
    for entry in data["inputs"]["dbc"]:
        entry["path"] = str((base / entry["path"]).resolve())
    data["outputs"]["dbc"] = str((base / data["outputs"]["dbc"]).resolve())
    return data


@pytest.fixture
def service_yaml(tmp_path):
    """``service_yaml(edit=None, name="service.yaml") -> Path``: the shipped service config
    with absolute paths, changed in place by ``edit(dict)``, written under ``tmp_path``."""

    def write(edit=None, name: str = "service.yaml") -> Path:
        data = shipped_service_dict()
        if edit is not None:
            edit(data)
        path = tmp_path / name
        path.write_text(yaml.safe_dump(data, sort_keys=False))
        return path

    return write
