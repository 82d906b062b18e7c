"""The self-calibration's learnt quantities, once: name, width, unit, nominal value, bounds.

Each is a correction of a vehicle-file value or of a sensor, per vehicle of the batch:

  * ``radius_scale`` (per wheel): effective rolling radius / the vehicle file's R_eff, so that
    a wheel's speed is omega R_eff radius_scale (tire wear, pressure, load: 1-3 %);
  * ``ax_bias``, ``ay_bias`` (m/s^2): accelerometer bias, measured = true + bias;
  * ``yaw_rate_bias`` (rad/s): yaw-gyro bias, measured = true + bias;
  * ``mass_scale``: mass / the vehicle file's (load, passengers: 10-20 %);
  * ``cornering_scale`` (per axle, front then rear): cornering stiffness / the vehicle file's.

A learnt value stays inside [lo, hi] (a value at a bound says the learner saw something it
cannot explain); ``nominal`` is what it starts at without a persisted calibration.  ``dbc`` is
the CamelCase stem of its signals in dbc/estimator.dbc (``<dbc>`` per vehicle, ``<dbc>_FL ..``
per wheel, ``<dbc>_Front``, ``<dbc>_Rear`` per axle) and of its bit ``Valid_<dbc>``.
"""

from __future__ import annotations

from dataclasses import dataclass

from estimator.conventions import WHEELS


@dataclass(frozen=True)
class Quantity:
    name: str
    width: int        # 1: per vehicle (n,), 2: per axle (front, rear), 4: per wheel (FL..RR)
    unit: str
    nominal: float
    lo: float
    hi: float
    doc: str
    dbc: str          # CamelCase stem in dbc/estimator.dbc


QUANTITIES: tuple[Quantity, ...] = (
    Quantity("radius_scale", 4, "-", 1.0, 0.95, 1.05,
             "effective rolling radius / vehicle file's effective_radius", "RadiusScale"),
    Quantity("ax_bias", 1, "m/s^2", 0.0, -0.5, 0.5, "longitudinal accelerometer bias",
             "AxBias"),
    Quantity("ay_bias", 1, "m/s^2", 0.0, -0.5, 0.5, "lateral accelerometer bias",
             "AyBias"),
    Quantity("yaw_rate_bias", 1, "rad/s", 0.0, -0.03, 0.03, "yaw-rate gyro bias",
             "YawRateBias"),
    Quantity("mass_scale", 1, "-", 1.0, 0.75, 1.4, "mass / vehicle file's mass",
             "MassScale"),
    Quantity("cornering_scale", 2, "-", 1.0, 0.6, 1.5,
             "cornering stiffness / vehicle file's, front and rear axle", "CorneringScale"),
)

BY_NAME: dict[str, Quantity] = {q.name: q for q in QUANTITIES}

AXLES = ("front", "rear")


def elements(q: Quantity) -> tuple[str, ...]:
    """Names of the elements of ``q``: () per vehicle, front and rear per axle, fl .. rr per
    wheel."""
    return {1: (), 2: AXLES, 4: WHEELS}[q.width]
