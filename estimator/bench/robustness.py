"""robustness: Monte Carlo of every variant over seeds and model errors, on the batch axis.

N vehicles are simulated at once (``sim.run.simulate_batch``), each with its own seed and its
own plant perturbed against the estimator's vehicle file (:data:`SPREAD`, issue 14): mass
+-15 %, tire grip (the plant's mu scale, which moves the tire's friction and so its effective
stiffness at a given slip) +-20 %, cornering stiffness (the plant's ``cornering_scale``) +-20 %,
inverter torque scale error +-2 %, accelerometer biases a_x and a_y +-0.15 m/s^2, yaw-gyro bias
+-0.005 rad/s, drawn uniformly from a generator of the seed and the manoeuvre's name (the same
vehicles whichever manoeuvres run with it).  The estimator keeps the nominal parameters, and,
to perturb each wheel's effective rolling radius by +-2 % independently, each wheel-speed
sensor is scaled by its own (1 + e_R) before the estimator sees it.  Every variant then runs
the N vehicles as one batch through the facade (the batch path feeds the sensor values
directly: no CAN quantization, unlike ``estimator bench accuracy``).  Printed: the median and
95th percentile over the N runs of each signal's RMS error (units as the accuracy benchmark:
m/s, N, deg, deg/s).

``--prelude NAME`` (default ``drive_cycle``, ``none`` for no prelude): before each manoeuvre,
every variant with a self-calibration (``est.variant.calibration``, the ``fused`` mode) first
drives the same perturbed vehicles through that manoeuvre (their own seeds, seed + 10 000,
simulated once per manoeuvre and only if some variant needs it), its learnt calibration is
snapshot at the end and restored into the fresh estimator that runs the manoeuvre, as a restart
with a persisted calibration would do.  The learnt values against the plants' truth
(:mod:`.calibration_error`) are printed and written to the JSON's ``calibration``.  A variant
without a calibration runs the manoeuvre alone.

``--exclude NAME`` (repeatable) draws that perturbation at its nominal value for every vehicle
(:func:`exclude`; ``radius_mean``: the four wheels' common part of the radius error, what no
sensor here observes), so that a tail can be traced to what causes it: the same draws with
that part removed.

``--vehicle NAME`` perturbs one of the reference vehicles of :mod:`sim.vehicles` (``all``: each
of them in turn) against its own vehicle file, which the estimator then reads; the JSON holds
``vehicles[NAME]["results"]`` (and ``["calibration"]``).  Without it: the saloon and
``config/vehicle.yaml``, the JSON ``results[manoeuvre][variant][signal]`` as before, and
``calibration[manoeuvre][variant][quantity]``.
"""

from __future__ import annotations

import argparse
import sys
import zlib

import numpy as np

from estimator.bench import calibration_error
from estimator.bench.accuracy import ANGLES, SETTLE_ROAD_S, SETTLE_S, SIGNALS, UNITS
from estimator.bench.report import write_json

DEFAULT_MANEUVERS = ("paper_slalom", "paper_sudden_steer", "braking_downhill")
SPREAD = {"mass": 0.15, "mu_scale": 0.20, "cornering_scale": 0.20, "torque_scale_error": 0.02,
          "imu_bias_ax": 0.15, "imu_bias_ay": 0.15, "imu_bias_yaw_rate": 0.005, "radius": 0.02}
