"""The service config (``config/service.yaml``): vehicle, observer, rate, bus, CAN mapping,
where the self-calibration is kept (``calibration``, estimator.calibration.settings).

:func:`load_service_config` reads it strictly (every key known, see docs/integration.md) and
resolves everything it names: the vehicle parameter file, the observer config, the input DBC
files with the signal mapping, and the output DBC, and lints the mapped DBC signals
(estimator/canbus/lint.py: errors raise, warnings are kept in ``ServiceConfig.findings``).  Any
problem raises :class:`~estimator.errors.ConfigError` naming the file, the key and the
problem; the service exits with code 2 on it.  :func:`run_bus_settings` is what ``run`` adds
before it opens the bus (python-can settings merged and checked, FD against the bus);
``check-config`` calls the same function, so it accepts exactly what ``run`` accepts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from estimator.calibration.settings import Persistence, parse_persistence
from estimator.canbus.lint import Finding, errors, lint
from estimator.canbus.mapping import InputMapping, load_input_mapping
from estimator.canbus.output_spec import OutputSpec, load_output_spec
from estimator.errors import ConfigError
from estimator.observer_config import ObserverConfig, load_observer_config
from estimator.resources import CONFIG_DIR
from estimator.signals import per_wheel
from estimator.vehicle_config import VehicleParams, load_vehicle, require_brake_gain
from estimator.yamlfile import Section, read_yaml

DEFAULT_SERVICE = CONFIG_DIR / "service.yaml"

MAX_RATE_HZ = 1000.0


@dataclass(frozen=True)
class ServiceConfig:
    """Everything the service needs, loaded and checked."""

    vehicle: VehicleParams
    observer: ObserverConfig    # .mode, .dt, per-variant gains (checked at dt for this vehicle)
    rate_hz: float              # estimator steps per second = 1 / observer.dt
    bus: dict[str, Any]         # python-can keyword arguments (interface, channel, fd, ...)
    inputs: InputMapping
    outputs: OutputSpec
    source: str = ""            # the file it was read from
    findings: tuple[Finding, ...] = ()   # DBC lint warnings (estimator.canbus.lint)
    calibration: Persistence = Persistence(None, 60.0, "no calibration section read")


def load_service_config(path: str | Path = DEFAULT_SERVICE, *,
                        mode: str | None = None) -> ServiceConfig:
    """Read and check a service config and every file it names (paths relative to it);
    ``mode`` runs that observer mode instead of the observer file's (``--mode``)."""
    sec = read_yaml(path)
    base = Path(sec.file).resolve().parent
    vehicle = load_vehicle(_file(sec, base, "vehicle"))
    bus = _bus(sec.section("bus", None))
    inputs = load_input_mapping(sec.section("inputs"), vehicle.effective_radius)
    require_brake_gain(vehicle, any(k in inputs.signals for k in per_wheel("brake_pressure")),
                       f"{sec.file}: inputs.signals")
    outputs = load_output_spec(sec.section("outputs"))
    if outputs.fd and bus.get("fd") is False:
        raise sec.error("bus.fd", "must be true: outputs.fd is true")
    _raise_first(sec.file, errors(inputs, outputs, bus.get("fd") if "fd" in bus else None))
    observer = load_observer_config(_file(sec, base, "observer"), vehicle, mode=mode)
    rate_hz = _rate(sec, float(observer.dt))
    calibration = parse_persistence(sec.section("calibration", None), base)
    sec.done()
    return ServiceConfig(vehicle=vehicle, observer=observer, rate_hz=rate_hz, bus=bus,
                         inputs=inputs, outputs=outputs, source=str(path),
                         findings=tuple(lint(inputs, vehicle.effective_radius, bus.get("fd"))),
                         calibration=calibration)


def run_bus_settings(config: ServiceConfig, *, interface: str | None = None,
                     channel: str | None = None) -> dict[str, Any]:
    """The python-can settings ``run`` opens the bus with (CLI flags, the config's ``bus:``,
    python-can's own config), checked: a known interface, and ``fd`` where FD frames go in or
    out.  ConfigError (file = the service config) otherwise."""
    from estimator.service.bus import bus_settings

    settings = bus_settings(config.bus, config.source, interface=interface, channel=channel)
    if not settings.get("fd"):
        if config.outputs.fd:
            raise ConfigError(config.source, "bus.fd", "outputs.fd is true (CAN FD output "
                              "frames): the bus must be opened with fd: true")
        _raise_first(config.source, errors(config.inputs, config.outputs, False))
    return settings


def _raise_first(file: str, found: list[Finding]) -> None:
    if found:
        f = found[0]
        raise ConfigError(file, f.key, f"{f.where} ({f.file}): {f.problem}; fix: {f.fix}")


def _file(sec: Section, base: Path, key: str) -> Path:
    """The file named by ``key`` (relative to the config); missing: an error at that key."""
    raw = sec.string(key)
    p = Path(raw)
    p = p if p.is_absolute() else base / p
    if not p.is_file():
        raise sec.error(key, f"file not found: {p}" if not p.exists() else
                        f"not a regular file: {p}")
    return p


def _rate(sec: Section, dt: float) -> float:
    """``rate_hz`` (1..1000, default 1/dt); it must agree with the observer's fixed step."""
    if "rate_hz" not in sec:
        rate = 1.0 / dt
        if not 1.0 <= rate <= MAX_RATE_HZ:
            raise sec.error("rate_hz", f"observer dt {dt:g} s gives {rate:g} Hz, outside 1..1000")
        return rate
    rate = sec.number("rate_hz", lo=1.0, hi=MAX_RATE_HZ, unit="Hz")
    if not math.isclose(rate * dt, 1.0, rel_tol=1e-9):
        raise sec.error("rate_hz", f"{rate:g} Hz does not match the observer's dt {dt:g} s "
                        f"(the estimator steps by dt; use rate_hz {1.0 / dt:g} or change dt)")
    return rate


def _bus(sec: Section) -> dict[str, Any]:
    """The ``bus:`` section as python-can keyword arguments; values must be scalars."""
    out: dict[str, Any] = {}
    for key in list(sec.keys()):
        value = sec.raw(key)
        if not isinstance(value, (str, int, float, bool)):
            raise sec.error(key, "must be a string, number or true/false "
                            "(passed to python-can as a keyword argument)")
        out[str(key)] = value
    sec.done()
    return out
