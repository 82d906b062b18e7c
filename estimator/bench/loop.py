"""Service loop at 100 Hz and 1 kHz on a virtual bus: CPU share, lateness, missed deadlines.

For each rate the live loop (:meth:`Service.run`, monotonic deadlines) runs ``--seconds`` s,
counted from its first cycle, on a python-can ``virtual`` bus that a feeder thread fills at
the vehicle's real rates: the simulator's frames of one manoeuvre (every ``dbc/vehicle.dbc``
message each 10 ms, 1000 frames/s), sent on the wall clock and looped.  The feeder also
drains the service's outputs, as a consumer would.  Figures:

``cpu_share``        CPU time of the service thread / wall time (1.0 = one core), start-up
                     included (opening the bus, the full collection and gc.freeze());
``cpu_share_running`` the same from the first cycle on: the running loop alone;
``lateness_*_ms``    cycle start minus its deadline (p50, p99, max), ms;
``missed_fraction``  deadlines skipped because the loop was a period or more behind / due;
``late_cycles``, ``overruns``, ``cycles``, ``rejected_frames`` (counter resyncs at each loop of
the manoeuvre), ``send_errors``.

``stale_events``: times inputs went stale (the feeder was held up: a loaded machine);
``late_frames``: frames read after their timeout (the loop fell behind), not decoded;
``load_average_1min``: the machine's load when the run ended (others' work skews every figure).
``decode_us`` .. ``recv_us``: the single-thread cost of each stage (the loop's budget);
``step_after_sleep_us``, ``copy_after_sleep_us``: the step, and a 0.5 us copy, as the first
work after a period's sleep (what the live loop pays at each deadline, :func:`measure_wake`).
``floor_*``: the machine's own floor at the same rate: a loop that does nothing but sleep to the
same RateKeeper deadlines (one thread, no bus, no estimator) for ``--floor-seconds``.  On a
shared or virtual machine its missed deadlines are the scheduler's, and the service cannot do
better than them (docs/performance.md has the figures of one machine).

"100" also holds ``replay_speed``: log seconds per wall second of ``estimator replay`` on a
candump log of the same manoeuvre (100 Hz), after one replay that compiles its kernels.
The 1 kHz run steps the observers at dt = 1 ms.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

import can
import numpy as np

from estimator.bench.report import write_json

RATES = (100, 1000)

START_TIMEOUT = 300.0
"""Most seconds the live run waits for the service's first cycle before its ``--seconds``."""


def add_arguments(parser) -> None:
    parser.add_argument("--seconds", type=float, default=60.0, metavar="S",
                        help="live run per rate, s (default 60)")
    parser.add_argument("--rates", default=",".join(map(str, RATES)), metavar="HZ,HZ",
                        help="loop rates to run (default 100,1000)")
    parser.add_argument("--maneuver", default="paper_slalom", metavar="NAME",
                        help="simulator manoeuvre whose frames feed the bus")
    parser.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    parser.add_argument("--fifo", type=int, default=0, metavar="PRIO",
                        help="run the service and feeder threads under SCHED_FIFO at this "
                             "priority (1-99; needs root or CAP_SYS_NICE), as "
                             "CPUSchedulingPolicy=fifo would the whole service")
    parser.add_argument("--floor-seconds", type=float, default=20.0, metavar="S",
                        help="run of the machine's scheduling floor per rate (an empty loop "
                             "on the same deadlines), s; 0: skip (default 20)")


def at_rate(config, rate_hz: float):
    """``config`` with the loop and the observers at ``rate_hz`` (gains re-checked at 1/rate)."""
    from estimator.observer_config import load_observer_config

    observer = load_observer_config(config.observer.source, config.vehicle,
                                    mode=config.observer.mode, dt=1.0 / rate_hz)
    return dataclasses.replace(config, observer=observer, rate_hz=float(rate_hz))