"""Half-width of each uniform perturbation: relative for mass, mu_scale, cornering_scale and
radius (each wheel's own), -, m/s^2 for the accelerometer biases, rad/s for the gyro's."""
DEFAULT_PRELUDE = "drive_cycle"
PRELUDE_SEED_OFFSET = 10_000
"""The prelude of vehicle ``seed`` runs with seed ``seed + PRELUDE_SEED_OFFSET`` (its own
sensor noise, the same perturbed plant)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("-n", type=int, default=32, help="vehicles per manoeuvre (default 32)")
    parser.add_argument("--maneuver", action="append",
                        help=f"manoeuvre (repeatable; default {', '.join(DEFAULT_MANEUVERS)})")
    parser.add_argument("--variant", action="append", help="only this variant (repeatable)")
    parser.add_argument("--seconds", type=float, default=None,
                        help="cut each manoeuvre (not the prelude) to its first SECONDS")
    parser.add_argument("--seed", type=int, default=0, help="first seed (default 0)")
    parser.add_argument("--json", metavar="FILE", help="write the distribution as JSON")
    parser.add_argument("--prelude", default=DEFAULT_PRELUDE, metavar="MANOEUVRE",
                        help="drive this first and restore the learnt calibration into the "
                             f"estimator of each manoeuvre (default {DEFAULT_PRELUDE}; none: "
                             "no prelude)")
    parser.add_argument("--exclude", action="append", default=[], metavar="NAME",
                        choices=sorted(EXCLUDABLE),
                        help="draw this perturbation at its nominal value (repeatable): "
                             + ", ".join(sorted(EXCLUDABLE)) + " (radius_mean: the four "
                             "wheels' common part of the radius error)")
    parser.add_argument("--vehicle", metavar="NAME",
                        help="reference vehicle of sim/vehicles.py (saloon, compact, suv) or all "
                             "(default: the saloon; with it the JSON is keyed by vehicle)")


def maneuver_rng(seed: int, name: str) -> np.random.Generator:
    """The generator of one manoeuvre's perturbations, from the seed and the manoeuvre's name
    alone: a manoeuvre draws the same vehicles on its own (``--maneuver``) as among others."""
    return np.random.default_rng([seed, zlib.crc32(name.encode())])


def perturbations(n: int, rng: np.random.Generator, vehicle) -> dict[str, np.ndarray]:
    """The overrides for simulate_batch, each (n,), plus ``radius`` (n, 4): each wheel-speed
    sensor's relative scale error e_R (:func:`with_radius_error`)."""
    u = lambda *shape: rng.uniform(-1.0, 1.0, (n, *shape))  # noqa: E731
    return {
        "mass": vehicle.mass * (1.0 + SPREAD["mass"] * u()),
        "mu_scale": 1.0 + SPREAD["mu_scale"] * u(),
        "torque_scale_error": SPREAD["torque_scale_error"] * u(),
        "imu_bias_ax": SPREAD["imu_bias_ax"] * u(),
        "imu_bias_yaw_rate": SPREAD["imu_bias_yaw_rate"] * u(),
        "radius": SPREAD["radius"] * u(4),
        "imu_bias_ay": SPREAD["imu_bias_ay"] * u(),
        "cornering_scale": 1.0 + SPREAD["cornering_scale"] * u(),
    }


EXCLUDABLE = frozenset(SPREAD) | {"radius_mean"}
"""What ``--exclude`` takes: a perturbation of SPREAD, or ``radius_mean``."""


def exclude(pert: dict[str, np.ndarray], names, vehicle) -> dict[str, np.ndarray]:
    """:func:`perturbations`' ``pert`` with each of ``names`` (of EXCLUDABLE) at its nominal
    value (the vehicle file's mass, scales 1, errors and biases 0) and, for ``radius_mean``,
    each vehicle's mean over its four wheels taken out of ``radius`` (what is left is the
    wheels' spread about their mean, which the self-calibration learns).  The others, and the
    draws, are kept: the same vehicles with those parts removed."""
    out = {k: np.array(v) for k, v in pert.items()}
    nominal = {"mass": vehicle.mass, "mu_scale": 1.0, "cornering_scale": 1.0}
    for name in names:
        if name == "radius_mean":
            out["radius"] -= out["radius"].mean(axis=1, keepdims=True)
        else:
            out[name][...] = nominal.get(name, 0.0)
    return out


def with_radius_error(sensors: dict[str, np.ndarray], radius: np.ndarray) -> dict:
    """``sensors`` (batch arrays (n, samples[, 4])) with each wheel speed scaled by
    (1 + radius) (n, 4): a wheel whose effective rolling radius is (1 + e_R) times smaller
    than the vehicle file's turns that much faster at the same speed."""
    out = dict(sensors)
    out["wheel_speed"] = sensors["wheel_speed"] * (1.0 + radius)[:, None, :]
    return out


