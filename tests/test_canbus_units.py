"""Unit factors of the CAN edge against values worked out by hand."""

from __future__ import annotations

import math
import re

import pytest

from estimator.canbus import units
from estimator.conventions import G


@pytest.mark.parametrize(("unit", "quantity", "value", "si"), [
    ("rpm", units.WHEEL_SPEED, 60.0, 2 * math.pi),           # 1 rev/s
    ("rad/s", units.WHEEL_SPEED, 3.0, 3.0),
    ("deg/s", units.ANGULAR_SPEED, 180.0, math.pi),
    ("rpm", units.ANGULAR_SPEED, 30.0, math.pi),
    ("deg", units.ANGLE, 90.0, math.pi / 2),
    ("rad", units.ANGLE, 0.5, 0.5),
    ("g", units.ACCELERATION, 0.5, 0.5 * G),
    ("m/s^2", units.ACCELERATION, 3.2, 3.2),
    ("N*m", units.TORQUE, 250.0, 250.0),
    ("bar", units.PRESSURE, 1.0, 1e5),
    ("kPa", units.PRESSURE, 250.0, 2.5e5),
    ("Pa", units.PRESSURE, 7.0, 7.0),
])
def test_factors(unit, quantity, value, si):
    assert units.si_factor(unit, quantity, 0.3) * value == pytest.approx(si)


def test_linear_wheel_speed_is_divided_by_the_effective_radius():
    # 36 km/h = 10 m/s on a 0.315 m rolling radius: 31.746 rad/s
    assert units.si_factor("km/h", units.WHEEL_SPEED, 0.315) * 36.0 == pytest.approx(10 / 0.315)
    assert units.si_factor("m/s", units.WHEEL_SPEED, 0.25) * 5.0 == pytest.approx(20.0)


@pytest.mark.parametrize(("unit", "quantity", "why"), [
    ("km/h", units.ANGULAR_SPEED, "does not convert to angular speed"),
    ("deg", units.ACCELERATION, "use one of m/s^2, g"),
    ("bar", units.TORQUE, "does not convert to torque"),
    ("rpm", units.ANGLE, "does not convert to angle"),
    ("mph", units.WHEEL_SPEED, "unknown unit 'mph'"),
])
def test_units_that_do_not_convert(unit, quantity, why):
    with pytest.raises(ValueError, match=re.escape(why)):
        units.si_factor(unit, quantity, 0.3)


def test_every_unit_the_contract_names_is_known():
    named = "m/s km/h rad/s rpm deg/s rad deg g m/s^2 N*m Pa bar kPa".split()
    assert set(named) == set(units.UNITS)
