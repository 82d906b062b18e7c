"""Section ``fused.calibration`` of config/observer.yaml: the self-calibration's switch and
time constants (the learners' module docs have what each does)."""

from __future__ import annotations

from dataclasses import dataclass

from estimator.observers.calibration_cornering import CorneringGains, parse_cornering_gains
from estimator.observers.calibration_lateral import LateralGains, parse_lateral_gains
from estimator.observers.calibration_longitudinal import (
    LongitudinalGains,
    parse_longitudinal_gains,
)
from estimator.observers.calibration_radius import RadiusGains, parse_radius_gains
from estimator.yamlfile import Section


@dataclass(frozen=True)
class CalibrationGains:
    enabled: bool                   # False: nominal values; nothing learnt, restored or saved
    radius: RadiusGains
    longitudinal: LongitudinalGains
    lateral: LateralGains
    cornering: CorneringGains


def parse_calibration_gains(section: Section, dt: float) -> CalibrationGains:
    enabled = section.boolean("enabled")
    gains = CalibrationGains(enabled=enabled, radius=parse_radius_gains(section, dt),
                             longitudinal=parse_longitudinal_gains(section, dt),
                             lateral=parse_lateral_gains(section, dt),
                             cornering=parse_cornering_gains(section, dt))
    section.done()
    return gains
