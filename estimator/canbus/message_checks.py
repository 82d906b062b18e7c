"""The mapped input messages and their end-to-end checks: the ``messages:`` entries of the
inputs section (alive counter, checksum algorithm) resolved against the DBC into one
:class:`MessageSpec` per message; every problem is a :class:`~estimator.errors.ConfigError`
naming the file, the key and the problem."""

from __future__ import annotations

from dataclasses import dataclass

import cantools

from estimator.canbus.checksum_config import algorithm, protection
from estimator.canbus.dbc_files import find_signal, is_fd
from estimator.canbus.protection import Field, Protection
from estimator.yamlfile import Section


@dataclass(frozen=True)
class MessageSpec:
    """One mapped input message, its end-to-end checks and the inputs it carries."""

    name: str
    frame_id: int
    extended: bool
    length: int             # bytes, from the DBC; any other length is rejected
    is_fd: bool             # the DBC's FD frame format, or longer than 8 bytes
    dbc: cantools.database.can.Message
    source: str             # DBC file it comes from
    inputs: tuple[str, ...]
    counter: str | None = None       # alive-counter signal name
    counter_bits: int = 0
    max_delta: int = 1               # accepted counter steps 1..max_delta
    counter_modulo: int = 0          # the counter wraps to 0 here (2**counter_bits by default)
    checksum: str | None = None      # checksum signal name
    checksum_byte: int = 0           # first payload byte of the checksum signal
    algorithm: str = "none"
    protection: Protection | None = None   # the checksum check; None: none
    timeout: float = 0.0    # s, longest timeout of its inputs: a longer gap resyncs the counter


def message_specs(sec: Section, used, signals: dict) -> dict[str, MessageSpec]:
    """One :class:`MessageSpec` per message in ``used`` (name -> (DBC file, message)), with
    the checks of its entry in the ``messages:`` section ``sec``."""
    specs: dict[str, MessageSpec] = {}
    checks = {}
    for mname in sec.keys():
        if mname not in used:
            raise sec.error(mname, "no mapped input uses this message (checks apply only to "
                            "messages that feed an input)")
        checks[mname] = sec.section(mname)
    for mname, (src, msg) in used.items():
        inputs = tuple(n for n, s in signals.items() if s.message == mname)
        spec = dict(name=mname, frame_id=msg.frame_id, extended=msg.is_extended_frame,
                    length=msg.length, is_fd=is_fd(msg), dbc=msg, source=src,
                    inputs=inputs, timeout=max(signals[n].timeout for n in inputs))
        if mname in checks:
            spec.update(_checks(checks[mname], msg, src))
        specs[mname] = MessageSpec(**spec)
    sec.done()
    return specs


def _checks(entry: Section, msg, src: str) -> dict:
    out: dict = {}
    counter = None
    if "counter" in entry:
        sig = find_signal(entry, "counter", msg, src)
        if sig.is_float or sig.is_signed or sig.scale != 1 or sig.offset != 0 or sig.length > 32:
            raise entry.error("counter", f"{sig.name} must be an unsigned integer signal of at "
                              "most 32 bits with scale 1 and offset 0")
        modulo = entry.integer("counter_modulo", 1 << sig.length, lo=2, hi=1 << sig.length)
        out.update(counter=sig.name, counter_bits=sig.length, counter_modulo=modulo,
                   max_delta=entry.integer("max_delta", 1, lo=1, hi=modulo - 1))
        counter = Field.of(sig)
    elif "max_delta" in entry or "counter_modulo" in entry:
        raise entry.error("max_delta" if "max_delta" in entry else "counter_modulo",
                          "applies to a counter: name its signal under counter")
    if "checksum" in entry or "algorithm" in entry:
        sig = find_signal(entry, "checksum", msg, src)
        name, options = algorithm(entry)
        out.update(checksum=sig.name, algorithm=name,
                   checksum_byte=min(Field.of(sig).byte_masks()),
                   protection=protection(name, options, sig, msg.length, counter,
                                         entry.key("checksum")))
    entry.done()
    return out


def check_ids_unique(sec: Section, messages: dict[str, MessageSpec]) -> None:
    """A ConfigError when two mapped messages share a frame ID (and format)."""
    seen: dict[tuple[int, bool], str] = {}
    for spec in messages.values():
        key = (spec.frame_id, spec.extended)
        if key in seen:
            raise sec.error("signals", f"messages {seen[key]} and {spec.name} have the same "
                            f"frame ID 0x{spec.frame_id:X}")
        seen[key] = spec.name
