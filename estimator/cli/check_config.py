"""``estimator check-config FILE``: validate a service config against its DBC files and print
what maps to what, and the DBC lint's warnings (estimator/canbus/lint.py).  It checks exactly
what ``estimator run`` checks before it opens the bus (the same ``--interface`` / ``--channel``
flags): exit 0 when ``run`` would start; a bad config or DBC exits 2 with FILE: KEY: PROBLEM.
"""

from __future__ import annotations

import sys

from estimator import signals
from estimator.canbus.mapping import INPUTS
from estimator.cli import add_mode_argument
from estimator.service_config import (
    DEFAULT_SERVICE,
    ServiceConfig,
    load_service_config,
    run_bus_settings,
)
from estimator.variants import variant_module

SI = {"wheel speed": "rad/s", "angular speed": "rad/s", "angle": "rad",
      "acceleration": "m/s^2", "torque": "N*m", "pressure": "Pa"}


def add_parser(sub) -> None:
    p = sub.add_parser("check-config", help="validate a service config and print its mapping")
    p.add_argument("file", nargs="?", default=str(DEFAULT_SERVICE),
                   help="service config (default: %(default)s)")
    p.add_argument("--interface", metavar="I", help="as estimator run's --interface")
    p.add_argument("--channel", metavar="C", help="as estimator run's --channel")
    add_mode_argument(p)
    p.set_defaults(func=run)


def run(args) -> int:
    # ConfigError -> exit 2 in estimator.cli.main
    cfg = load_service_config(args.file, mode=args.mode)
    run_bus_settings(cfg, interface=args.interface, channel=args.channel)
    sys.stdout.write(describe(cfg))
    return 0


def _frame(spec) -> str:
    ident = f"0x{spec.frame_id:08X} ext" if spec.extended else f"0x{spec.frame_id:03X} std"
    return f"{ident}, {'FD' if spec.is_fd else 'classic'}, {spec.length} B"


def describe(cfg: ServiceConfig) -> str:
    """A readable table of the resolved config."""
    lines = [f"config   {cfg.source}",
             f"vehicle  {cfg.vehicle.source}  (R_eff {cfg.vehicle.effective_radius:g} m)",
             f"observer mode {cfg.observer.mode}, dt {cfg.observer.dt:g} s, "
             f"rate {cfg.rate_hz:g} Hz",
             f"calibration {persistence(cfg)}",
             f"bus      {cfg.bus or '(from CLI flags / python-can config)'}",
             "input DBCs:"]
    lines += [f"  {src}  ({len(db.messages)} messages)" for src, db in cfg.inputs.databases]
    lines.append("inputs (estimator input <- message.signal [unit] [range] -> SI = gain*p):")
    for name in INPUTS:
        s = cfg.inputs.signals.get(name)
        if s is None:
            lines.append(f"  {name:21s} not mapped: 0 {SI[INPUTS[name].quantity]}")
            continue
        spec = cfg.inputs.messages[s.message]
        rng = (f"[{s.minimum:g}|{s.maximum:g}]" if s.minimum is not None else
               "[range ignored]" if s.range_from == "ignore" else "[no range]")
        if s.range_from == "config":
            rng += " (mapping)"
        lines.append(f"  {name:21s} <- {s.message}.{s.signal} [{s.unit}] {rng}  "
                     f"-> {SI[s.kind.quantity]} = {s.gain:.6g}*p, "
                     f"timeout {s.timeout * 1e3:g} ms  ({_frame(spec)})")
        extra = []
        if (s.a, s.b) != (1.0, 0.0):
            extra.append(f"p = {s.a:.6g}*DBC value + {s.b:.6g} (scale/offset replaced)")
        if s.direction is not None:
            sig, fwd, back = s.direction
            extra.append(f"direction {sig}: forward {_vals(fwd)}, backward {_vals(back)}")
        if s.valid_when is not None:
            extra.append(f"valid when {s.valid_when[0]} in {_vals(s.valid_when[1])}")
        if extra:
            lines.append(f"  {'':21s}    {'; '.join(extra)}")
    lines.append("checks per message:")
    for spec in cfg.inputs.messages.values():
        counter = (f"counter {spec.counter} ({spec.counter_bits} bit, max step "
                   f"{spec.max_delta})" if spec.counter else "no counter")
        checksum = (f"checksum {spec.checksum} byte {spec.checksum_byte} {spec.algorithm}"
                    if spec.checksum else "no checksum")
        lines.append(f"  {spec.name:20s} {_frame(spec)}: {counter}; {checksum}")
    out = cfg.outputs
    lines.append(f"outputs {out.path} ({'CAN FD' if out.fd else 'classic CAN'}):")
    for m in out.messages:
        sigs = [s.name for s in m.dbc.signals if s.name not in (m.counter, m.checksum)]
        lines.append(f"  0x{m.dbc.frame_id:03X} {m.dbc.name} {m.dbc.length} B: "
                     f"{', '.join(sigs)}")
    lines += availability(cfg)
    if cfg.findings:
        lines.append(f"warnings ({len(cfg.findings)}, DBC lint):")
        lines += [f"  {f}" for f in cfg.findings]
    return "\n".join(lines) + "\n"


def persistence(cfg: ServiceConfig) -> str:
    """Where ``estimator run`` keeps the self-calibration (estimator.calibration.settings)."""
    p = cfg.calibration
    if cfg.observer.mode != "fused":
        return f"none (mode {cfg.observer.mode} has no self-calibration)"
    if not cfg.observer.mode_gains.calibration.enabled:
        return "off (fused.calibration.enabled is false)"
    if p.file is None:
        return f"learnt, not kept across restarts ({p.why})"
    return f"learnt, kept in {p.file} ({p.why}), saved every {p.save_every:g} s"


def availability(cfg: ServiceConfig) -> list[str]:
    """The outputs the mapped inputs allow (estimator.signals.available, with the mode's
    dependencies); an output that needs an unmapped input is flagged invalid at every step."""
    depends = getattr(variant_module(cfg.observer.mode), "DEPENDS", signals.DEPENDS)
    absent = signals.absent_inputs(cfg.inputs.signals)
    mode = cfg.observer.mode
    need = signals.needs(mode, depends)
    avail = signals.available({i.name for i in signals.INPUTS} - set(absent), mode, depends)
    lines = [f"outputs available with the mapped inputs (mode {mode}"
             + (f"; not mapped: {', '.join(absent)}" if absent else "") + "):"]
    for out, ok in avail.items():
        missing = [i for i in need[out] if i in absent]
        lines.append(f"  {out:10s} " + ("yes" if ok else f"NO (needs {', '.join(missing)}): "
                                        "flagged invalid at every step"))
    return lines


def _vals(values) -> str:
    return "[" + ", ".join(f"{v:g}" for v in sorted(values)) + "]"
