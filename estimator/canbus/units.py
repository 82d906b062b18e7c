"""Unit names accepted in the signal mapping and their factors to SI.

Every conversion here is a pure factor (no offset): ``si = factor * value``.  Each estimator
input has a *quantity*; a unit converts only to its own quantity, with one exception the issue
asks for: a wheel speed given as a linear speed (m/s, km/h) becomes a wheel angular speed by
dividing by the vehicle's effective rolling radius (``omega = v / R_eff``, rad/s).

Real DBC files spell units in many ways (``Nm``, ``N.m``, ``kph``, ``km^h``, ``Deg/s``, a
degree sign mis-decoded as ``Â°`` or ``\\ufffd``, the ``Unit_*`` names of VW's files, as
opendbc's copies of them spell them: ``Unit_KiloMeterPerHour``, ``Unit_NewtoMeter``).
:func:`canonical` maps each spelling of :data:`SPELLINGS` to one name of :data:`UNITS`; the
lookup ignores case and repeated blanks; only the spellings listed are taken, nothing is
guessed (``grad/s`` could be degrees or gon: refused).
"""

from __future__ import annotations

import math

from estimator.conventions import G
from estimator.signals import (  # noqa: F401 - the quantities, named where the inputs are
    ACCELERATION,
    ANGLE,
    ANGULAR_SPEED,
    PRESSURE,
    SPEED,
    TORQUE,
    WHEEL_SPEED,
)

UNITS: dict[str, tuple[str, float]] = {
    "rad/s": (ANGULAR_SPEED, 1.0),
    "deg/s": (ANGULAR_SPEED, math.pi / 180.0),
    "rpm": (ANGULAR_SPEED, 2.0 * math.pi / 60.0),
    "rad": (ANGLE, 1.0),
    "deg": (ANGLE, math.pi / 180.0),
    "m/s^2": (ACCELERATION, 1.0),
    "g": (ACCELERATION, G),
    "N*m": (TORQUE, 1.0),
    "Pa": (PRESSURE, 1.0),
    "kPa": (PRESSURE, 1.0e3),
    "bar": (PRESSURE, 1.0e5),
    "mbar": (PRESSURE, 1.0e2),
    "psi": (PRESSURE, 6894.757293168361),      # lbf/in^2
    "m/s": (SPEED, 1.0),
    "km/h": (SPEED, 1.0 / 3.6),
    "mph": (SPEED, 0.44704),                    # international mile per hour, exact
}
"""Canonical unit name -> (quantity, factor to the quantity's SI unit: rad/s, rad, m/s^2, N*m,
Pa, m/s)."""

_DEGREE_SIGNS = ("°", "º", "Â°", "\ufffd", "\u00c2\u00ba")
"""The degree sign, the masculine ordinal often typed for it, and the degree sign of a UTF-8
file read as Latin-1 (``Â°``) or of a Latin-1 file read as UTF-8 (the replacement character)."""

SPELLINGS: dict[str, str] = {
    # angular speed
    "rad/sec": "rad/s", "radians/s": "rad/s", "radians/second": "rad/s", "radian/s": "rad/s",
    "deg/sec": "deg/s", "degree/s": "deg/s", "degrees/s": "deg/s", "degrees/second": "deg/s",
    "degs/s": "deg/s", "deg/sek": "deg/s",
    "unit_degreofarcpersecon": "deg/s", "unit_degreepersecond": "deg/s",
    **{f"{d}/s": "deg/s" for d in _DEGREE_SIGNS}, **{f"{d}/sec": "deg/s" for d in _DEGREE_SIGNS},
    "1/min": "rpm", "u/min": "rpm", "r/min": "rpm", "rev/min": "rpm", "min^-1": "rpm",
    "min-1": "rpm", "unit_minutinver": "rpm",
    # angle
    "degree": "deg", "degrees": "deg", "degs": "deg", "unit_degreofarc": "deg",
    "unit_degreeofarc": "deg", **dict.fromkeys(_DEGREE_SIGNS, "deg"),
    "radian": "rad", "radians": "rad",
    # acceleration
    "m/s2": "m/s^2", "m/s²": "m/s^2", "m/s/s": "m/s^2", "m/s**2": "m/s^2", "m/sec^2": "m/s^2",
    "m/sec2": "m/s^2", "unit_meterperseconsquar": "m/s^2",
    "unit_meterpersquaresecond": "m/s^2", "unit_forceofgravi": "g",
    # torque
    "nm": "N*m", "n.m": "N*m", "n m": "N*m", "n·m": "N*m", "n-m": "N*m",
    "unit_newtometer": "N*m",
    # pressure
    "unit_bar": "bar", "unit_millibar": "mbar", "hpa": "mbar",
    # speed
    "kph": "km/h", "kmh": "km/h", "km/hr": "km/h", "km^h": "km/h", "kmph": "km/h",
    "unit_kilometerperhour": "km/h", "mi/h": "mph", "m/sec": "m/s",
    "unit_meterpersecond": "m/s", "unit_meterpersecon": "m/s",
}
"""Other spellings (matched ignoring case) -> canonical name in :data:`UNITS`."""

_LOOKUP: dict[str, str] = ({u.lower(): u for u in UNITS}
                          | {k.lower(): v for k, v in SPELLINGS.items()})


def canonical(spelling: str | None) -> str | None:
    """The :data:`UNITS` name written ``spelling``, or None when it is not a known spelling."""
    if spelling is None:
        return None
    s = spelling.strip()
    return _LOOKUP.get(s.lower()) or _LOOKUP.get(" ".join(s.lower().split()))


def si_factor(unit: str, quantity: str, radius: float) -> float:
    """Factor from ``unit`` (any spelling :func:`canonical` knows) to the SI unit of ``quantity``.

    ``radius`` (m, the effective rolling radius) converts a linear speed to a wheel angular
    speed; it is used only when ``quantity`` is :data:`WHEEL_SPEED` and ``unit`` a linear speed.
    Raises ``ValueError`` with a readable reason when the unit is unknown or does not convert.
    """
    name = canonical(unit)
    if name is None:
        raise ValueError(f"unknown unit {unit!r}; known: {', '.join(UNITS)} "
                         "(and their usual spellings: docs/integration.md)")
    have, factor = UNITS[name]
    if have == quantity:
        return factor
    if quantity == WHEEL_SPEED and have == ANGULAR_SPEED:
        return factor
    if quantity == WHEEL_SPEED and have == SPEED:
        return factor / radius
    raise ValueError(f"unit {unit!r} ({have}) does not convert to {quantity}; "
                     f"use one of {', '.join(accepted(quantity))}")


def accepted(quantity: str) -> list[str]:
    """The canonical units that convert to ``quantity``."""
    return [u for u, (q, _) in UNITS.items()
            if q == quantity or (quantity == WHEEL_SPEED and q in (ANGULAR_SPEED, SPEED))]
