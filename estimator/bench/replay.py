"""Replay speed of one 100 Hz log, and of a fleet of logs on 1 and on 2 worker processes.

One log: the simulator's ``--maneuver`` (every input message each 10 ms) written as a candump
``.log``; :func:`estimator.service.replay.replay` with its CSV, as ``estimator replay`` runs
it, ``--repeat`` times.  Figures: log seconds per wall second (best and median run) and per
second of this process's CPU time (what the replay costs, whatever else runs on the machine),
beside the 1-minute load average; the seconds per cycle of each stage of the best run
(``replay(...).stages``: reading, decoding, the cycles with the estimator step, writing the
CSV), and the per-frame replay (``bulk=False``) of the same log in the same run, for the
ratio.  Target (issue 16): >= 1000x real time.

Fleet: ``--fleet`` logs, each that log's frames ``--fleet-repeat`` times back to back (the
stamps shifted by the log's span each time: a fleet log is minutes long, not seconds, so the
figure is the replays and not the scheduler's overhead per task), replayed by
:func:`estimator.fleet_run.run_fleet` on a
:class:`dask.distributed.LocalCluster` of 1 and then of 2 single-threaded worker processes
(each worker warmed up first: its kernels loaded, so the figure is the replay, not the start),
every output rewritten (``force``).  Figure: the 1-worker wall time over the 2-worker one.
Target (issue 16): >= 1.7x for 8 logs on 2 cores.  Both figures are wall-clock on a shared
machine: the load average beside them says how shared.
"""

from __future__ import annotations

import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

TARGET_SPEED = 1000.0
TARGET_FLEET = 1.7


def add_arguments(parser) -> None:
    parser.add_argument("--maneuver", default="paper_slalom", help="simulated manoeuvre")
    parser.add_argument("--repeat", type=int, default=3, help="timed replays of the log")
    parser.add_argument("--fleet", type=int, default=8, metavar="N",
                        help="logs in the fleet run (0: no fleet run)")
    parser.add_argument("--fleet-repeat", type=int, default=10, metavar="R",
                        help="the log's frames this many times in each fleet log")
    parser.add_argument("--json", help="also write the figures to this file")


def _sim_log(maneuver: str, path: Path, repeat: int = 1) -> None:
    """The manoeuvre's frames as a candump log at ``path``, ``repeat`` times back to back."""
    import can

    from sim.maneuver import load_maneuver
    from sim.run import simulate

    frames = simulate(load_maneuver(maneuver), seed=0).frames
    shift = frames[-1].timestamp - frames[0].timestamp + 0.01
    with can.Logger(str(path)) as writer:
        for r in range(repeat):
            for f in frames:
                writer(f if r == 0 else can.Message(
                    timestamp=f.timestamp + r * shift, arbitration_id=f.arbitration_id,
                    is_extended_id=f.is_extended_id, is_fd=f.is_fd, data=f.data,
                    channel=f.channel))


def measure_one(log: Path, out: Path, repeat: int) -> dict:
    from estimator.service.replay import replay
    from estimator.service_config import load_service_config

    config = load_service_config()
    replay(log, config, out=out)                        # compile / load the kernels
    replay(log, config, out=out, bulk=False)
    walls, cpus, frame_walls = [], [], []
    best = None
    for _ in range(repeat):
        cpu = time.process_time()
        result = replay(log, config, out=out)
        cpus.append(time.process_time() - cpu)
        walls.append(result.wall_seconds)
        if best is None or result.wall_seconds < best.wall_seconds:
            best = result
        frame_walls.append(replay(log, config, out=out, bulk=False).wall_seconds)
    span = result.log_seconds
    figures = {"log_seconds": span, "cycles": result.cycles, "frames": result.frames,
               "speed_best": span / min(walls), "speed_median": span / statistics.median(walls),
               "speed_cpu": span / min(cpus),
               "us_per_cycle_cpu": 1e6 * min(cpus) / result.cycles,
               "speed_per_frame_best": span / min(frame_walls),
               "bulk_over_per_frame": min(frame_walls) / min(walls)}
    for stage, seconds in best.stages.items():
        figures[f"{stage}_us_per_cycle"] = 1e6 * seconds / best.cycles
    figures["load_average_1min"] = os.getloadavg()[0]
    return figures


