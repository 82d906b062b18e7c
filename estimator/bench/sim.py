"""Plant simulator speed: real-time factor at N = 1 per manoeuvre, and batch throughput.

The figure is simulated seconds per second of the plant integration alone (RK4 at the plant's
step and truth recording; sensors and CAN encoding are timed separately), best of ``--repeat``
runs, on this machine: by the wall clock, and by the process's CPU time (which a busy machine
inflates less: compare the two to see the load).  Issue 16 asks for at least 30x real time at
N = 1.
"""

from __future__ import annotations

import time

from estimator.bench.report import write_json


def add_arguments(parser) -> None:
    parser.add_argument("--maneuver", action="append",
                        help="manoeuvre(s) to time (default: every shipped one)")
    parser.add_argument("--repeat", type=int, default=3, help="runs per figure, best is kept")
    parser.add_argument("--batch", type=int, default=64, help="batch size for the throughput")
    parser.add_argument("--json", help="also write the figures to this file")


def run(args) -> int:
    from sim.frames import encode_frames
    from sim.maneuver import list_maneuvers, load_maneuver
    from sim.run import simulate_batch

    names = args.maneuver or list_maneuvers()
    figures: dict[str, dict] = {}
    print(f"{'manoeuvre':<22}{'sim s':>7}{'wall s':>8}{'x real':>8}{'cpu s':>8}{'x real':>8}"
          f"{'frames s':>10}")
    for name in names:
        man = load_maneuver(name)
        runs = [simulate_batch(man, [0]) for _ in range(max(args.repeat, 1))]
        wall = min(r.wall_time for r in runs)
        cpu = min(r.cpu_time for r in runs)
        res = runs[0]
        t0 = time.perf_counter()
        encode_frames(res.truth["t"][0], {k: v[0] for k, v in res.sensors.items()},
                      {k: v[0] for k, v in res.extra.items()})
        enc = time.perf_counter() - t0
        figures[name] = {"simulated_s": man.duration, "plant_wall_s": wall, "plant_cpu_s": cpu,
                         "realtime_factor_wall": man.duration / wall,
                         "realtime_factor_cpu": man.duration / cpu, "encode_wall_s": enc}
        print(f"{name:<22}{man.duration:>7.1f}{wall:>8.3f}{man.duration / wall:>8.1f}"
              f"{cpu:>8.3f}{man.duration / cpu:>8.1f}{enc:>10.3f}")
    worst = min(f["realtime_factor_wall"] for f in figures.values())
    worst_cpu = min(f["realtime_factor_cpu"] for f in figures.values())
    print(f"slowest manoeuvre at N=1: {worst:.1f}x real time by the wall clock, "
          f"{worst_cpu:.1f}x by CPU time")
    man = load_maneuver(names[0])
    n = args.batch
    t0 = time.perf_counter()
    simulate_batch(man, list(range(n)))
    wall = time.perf_counter() - t0
    print(f"batch N={n} on {man.name}: {wall:.2f} s for {n * man.duration:.0f} vehicle-seconds "
          f"({n * man.duration / wall:.0f} vehicle-s per s)")
    figures["_batch"] = {"maneuver": man.name, "n": n, "wall_s": wall,
                         "vehicle_s_per_s": n * man.duration / wall}
    if args.json:
        write_json(args.json, figures)
    return 0
