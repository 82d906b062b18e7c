"""robustness: Monte Carlo of every variant over seeds and model errors, on the batch axis.

N vehicles are simulated at once (``sim.run.simulate_batch``), each with its own seed and its
own plant perturbed against the estimator's vehicle file: mass +-10 %, tire grip (the plant's
mu scale, which moves the tire's friction and so its effective stiffness at a given slip)
+-20 %, inverter torque scale error +-2 %, accelerometer bias +-0.1 m/s^2, yaw-gyro bias
+-0.005 rad/s, drawn uniformly from a generator of the seed and the manoeuvre's name (the same
vehicles whichever manoeuvres run with it).  The estimator keeps the nominal parameters, and,
to perturb the effective rolling radius by +-1 %, the wheel-speed sensors are scaled by
(1 + e_R) before the estimator sees them.  Every variant then runs the N vehicles as one batch
through the facade (the batch path feeds the sensor values directly: no CAN quantization,
unlike ``estimator bench accuracy``).  Printed: the median and 95th percentile over the N runs
of each signal's RMS error (units as the accuracy benchmark: m/s, N, deg, deg/s).

``--vehicle NAME`` perturbs one of the reference vehicles of :mod:`sim.vehicles` (``all``: each
of them in turn) against its own vehicle file, which the estimator then reads; the JSON holds
``vehicles[NAME]["results"]``.  Without it: the saloon and ``config/vehicle.yaml``, the JSON
``results[manoeuvre][variant][signal]`` as before.
"""

from __future__ import annotations

import argparse
import sys
import zlib

import numpy as np

from estimator.bench.accuracy import ANGLES, SETTLE_ROAD_S, SETTLE_S, SIGNALS, UNITS
from estimator.bench.report import write_json

DEFAULT_MANEUVERS = ("paper_slalom", "paper_sudden_steer", "braking_downhill")
SPREAD = {"mass": 0.10, "mu_scale": 0.20, "torque_scale_error": 0.02, "imu_bias_ax": 0.1,
          "imu_bias_yaw_rate": 0.005, "radius": 0.01}
