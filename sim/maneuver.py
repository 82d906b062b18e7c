"""Manoeuvres (``sim/maneuvers/*.yaml``): driver inputs over time, road over distance, sensors.

A value is given as a number (constant), a list of ``[x, value]`` pairs (piecewise linear, x in s
for inputs, in m of distance for the road; the end values hold outside), or for time inputs
``{sine: {amplitude, period, start, stop}}`` (zero outside [start, stop]).  Per-wheel values
(``mu``, ``drive_torque``, ``brake_pressure_bar``) are one value for all wheels, or a mapping of
``all``, ``front``, ``rear``, ``left``, ``right``, ``fl``, ``fr``, ``rl``, ``rr`` (later, more
specific keys win in that order).  Keys ending in ``_deg`` / ``_bar`` are converted to rad / Pa
here, at the file edge.  See docs/simulator.md for every key.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from estimator.errors import ConfigError
from estimator.yamlfile import Section, read_yaml
from sim.road import Road, Table

MANEUVER_DIR = Path(__file__).resolve().parent / "maneuvers"
_GROUPS = {
    "all": (0, 1, 2, 3), "front": (0, 1), "rear": (2, 3), "left": (0, 2), "right": (1, 3),
    "fl": (0,), "fr": (1,), "rl": (2,), "rr": (3,),
}


@dataclass(frozen=True)
class Sine:
    """amplitude * sin(2 pi (t - start) / period) on [start, stop], else 0."""

    amplitude: float
    period: float
    start: float
    stop: float

    def __call__(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        on = (t >= self.start) & (t <= self.stop)
        phase = 2 * np.pi * (t - self.start) / self.period
        return np.where(on, self.amplitude * np.sin(phase), 0.0)


Profile = Table | Sine


@dataclass(frozen=True)
class Maneuver:
    """One manoeuvre, SI units."""

    name: str
    description: str
    duration: float                 # s
    initial_speed: float            # m/s
    road: Road
    steering_wheel: Profile         # rad over time
    drive_torque: tuple[Profile, ...]    # 4 x N m at the wheel over time
    brake_pressure: tuple[Profile, ...]  # 4 x Pa over time
    speed_target: Profile | None    # m/s over time, or None (open-loop torques only)
    speed_gain: float               # 1/s, speed controller gain
    noise_scale: float              # -, multiplies every sensor noise std
    bias_scale: float               # -, multiplies every sensor bias std
    source: str = ""


def _profile(sec: Section, name: str, scale: float, allow_sine: bool, default=...) -> Profile:
    value = sec.raw(name, default)
    key = sec.key(name)
    if isinstance(value, bool):
        raise ConfigError(sec.file, key, "must be a number, a list of [x, value] pairs or a sine")
    if isinstance(value, (int, float)):
        if not np.isfinite(value):
            raise ConfigError(sec.file, key, "must be finite")
        return Table.constant(float(value) * scale)
    if isinstance(value, list):
        try:
            arr = np.array(value, dtype=float)
        except (TypeError, ValueError):
            arr = np.zeros((0, 0))
        if arr.ndim != 2 or arr.shape[1] != 2 or len(arr) < 1 or not np.all(np.isfinite(arr)):
            raise ConfigError(sec.file, key, "must be a list of [x, value] number pairs")
        if np.any(np.diff(arr[:, 0]) <= 0):
            raise ConfigError(sec.file, key, "x values must increase strictly")
        return Table(arr[:, 0].copy(), arr[:, 1] * scale)
    if allow_sine and isinstance(value, dict) and set(value) == {"sine"}:
        s = sec.section(name).section("sine")
        sine = Sine(s.number("amplitude") * scale, s.positive("period", unit="s"),
                    s.number("start", lo=0.0, unit="s"), s.number("stop", lo=0.0, unit="s"))
        s.done()
        return sine
    raise ConfigError(sec.file, key, "must be a number, a list of [x, value] pairs"
                      + (" or {sine: ...}" if allow_sine else ""))


def _per_wheel(sec: Section, name: str, scale: float, allow_sine: bool, default=...
               ) -> tuple[Profile, ...]:
    value = sec.raw(name, default)
    if not isinstance(value, dict) or set(value) == {"sine"}:
        prof = _profile(sec, name, scale, allow_sine, default)
        return (prof,) * 4
    sub = sec.section(name)
    out: list[Profile | None] = [None] * 4
    for group, wheels in _GROUPS.items():
        if group in sub:
            prof = _profile(sub, group, scale, allow_sine)
            for w in wheels:
                out[w] = prof
    sub.done()
    if any(p is None for p in out):
        raise sec.error(name, "must give a value for every wheel (use 'all' for a default)")
    return tuple(out)  # type: ignore[return-value]


def list_maneuvers() -> list[str]:
    """Names (YAML stems) of the shipped manoeuvres, sorted."""
    return sorted(p.stem for p in MANEUVER_DIR.glob("*.yaml"))


def load_maneuver(name_or_path: str | Path | Maneuver) -> Maneuver:
    """A shipped manoeuvre by name, or any manoeuvre file by path; ConfigError when unusable."""
    if isinstance(name_or_path, Maneuver):
        return name_or_path
    text = str(name_or_path)
    path = Path(text)
    if not (text.endswith((".yaml", ".yml")) or path.exists()):
        path = MANEUVER_DIR / f"{text}.yaml"
        if not path.exists():
            raise ConfigError(str(path), "", "unknown manoeuvre; shipped: "
                              + ", ".join(list_maneuvers()))
    sec = read_yaml(path)
    road = sec.section("road")
    deg = np.pi / 180.0
    road_obj = Road(_profile(road, "grade_deg", deg, False, 0.0),
                    _profile(road, "bank_deg", deg, False, 0.0),
                    _per_wheel(road, "mu", 1.0, False))  # type: ignore[arg-type]
    road.done()
    inp = sec.section("inputs")
    steer = _profile(inp, "steering_wheel_deg", deg, True, 0.0)
    drive = _per_wheel(inp, "drive_torque", 1.0, True, 0.0)
    brake = _per_wheel(inp, "brake_pressure_bar", 1.0e5, True, 0.0)
    target, gain = None, 0.0
    if "speed_control" in inp:
        sc = inp.section("speed_control")
        target = _profile(sc, "target", 1.0, True)
        gain = sc.positive("gain", hi=100.0, unit="1/s")
        sc.done()
    inp.done()
    sens = sec.section("sensors", {})
    noise = sens.number("noise_scale", 1.0, lo=0.0, hi=100.0)
    bias = sens.number("bias_scale", 1.0, lo=0.0, hi=100.0)
    sens.done()
    man = Maneuver(
        name=path.stem,
        description=sec.string("description"),
        duration=sec.number("duration", lo=0.01, hi=600.0, unit="s"),
        initial_speed=sec.number("initial_speed", lo=0.0, hi=70.0, unit="m/s"),
        road=road_obj, steering_wheel=steer, drive_torque=drive, brake_pressure=brake,
        speed_target=target, speed_gain=gain, noise_scale=noise, bias_scale=bias,
        source=str(path),
    )
    sec.done()
    return man
