"""observers.road_bank: the bank rate the roll gyro leaves, and the bank integral."""

import numpy as np
import pytest

from estimator.conventions import G
from estimator.observers.road_bank import RoadBank, gyro_bank_rate, integrate_bank
from estimator.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
DT = 0.01
MODEL = (VEHICLE.roll_damping / VEHICLE.roll_inertia,
         VEHICLE.roll_stiffness / VEHICLE.roll_inertia,
         VEHICLE.sprung_mass * VEHICLE.roll_arm / VEHICLE.roll_inertia)


def _bank(k_bank=0.5, sin_bank=0.0):
    bank = RoadBank(k_bank, MODEL, 1, DT)
    bank.state.sin_bank[0] = sin_bank
    return bank


def test_a_turn_on_a_grade_is_not_taken_for_a_bank_rate():
    """Against sim/sensors.py: turning at r on a road of grade theta (the road turns about the
    vertical), the roll gyro reads r tan(theta)/cos(bank) with no bank change; with the grade
    known, the bank rate left is 0 (and r tan(theta)/cos(bank) without the correction)."""
    grade, bank_angle, r, ay = np.arctan(0.05), np.radians(2.0), 0.3, 4.0
    bank = _bank(sin_bank=np.sin(bank_angle))
    bank.start(np.array([ay]))                  # the suspension at rest under a_y
    gyro = np.array([r * np.tan(grade) / np.cos(bank_angle)])
    for _ in range(100):
        gyro_bank_rate(bank.state.rows, bank.params, gyro, np.array([ay]), np.array([r]),
                       np.array([np.sin(grade)]))
        assert abs(bank.state.bank_rate[0]) < 1e-9
    assert bank.state.roll[0] == pytest.approx(bank.params["static_gain"][0] * ay, rel=1e-12)
    bank.state.sin_bank[0] = 0.0
    gyro_bank_rate(bank.state.rows, bank.params, gyro, np.array([ay]), np.array([r]),
                   np.zeros(1))
    assert bank.state.bank_rate[0] == pytest.approx(gyro[0], rel=1e-6)


def test_the_suspension_model_follows_a_lateral_step():
    """Eq. (13) open loop under a step of a_y settles at m_s h_roll a_y / K_roll, and the
    suspension's roll rate is not read as bank rate (gyro = model rate gives 0)."""
    bank = _bank()
    ay = np.array([5.0])
    for _ in range(500):
        gyro_bank_rate(bank.state.rows, bank.params, np.zeros(1), ay, np.zeros(1), np.zeros(1))
    static = VEHICLE.sprung_mass * VEHICLE.roll_arm / VEHICLE.roll_stiffness * 5.0
    assert bank.state.roll[0] == pytest.approx(static, rel=1e-3)
    assert bank.state.bank_rate[0] == pytest.approx(-bank.state.roll_rate[0])


def test_the_integral_takes_the_lateral_residual_for_bank():
    """Moving (not at rest), no hold: g sin(bank) -= dt k_bank u_y, plus the gyro's bank rate,
    and v_y -= dt g sin(bank).  At rest it does neither integral nor rate."""
    bank = _bank()
    bank.state.bank_rate[0] = 0.01
    velocity = np.array([[20.0], [0.1], [0.0]])
    u_y = np.array([-0.2])
    integrate_bank(bank.state.rows, bank.params, u_y, np.zeros(1), np.zeros(1), velocity)
    expect = 0.2 * 0.5 / G * DT + 0.01 * DT
    assert bank.state.sin_bank[0] == pytest.approx(expect, rel=1e-12)
    assert velocity[1, 0] == pytest.approx(0.1 - DT * G * expect, rel=1e-12)
    held = _bank(sin_bank=0.02)
    held.state.bank_rate[0] = 0.01
    integrate_bank(held.state.rows, held.params, u_y, np.ones(1), np.ones(1), velocity)
    assert held.state.sin_bank[0] == 0.02


def test_the_hold_weighs_the_integral_out():
    bank = _bank()
    velocity = np.zeros((3, 1))
    integrate_bank(bank.state.rows, bank.params, np.array([-0.2]), np.array([0.75]),
                   np.zeros(1), velocity)
    assert bank.state.sin_bank[0] == pytest.approx(0.25 * 0.2 * 0.5 / G * DT, rel=1e-12)
