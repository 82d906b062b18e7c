"""Vehicle parameter file: the shipped set loads, and every kind of bad file is a clear error."""

import numpy as np
import pytest

from estimator.errors import ConfigError
from estimator.vehicle_config import DEFAULT_VEHICLE, load_vehicle


def test_shipped_vehicle_loads_with_consistent_geometry():
    p = load_vehicle()
    assert p.wheelbase == pytest.approx(2.66)
    assert p.roll_arm == pytest.approx(0.46)
    np.testing.assert_allclose(p.wheel_x, [1.25, 1.25, -1.41, -1.41])
    np.testing.assert_allclose(p.wheel_y, [0.7825, -0.7825, 0.7825, -0.7825])
    assert p.cornering_stiffness[0] == p.cornering_stiffness[1] == 65000.0
    with pytest.raises(ValueError):
        p.cornering_stiffness[0] = 1.0  # read-only: the object is immutable
    assert (p.long_peak_load, p.cornering_peak_load) == (3.0, 2.0)


def test_tire_load_section_is_optional(tmp_path):
    text = DEFAULT_VEHICLE.read_text()
    start = text.index("tire_load:")
    end = text.index("drag_coefficient:")
    path = tmp_path / "vehicle.yaml"
    path.write_text(text[:start] + text[end:])
    p = load_vehicle(path)
    assert (p.long_peak_load, p.cornering_peak_load) == (3.0, 2.0)


@pytest.mark.parametrize(
    ("old", "new", "key", "problem"),
    [
        ("mass: 1830.0", "mass: heavy", "mass", "must be a number"),
        ("mass: 1830.0", "mass: .nan", "mass", "must be finite"),
        ("mass: 1830.0", "mass: 1.83", "mass", "must be >= 300"),
        ("mass: 1830.0", "mas: 1830.0", "mass", "required key is missing"),
        ("steering_ratio: 15.0", "steering_ratio: 15.0\nsteering_ratios: 3", "steering_ratios",
         "unknown key"),
        ("  front: 65000.0", "  front: -65000.0", "cornering_stiffness.front", "must be > 1000"),
        ("sprung_mass: 1610.0", "sprung_mass: 1900.0", "sprung_mass", "less than mass"),
        ("roll_stiffness: 140000.0", "roll_stiffness: 5000.0", "roll_stiffness", "rolls over"),
        ("cornering_peak_load: 2.0", "cornering_peak_load: 0.9", "tire_load.cornering_peak_load",
         "must be > 1"),
        ("long_peak_load: 3.0", "long_peak_loads: 3.0", "tire_load.long_peak_loads",
         "unknown key"),
    ],
)
def test_bad_vehicle_file_names_file_key_and_problem(edited, old, new, key, problem):
    path = edited(DEFAULT_VEHICLE, old, new)
    with pytest.raises(ConfigError) as info:
        load_vehicle(path)
    err = info.value
    assert err.file == str(path)
    assert err.key == key
    assert problem in err.problem
    assert str(err).startswith(f"{path}: {key}: ")


def test_unreadable_and_malformed_files(tmp_path):
    with pytest.raises(ConfigError, match="cannot read file"):
        load_vehicle(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("mass: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_vehicle(bad)
    seq = tmp_path / "seq.yaml"
    seq.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="top level must be a mapping"):
        load_vehicle(seq)