def estimator_for(mode: str, vehicle, observer, n: int):
    """A facade of n vehicles for ``mode``, with ``observer`` (an ObserverConfig) read again
    for ``vehicle`` and ``mode`` at its dt when its mode differs."""
    from estimator.facade import Estimator
    from estimator.observer_config import load_observer_config

    if mode != observer.mode:
        observer = load_observer_config(observer.source, vehicle, mode=mode, dt=observer.dt)
    return Estimator(vehicle, observer, n)


def calibration_of(est):
    """The estimator's self-calibration (snapshot, valid_snapshot, restore), or None for a
    variant without one."""
    return getattr(est.variant, "calibration", None)


def drive(est, sensors: dict, record: bool = True) -> dict[str, np.ndarray]:
    """Every sample of ``sensors`` (arrays (n, samples[, 4])) through ``est``, one step each;
    returns the estimates (n, samples[, 4]) per signal (nothing unless ``record``)."""
    from estimator.facade import INPUTS

    n, samples = sensors["ax"].shape[:2]
    keys = SIGNALS if record else ()
    out = {key: np.empty((n, samples, 4) if key in ("fx", "fy") else (n, samples))
           for key in keys}
    for k in range(samples):
        for name, _ in INPUTS:
            getattr(est.inputs, name)[...] = sensors[name][:, k]
        est.step()
        for key in keys:
            out[key][:, k] = getattr(est.outputs, key)
    return out


def run_batch(mode: str, sensors: dict, vehicle, observer,
              calibration: tuple[dict, dict] | None = None) -> dict[str, np.ndarray]:
    """Every vehicle of ``sensors`` (arrays (n, samples[, 4])) through one facade of n
    (:func:`estimator_for`); returns the estimates (n, samples[, 4]) per signal.
    ``calibration`` (values, valid) of a snapshot (:func:`learn`) is restored into the
    estimator before its first step, where the variant has a calibration."""
    est = estimator_for(mode, vehicle, observer, sensors["ax"].shape[0])
    cal = calibration_of(est)
    if calibration is not None and cal is not None:
        cal.restore(*calibration)
    return drive(est, sensors)


def snapshot(cal) -> tuple[dict, dict]:
    """Copies of a calibration's learnt values and validity flags (values, valid)."""
    return ({k: np.array(v) for k, v in cal.snapshot().items()},
            {k: np.array(v) for k, v in cal.valid_snapshot().items()})


def learn(est, sensors: dict) -> tuple[dict, dict]:
    """The calibration (values, valid) that ``est``, an estimator with a calibration, holds
    after driving ``sensors`` (the prelude)."""
    drive(est, sensors, record=False)
    return snapshot(calibration_of(est))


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
    from sim.maneuver import load_maneuver
    from sim.vehicles import select

    try:
        refs = select(args.vehicle) if args.vehicle else [None]
    except ValueError as exc:
        print(f"estimator bench robustness: --vehicle: {exc}", file=sys.stderr)
        return 2
    prelude = None if args.prelude == "none" else load_maneuver(args.prelude)
    doc: dict = {"n": args.n, "spread": SPREAD, "units": UNITS,
                 "prelude": prelude.name if prelude else None,
                 "excluded": sorted(set(args.exclude))}
    vehicles: dict = {}
    print(f"Monte Carlo, N = {args.n} per manoeuvre; RMS error median / 95th percentile "
          f"(m/s, N, deg, deg/s); prelude: {prelude.name if prelude else 'none'}"
          + (f"; at nominal: {', '.join(sorted(set(args.exclude)))}" if args.exclude else ""))
    for ref in refs:
        print()
        if ref is not None:
            print(f"vehicle {ref.name} ({ref.description}): {ref.files}\n")
        results, learnt = _run_vehicle(args, ref, prelude)
        if ref is None:
            doc["results"] = results
            doc["calibration"] = learnt
        else:
            vehicles[ref.name] = {"results": results, "calibration": learnt,
                                  "vehicle_file": str(ref.vehicle_file),
                                  "plant_file": str(ref.plant_file)}
    if args.vehicle:
        doc["vehicles"] = vehicles
    if args.json:
        write_json(args.json, doc)
    return 0


