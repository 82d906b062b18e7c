"""CAN edge cost: decoder feed per frame, publish per cycle, encoder per cycle (classic, FD),
each beside cantools' own cost of the same work measured in the same run.

Frames are the plant simulator's (``sim.run.simulate``, dbc/vehicle.dbc, 10 messages every
10 ms) decoded through ``config/service.yaml``, fed in their own time with a publish every
cycle, as the service does: ``feed`` (a ``can.Message``) and ``feed_raw`` (the SocketCAN
path's can_id, payload and time).  ``encode`` makes the ``can.Message`` objects of a cycle,
``encode_wire`` the SocketCAN frame structs the service sends on a raw socket.  The reference
figures are cantools' ``Message.decode`` of each frame and ``Message.encode`` of each output
message's physical values (no checksum, no frame object); ``*_vs_cantools`` is ours divided
by cantools' (below 1: faster).  Figures are wall-clock microseconds on this machine.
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
    figures = {
        "frames": len(frames),
        "feed_us_per_frame": statistics.median(feed_us),
        "feed_raw_us_per_frame": _feed_raw_us(cfg, frames, args.repeat),
        "cantools_decode_us_per_frame": _cantools_decode_us(cfg, frames, args.repeat),
        "publish_us_per_cycle": statistics.median(publish_us),
    }
    status = ServiceStatus(cycle_time_s=0.0004, stale_inputs=0)
    for fd in (False, True):
        kind = "fd" if fd else "classic"
        spec = _spec(args.config, fd)
        enc = OutputEncoder(spec, est.outputs, est.valid)
        for method in ("encode", "encode_wire"):
            call = getattr(enc, method)
            figures[f"{method}_us_per_cycle_{kind}"] = _per_call_us(
                lambda k, call=call: call(k * period, status), 2000, args.repeat)
        figures[f"cantools_encode_us_per_cycle_{kind}"] = _cantools_encode_us(
            spec, enc.encode(0.0, status), args.repeat)
    for ours, ref in (("feed_us_per_frame", "cantools_decode_us_per_frame"),
                      ("feed_raw_us_per_frame", "cantools_decode_us_per_frame"),
                      ("encode_us_per_cycle_classic", "cantools_encode_us_per_cycle_classic"),
                      ("encode_wire_us_per_cycle_classic",
                       "cantools_encode_us_per_cycle_classic"),
                      ("encode_wire_us_per_cycle_fd", "cantools_encode_us_per_cycle_fd")):
        figures[f"{ours.split('_us_')[0]}_vs_cantools{_suffix(ours)}"] = (
            figures[ours] / figures[ref])
    frames_per_s = len(frames) / args.seconds
    share = (frames_per_s * figures["feed_raw_us_per_frame"] + cfg.rate_hz * (
        figures["publish_us_per_cycle"] + figures["encode_wire_us_per_cycle_classic"])) * 1e-6
    figures["edge_cpu_share_at_config_rate"] = share
    f = figures
    print(f"CAN edge, {len(frames)} frames ({frames_per_s:.0f}/s), {args.repeat} passes "
          "(cantools doing the same work, same run, in brackets):")
    print(f"  feed         {f['feed_us_per_frame']:7.2f} us per frame, feed_raw "
          f"{f['feed_raw_us_per_frame']:.2f} (cantools decode "
          f"{f['cantools_decode_us_per_frame']:.2f}; x{f['feed_vs_cantools']:.2f}, "
          f"x{f['feed_raw_vs_cantools']:.2f})")
    print(f"  publish      {f['publish_us_per_cycle']:7.2f} us per cycle "
          f"({len(cfg.inputs.signals)} inputs)")
    for kind, n in (("classic", len(_spec(args.config, False).messages)), ("fd", 1)):
        print(f"  encode {kind:7s} {f[f'encode_us_per_cycle_{kind}']:7.2f} us per cycle "
              f"({n} frames as can.Message), wire {f[f'encode_wire_us_per_cycle_{kind}']:.2f} "
              f"(cantools encode {f[f'cantools_encode_us_per_cycle_{kind}']:.2f}; wire "
              f"x{f[f'encode_wire_vs_cantools_{kind}']:.2f})")
    print(f"  edge share of one core at {cfg.rate_hz:g} Hz with these frames (feed_raw, "
          f"publish, encode_wire): {share:.2%}")
    if args.json:
        write_json(args.json, figures)
    return 0


def _suffix(key: str) -> str:
    return "_" + key.rsplit("_", 1)[1] if key.endswith(("_classic", "_fd")) else ""


def _per_call_us(call, n: int, repeat: int) -> float:
    """Median over ``repeat`` passes of the mean time of ``call(k)``, k < n, us."""
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for k in range(n):
            call(k)
        out.append((time.perf_counter() - t0) / n * 1e6)
    return statistics.median(out)


def _feed_raw_us(cfg, frames, repeat: int) -> float:
    """feed_raw of every frame, as the SocketCAN reader gives them (payload bytes)."""
    est = Estimator(cfg.vehicle, cfg.observer)
    words = [(m.arbitration_id | (0x80000000 if m.is_extended_id else 0), bytes(m.data),
              m.timestamp) for m in frames]
    out = []
    for _ in range(repeat):
        dec = InputDecoder(cfg.inputs, est.inputs)
        feed, clock = dec.feed_raw, time.perf_counter
        t0 = clock()
        for can_id, data, t in words:
            feed(can_id, data, t)
        out.append((clock() - t0) / len(words) * 1e6)
        assert dec.stats.accepted == len(words), dec.stats
    return statistics.median(out)


def _cantools_decode_us(cfg, frames, repeat: int) -> float:
    """cantools' decode of each frame by its mapped message (the reference)."""
    by_id = {s.frame_id: s.dbc for s in cfg.inputs.messages.values()}
    work = [(by_id[m.arbitration_id].decode, bytes(m.data)) for m in frames]
    return _per_call_us(lambda k: work[k][0](work[k][1], decode_choices=False), len(work),
                        repeat)


def _cantools_encode_us(spec, messages, repeat: int) -> float:
    """cantools' encode of every output message from its physical values, per cycle."""
    work = []
    for out, frame in zip(spec.messages, messages, strict=True):
        values = out.dbc.decode(bytes(frame.data), decode_choices=False)
        work.append((out.dbc.encode, values))

    def cycle(_k):
        for encode, values in work:
            encode(values)
    return _per_call_us(cycle, 500, repeat)
