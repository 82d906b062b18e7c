"""The service config (``config/service.yaml``): vehicle, observer, rate, bus, CAN mapping.

:func:`load_service_config` reads it strictly (every key known, see docs/integration.md) and
resolves everything it names: the vehicle parameter file, the observer config, the input DBC
files with the signal mapping, and the output DBC.  Any problem raises
:class:`~estimator.errors.ConfigError` naming the file, the key and the problem; the service
exits with code 2 on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from estimator.canbus.mapping import InputMapping, OutputSpec, load_input_mapping, load_output_spec
from estimator.gains import ObserverConfig, load_observer_config
from estimator.params import VehicleParams, load_vehicle
from estimator.resources import CONFIG_DIR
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


def load_service_config(path: str | Path = DEFAULT_SERVICE) -> ServiceConfig:
    """Read and check a service config and every file it names (paths relative to it)."""
    sec = read_yaml(path)
    base = Path(sec.file).resolve().parent
    vehicle = load_vehicle(_path(base, sec.string("vehicle")))
    bus = _bus(sec.section("bus", None))
    inputs = load_input_mapping(sec.section("inputs"), vehicle.effective_radius)
    outputs = load_output_spec(sec.section("outputs"))
    _check_fd(sec, bus, inputs, outputs)
    observer = load_observer_config(_path(base, sec.string("observer")), vehicle)
    rate_hz = _rate(sec, float(observer.dt))
    sec.done()
    return ServiceConfig(vehicle=vehicle, observer=observer, rate_hz=rate_hz, bus=bus,
                         inputs=inputs, outputs=outputs, source=str(path))


def _path(base: Path, raw: str) -> Path:
    p = Path(raw)
    return p if p.is_absolute() else base / p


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


def _check_fd(sec: Section, bus: dict[str, Any], inputs: InputMapping,
              outputs: OutputSpec) -> None:
    """CAN FD frames in or out need a bus opened with ``fd: true`` (when the config says)."""
    if bus.get("fd", True) is not False:
        return
    fd_in = [m.name for m in inputs.messages.values() if m.is_fd]
    if outputs.fd or fd_in:
        what = "outputs.fd is true" if outputs.fd else f"input messages {', '.join(fd_in)} are FD"
        raise sec.error("bus.fd", f"must be true: {what}")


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