def _run_vehicle(args, ref, prelude) -> tuple[dict, dict]:
    """Every manoeuvre and variant on one reference vehicle (None: the saloon, the shipped
    files), each variant with a calibration after ``prelude`` (a Maneuver, or None); prints
    the tables and returns ({manoeuvre: {variant: {signal: stats}}},
    {manoeuvre: {variant: {quantity: stats}}})."""
    import dataclasses

    from estimator.observer_config import load_observer_config
    from estimator.variants import VARIANTS
    from estimator.vehicle_config import load_vehicle
    from sim.maneuver import load_maneuver
    from sim.plant_params import load_plant
    from sim.run import simulate_batch
    from sim.vehicles import DEFAULT_REFERENCE, reference_vehicle

    files = ref or reference_vehicle(DEFAULT_REFERENCE)
    vehicle = load_vehicle(files.vehicle_file)
    observer = load_observer_config(vehicle=vehicle)
    variants = args.variant or list(VARIANTS)
    seeds = list(range(args.seed, args.seed + args.n))
    results: dict = {}
    learnt: dict = {}
    rows: list[str] = []
    print("| manoeuvre | variant | " + " | ".join(SIGNALS) + " |")
    print("|" + "---|" * (len(SIGNALS) + 2))
    for name in args.maneuver or DEFAULT_MANEUVERS:
        man = load_maneuver(name)
        if args.seconds:
            man = dataclasses.replace(man, duration=min(man.duration, args.seconds))
        pert = exclude(perturbations(args.n, maneuver_rng(args.seed, name), vehicle),
                       args.exclude, vehicle)
        radius = pert.pop("radius")
        sim = simulate_batch(man, seeds, pert, vehicle=files.vehicle_file,
                             plant=files.plant_file)
        sensors = with_radius_error(sim.sensors, radius)
        prelude_sensors = None          # simulated at the first variant that learns
        t = sim.truth["t"][0] if sim.truth["t"].ndim == 2 else sim.truth["t"]
        results[name] = {}
        for mode in variants:
            calibration = None
            est = estimator_for(mode, vehicle, observer, args.n) if prelude else None
            if est is not None and calibration_of(est) is not None:
                if prelude_sensors is None:
                    pre = simulate_batch(prelude, [s + PRELUDE_SEED_OFFSET for s in seeds], pert,
                                         vehicle=files.vehicle_file, plant=files.plant_file)
                    prelude_sensors = with_radius_error(pre.sensors, radius)
                nominal = snapshot(calibration_of(est))[0]
                calibration = learn(est, prelude_sensors)
                truth = calibration_error.calibration_truth(
                    pert, radius, vehicle, load_plant(files.plant_file).tire.pky2)
                errors = calibration_error.learnt_errors(*calibration, truth, nominal)
                learnt.setdefault(name, {})[mode] = errors
                rows += calibration_error.table_rows(name, mode, errors)
            estimates = run_batch(mode, sensors, vehicle, observer, calibration)
            rms = rms_per_vehicle(t, estimates, sim.truth)
            stats = {k: {"median": float(np.median(v)), "p95": float(np.percentile(v, 95))}
                     for k, v in rms.items()}
            results[name][mode] = stats
            cells = [f"{stats[k]['median']:.3g} / {stats[k]['p95']:.3g}" for k in SIGNALS]
            print(f"| {name} | {mode} | " + " | ".join(cells) + " |")
            print(f"{files.name} {name} {mode}: done", file=sys.stderr)
    if rows:
        print(f"\nLearnt calibration after {prelude.name} against the truth, |error| median / "
              "95th percentile over every vehicle (and wheel, axle); scales -, accelerometer "
              "biases m/s^2, gyro bias rad/s:\n")
        print(calibration_error.TABLE_HEADER)
        print("\n".join(rows))
    return results, learnt
