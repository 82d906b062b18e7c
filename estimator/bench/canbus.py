"""CAN edge cost: decoder feed per frame, publish per cycle, encoder per cycle (classic, FD).

Frames are the plant simulator's (``sim.run.simulate``, dbc/vehicle.dbc, 10 messages every
10 ms) decoded through ``config/service.yaml``, fed in their own time with a publish every
cycle, as the service does.  Figures are wall-clock microseconds on this machine.
"""

from __future__ import annotations

import dataclasses
import statistics
import time

from estimator.bench.report import write_json
from estimator.canbus.decoder import InputDecoder
from estimator.canbus.encoder import OutputEncoder, ServiceStatus
from estimator.canbus.output_spec import load_output_spec
from estimator.facade import Estimator
from estimator.service_config import DEFAULT_SERVICE, load_service_config
from estimator.yamlfile import Section, read_yaml


def add_arguments(parser) -> None:
    parser.add_argument("--config", default=str(DEFAULT_SERVICE), help="service config")
    parser.add_argument("--maneuver", default="coast_down", help="simulator manoeuvre")
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds")
    parser.add_argument("--repeat", type=int, default=5, help="passes over the frames")
    parser.add_argument("--json", help="also write the figures to this file")


def _spec(config_path: str, fd: bool):
    """The config's outputs section, classic or FD."""
    sec = read_yaml(config_path)
    return load_output_spec(Section(dict(sec.raw("outputs"), fd=fd), sec.file, "outputs"))


def run(args) -> int:
    from sim.maneuver import load_maneuver
    from sim.run import simulate

    cfg = load_service_config(args.config)
    man = dataclasses.replace(load_maneuver(args.maneuver), duration=args.seconds)
    frames = simulate(man, seed=0).frames
    period = 1.0 / cfg.rate_hz
    feed_us, publish_us = [], []
    for _ in range(args.repeat):
        est = Estimator(cfg.vehicle, cfg.observer)
        dec = InputDecoder(cfg.inputs, est.inputs)
        feed, publish, clock = dec.feed, dec.publish, time.perf_counter
        cycle_end, t_feed, t_pub, cycles = period, 0.0, 0.0, 0
        for msg in frames:
            while msg.timestamp >= cycle_end:
                t0 = clock()
                publish(cycle_end)
                t_pub += clock() - t0
                cycles += 1
                cycle_end += period
            t0 = clock()
            feed(msg)
            t_feed += clock() - t0
        assert dec.stats.accepted == len(frames), dec.stats
        feed_us.append(t_feed / len(frames) * 1e6)
        publish_us.append(t_pub / cycles * 1e6)
    encode_us = {}
    status = ServiceStatus(cycle_time_s=0.0004, stale_inputs=0)
    for fd in (False, True):
        enc = OutputEncoder(_spec(args.config, fd), est.outputs, est.valid)
        n = 2000
        t0 = time.perf_counter()
        for k in range(n):
            enc.encode(k * period, status)
        encode_us["fd" if fd else "classic"] = (time.perf_counter() - t0) / n * 1e6
    figures = {
        "frames": len(frames),
        "feed_us_per_frame": statistics.median(feed_us),
        "publish_us_per_cycle": statistics.median(publish_us),
        "encode_us_per_cycle_classic": encode_us["classic"],
        "encode_us_per_cycle_fd": encode_us["fd"],
    }
    frames_per_s = len(frames) / args.seconds
    share = (frames_per_s * figures["feed_us_per_frame"] + cfg.rate_hz * (
        figures["publish_us_per_cycle"] + figures["encode_us_per_cycle_classic"])) * 1e-6
    figures["edge_cpu_share_at_config_rate"] = share
    print(f"CAN edge, {len(frames)} frames ({frames_per_s:.0f}/s), {args.repeat} passes:")
    print(f"  feed     {figures['feed_us_per_frame']:7.2f} us per frame (accepted path)")
    print(f"  publish  {figures['publish_us_per_cycle']:7.2f} us per cycle "
          f"({len(cfg.inputs.signals)} inputs)")
    print(f"  encode   {figures['encode_us_per_cycle_classic']:7.2f} us per cycle classic "
          f"(7 frames), {figures['encode_us_per_cycle_fd']:.2f} us FD (1 frame)")
    print(f"  edge share of one core at {cfg.rate_hz:g} Hz with these frames: {share:.2%}")
    if args.json:
        write_json(args.json, figures)
    return 0
