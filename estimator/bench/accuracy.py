"""accuracy: RMS and max error of every variant on every manoeuvre, through the CAN path.

Every manoeuvre of ``sim/maneuvers/`` is simulated with a fixed seed; its frames (DBC
quantization, cycle times, counters, checksums) are decoded by the real CAN edge with the mapping
of ``config/service.yaml`` into the facade's inputs, and the facade steps at the observer config's
``dt`` in the frames' time, once per variant.  Errors are taken against the simulator's truth
interpolated to the step times, after ``SETTLE_S`` (``SETTLE_ROAD_S`` for grade and bank: "once
converged").  Units: m/s, N, and degrees (deg/s for the yaw rate).

``--vehicle NAME`` simulates one of the reference vehicles of :mod:`sim.vehicles` (``all``: every
one) and points the estimator at that car's vehicle file (:func:`service_for`: the service config
as loaded, with the vehicle, its observer gains and its input mapping re-derived; the shipped
files are not changed); the JSON then holds ``vehicles[NAME]`` with that car's ``results``.
Without it the saloon runs with the config's own vehicle file and the JSON keeps its shape
``results[manoeuvre][variant][signal]``.  Beside the signals ({"rms", "max"}) each variant has
the per-wheel force figures ``fx_wheel`` and ``fy_wheel`` ({"rms", "bias", "peak", "rms_pct"},
lists in wheel order: :func:`wheel_errors`), printed as a second table.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

from estimator.bench.report import write_json
from estimator.resources import CONFIG_DIR

SIGNALS = ("vx", "vy", "beta", "yaw_rate", "roll", "fx", "fy", "grade", "bank")
"""Signal names of the JSON and the table, in order."""
ANGLES = frozenset({"beta", "yaw_rate", "roll", "grade", "bank"})
"""Signals reported in degrees (deg/s for the yaw rate)."""
UNITS = {"vx": "m/s", "vy": "m/s", "beta": "deg", "yaw_rate": "deg/s", "roll": "deg",
         "fx": "N", "fy": "N", "grade": "deg", "bank": "deg"}
WHEELS = ("fl", "fr", "rl", "rr")
"""Wheel labels of the per-wheel figures, in wheel order (estimator.conventions)."""
PER_WHEEL = ("fx_wheel", "fy_wheel")
"""Per-wheel entries beside SIGNALS in each variant's errors (see :func:`wheel_errors`)."""
SETTLE_S = 1.0
"""Start-up time left out of every error, s (the filters start from the first wheel speeds)."""
SETTLE_ROAD_S = 3.0
"""Time left out of the grade and bank errors, s ("once converged")."""
SEED = 0
QUICK = {"paper_slalom": 8.0, "paper_sudden_steer": 9.0, "banked_turn": 6.0,
         "ice_acceleration": 6.0, "braking_downhill": 6.0, "standstill_banked": 4.0}
"""``--quick`` (and the regression test): manoeuvre -> simulated seconds, from its start."""
DEFAULT_SERVICE = CONFIG_DIR / "service.yaml"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", metavar="FILE", help="write the results as JSON")
    parser.add_argument("--plots", metavar="DIR", help="write PNG figures (needs matplotlib)")
    parser.add_argument("--quick", action="store_true",
                        help="short runs: " + ", ".join(f"{m} {s:g} s" for m, s in QUICK.items()))
    parser.add_argument("--seed", type=int, default=SEED, help="simulator seed (default 0)")
    parser.add_argument("--maneuver", action="append", help="only this manoeuvre (repeatable)")
    parser.add_argument("--variant", action="append", help="only this variant (repeatable)")
    parser.add_argument("--config", default=str(DEFAULT_SERVICE),
                        help="service config with the CAN mapping (default config/service.yaml)")
    parser.add_argument("--vehicle", metavar="NAME",
                        help="reference vehicle of sim/vehicles.py (saloon, compact, suv) or all; "
                             "the estimator reads that car's vehicle file and the JSON is keyed "
                             "by vehicle (default: the saloon, the config's vehicle file)")


# -- the estimator's config for a car and a mode ------------------------------------------------

def service_for(service, vehicle_file=None, mode: str | None = None):
    """``service`` (a loaded ServiceConfig) with the estimator reading ``vehicle_file`` instead of
    the vehicle file the config names, and running observer ``mode``.  What depends on them is
    derived again from the files ``service`` came from: the observer config is read and checked
    for that vehicle and mode at the same dt, and the input mapping is resolved again when the
    wheel radius differs (linear wheel-speed units).  No file is written or changed."""
    from estimator.canbus.mapping import load_input_mapping
    from estimator.observer_config import load_observer_config
    from estimator.vehicle_config import load_vehicle
    from estimator.yamlfile import read_yaml

    mode = mode or service.observer.mode
    if vehicle_file is None and mode == service.observer.mode:
        return service
    vehicle = service.vehicle if vehicle_file is None else load_vehicle(vehicle_file)
    observer = load_observer_config(service.observer.source, vehicle, mode=mode,
                                    dt=service.observer.dt)
    inputs = service.inputs
    if vehicle.effective_radius != service.vehicle.effective_radius:
        inputs = load_input_mapping(read_yaml(service.source).section("inputs"),
                                    vehicle.effective_radius)
    return dataclasses.replace(service, vehicle=vehicle, observer=observer, inputs=inputs)


