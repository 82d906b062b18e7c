"""Observer configuration (``config/observer.yaml``): mode, step and every variant's gains.

Top level: ``mode`` (a name in :data:`estimator.variants.VARIANTS`), ``dt`` (s), ``warmup`` (s),
and one section per variant.  Only the section of the mode that runs (the file's ``mode``, or
the ``mode`` override of ``--mode``) is required, read and checked at ``dt`` by that variant's
``parse_gains``; the other sections need only be named after a known variant, so one file can
hold the gains of every mode and a car that runs one of them need not make the others stable.

A gain written ``auto``, or left out, is derived from the vehicle and ``dt`` by the rules of
:mod:`estimator.gain_rules` before that check; a number is an override, checked the same way.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from estimator.errors import ConfigError
from estimator.gain_rules import Rule, resolve
from estimator.resources import CONFIG_DIR
from estimator.variants import VARIANTS, variant_module
from estimator.vehicle_config import VehicleParams, load_vehicle
from estimator.yamlfile import Section, read_yaml

DEFAULT_OBSERVER = CONFIG_DIR / "observer.yaml"

DT_MIN, DT_MAX = 1e-4, 0.05
"""Accepted fixed steps, s (10 kHz .. 20 Hz)."""


@dataclass(frozen=True)
class ObserverConfig:
    """``mode``: the variant to run; ``dt``: fixed step, s; ``gains``: {mode: its Gains};
    ``warmup``: s after a start or reset during which every output is flagged invalid (the
    observers converge from their initial state meanwhile); ``rules``: {mode: the gains of
    :mod:`estimator.gain_rules` with their rule, derived or overridden}."""

    mode: str
    dt: float
    gains: Mapping[str, Any]
    source: str = ""
    warmup: float = 0.0
    rules: Mapping[str, tuple[Rule, ...]] = field(default_factory=lambda: MappingProxyType({}))

    @property
    def mode_gains(self) -> Any:
        """The Gains of the selected mode."""
        return self.gains[self.mode]


def load_observer_config(path: str | Path = DEFAULT_OBSERVER,
                         vehicle: VehicleParams | None = None, *, mode: str | None = None,
                         dt: float | None = None) -> ObserverConfig:
    """Read and check the observer config.

    ``vehicle`` defaults to the shipped ``config/vehicle.yaml``.  ``mode`` and ``dt`` override the
    file's values (for example ``dt=0.001`` to run at 1 kHz); the gains are checked at the dt
    actually used.  Any problem raises ConfigError(file, key, problem).
    """
    sec = read_yaml(path)
    file_mode = sec.string("mode", choices=tuple(VARIANTS))
    file_dt = sec.number("dt", lo=DT_MIN, hi=DT_MAX, unit="s")
    warmup = sec.number("warmup", 0.0, lo=0.0, hi=60.0, unit="s")
    if mode is not None and mode not in VARIANTS:
        raise ConfigError(str(path), "mode", f"must be one of {', '.join(VARIANTS)}; got {mode!r}")
    if dt is not None and not DT_MIN <= dt <= DT_MAX:
        raise ConfigError(str(path), "dt", f"override must be in [{DT_MIN:g}, {DT_MAX:g}] s, "
                          f"got {dt!r}")
    mode = file_mode if mode is None else mode
    dt = file_dt if dt is None else float(dt)
    if vehicle is None:
        vehicle = load_vehicle()
    gains: dict[str, Any] = {}
    rules: dict[str, tuple[Rule, ...]] = {}
    for name in list(sec.keys()):
        if name in ("mode", "dt", "warmup"):
            continue
        if name not in VARIANTS:
            raise sec.error(name, f"unknown key (variant sections: {', '.join(VARIANTS)})")
        if name == mode:
            raw = sec.section(name) and sec.raw(name)     # a mapping, else the error
            filled, rules[name] = resolve(name, raw, vehicle, dt, sec.file)
            gains[name] = variant_module(name).parse_gains(Section(filled, sec.file, name),
                                                           vehicle, dt)
        else:
            sec.raw(name)                       # another mode's gains: not read, not checked
    if mode not in gains:
        raise sec.error(mode, f"required section for mode {mode!r} is missing")
    sec.done()
    return ObserverConfig(mode=mode, dt=dt, gains=MappingProxyType(gains), source=str(path),
                          warmup=warmup, rules=MappingProxyType(rules))
