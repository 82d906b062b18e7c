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
    ("furlong/h", units.WHEEL_SPEED, "unknown unit 'furlong/h'"),
    ("grad/s", units.ANGULAR_SPEED, "unknown unit 'grad/s'"),     # degrees or gon?
])
def test_units_that_do_not_convert(unit, quantity, why):
    with pytest.raises(ValueError, match=re.escape(why)):
        units.si_factor(unit, quantity, 0.3)


def test_every_unit_the_contract_names_is_known():
    named = "m/s km/h mph rad/s rpm deg/s rad deg g m/s^2 N*m Pa bar kPa mbar psi".split()
    assert set(named) == set(units.UNITS)


@pytest.mark.parametrize(("spelling", "name"), [
    ("Nm", "N*m"), ("N.m", "N*m"), ("nm", "N*m"), ("N m", "N*m"), ("Unit_NewtoMeter", "N*m"),
    ("km/h", "km/h"), ("kph", "km/h"), ("Kph", "km/h"), ("km^h", "km/h"), ("KM/H", "km/h"),
    ("Unit_KiloMeterPerHour", "km/h"), ("mph", "mph"),
    ("deg/s", "deg/s"), ("Deg/s", "deg/s"), ("\u00b0/s", "deg/s"), ("deg/sec", "deg/s"),
    ("\u00c2\u00b0/s", "deg/s"),                      # a UTF-8 degree sign read as Latin-1
    ("\ufffd/s", "deg/s"),                            # a Latin-1 degree sign read as UTF-8
    ("Unit_DegreOfArcPerSecon", "deg/s"), ("degrees/second", "deg/s"),
    ("Degrees", "deg"), ("\u00b0", "deg"), ("Unit_DegreOfArc", "deg"),
    ("g", "g"), ("G", "g"), ("Unit_ForceOfGravi", "g"),
    ("m/s2", "m/s^2"), ("m/s\u00b2", "m/s^2"), ("M/S^2", "m/s^2"),
    ("rpm", "rpm"), ("RPM", "rpm"), ("1/min", "rpm"), ("U/min", "rpm"),
    ("BAR", "bar"), ("hPa", "mbar"), ("rad/sec", "rad/s"),
])
def test_spellings_of_real_dbcs(spelling, name):
    assert units.canonical(spelling) == name
    q, factor = units.UNITS[name]
    assert units.si_factor(spelling, q, 0.3) == factor


@pytest.mark.parametrize("spelling", ["", "grad", "grad/s", "None", "Unitless", "%", "degC"])
def test_spellings_not_taken(spelling):
    assert units.canonical(spelling) is None


def test_mph_and_psi_factors():
    assert units.si_factor("mph", units.SPEED, 0.3) * 60.0 == pytest.approx(26.8224)
    assert units.si_factor("psi", units.PRESSURE, 0.3) * 14.5038 == pytest.approx(1.0e5, rel=1e-5)
