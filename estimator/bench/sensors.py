"""What each optional sensor costs: RMS per output with it missing, mode ``fused``.

Each optional input of :data:`estimator.signals.INPUTS` (``required`` False) is left out the
way the CAN edge leaves out an input the mapping does not carry: it reads 0.  One facade batch
per manoeuvre on the simulator's sensors: vehicle 0 has every sensor, vehicle 1 + j lacks the
j-th optional one.  RMS as ``estimator bench accuracy`` (after SETTLE_S, SETTLE_ROAD_S for
grade and bank; angles in degrees), over every sample whether flagged valid or not; the table
also says which outputs the facade flags unavailable without that sensor
(:func:`estimator.signals.available`).
"""

from __future__ import annotations

import argparse
import dataclasses
import json

import numpy as np

from estimator import signals
from estimator.bench.accuracy import QUICK, SIGNALS, UNITS, errors

OPTIONAL = tuple(i.name for i in signals.INPUTS if not i.required)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--vehicle", default="saloon", metavar="NAME",
                        help="reference vehicle of sim/vehicles.py, or all (default saloon)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true",
                        help="the accuracy bench's quick manoeuvres and lengths")
    parser.add_argument("--json", metavar="FILE", help="also write the figures here")


def missing_sensor_errors(ref, maneuver: str, seconds: float | None, seed: int) -> dict:
    """{case: {signal: rms}} for "all" and each missing optional input."""
    from estimator.facade import INPUTS, Estimator
    from estimator.observer_config import load_observer_config
    from estimator.vehicle_config import load_vehicle
    from sim.maneuver import load_maneuver
    from sim.run import simulate

    man = load_maneuver(maneuver)
    if seconds is not None:
        man = dataclasses.replace(man, duration=seconds)
    vehicle = load_vehicle(ref.vehicle_file)
    est = Estimator(vehicle, load_observer_config(vehicle=vehicle), 1 + len(OPTIONAL))
    res = simulate(man, seed=seed, vehicle=ref.vehicle_file, plant=ref.plant_file,
                   frames=False)
    t = res.truth["t"]
    rows = {key: [] for key in SIGNALS}
    for k in range(len(t)):
        for name, _ in INPUTS:
            getattr(est.inputs, name)[:] = res.sensors[name][k]
        for j, name in enumerate(OPTIONAL):
            getattr(est.inputs, name)[1 + j] = 0.0
        est.step()
        for key in SIGNALS:
            rows[key].append(getattr(est.outputs, key).copy())
    arrays = {key: np.asarray(v) for key, v in rows.items()}
    out = {}
    for j, case in enumerate(("all",) + OPTIONAL):
        est_j = {key: a[:, j] for key, a in arrays.items()}
        out[case] = {key: e["rms"] for key, e in errors(t, est_j, res.truth).items()}
    return out


def markdown(results: dict) -> str:
    """Worst RMS over the manoeuvres, per vehicle and case, and the outputs lost."""
    head = "| vehicle | missing | " + " | ".join(f"{s} [{UNITS[s]}]" for s in SIGNALS) + \
        " | flagged unavailable |"
    lines = [head, "|" + "---|" * (len(SIGNALS) + 3)]
    mapped_all = {i.name for i in signals.INPUTS}
    for vehicle, by_man in results.items():
        for case in ("all",) + OPTIONAL:
            worst = {s: max(by_man[m][case][s] for m in by_man) for s in SIGNALS}
            lost = [o for o, ok in signals.available(mapped_all - {case}, "fused").items()
                    if not ok]
            lines.append(f"| {vehicle} | {'none' if case == 'all' else case} | " + " | ".join(
                f"{worst[s]:.3g}" for s in SIGNALS) + f" | {', '.join(lost) or '-'} |")
    return "\n".join(lines)


def run(args) -> int:
    from sim.maneuver import list_maneuvers
    from sim.vehicles import select

    cases = dict(QUICK) if args.quick else {m: None for m in list_maneuvers()}
    results: dict = {}
    for ref in select(args.vehicle):
        results[ref.name] = {m: missing_sensor_errors(ref, m, s, args.seed)
                             for m, s in cases.items()}
        print(f"{ref.name}: {len(cases)} manoeuvres", flush=True)
    print("Worst RMS over the manoeuvres (fused, seed "
          f"{args.seed}{', quick' if args.quick else ''}):")
    print(markdown(results))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"seed": args.seed, "quick": bool(args.quick), "units": UNITS,
                       "results": results}, f, indent=1)
    return 0
