"""Vehicle parameters (``config/vehicle.yaml``) as one immutable, typed object.

Every key is required but ``brake_gain``, which a car whose CAN mapping carries no brake
pressure may leave out (:func:`require_brake_gain`, checked with the service config; 0 then:
no friction-brake torque is modelled); ``pitch_gradient`` defaults to 0 and
``rolling_resistance`` to :data:`ROLLING_RESISTANCE`.  Physical quantities must be positive
and within plausible bounds for a passenger car, so that a unit slip (mm for m, g for kg) is
caught at start-up.  Per-tire values are given for front and rear and expanded
to arrays of length 4 in wheel order (see :mod:`estimator.conventions`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from estimator.conventions import G
from estimator.errors import ConfigError
from estimator.resources import CONFIG_DIR
from estimator.yamlfile import Section, read_yaml

DEFAULT_VEHICLE = CONFIG_DIR / "vehicle.yaml"


ROLLING_RESISTANCE = 0.010
"""-, f_r where the vehicle file gives none: a passenger-car tire's on asphalt (0.007-0.013,
low-rolling-resistance EV tires at the low end).  Used by the self-calibration's force balance
(observers.calibration_longitudinal)."""


@dataclass(frozen=True)
class VehicleParams:
    """Physical parameters of one vehicle.  Units in each field's comment."""

    mass: float                # m, kg
    sprung_mass: float         # m_s, kg
    yaw_inertia: float         # J_z, kg m^2
    roll_inertia: float        # J_x, kg m^2
    l_front: float             # l_F, m
    l_rear: float              # l_R, m
    track_front: float         # b_F, m
    track_rear: float          # b_R, m
    cog_height: float          # h, m
    roll_centre_height: float  # m
    sprung_cog_height: float   # m
    roll_stiffness: float      # K_roll, N m/rad
    roll_damping: float        # C_roll, N m s/rad
    wheel_inertia: float       # J_R, kg m^2
    effective_radius: float    # R_eff, m
    long_stiffness: np.ndarray       # C_sigma per wheel, N, shape (4,)
    cornering_stiffness: np.ndarray  # C_alpha per wheel, N/rad, shape (4,)
    drag_coefficient: float    # C_x, N s^2/m^2
    steering_ratio: float      # -
    brake_gain: np.ndarray     # N m/Pa per wheel, shape (4,)
    pitch_gradient: float = 0.0  # rad of body pitch (nose up) per m/s^2 of specific force a_x
    rolling_resistance: float = ROLLING_RESISTANCE  # f_r, -, the tires' coefficient
    long_peak_load: float = 3.0        # -, load at which C_sigma(F_z) peaks, in nominal loads
    cornering_peak_load: float = 2.0   # -, load at which C_alpha(F_z) peaks, in nominal loads
    source: str = ""           # file it was read from

    @property
    def wheelbase(self) -> float:
        """l_F + l_R, m."""
        return self.l_front + self.l_rear

    @property
    def roll_arm(self) -> float:
        """h_roll of eq. (1): sprung-mass CoG height above the roll axis, m."""
        return self.sprung_cog_height - self.roll_centre_height

    @property
    def wheel_x(self) -> np.ndarray:
        """Longitudinal wheel positions from the CoG, m, shape (4,)."""
        return np.array([self.l_front, self.l_front, -self.l_rear, -self.l_rear])

    @property
    def wheel_y(self) -> np.ndarray:
        """Lateral wheel positions from the CoG (left positive), m, shape (4,)."""
        bf, br = self.track_front / 2, self.track_rear / 2
        return np.array([bf, -bf, br, -br])


NO_BRAKE_GAIN = np.zeros(4)
"""brake_gain of a vehicle file without the key (a car whose CAN carries no brake pressures)."""
NO_BRAKE_GAIN.setflags(write=False)


def require_brake_gain(vehicle: VehicleParams, pressures_mapped: bool, where: str) -> None:
    """ConfigError(vehicle file, brake_gain) if brake pressures are mapped (``where`` names the
    mapping) and the vehicle file has no brake_gain."""
    if pressures_mapped and not np.all(vehicle.brake_gain > 0):
        raise ConfigError(vehicle.source, "brake_gain", "required key is missing: "
                          f"{where} maps brake pressures (front and rear N m/Pa > 0)")


