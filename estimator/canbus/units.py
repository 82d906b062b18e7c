"""Unit names accepted in the signal mapping and their factors to SI.

Every conversion here is a pure factor (no offset): ``si = factor * value``.  Each estimator
input has a *quantity*; a unit converts only to its own quantity, with one exception the issue
asks for: a wheel speed given as a linear speed (m/s, km/h) becomes a wheel angular speed by
dividing by the vehicle's effective rolling radius (``omega = v / R_eff``, rad/s).
"""

from __future__ import annotations

import math

from estimator.conventions import G

ANGULAR_SPEED = "angular speed"
ANGLE = "angle"
ACCELERATION = "acceleration"
TORQUE = "torque"
PRESSURE = "pressure"
SPEED = "speed"
WHEEL_SPEED = "wheel speed"
"""A wheel's angular speed (rad/s), given either as an angular speed or as a linear speed."""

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
    "m/s": (SPEED, 1.0),
    "km/h": (SPEED, 1.0 / 3.6),
}
"""Unit name -> (quantity, factor to the quantity's SI unit: rad/s, rad, m/s^2, N*m, Pa, m/s)."""


def si_factor(unit: str, quantity: str, radius: float) -> float:
    """Factor from ``unit`` to the SI unit of ``quantity``.

    ``radius`` (m, the effective rolling radius) converts a linear speed to a wheel angular
    speed; it is used only when ``quantity`` is :data:`WHEEL_SPEED` and ``unit`` a linear speed.
    Raises ``ValueError`` with a readable reason when the unit is unknown or does not convert.
    """
    if unit not in UNITS:
        raise ValueError(f"unknown unit {unit!r}; known: {', '.join(UNITS)}")
    have, factor = UNITS[unit]
    if have == quantity:
        return factor
    if quantity == WHEEL_SPEED and have == ANGULAR_SPEED:
        return factor
    if quantity == WHEEL_SPEED and have == SPEED:
        return factor / radius
    accepted = [u for u, (q, _) in UNITS.items()
                if q == quantity or (quantity == WHEEL_SPEED and q in (ANGULAR_SPEED, SPEED))]
    raise ValueError(f"unit {unit!r} ({have}) does not convert to {quantity}; "
                     f"use one of {', '.join(accepted)}")