def _set_fifo(priority: int) -> bool:
    """SCHED_FIFO for the calling thread (as systemd's CPUSchedulingPolicy=fifo gives every
    thread of the service); False, with a message, when refused."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as exc:
        print(f"SCHED_FIFO refused ({exc}); running SCHED_OTHER", file=sys.stderr)
        return False
    return True


def measure_floor(rate_hz: float, seconds: float, fifo: int = 0) -> dict:
    """The scheduling floor of this machine: RateKeeper deadlines at ``rate_hz`` with no work,
    in a thread of its own (SCHED_FIFO at ``fifo`` if given), for ``seconds`` s."""
    from estimator.service.ratekeeper import RateKeeper

    result = {}

    def run() -> None:
        if fifo:
            _set_fifo(fifo)
        keeper = RateKeeper(rate_hz)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            remaining = keeper.remaining()
            if remaining > 0:
                time.sleep(remaining)
            keeper.start_cycle()
            keeper.end_cycle()
        result.update(floor_missed_fraction=keeper.missed_fraction,
                      floor_lateness_p99_ms=keeper.percentile(99) * 1e3,
                      floor_lateness_max_ms=keeper.max_lateness * 1e3,
                      floor_seconds=seconds)

    thread = threading.Thread(target=run, name="bench-floor", daemon=True)
    thread.start()
    thread.join()
    return result


def measure_live(config, frames: list[can.Message], seconds: float, fifo: int = 0) -> dict:
    """Run the live service ``seconds`` s on a virtual bus fed with ``frames`` in real time."""
    from estimator.service.loop import Service

    channel = f"bench-loop-{time.monotonic_ns()}"
    stop = threading.Event()
    service = Service(config, lambda: can.Bus(interface="virtual", channel=channel),
                      stop=stop, name="bench")
    feeder_bus = can.Bus(interface="virtual", channel=channel)
    span = frames[-1].timestamp - frames[0].timestamp + 0.01
    cpu = {}
    cycling = threading.Event()

    def first_cycle(_now: float) -> None:       # in the service thread: its CPU clock
        if "first" not in cpu:
            cpu["first"] = (time.thread_time(), time.monotonic())
            cycling.set()

    service.on_cycle.append(first_cycle)

    def feed() -> None:
        if fifo:
            _set_fifo(fifo)
        t_start = time.monotonic()
        rounds = 0
        while not stop.is_set():
            base = t_start + rounds * span - frames[0].timestamp
            for f in frames:
                delay = base + f.timestamp - time.monotonic()
                if delay > 0:
                    if stop.wait(delay):
                        return
                    while feeder_bus.recv(0.0) is not None:   # drain the outputs
                        pass
                feeder_bus.send(f)
            rounds += 1

    def serve() -> None:
        if fifo and _set_fifo(fifo):
            cpu["fifo"] = fifo
        cpu["start"] = (time.thread_time(), time.monotonic())
        service.run()
        cpu["end"] = (time.thread_time(), time.monotonic())

    feeder = threading.Thread(target=feed, name="bench-feeder", daemon=True)
    server = threading.Thread(target=serve, name="bench-service", daemon=True)
    started = time.monotonic()
    server.start()
    feeder.start()
    cycling.wait(START_TIMEOUT)         # start-up (bus, collection, first compile) not counted
    time.sleep(seconds)
    stop.set()
    server.join(10.0)
    wall = time.monotonic() - started
    feeder.join(5.0)
    feeder_bus.shutdown()
    k = service.keeper
    def share(since: str) -> float:
        """The service thread's CPU / wall time from ``since`` to its end, both read in that
        thread (so at most 1: the start-up's full collection holds the GIL, and a wall clock
        read in another thread could start after it)."""
        if since not in cpu or "end" not in cpu or cpu["end"][1] <= cpu[since][1]:
            return float("nan")
        return (cpu["end"][0] - cpu[since][0]) / (cpu["end"][1] - cpu[since][1])

    return {
        "rate_hz": config.rate_hz,
        "seconds": round(wall, 3),
        "cpu_share": share("start"),
        "cpu_share_running": share("first"),
        "lateness_p50_ms": k.percentile(50) * 1e3,
        "lateness_p99_ms": k.percentile(99) * 1e3,
        "lateness_max_ms": k.max_lateness * 1e3,
        "missed_fraction": k.missed_fraction,
        "cycles": k.cycles,
        "missed": k.missed,
        "late_cycles": k.late,
        "overruns": k.overruns,
        "lateness_samples": k.samples,
        "frames_in": service.dec.stats.frames,
        "rejected_frames": service.dec.stats.rejected,
        "late_frames": service.dec.stats.late,
        "send_errors": service.link.send_errors,
        "sched_fifo_priority": cpu.get("fifo", 0),
        "stale_events": service.stale_events,
        "load_average_1min": os.getloadavg()[0],
    }


def measure_replay(config, frames: list[can.Message]) -> dict:
    """``estimator replay`` of ``frames`` as a candump log, timed at its second run: the first
    compiles (or loads from the cache) the replay's kernels, which on a fresh install takes
    longer than the whole log (10 s of log in 23 s)."""
    from estimator.service.replay import replay

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.log"
        with can.Logger(str(path)) as writer:
            for f in frames:
                writer(f)
        replay(path, config, out=Path(tmp) / "warm-up.csv")
        result = replay(path, config, out=Path(tmp) / "estimates.csv")   # as the command does
    return {"replay_speed": result.speed, "replay_log_seconds": result.log_seconds,
            "replay_wall_seconds": result.wall_seconds}


def measure_stages(config, frames: list[can.Message]) -> dict:
    """Single-thread cost of each stage of a cycle, us (median of 5 passes over the frames).

    ``decode`` per frame; ``publish``, ``step``, ``encode`` per cycle; ``send`` and ``recv``
    per frame through python-can's virtual bus (one receiver: its copy per send is part of it).
    """
    from estimator.service.loop import Service

    svc = Service(config, None)
    period = 1.0 / config.rate_hz
    t_end = frames[-1].timestamp
    n_cycles = int(t_end / period)
    channel = f"bench-stages-{time.monotonic_ns()}"
    tx = can.Bus(interface="virtual", channel=channel)
    rx = can.Bus(interface="virtual", channel=channel)
    out = svc.enc.encode(0.0, svc.status)
    passes: dict[str, list[float]] = {k: [] for k in ("decode", "publish", "step", "encode",
                                                      "send", "recv")}
    clock = time.perf_counter
    try:
        for _ in range(5):
            t = clock()
            for f in frames:
                svc.dec.feed(f)
            passes["decode"].append((clock() - t) / len(frames))
            t = clock()
            for _ in range(n_cycles):
                svc.dec.publish(t_end)
            passes["publish"].append((clock() - t) / n_cycles)
            t = clock()
            for _ in range(n_cycles):
                svc.est.step()
            passes["step"].append((clock() - t) / n_cycles)
            t = clock()
            for k in range(n_cycles):
                svc.enc.encode(k * period, svc.status)
            passes["encode"].append((clock() - t) / n_cycles)
            n = 2000
            t = clock()
            for k in range(n):
                tx.send(out[k % len(out)])
            passes["send"].append((clock() - t) / n)
            t = clock()
            for _ in range(n):
                rx.recv(0.0)
            passes["recv"].append((clock() - t) / n)
    finally:
        tx.shutdown()
        rx.shutdown()
    costs = {f"{k}_us": sorted(v)[len(v) // 2] * 1e6 for k, v in passes.items()}
    costs.update(measure_wake(svc, period))
    return costs


def measure_wake(svc, period: float, samples: int = 50) -> dict:
    """What the first work after a period's sleep costs, us (median of ``samples``): the
    estimator step (``step_us`` is the same back to back), and a copy of its inputs block
    (np.copyto: 0.5 us back to back).  The live loop sleeps to every deadline, so it pays these,
    not the single-thread figures: the gap is the machine's (caches, predictors and TLB cold, a
    vCPU woken), not the step's."""
    rows = svc.est.inputs.rows
    held = rows.copy()
    clock, sleep = time.perf_counter, time.sleep
    after_sleep: dict[str, list[float]] = {"step": [], "copy": []}
    for _ in range(samples):
        for key, work in (("step", svc.est.step), ("copy", lambda: np.copyto(rows, held))):
            sleep(period)
            t = clock()
            work()
            after_sleep[key].append(clock() - t)
    return {f"{k}_after_sleep_us": float(np.median(v)) * 1e6 for k, v in after_sleep.items()}


