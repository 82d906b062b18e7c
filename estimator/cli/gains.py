"""``estimator gains [--config FILE] [--mode M] [--rate HZ]``: the gains a service config runs
with, each with its rule (:mod:`estimator.gain_rules`) or ``override`` where the observer file
gives a number, and the margin to each stability bound it is checked against.

The vehicle and observer files are those the service config names; ``--rate`` asks for the
gains at another step rate (dt = 1/rate) than the observer file's ``dt``.  A bad file or a gain
that fails its check exits 2 with FILE: KEY: PROBLEM, as ``check-config`` would.
"""

from __future__ import annotations

import sys
from pathlib import Path

from estimator.cli import add_mode_argument
from estimator.gain_rules import (
    lateral_pole,
    roll_frequency,
    wheel_force_floor,
    wheel_slip_rate,
    yaw_pole,
)
from estimator.observer_config import ObserverConfig, load_observer_config
from estimator.service_config import DEFAULT_SERVICE
from estimator.vehicle_config import VehicleParams, load_vehicle
from estimator.yamlfile import read_yaml


def add_parser(sub) -> None:
    p = sub.add_parser("gains", help="print the gains derived from the vehicle and the rate, "
                       "with their rules and stability margins")
    p.add_argument("--config", default=str(DEFAULT_SERVICE), metavar="FILE",
                   help="service config naming the vehicle and observer files "
                        "(default: %(default)s)")
    p.add_argument("--rate", type=float, metavar="HZ",
                   help="step rate to derive and check the gains at (default: 1/dt of the "
                        "observer file)")
    add_mode_argument(p)
    p.set_defaults(func=run)


def _named_file(sec, key: str) -> Path:
    path = Path(sec.string(key))
    return path if path.is_absolute() else Path(sec.file).resolve().parent / path


def run(args) -> int:
    # ConfigError -> exit 2 in estimator.cli.main
    sec = read_yaml(args.config)
    vehicle = load_vehicle(_named_file(sec, "vehicle"))
    dt = None if args.rate is None else 1.0 / args.rate if args.rate > 0 else float("inf")
    observer = load_observer_config(_named_file(sec, "observer"), vehicle, mode=args.mode, dt=dt)
    sys.stdout.write(describe(vehicle, observer))
    return 0


def describe(vehicle: VehicleParams, observer: ObserverConfig) -> str:
    """The table ``estimator gains`` prints."""
    mode, dt = observer.mode, observer.dt
    v_min = getattr(getattr(observer.mode_gains, "base", observer.mode_gains), "v_min", 1.0)
    lines = [f"vehicle   {vehicle.source}",
             f"observer  {observer.source}  mode {mode}  dt {dt:g} s ({1.0 / dt:g} Hz)",
             "vehicle rates: "
             f"wheel slip lambda_w {wheel_slip_rate(vehicle):.1f} 1/s, "
             f"wheel force floor rho_0 {wheel_force_floor(vehicle):.0f} rad/s^2, "
             f"roll sqrt(K/J_x) {roll_frequency(vehicle):.2f} rad/s, "
             f"yaw lambda_r {yaw_pole(vehicle):.2f} 1/s, "
             f"lateral sum(C_alpha)/(m v_min) {lateral_pole(vehicle, v_min):.1f} 1/s", ""]
    rules = observer.rules.get(mode, ())
    if not rules:
        lines.append(f"mode {mode}: no gain of this mode has a rule")
    for r in rules:
        value = (", ".join(f"{x:g}" for x in r.value) if isinstance(r.value, (list, tuple))
                 else f"{r.value:g}")
        source = "rule" if r.derived else "override (the file's value)"
        lines.append(f"{mode}.{r.key} = {value} {r.unit}  [{source}]")
        lines.append(f"    {r.equation}")
        for b in r.bounds:
            lines.append(f"    bound {b.what}: {b.value:.4g} vs {b.limit:.4g}, "
                         f"margin {100.0 * b.margin:.0f} %")
    return "\n".join(lines) + "\n"
