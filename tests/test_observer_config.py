"""Observer config: the shipped file loads at 100 Hz and 1 kHz; bad gain files are clear errors."""

import pytest

from estimator.errors import ConfigError
from estimator.observer_config import DEFAULT_OBSERVER, load_observer_config
from estimator.variants import VARIANTS
from estimator.vehicle_config import load_vehicle

VEHICLE = load_vehicle()


def test_shipped_config_loads_every_mode_at_100_hz_and_1_khz():
    cfg = load_observer_config(vehicle=VEHICLE)
    assert cfg.mode == "fused" and cfg.dt == 0.01   # the default mode (docs/accuracy.md)
    assert set(cfg.gains) == {"fused"}               # only the mode that runs is read
    for mode in VARIANTS:
        for dt in (0.01, 0.001):
            other = load_observer_config(vehicle=VEHICLE, mode=mode, dt=dt)
            assert other.mode == mode and other.dt == dt and set(other.gains) == {mode}
    roll = load_observer_config(vehicle=VEHICLE, mode="paper").mode_gains.roll
    assert roll.poles == (-8.0, -10.0) and roll.k_phi < 0 < roll.k_varphi


def test_only_the_selected_mode_is_checked(edited):
    """A broken section of another mode does not stop the mode that runs (issue 13)."""
    path = edited(DEFAULT_OBSERVER, "    rho: auto ", "    rho: lots ")      # in paper's section
    assert load_observer_config(path, VEHICLE).mode == "fused"
    with pytest.raises(ConfigError) as info:
        load_observer_config(path, VEHICLE, mode="paper")
    assert info.value.key == "paper.wheel_force.rho"


@pytest.mark.parametrize(
    ("old", "new", "key", "problem"),
    [
        ("mode: fused", "mode: kalman", "mode", "must be one of"),
        ("dt: 0.01 ", "dt: 0.5 ", "dt", "must be <= 0.05"),
        ("    rho: auto ", "    rho: lots ", "paper.wheel_force.rho", "must be a number"),
        # notes item 8: rho dt / eta < 2 for the smoothed switch
        ("    eta: auto ", "    eta: 10.0 ", "paper.wheel_force.rho", "unstable"),
        # (l + rho/eta) dt < 2 (up to l = 190 1/s the derived eta keeps it at 1.9)
        ("    l: auto ", "    l: 200.0 ", "paper.wheel_force.l", "unstable"),
        # eq. (10): the switch must dominate the largest force
        ("    rho: auto ", "    rho: 1000.0 ", "paper.wheel_force.rho", "eq. (10)"),
        ("poles: auto ", "poles: [-8.0, 2.0] ", "paper.roll.poles", "must be negative"),
        ("poles: auto ", "poles: [-8.0, -300.0] ", "paper.roll.poles",
         "unstable in discrete time"),
        # the lateral loop through eq. (12) at v_min
        ("    l_y: auto ", "    l_y: 2.0 ", "paper.velocity.l_y", "lateral loop"),
        ("    l_r: auto ", "    l_r: 250.0 ", "paper.velocity.l_r", "unstable"),
        ("    eta_x: 0.1 ", "    eta_x: 0.0001 ", "paper.velocity.rho_x", "unstable"),
        ("    eta_y: 0.1 ", "    eta_y: -0.1 ", "paper.velocity.eta_y", "must be > 0"),
        ("    sigma_min: 0.02", "    sigma_min: 0.0", "paper.lateral_force.sigma_min", "> 0"),
        ("    v_min: 0.3 ", "    v_minimum: 0.3 ", "paper.slip.v_min", "required key"),
        ("  road_angles:\n    filter_time: 2.0", "  road_angles:\n    filter_time: 2.0\n"
         "    gain: 1.0", "paper.road_angles.gain", "unknown key"),
    ],
)
def test_bad_gain_file_names_file_key_and_problem(edited, old, new, key, problem):
    path = edited(DEFAULT_OBSERVER, old, new)
    mode = key.split(".")[0] if "." in key else None
    with pytest.raises(ConfigError) as info:
        load_observer_config(path, VEHICLE, mode=mode)
    err = info.value
    assert (err.file, err.key) == (str(path), key), str(err)
    assert problem in err.problem, str(err)


def test_gains_stable_at_100_hz_can_be_unstable_at_a_slower_step(edited):
    """The saloon's 100 Hz gains written out (overrides) fail at 20 Hz; ``auto`` adapts."""
    path = edited(DEFAULT_OBSERVER, "    l: auto          ", "    l: 10.0          ")
    path.write_text(path.read_text().replace("    rho: auto ", "    rho: 3000.0 ", 1)
                    .replace("    eta: auto ", "    eta: 40.0 ", 1))
    assert load_observer_config(path, VEHICLE, mode="paper").mode_gains.wheel_force.eta == 40.0
    with pytest.raises(ConfigError) as info:
        load_observer_config(path, VEHICLE, mode="paper", dt=0.05)
    assert info.value.key == "paper.wheel_force.rho" and "dt = 0.05" in info.value.problem
    derived = load_observer_config(vehicle=VEHICLE, mode="paper", dt=0.05).mode_gains
    k_w = derived.wheel_force.l + derived.wheel_force.rho / derived.wheel_force.eta
    assert k_w * 0.05 <= 1.9 * 1.005           # capped at EULER_CAP/dt (3 digits)


def test_unknown_section_missing_mode_section_and_bad_override(tmp_path):
    path = tmp_path / "observer.yaml"
    path.write_text("mode: paper\ndt: 0.01\nkalman: {}\n")
    with pytest.raises(ConfigError, match="kalman: unknown key"):
        load_observer_config(path, VEHICLE)
    path.write_text("mode: paper\ndt: 0.01\n")
    with pytest.raises(ConfigError, match="paper: required section"):
        load_observer_config(path, VEHICLE)
    with pytest.raises(ConfigError, match="mode: must be one of"):
        load_observer_config(vehicle=VEHICLE, mode="nope")
    with pytest.raises(ConfigError, match="dt: override"):
        load_observer_config(vehicle=VEHICLE, dt=1.0)