def run(args) -> int:
    import logging

    # the figures, not the service's log: staleness is counted in stale_events instead (the
    # level is restored on the way out, so that a caller's logging is as it was)
    service_log = logging.getLogger("estimator.service")
    level = service_log.level
    service_log.setLevel(logging.ERROR)
    try:
        return _run(args)
    finally:
        service_log.setLevel(level)


def _run(args) -> int:
    from estimator.service_config import load_service_config
    from sim.run import simulate

    base = load_service_config()
    frames = simulate(args.maneuver, seed=0).frames
    rates = [int(r) for r in args.rates.split(",") if r.strip()]
    results: dict[str, dict] = {}
    for rate in rates:
        config = at_rate(base, rate)
        print(f"loop at {rate} Hz for {args.seconds:g} s ...", file=sys.stderr, flush=True)
        r = measure_live(config, frames, args.seconds, fifo=args.fifo)
        r.update(measure_stages(config, frames))
        if args.floor_seconds > 0:
            r.update(measure_floor(rate, args.floor_seconds, args.fifo))
        if rate == 100:
            r.update(measure_replay(config, frames))
        results[str(rate)] = r
    print(f"{'rate':>6} {'cpu %':>7} {'run %':>7} {'p50 ms':>8} {'p99 ms':>8} {'max ms':>8} "
          f"{'missed %':>9} {'late':>6} {'cycles':>8} {'stale':>6} {'load':>5}")
    for key, r in results.items():
        print(f"{key:>6} {r['cpu_share'] * 100:7.2f} {r['cpu_share_running'] * 100:7.2f} "
              f"{r['lateness_p50_ms']:8.3f} "
              f"{r['lateness_p99_ms']:8.3f} {r['lateness_max_ms']:8.3f} "
              f"{r['missed_fraction'] * 100:9.4f} {r['late_cycles']:6d} {r['cycles']:8d} "
              f"{r['stale_events']:6d} {r['load_average_1min']:5.2f}")
    print("(cpu: the service thread's share of one core, start-up included; run: from its first "
          "cycle on; stale: times inputs went stale, a sign the feeder itself was held up; load: "
          "the machine's 1-minute load average at the end of the run, on "
          f"{os.cpu_count()} cores)")
    for key, r in results.items():
        if "floor_missed_fraction" in r:
            print(f"{key:>6} machine floor (an empty loop on the same deadlines, "
                  f"{r['floor_seconds']:g} s): missed {r['floor_missed_fraction'] * 100:.4f} %, "
                  f"p99 {r['floor_lateness_p99_ms']:.3f} ms, "
                  f"max {r['floor_lateness_max_ms']:.3f} ms")
    print("cost per stage, us (single thread): decode and send/recv per frame, the rest per "
          "cycle")
    for key, r in results.items():
        print(f"{key:>6}  decode {r['decode_us']:6.1f}  publish {r['publish_us']:6.1f}  "
              f"step {r['step_us']:6.1f}  encode {r['encode_us']:6.1f}  send {r['send_us']:6.1f}"
              f"  recv {r['recv_us']:6.1f}")
    for key, r in results.items():
        print(f"{key:>6}  after a period's sleep: step {r['step_after_sleep_us']:.1f} us, a copy "
              f"of the inputs block {r['copy_after_sleep_us']:.1f} us (the machine's wake-up)")
    if "100" in results and "replay_speed" in results["100"]:
        r = results["100"]
        print(f"replay of a 100 Hz log: {r['replay_speed']:.0f}x real time "
              f"({r['replay_log_seconds']:.1f} s of log in {r['replay_wall_seconds']:.2f} s)")
    if args.json:
        write_json(args.json, results)
    return 0
