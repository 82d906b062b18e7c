"""The output side of the signal mapping: the ``outputs:`` section of the service config (the
output DBC and its classic or FD messages, each with its counter, checksum and cycle) and where
each output DBC signal's value comes from: an estimate and its flags (estimator.signals), the
service status, a stale bit, or a self-calibration value and its validity
(estimator.calibration.schema).  Checked against the DBC at start-up so that the encoder never
meets an unknown name at run time; every problem is a :class:`~estimator.errors.ConfigError`
naming the file, the key and the problem.

Cycle: a message is sent every service cycle, unless its ``GenMsgCycleTime`` is a multiple k > 1
of the shortest among the messages chosen (dbc/estimator.dbc: the estimates' 10 ms, every
cycle whatever the service rate): then every k cycles (``OutputMessage.every``), the first at the
first cycle.  The calibration messages' 100 ms are 10 cycles."""

from __future__ import annotations

from dataclasses import dataclass, field

import cantools

from estimator import signals
from estimator.calibration.schema import AXLES, QUANTITIES
from estimator.canbus.checksum_config import protection
from estimator.canbus.dbc_files import load_dbc, resolve_path
from estimator.canbus.mapping import INPUTS
from estimator.canbus.protection import Field, Protection
from estimator.errors import ConfigError
from estimator.yamlfile import Section


@dataclass(frozen=True)
class OutputMessage:
    """One output message of the chosen variant (classic or FD) and its end-to-end fields."""

    dbc: cantools.database.can.Message
    counter: str
    counter_bits: int
    checksum: str
    checksum_byte: int
    algorithm: str = "crc8_j1850_id"
    protection: Protection | None = None
    every: int = 1              # service cycles between two frames (module doc)


@dataclass(frozen=True)
class OutputSpec:
    """The ``outputs:`` section: the output DBC and the messages to send each cycle."""

    path: str
    database: cantools.database.can.Database
    fd: bool
    messages: tuple[OutputMessage, ...] = field(default=())


OUTPUT_ESTIMATES: dict[str, tuple[str, int | None]] = {
    sig: (o.name, None if o.width == 1 else i)
    for o in signals.OUTPUTS
    for i, sig in enumerate((o.dbc,) if o.width == 1 else signals.per_wheel(o.dbc, upper=True))
}
"""Output DBC signal -> (facade output name, wheel index or None), from the catalogue."""

ESTIMATE_FLAGS: dict[str, str] = {o.dbc: o.name for o in signals.OUTPUTS}
"""Suffix of the Valid_* and Saturated_* status bits -> facade output name."""

STATUS_FIELDS: dict[str, str] = {
    "CycleTime": "cycle_time_s", "Overruns": "overruns", "LateCycles": "late_cycles",
    "RejectedFrames": "rejected_frames", "SendErrors": "send_errors",
}
"""Output DBC status signal -> ServiceStatus attribute (counters are sent modulo their range)."""

STALE_BITS: dict[str, str] = {kind.dbc_stale_signal: name for name, kind in INPUTS.items()}
"""Output DBC stale bit -> estimator input name."""


def calibration_signals(q) -> tuple[str, ...]:
    """The output DBC signals of calibration quantity ``q``: ``<dbc>``, ``<dbc>_FL .. _RR`` per
    wheel, ``<dbc>_Front``, ``<dbc>_Rear`` per axle."""
    if q.width == 1:
        return (q.dbc,)
    if q.width == 2:
        return tuple(f"{q.dbc}_{a.capitalize()}" for a in AXLES)
    return signals.per_wheel(q.dbc, upper=True)


CALIBRATION_VALUES: dict[str, tuple[str, int]] = {
    sig: (q.name, i) for q in QUANTITIES for i, sig in enumerate(calibration_signals(q))}
"""Output DBC signal -> (self-calibration quantity, element index), from the schema."""

CALIBRATION_FLAGS: dict[str, str] = {f"Valid_{q.dbc}": q.name for q in QUANTITIES}
"""Output DBC validity bit of a self-calibration quantity -> its name."""


def output_signal_known(name: str) -> bool:
    """True when the encoder knows where the value of output signal ``name`` comes from."""
    if name in OUTPUT_ESTIMATES or name in STATUS_FIELDS or name in STALE_BITS:
        return True
    if name in CALIBRATION_VALUES or name in CALIBRATION_FLAGS:
        return True
    head, _, tail = name.partition("_")
    return head in ("Valid", "Saturated") and tail in ESTIMATE_FLAGS


def load_output_spec(sec: Section) -> OutputSpec:
    """Resolve the ``outputs:`` section: the output DBC and the classic or FD messages."""
    path = resolve_path(sec, sec.string("dbc"))
    fd = sec.boolean("fd", False)
    sec.done()
    key = sec.key("dbc")
    db = load_dbc(path, True, key)
    chosen = [m for m in db.messages if bool(m.is_fd) == fd]
    if not chosen:
        raise ConfigError(str(path), key, f"has no {'CAN FD' if fd else 'classic CAN'} messages")
    shortest = min(_cycle_time(m) for m in chosen)
    messages = []
    for msg in chosen:
        def err(problem, msg=msg):
            return ConfigError(str(path), f"{msg.name}", problem)
        counters = [s for s in msg.signals if s.name.endswith("_Counter")]
        checksums = [s for s in msg.signals if s.name.endswith("_Checksum")]
        if len(counters) != 1 or len(checksums) != 1:
            raise err("each output message needs one *_Counter and one *_Checksum signal")
        for s in msg.signals:
            if s not in counters and s not in checksums and not output_signal_known(s.name):
                raise err(f"signal {s.name} has no source in the estimator "
                          "(see docs/integration.md, output DBC)")
        options = Section({}, str(path), f"{msg.name}.{checksums[0].name}")
        messages.append(OutputMessage(
            dbc=msg, counter=counters[0].name, counter_bits=counters[0].length,
            checksum=checksums[0].name, checksum_byte=min(Field.of(checksums[0]).byte_masks()),
            protection=protection("crc8_j1850_id", options, checksums[0], msg.length,
                                  Field.of(counters[0]), msg.name),
            every=_every(_cycle_time(msg), shortest)))
    return OutputSpec(path=str(path), database=db, fd=fd, messages=tuple(messages))


def _cycle_time(msg) -> float:
    """GenMsgCycleTime of ``msg`` (ms; cantools gives the DBC's default where it has none),
    0 where there is none at all (sent every cycle)."""
    return float(msg.cycle_time or 0)


def _every(cycle_time: float, shortest: float) -> int:
    """Service cycles between frames of a message of ``cycle_time`` (module doc)."""
    if shortest <= 0 or cycle_time <= shortest:
        return 1
    k = round(cycle_time / shortest)
    return k if abs(k * shortest - cycle_time) < 1e-6 * cycle_time else 1
