"""Plant-only parameters (``sim/plant.yaml``): tire, suspension, actuators and sensors.

The shared physical quantities of the car come from
:func:`estimator.vehicle_config.load_vehicle`; this file holds what only the plant needs.
Front/rear values are expanded to arrays of shape (4,) in wheel order (0 FL, 1 FR, 2 RL,
3 RR).  Units are those of the YAML comments (SI).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from estimator.yamlfile import Section, read_yaml

DEFAULT_PLANT = Path(__file__).resolve().parent / "plant.yaml"


@dataclass(frozen=True)
class TireParams:
    """Magic Formula coefficients (dimensionless unless noted); per-wheel arrays shape (4,)."""

    fz0: np.ndarray          # N
    pcx1: float
    pdx1: float
    pdx2: float
    pex1: float
    pex2: float
    pkx1: np.ndarray
    pkx2: float
    pkx3: float
    pcy1: float
    pdy1: float
    pdy2: float
    pey1: float
    pey2: float
    pky1: np.ndarray
    pky2: float
    rbx1: float
    rbx2: float
    rcx1: float
    rby1: float
    rby2: float
    rcy1: float
    relaxation_long: float   # m
    relaxation_lat: float    # m
    relaxation_min: float    # m
    relaxation_rate: float   # 1/s
    low_speed: float         # m/s
    damping_long: float      # N s/m
    damping_lat: float       # N s/m
    rolling_resistance: float
    rolling_speed: float     # m/s


@dataclass(frozen=True)
class PlantParams:
    """Everything of ``sim/plant.yaml``; units in the YAML comments."""

    step: float              # s
    sample_rate: float       # Hz
    tire: TireParams
    roll_stiffness_front: float
    pitch_stiffness: float   # N m/rad
    pitch_arm: float         # m
    load_lag: float          # s
    ackermann: float
    motor_max_torque: float  # N m
    motor_max_power: float   # W
    motor_lag: float         # s
    torque_scale_error: float
    torque_noise: float      # N m
    brake_lag: float         # s
    brake_stiffness: float   # N m/rad
    brake_damping: float     # N m s/rad
    pressure_noise: float    # Pa
    accel_noise: float       # m/s^2
    accel_bias: float        # m/s^2
    gyro_noise: float        # rad/s
    gyro_bias: float         # rad/s
    wheel_speed_noise: float  # rad/s
    steering_noise: float    # rad
    source: str = ""

    @property
    def steps_per_sample(self) -> int:
        """Integration steps between two sensor samples."""
        return int(round(1.0 / (self.sample_rate * self.step)))


def _tire(sec: Section) -> TireParams:
    num = sec.number
    tire = TireParams(
        fz0=sec.front_rear("fz0", unit="N"),
        pcx1=num("pcx1", lo=1.0, hi=2.0), pdx1=sec.positive("pdx1", hi=2.0),
        pdx2=num("pdx2", lo=-0.5, hi=0.5), pex1=num("pex1", lo=-5.0, hi=1.0),
        pex2=num("pex2", lo=-1.0, hi=1.0),
        pkx1=sec.front_rear("pkx1"), pkx2=num("pkx2", lo=-20.0, hi=20.0),
        pkx3=num("pkx3", lo=-2.0, hi=2.0),
        pcy1=num("pcy1", lo=1.0, hi=2.0), pdy1=sec.positive("pdy1", hi=2.0),
        pdy2=num("pdy2", lo=-0.5, hi=0.5), pey1=num("pey1", lo=-5.0, hi=1.0),
        pey2=num("pey2", lo=-1.0, hi=1.0),
        pky1=sec.front_rear("pky1"), pky2=sec.positive("pky2", hi=10.0),
        rbx1=sec.positive("rbx1"), rbx2=sec.positive("rbx2"), rcx1=sec.positive("rcx1", hi=2.0),
        rby1=sec.positive("rby1"), rby2=sec.positive("rby2"), rcy1=sec.positive("rcy1", hi=2.0),
        relaxation_long=sec.positive("relaxation_long", hi=2.0, unit="m"),
        relaxation_lat=sec.positive("relaxation_lat", hi=3.0, unit="m"),
        relaxation_min=sec.positive("relaxation_min", hi=0.1, unit="m"),
        relaxation_rate=sec.positive("relaxation_rate", hi=2700.0, unit="1/s"),
        low_speed=sec.positive("low_speed", hi=20.0, unit="m/s"),
        damping_long=num("damping_long", lo=0.0, hi=1e5, unit="N s/m"),
        damping_lat=num("damping_lat", lo=0.0, hi=1e5, unit="N s/m"),
        rolling_resistance=num("rolling_resistance", lo=0.0, hi=0.1),
        rolling_speed=sec.positive("rolling_speed", hi=10.0, unit="m/s"),
    )
    sec.done()
    return tire


def load_plant(path: str | Path = DEFAULT_PLANT) -> PlantParams:
    """Read and check ``sim/plant.yaml``; raise ConfigError naming file and key."""
    sec = read_yaml(path)
    integ = sec.section("integration")
    step = integ.positive("step", hi=0.01, unit="s")
    rate = integ.positive("sample_rate", hi=1000.0, unit="Hz")
    integ.done()
    ratio = 1.0 / (rate * step)
    if abs(ratio - round(ratio)) > 1e-9:
        raise integ.error("sample_rate", f"period must be a whole number of steps ({step} s)")
    tire = _tire(sec.section("tire"))
    sus = sec.section("suspension")
    mot = sec.section("motor")
    brk = sec.section("brake")
    sen = sec.section("sensors")
    params = PlantParams(
        step=step, sample_rate=rate, tire=tire,
        roll_stiffness_front=sus.number("roll_stiffness_front", lo=0.0, hi=1.0),
        pitch_stiffness=sus.positive("pitch_stiffness", unit="N m/rad"),
        pitch_arm=sus.positive("pitch_arm", hi=2.0, unit="m"),
        load_lag=sus.positive("load_lag", hi=1.0, unit="s"),
        ackermann=sus.number("ackermann", lo=0.0, hi=1.0),
        motor_max_torque=mot.positive("max_torque", hi=1e4, unit="N m"),
        motor_max_power=mot.positive("max_power", hi=1e6, unit="W"),
        motor_lag=mot.positive("lag", hi=1.0, unit="s"),
        torque_scale_error=mot.number("scale_error", lo=0.0, hi=0.5),
        torque_noise=mot.number("noise", lo=0.0, hi=100.0, unit="N m"),
        brake_lag=brk.positive("lag", hi=1.0, unit="s"),
        brake_stiffness=brk.positive("stiffness", unit="N m/rad"),
        brake_damping=brk.number("damping", lo=0.0, unit="N m s/rad"),
        pressure_noise=brk.number("pressure_noise", lo=0.0, hi=1e6, unit="Pa"),
        accel_noise=sen.number("accel_noise", lo=0.0, hi=10.0, unit="m/s^2"),
        accel_bias=sen.number("accel_bias", lo=0.0, hi=10.0, unit="m/s^2"),
        gyro_noise=sen.number("gyro_noise", lo=0.0, hi=1.0, unit="rad/s"),
        gyro_bias=sen.number("gyro_bias", lo=0.0, hi=1.0, unit="rad/s"),
        wheel_speed_noise=sen.number("wheel_speed_noise", lo=0.0, hi=10.0, unit="rad/s"),
        steering_noise=sen.number("steering_noise", lo=0.0, hi=1.0, unit="rad"),
        source=str(path),
    )
    for s in (sus, mot, brk, sen):
        s.done()
    sec.done()
    return params
