"""The conventions of estimator/conventions.py, checked against the plant simulator.

The estimator's observers assume these signs and this wheel order; the simulator is written
independently.  If either side flips a sign, these tests fail before any observer test does.
"""

import dataclasses

import numpy as np
import pytest

from estimator.conventions import FL, FR, RL, RR, G
from sim.maneuver import load_maneuver
from sim.run import simulate


def _run(name: str, duration: float):
    man = dataclasses.replace(load_maneuver(name), duration=duration)
    return simulate(man, seed=0, ideal_sensors=True, frames=False)


@pytest.fixture(scope="module")
def turn():
    return _run("banked_turn", 6.0)


def test_specific_force_equations_hold_on_the_plant(turn):
    """a_x = dv_x/dt - r v_y + g sin(theta_r); a_y = dv_y/dt + r v_x + g sin(phi_r) + g sin(phi)."""
    t, tr, s = turn.truth["t"], turn.truth, turn.sensors
    dvx = np.gradient(tr["vx"], t)
    dvy = np.gradient(tr["vy"], t)
    ax_model = dvx - tr["yaw_rate"] * tr["vy"] + G * np.sin(tr["grade"])
    ay_model = dvy + tr["yaw_rate"] * tr["vx"] + G * np.sin(tr["bank"]) + G * np.sin(tr["roll"])
    k = slice(50, -5)  # after the start transient, away from the gradient's end points
    # the residual is the body pitch and the IMU's position; it stays well under 0.1 m/s^2
    assert np.max(np.abs(s["ax"][k] - ax_model[k])) < 0.1
    assert np.max(np.abs(s["ay"][k] - ay_model[k])) < 0.1
    # and the paper's sign of g sin(phi) in eq. (1) would be off by 2 g sin(phi + phi_r)
    ay_paper = dvy + tr["yaw_rate"] * tr["vx"] - G * np.sin(tr["bank"] + tr["roll"])
    assert np.max(np.abs(s["ay"][k] - ay_paper[k])) > 1.0


def test_left_turn_signs_and_wheel_order(turn):
    tr, s = turn.truth, turn.sensors
    end = -1
    assert s["steering_wheel_angle"][end] > 0        # steering left
    assert tr["yaw_rate"][end] > 0 and s["yaw_rate"][end] > 0
    assert tr["roll"][end] > 0                       # body rolls to the outside: left side up
    assert tr["bank"][end] < 0                       # a turn banked for a left turn: left side down
    fz = tr["fz"][end]
    assert fz[FL] < fz[FR] and fz[RL] < fz[RR]       # the inner (left) wheels unload, eq. (6)
    w = tr["wheel_speed"][end]
    assert w[FL] < w[FR] and w[RL] < w[RR]           # the outer (right) wheels turn faster
    steer = tr["steer"][end]
    assert steer[FL] > steer[FR] > 0 and steer[RL] == steer[RR] == 0  # Ackermann: inner steers more


def test_standstill_on_a_bank_reads_gravity_with_the_convention_sign():
    res = _run("standstill_banked", 4.0)
    tr, s = res.truth, res.sensors
    assert abs(tr["vx"][-1]) < 1e-3 and abs(tr["vy"][-1]) < 1e-3
    expect_ay = G * np.sin(tr["bank"][-1] + tr["roll"][-1])
    assert s["ay"][-1] == pytest.approx(expect_ay, abs=0.02)
    assert s["ax"][-1] == pytest.approx(G * np.sin(tr["grade"][-1]), abs=0.05)
    # roll and bank have the same sense: the body leans further downhill on its springs
    assert np.sign(tr["roll"][-1]) == np.sign(tr["bank"][-1])