# -- running the estimator on frames ------------------------------------------------------------

def estimate_from_frames(frames, service, mode: str) -> dict:
    """Run ``frames`` through the service's frame-time path (estimator.service.loop.Service with
    no bus: the CAN edge decodes, the facade steps at every deadline, the outputs are encoded)
    with the observer ``mode``.

    Returns ``{"t": (k,), SIGNAL: (k,) or (k, 4)}`` in SI, one row per estimator cycle, and
    ``"mass"``: the vehicle mass (kg) the estimator ran with."""
    from estimator.service.loop import Service

    svc = Service(service_for(service, mode=mode), None)
    out = svc.est.outputs
    times: list[float] = []
    rows = {key: [] for key in SIGNALS}
    reads = [(rows[key], getattr(out, key)) for key in SIGNALS]

    def record(now: float) -> None:
        times.append(now)
        for row, arr in reads:
            row.append(arr[0].copy() if arr.ndim == 2 else float(arr[0]))

    svc.on_cycle.append(record)
    svc.play_all(frames)
    res = {"t": np.asarray(times), "mass": float(svc.est.vehicle.mass)}
    for key in SIGNALS:
        res[key] = np.asarray(rows[key])
    return res


def truth_at(truth: dict, t: np.ndarray) -> dict:
    """The simulator's truth signals linearly interpolated to the estimator's step times."""
    res = {}
    for key in SIGNALS:
        src = truth[key]
        if src.ndim == 2:
            res[key] = np.stack([np.interp(t, truth["t"], src[:, j]) for j in range(4)], axis=1)
        else:
            res[key] = np.interp(t, truth["t"], src)
    return res


def errors(t: np.ndarray, est: dict, truth: dict) -> dict:
    """{SIGNAL: {"rms": x, "max": x}} over the settled part; angles in degrees."""
    res = {}
    for key in SIGNALS:
        start = SETTLE_ROAD_S if key in ("grade", "bank") else SETTLE_S
        keep = t >= start
        err = est[key][keep] - truth[key][keep]
        if key in ANGLES:
            err = np.degrees(err)
        finite = np.isfinite(err)
        if not finite.all():
            res[key] = {"rms": math.inf, "max": math.inf}
            continue
        res[key] = {"rms": float(np.sqrt(np.mean(err ** 2))), "max": float(np.max(np.abs(err)))}
    res.update(wheel_errors(t, est, truth))
    return res


def wheel_errors(t: np.ndarray, est: dict, truth: dict) -> dict:
    """Per-wheel force figures over the settled part: ``fx_wheel`` and ``fy_wheel``, each
    {"rms": [4], "bias": [4] (mean error), "peak": [4] (the wheel's peak |truth|), "rms_pct":
    [4] (RMS as % of that peak)}, N and %, in wheel order."""
    keep = t >= SETTLE_S
    res = {}
    for key in ("fx", "fy"):
        err = est[key][keep] - truth[key][keep]
        peak = np.max(np.abs(truth[key][keep]), axis=0) if keep.any() else np.zeros(4)
        rms = np.sqrt(np.mean(err ** 2, axis=0))
        res[key + "_wheel"] = {"rms": rms.tolist(), "bias": np.mean(err, axis=0).tolist(),
                               "peak": peak.tolist(),
                               "rms_pct": (100.0 * rms / np.maximum(peak, 1.0)).tolist()}
    return res


def mean_speed(truth: dict, t: np.ndarray) -> float:
    keep = t >= SETTLE_S
    return float(np.mean(np.abs(truth["vx"][keep])))


# -- presentation -------------------------------------------------------------------------------