"""Half-width of each uniform perturbation (relative for mass, mu_scale and radius)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("-n", type=int, default=32, help="vehicles per manoeuvre (default 32)")
    parser.add_argument("--maneuver", action="append",
                        help=f"manoeuvre (repeatable; default {', '.join(DEFAULT_MANEUVERS)})")
    parser.add_argument("--variant", action="append", help="only this variant (repeatable)")
    parser.add_argument("--seconds", type=float, default=None,
                        help="cut each manoeuvre to its first SECONDS")
    parser.add_argument("--seed", type=int, default=0, help="first seed (default 0)")
    parser.add_argument("--json", metavar="FILE", help="write the distribution as JSON")
    parser.add_argument("--vehicle", metavar="NAME",
                        help="reference vehicle of sim/vehicles.py (saloon, compact, suv) or all "
                             "(default: the saloon; with it the JSON is keyed by vehicle)")


def maneuver_rng(seed: int, name: str) -> np.random.Generator:
    """The generator of one manoeuvre's perturbations, from the seed and the manoeuvre's name
    alone: a manoeuvre draws the same vehicles on its own (``--maneuver``) as among others."""
    return np.random.default_rng([seed, zlib.crc32(name.encode())])


def perturbations(n: int, rng: np.random.Generator, vehicle) -> dict[str, np.ndarray]:
    """The overrides for simulate_batch plus ``radius`` (relative wheel-speed scale error)."""
    u = lambda: rng.uniform(-1.0, 1.0, n)  # noqa: E731
    return {
        "mass": vehicle.mass * (1.0 + SPREAD["mass"] * u()),
        "mu_scale": 1.0 + SPREAD["mu_scale"] * u(),
        "torque_scale_error": SPREAD["torque_scale_error"] * u(),
        "imu_bias_ax": SPREAD["imu_bias_ax"] * u(),
        "imu_bias_yaw_rate": SPREAD["imu_bias_yaw_rate"] * u(),
        "radius": SPREAD["radius"] * u(),
    }


def run_batch(mode: str, sensors: dict, vehicle, observer) -> dict[str, np.ndarray]:
    """Every vehicle of ``sensors`` (arrays (n, samples[, 4])) through one facade of n, with
    ``observer`` (an ObserverConfig) read again for ``vehicle`` and ``mode`` at its dt when its
    mode differs; returns the estimates (n, samples[, 4]) per signal."""
    from estimator.facade import INPUTS, Estimator
    from estimator.observer_config import load_observer_config

    n, samples = sensors["ax"].shape[:2]
    if mode != observer.mode:
        observer = load_observer_config(observer.source, vehicle, mode=mode, dt=observer.dt)
    est = Estimator(vehicle, observer, n)
    out = {key: np.empty((n, samples, 4) if key in ("fx", "fy") else (n, samples))
           for key in SIGNALS}
    for k in range(samples):
        for name, _ in INPUTS:
            getattr(est.inputs, name)[...] = sensors[name][:, k]
        est.step()
        for key in SIGNALS:
            out[key][:, k] = getattr(est.outputs, key)
    return out


def rms_per_vehicle(t: np.ndarray, est: dict, truth: dict) -> dict[str, np.ndarray]:
    res = {}
    for key in SIGNALS:
        keep = t >= (SETTLE_ROAD_S if key in ("grade", "bank") else SETTLE_S)
        if not keep.any():                     # run shorter than the settling time
            res[key] = np.full(est[key].shape[0], np.nan)
            continue
        err = est[key][:, keep] - truth[key][:, keep]
        if key in ANGLES:
            err = np.degrees(err)
        axes = (1, 2) if err.ndim == 3 else 1
        with np.errstate(over="ignore", invalid="ignore"):
            rms = np.sqrt(np.mean(err ** 2, axis=axes))
        res[key] = np.where(np.isfinite(rms), rms, np.inf)
    return res


def run(args) -> int:
    from sim.vehicles import select

    try:
        refs = select(args.vehicle) if args.vehicle else [None]
    except ValueError as exc:
        print(f"estimator bench robustness: --vehicle: {exc}", file=sys.stderr)
        return 2
    doc: dict = {"n": args.n, "spread": SPREAD, "units": UNITS}
    vehicles: dict = {}
    print(f"Monte Carlo, N = {args.n} per manoeuvre; RMS error median / 95th percentile "
          f"(m/s, N, deg, deg/s)")
    for ref in refs:
        print()
        if ref is not None:
            print(f"vehicle {ref.name} ({ref.description}): {ref.files}\n")
        results = _run_vehicle(args, ref)
        if ref is None:
            doc["results"] = results
        else:
            vehicles[ref.name] = {"results": results, "vehicle_file": str(ref.vehicle_file),
                                  "plant_file": str(ref.plant_file)}
    if args.vehicle:
        doc["vehicles"] = vehicles
    if args.json:
        write_json(args.json, doc)
    return 0


def _run_vehicle(args, ref) -> dict:
    """Every manoeuvre and variant on one reference vehicle (None: the saloon, the shipped
    files); prints the table and returns {manoeuvre: {variant: {signal: stats}}}."""
    import dataclasses

    from estimator.observer_config import load_observer_config
    from estimator.variants import VARIANTS
    from estimator.vehicle_config import load_vehicle
    from sim.maneuver import load_maneuver
    from sim.run import simulate_batch
    from sim.vehicles import DEFAULT_REFERENCE, reference_vehicle

    files = ref or reference_vehicle(DEFAULT_REFERENCE)
    vehicle = load_vehicle(files.vehicle_file)
    observer = load_observer_config(vehicle=vehicle)
    variants = args.variant or list(VARIANTS)
    seeds = list(range(args.seed, args.seed + args.n))
    results: dict = {}
    print("| manoeuvre | variant | " + " | ".join(SIGNALS) + " |")
    print("|" + "---|" * (len(SIGNALS) + 2))
    for name in args.maneuver or DEFAULT_MANEUVERS:
        man = load_maneuver(name)
        if args.seconds:
            man = dataclasses.replace(man, duration=min(man.duration, args.seconds))
        pert = perturbations(args.n, maneuver_rng(args.seed, name), vehicle)
        radius = pert.pop("radius")
        sim = simulate_batch(man, seeds, pert, vehicle=files.vehicle_file,
                             plant=files.plant_file)
        sensors = dict(sim.sensors)
        sensors["wheel_speed"] = sensors["wheel_speed"] * (1.0 + radius)[:, None, None]
        t = sim.truth["t"][0] if sim.truth["t"].ndim == 2 else sim.truth["t"]
        results[name] = {}
        for mode in variants:
            est = run_batch(mode, sensors, vehicle, observer)
            rms = rms_per_vehicle(t, est, sim.truth)
            stats = {k: {"median": float(np.median(v)), "p95": float(np.percentile(v, 95))}
                     for k, v in rms.items()}
            results[name][mode] = stats
            cells = [f"{stats[k]['median']:.3g} / {stats[k]['p95']:.3g}" for k in SIGNALS]
            print(f"| {name} | {mode} | " + " | ".join(cells) + " |")
            print(f"{files.name} {name} {mode}: done", file=sys.stderr)
    return results