def _load_sensitivity(sec: Section) -> dict:
    """The optional ``tire_load`` section: where C_sigma(F_z) and C_alpha(F_z) peak, in nominal
    (static) loads (estimator.model.tire_stiffness); absent keys keep the defaults."""
    sub = sec.section("tire_load", {})
    peaks = {f"{key}_peak_load": sub.number(f"{key}_peak_load", default, lo=1.0, lo_open=True,
                                            hi=20.0)
             for key, default in (("long", 3.0), ("cornering", 2.0))}
    sub.done()
    return peaks


def load_vehicle(path: str | Path = DEFAULT_VEHICLE) -> VehicleParams:
    """Read and check a vehicle parameter file; raise ConfigError naming file and key."""
    sec = read_yaml(path)
    params = VehicleParams(
        mass=sec.number("mass", lo=300.0, hi=5000.0, unit="kg"),
        sprung_mass=sec.number("sprung_mass", lo=200.0, hi=5000.0, unit="kg"),
        yaw_inertia=sec.number("yaw_inertia", lo=100.0, hi=20000.0, unit="kg m^2"),
        roll_inertia=sec.number("roll_inertia", lo=20.0, hi=10000.0, unit="kg m^2"),
        l_front=sec.number("l_front", lo=0.3, hi=3.0, unit="m"),
        l_rear=sec.number("l_rear", lo=0.3, hi=3.0, unit="m"),
        track_front=sec.number("track_front", lo=0.8, hi=2.5, unit="m"),
        track_rear=sec.number("track_rear", lo=0.8, hi=2.5, unit="m"),
        cog_height=sec.number("cog_height", lo=0.1, hi=2.0, unit="m"),
        roll_centre_height=sec.number("roll_centre_height", lo=-0.2, hi=1.5, unit="m"),
        sprung_cog_height=sec.number("sprung_cog_height", lo=0.1, hi=2.0, unit="m"),
        roll_stiffness=sec.number("roll_stiffness", lo=1e3, hi=2e6, unit="N m/rad"),
        roll_damping=sec.number("roll_damping", lo=10.0, hi=2e5, unit="N m s/rad"),
        wheel_inertia=sec.number("wheel_inertia", lo=0.1, hi=20.0, unit="kg m^2"),
        effective_radius=sec.number("effective_radius", lo=0.15, hi=0.8, unit="m"),
        long_stiffness=sec.front_rear("long_stiffness", lo=1e3, hi=1e6, unit="N"),
        cornering_stiffness=sec.front_rear("cornering_stiffness", lo=1e3, hi=1e6, unit="N/rad"),
        drag_coefficient=sec.number("drag_coefficient", lo=0.0, hi=5.0, unit="N s^2/m^2"),
        steering_ratio=sec.number("steering_ratio", lo=1.0, hi=50.0),
        brake_gain=(sec.front_rear("brake_gain", lo=0.0, hi=1e-2, unit="N m/Pa")
                    if "brake_gain" in sec else NO_BRAKE_GAIN),
        pitch_gradient=sec.number("pitch_gradient", 0.0, lo=0.0, hi=0.02, unit="rad/(m/s^2)"),
        rolling_resistance=sec.number("rolling_resistance", ROLLING_RESISTANCE, lo=0.0,
                                      hi=0.05),
        **_load_sensitivity(sec),
        source=str(path),
    )
    sec.done()
    if params.sprung_mass >= params.mass:
        raise sec.error("sprung_mass", f"must be less than mass ({params.mass:g} kg)")
    if params.sprung_cog_height <= params.roll_centre_height:
        raise sec.error("sprung_cog_height", "must be above roll_centre_height (positive roll arm)")
    if params.roll_stiffness <= params.sprung_mass * G * params.roll_arm:
        limit = params.sprung_mass * G * params.roll_arm
        raise sec.error("roll_stiffness", "must exceed m_s*g*h_roll, or the body rolls over "
                        f"under its own weight ({limit:.0f} N m/rad)")
    return params
