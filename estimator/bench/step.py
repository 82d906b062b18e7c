"""One full estimator step: N = 1 median and p99 (us), and vehicle-steps/s at N = 10,000.

The step is the facade's (sanitising, the selected variant's observers, validity flags) on
inputs of a moderate left turn with noise, so every branch runs.  Each N = 1 step is timed on
its own with ``time.perf_counter_ns``.  The batch run is split into chunks of steps; the batch
figure is N * steps / wall time of the median chunk (robust to other processes taking the CPU
for a while), with the best chunk and the rate by process CPU time beside it.  Targets
(issue 2, 2-core machine): N = 1 median <= 150 us, N = 10,000 >= 3e6 vehicle-steps/s.
Figures are wall-clock on this machine, shared with whatever else runs on it.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from estimator.bench.report import write_json
from estimator.facade import Estimator
from estimator.observer_config import DEFAULT_OBSERVER, load_observer_config
from estimator.vehicle_config import DEFAULT_VEHICLE, load_vehicle

TARGET_N1_MEDIAN_US = 8.0
"""Fused step at N = 1, median (us): the target of docs/performance.md (``## Targets``)."""
TARGET_BATCH = 10e6
"""Vehicle-steps per second at N = 10,000 (fused): the same table's target."""


def add_arguments(parser) -> None:
    parser.add_argument("--vehicle", default=str(DEFAULT_VEHICLE), help="vehicle parameters")
    parser.add_argument("--observer", default=str(DEFAULT_OBSERVER), help="observer config")
    parser.add_argument("--mode", help="variant to time (default: the config's mode)")
    parser.add_argument("--dt", type=float, help="override the config's step, s")
    parser.add_argument("--steps", type=int, default=20000, help="timed steps at N = 1")
    parser.add_argument("--batch", type=int, default=10000, help="vehicles in the batch run")
    parser.add_argument("--batch-steps", type=int, default=300, help="steps of the batch run")
    parser.add_argument("--chunk", type=int, default=20, help="steps per timed batch chunk")
    parser.add_argument("--json", help="also write the figures to this file")


def _inputs(est: Estimator, rng: np.random.Generator) -> None:
    i, n = est.inputs, est.n
    i.wheel_speed[:] = 15.0 / 0.315 + rng.normal(0.0, 0.05, (n, 4))
    i.motor_torque[:] = 30.0 + rng.normal(0.0, 2.0, (n, 4))
    i.brake_pressure[:] = 0.0
    i.ax[:] = rng.normal(0.0, 0.05, n)
    i.ay[:] = 4.0 + rng.normal(0.0, 0.05, n)
    i.yaw_rate[:] = 0.26 + rng.normal(0.0, 0.002, n)
    i.roll_rate[:] = rng.normal(0.0, 0.002, n)
    i.steering_wheel_angle[:] = np.radians(45.0)


def run(args) -> int:
    vehicle = load_vehicle(args.vehicle)
    config = load_observer_config(args.observer, vehicle, mode=args.mode, dt=args.dt)
    rng = np.random.default_rng(0)

    est = Estimator(vehicle, config, 1)
    _inputs(est, rng)
    for _ in range(500):                                  # warm-up
        est.step()
    clock, step = time.perf_counter_ns, est.step
    times = np.empty(args.steps)
    for k in range(args.steps):
        t0 = clock()
        step()
        times[k] = clock() - t0
    times /= 1e3
    n1_median = float(statistics.median(times))
    n1_p99 = float(np.percentile(times, 99))

    big = Estimator(vehicle, config, args.batch)
    _inputs(big, rng)
    for _ in range(10):
        big.step()
    chunks = max(1, args.batch_steps // args.chunk)
    wall, cpu = np.empty(chunks), np.empty(chunks)
    for c in range(chunks):
        t0, p0 = time.perf_counter(), time.process_time()
        for _ in range(args.chunk):
            big.step()
        wall[c], cpu[c] = time.perf_counter() - t0, time.process_time() - p0
    per_step = float(np.median(wall)) / args.chunk
    rate = args.batch / per_step
    best = args.batch * args.chunk / float(wall.min())
    rate_cpu = args.batch * args.chunk / float(np.median(cpu))

    figures = {
        "mode": config.mode,
        "dt_s": config.dt,
        "n1_median_us": n1_median,
        "n1_p99_us": n1_p99,
        "n1_steps": args.steps,
        "batch_n": args.batch,
        "batch_steps": chunks * args.chunk,
        "batch_step_ms": per_step * 1e3,
        "batch_vehicle_steps_per_s": rate,
        "batch_best_vehicle_steps_per_s": best,
        "batch_cpu_vehicle_steps_per_s": rate_cpu,
        "target_n1_median_us": TARGET_N1_MEDIAN_US,
        "target_batch_vehicle_steps_per_s": TARGET_BATCH,
    }
    print(f"estimator step, mode {config.mode}, dt {config.dt:g} s")
    print(f"  N = 1:      median {n1_median:7.1f} us   p99 {n1_p99:7.1f} us   "
          f"({args.steps} steps; target median <= {TARGET_N1_MEDIAN_US:g} us)")
    print(f"  N = {args.batch}: {rate / 1e6:6.2f} M vehicle-steps/s median chunk "
          f"({per_step * 1e3:.2f} ms per step; best {best / 1e6:.2f} M, by CPU time "
          f"{rate_cpu / 1e6:.2f} M; target >= {TARGET_BATCH / 1e6:g} M)")
    if args.json:
        write_json(args.json, figures)
    return 0