def markdown_table(results: dict) -> str:
    """One row per manoeuvre and variant, RMS / max per signal."""
    head = "| manoeuvre | variant | " + " | ".join(
        f"{s} [{UNITS[s]}] rms / max" for s in SIGNALS) + " |"
    lines = [head, "|" + "---|" * (len(SIGNALS) + 2)]
    for man, by_variant in results.items():
        for variant, sig in by_variant.items():
            cells = []
            for s in SIGNALS:
                v = sig[s]
                fmt = "{:.0f}" if s in ("fx", "fy") else "{:.3f}"
                cells.append(f"{fmt.format(v['rms'])} / {fmt.format(v['max'])}")
            lines.append(f"| {man} | {variant} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def wheel_table(results: dict) -> str:
    """One row per manoeuvre and variant: per-wheel F_x RMS (bias) N, F_y RMS as % of that
    wheel's peak |F_y|, in wheel order FL FR RL RR."""
    lines = ["| manoeuvre | variant | F_x rms (bias) [N] FL / FR / RL / RR | "
             "F_y rms [% of wheel peak] FL / FR / RL / RR |", "|---|---|---|---|"]
    for man, by_variant in results.items():
        for variant, sig in by_variant.items():
            fx, fy = sig["fx_wheel"], sig["fy_wheel"]
            pairs = zip(fx["rms"], fx["bias"], strict=True)
            cx = " / ".join(f"{r:.0f} ({b:+.0f})" for r, b in pairs)
            cy = " / ".join(f"{p:.1f}" for p in fy["rms_pct"])
            lines.append(f"| {man} | {variant} | {cx} | {cy} |")
    return "\n".join(lines)


def evaluate(maneuver: str, variants, service, seed: int = SEED,
             duration: float | None = None, reference=None) -> tuple[dict, np.ndarray, dict, dict]:
    """Simulate ``maneuver`` (its YAML name; cut to ``duration`` s if given) with ``seed`` on the
    reference vehicle ``reference`` (a :class:`sim.vehicles.ReferenceVehicle`; default the
    saloon) and run every variant on its frames with ``service`` (which names the estimator's
    vehicle file: see :func:`service_for`).  Returns (errors by variant, step times, truth at
    those times, estimates by variant)."""
    from sim.maneuver import load_maneuver
    from sim.run import simulate
    from sim.vehicles import DEFAULT_REFERENCE, reference_vehicle

    ref = reference or reference_vehicle(DEFAULT_REFERENCE)
    man = load_maneuver(maneuver)
    if duration is not None:
        man = dataclasses.replace(man, duration=min(man.duration, duration))
    sim = simulate(man, seed=seed, vehicle=ref.vehicle_file, plant=ref.plant_file)
    by_variant, estimates = {}, {}
    t = truth = None
    for variant in variants:
        est = estimate_from_frames(sim.frames, service, variant)
        if truth is None:
            t = est["t"]
            truth = truth_at(sim.truth, t)
        by_variant[variant] = errors(t, est, truth)
        estimates[variant] = est
    return by_variant, t, truth, estimates


def run(args) -> int:
    from estimator.service_config import load_service_config
    from estimator.variants import VARIANTS
    from sim.maneuver import list_maneuvers
    from sim.vehicles import select

    service = load_service_config(args.config)
    if args.maneuver:
        cases = {m: (QUICK[m] if args.quick and m in QUICK else None) for m in args.maneuver}
    else:
        cases = dict(QUICK) if args.quick else {m: None for m in list_maneuvers()}
    variants = args.variant or list(VARIANTS)
    try:
        refs = select(args.vehicle) if args.vehicle else [None]
    except ValueError as exc:
        print(f"estimator bench accuracy: --vehicle: {exc}", file=sys.stderr)
        return 2
    print(f"Errors against the simulator's truth (seed {args.seed}): RMS / max; SI units, angles "
          f"in deg, yaw rate in deg/s; grade and bank after {SETTLE_ROAD_S:g} s, the rest after "
          f"{SETTLE_S:g} s.")
    vehicles: dict = {}
    for ref in refs:
        config = service if ref is None else service_for(service, ref.vehicle_file)
        results, speeds, masses = _run_vehicle(args, ref, config, cases, variants)
        print()
        if ref is not None:
            print(f"vehicle {ref.name} ({ref.description}): {ref.files}")
            print()
            vehicles[ref.name] = {"results": results, "mean_speed_mps": speeds,
                                  "vehicle_file": str(ref.vehicle_file),
                                  "plant_file": str(ref.plant_file),
                                  "estimator_mass_kg": masses}
        print(markdown_table(results))
        print()
        print(wheel_table(results))
    if args.json:
        doc = ({"vehicles": vehicles} if args.vehicle else
               {"results": results, "mean_speed_mps": speeds})
        doc.update(seed=args.seed, quick=bool(args.quick), units=UNITS)
        write_json(args.json, doc)
    return 0


def _run_vehicle(args, ref, service, cases: dict, variants) -> tuple[dict, dict, dict]:
    """Every case on one vehicle: (errors by manoeuvre and variant, mean speed by manoeuvre,
    the estimator's vehicle mass by variant)."""
    results: dict = {}
    speeds: dict = {}
    masses: dict = {}
    label = f"{ref.name} " if ref is not None else ""
    for man, duration in cases.items():
        by_variant, t, truth, estimates = evaluate(man, variants, service, args.seed, duration,
                                                   ref)
        results[man] = by_variant
        speeds[man] = mean_speed(truth, t)
        masses.update({v: est["mass"] for v, est in estimates.items()})
        print(f"{label}{man}: done", file=sys.stderr)
        if args.plots:
            from estimator.plots import plot_errors, plot_maneuver
            out_dir = Path(args.plots) / ref.name if ref is not None else Path(args.plots)
            plot_maneuver(man, t, truth, estimates, out_dir)
            plot_errors(man, t, truth, estimates, out_dir)
    return results, speeds, masses