def _warm() -> None:
    from estimator.fleet import _configs
    from estimator.service.loop import Service
    from estimator.service_config import DEFAULT_SERVICE

    Service(_configs(str(DEFAULT_SERVICE), None)[0], None, encode=False)


def measure_fleet(maneuver: str, tmp: Path, n_logs: int, repeat: int) -> dict:
    from dask.distributed import Client, LocalCluster

    from estimator.fleet import Job, config_fingerprint
    from estimator.fleet_run import run_fleet
    from estimator.service_config import DEFAULT_SERVICE, load_service_config

    logs = tmp / "fleet"
    logs.mkdir()
    _sim_log(maneuver, logs / "log0.log", repeat)
    for k in range(1, n_logs):
        shutil.copy(logs / "log0.log", logs / f"log{k}.log")
    fp = config_fingerprint(load_service_config(), None)
    jobs = [Job(log=str(p), config=str(DEFAULT_SERVICE), mode=None, out_dir=str(tmp),
                formats=("csv",), fingerprint=fp) for p in sorted(logs.iterdir())]
    figures = {"logs": n_logs, "log_repeat": repeat}
    for workers in (1, 2):
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                          dashboard_address=None, memory_limit=0) as cluster, \
                Client(cluster) as client:
            client.run(_warm)
            started = time.perf_counter()
            run_fleet(jobs, scheduler=cluster.scheduler_address, force=True)
            figures[f"wall_{workers}_worker"] = time.perf_counter() - started
    figures["speedup_2_over_1"] = figures["wall_1_worker"] / figures["wall_2_worker"]
    figures["load_average_1min"] = os.getloadavg()[0]
    return figures


def run(args) -> int:
    import logging

    from estimator.bench.report import write_json

    logging.getLogger("distributed").setLevel(logging.WARNING)   # its INFO: every start/stop
    logging.getLogger("estimator.service").setLevel(logging.WARNING)

    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        log = tmp / "bench.log"
        _sim_log(args.maneuver, log)
        one = measure_one(log, tmp / "estimates.csv", args.repeat)
        print(f"replay of a 100 Hz log ({one['log_seconds']:.1f} s, {one['cycles']} cycles): "
              f"{one['speed_best']:.0f}x real time best, {one['speed_median']:.0f}x median, "
              f"{one['speed_cpu']:.0f}x per CPU second ({one['us_per_cycle_cpu']:.0f} us CPU "
              f"per cycle); target >= {TARGET_SPEED:.0f}x; load {one['load_average_1min']:.2f}")
        print(f"  per cycle of the best run: read {one['read_us_per_cycle']:.1f} us, decode "
              f"{one['decode_us_per_cycle']:.1f}, step {one['step_us_per_cycle']:.1f} (the "
              f"estimator step and the cycle around it), write {one['write_us_per_cycle']:.1f}; "
              f"the per-frame replay {one['speed_per_frame_best']:.0f}x "
              f"({one['bulk_over_per_frame']:.2f}x slower)")
        figures = {"replay": one}
        if args.fleet:
            fleet = measure_fleet(args.maneuver, tmp, args.fleet, args.fleet_repeat)
            print(f"fleet of {fleet['logs']} logs ({args.fleet_repeat} x the log each): "
                  f"1 worker {fleet['wall_1_worker']:.2f} s, "
                  f"2 workers {fleet['wall_2_worker']:.2f} s: "
                  f"{fleet['speedup_2_over_1']:.2f}x (target >= {TARGET_FLEET}x); "
                  f"load {fleet['load_average_1min']:.2f}")
            figures["fleet"] = fleet
    if args.json:
        write_json(args.json, figures)
    return 0
