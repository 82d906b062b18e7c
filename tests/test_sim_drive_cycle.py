"""The drive cycle (sim/maneuvers/drive_cycle.yaml) is the ordinary minute its description says:
standing, pulling away, regenerative slowing, a stop at a traffic light, gentle curves both ways
and a road that climbs, falls and leans both ways a little (ideal sensors, the saloon)."""

import numpy as np
import pytest

from sim.maneuver import load_maneuver
from sim.run import simulate_batch


@pytest.fixture(scope="module")
def cycle():
    res = simulate_batch("drive_cycle", [0], ideal_sensors=True)
    tr = {k: v[0] for k, v in res.truth.items()}
    t = tr["t"]
    tr["a_x"] = np.gradient(tr["vx"], t) - tr["yaw_rate"] * tr["vy"]   # m/s^2, road plane
    tr["a_y"] = np.gradient(tr["vy"], t) + tr["yaw_rate"] * tr["vx"]
    return tr


def _during(tr, start, stop):
    return (tr["t"] >= start) & (tr["t"] <= stop)


def test_the_cycle_is_a_minute_on_a_dry_road():
    man = load_maneuver("drive_cycle")
    assert man.duration == 60.0 and man.initial_speed == 0.0
    assert all(float(np.max(m.y)) == 0.9 == float(np.min(m.y)) for m in man.road.mu)


def test_it_stands_at_the_start_and_at_the_traffic_light(cycle):
    assert np.all(np.abs(cycle["vx"][_during(cycle, 0.0, 3.9)]) < 0.01)
    light = _during(cycle, 40.2, 42.9)                          # stopped for about 3 s
    assert np.all(np.abs(cycle["vx"][light]) < 0.02)
    assert np.ptp(cycle["distance"][light]) < 0.01
    assert np.all(cycle["vx"][_during(cycle, 5.0, 38.5)] > 1.0)
    assert np.all(cycle["vx"][_during(cycle, 46.0, 60.0)] > 5.0)


def test_it_cruises_at_ordinary_speeds_and_accelerations(cycle):
    assert 21.0 < cycle["vx"].max() < 25.0
    for start, stop in ((12.0, 19.0), (25.0, 31.0), (50.0, 55.0)):   # the curves' cruises
        assert np.all(cycle["vx"][_during(cycle, start, stop)] > 10.0)
    ax, ay = cycle["a_x"], cycle["a_y"]
    assert np.abs(ax).max() < 3.0 and np.abs(ay).max() < 4.0
    assert ax.max() > 2.0 and ax.min() < -2.0                   # pulls away, slows
    assert ay.max() > 2.5 and ay.min() < -2.5                   # curves both ways
    assert np.degrees(np.abs(cycle["beta"])).max() < 1.0


def test_the_motors_slow_it_and_the_brakes_only_end_the_stops(cycle):
    slowing = _during(cycle, 31.5, 38.5)
    assert np.all(cycle["motor_torque"][slowing] < -100.0)      # regenerating, every wheel
    assert np.all(cycle["brake_pressure"][slowing] < 100.0)
    moving = _during(cycle, 4.5, 38.9) | _during(cycle, 43.6, 60.0)
    assert np.all(cycle["brake_pressure"][moving] < 100.0)      # Pa: off (1 mbar)
    assert cycle["brake_pressure"][_during(cycle, 40.0, 42.5)].min() > 5.0e5


def test_the_road_climbs_falls_and_leans_both_ways_a_little(cycle):
    grade = np.tan(cycle["grade"]) * 100.0                      # %
    bank = np.degrees(cycle["bank"])
    assert grade.max() > 2.0 and grade.min() < -2.0 and np.abs(grade).max() <= 4.0
    assert bank.max() > 1.0 and bank.min() < -1.0 and np.abs(bank).max() <= 2.5
