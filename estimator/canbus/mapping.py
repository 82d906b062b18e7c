"""The input signal mapping: which DBC signal feeds which estimator input.

Read from the ``inputs:`` section of the service config (see
``docs/integration.md`` for every key).  Everything is checked against the loaded DBC files at
start-up, so that the decoder never meets an unknown name at run time.  Every problem
is a :class:`~estimator.errors.ConfigError` naming the file, the key and the problem.
Loading the DBC files and finding what an entry names is :mod:`estimator.canbus.dbc_files`; the
``messages:`` checks (counter, checksum) are :mod:`estimator.canbus.message_checks`.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass

import cantools

from estimator import signals
from estimator.canbus import units
from estimator.canbus.dbc_files import find_message, find_signal, load_databases
from estimator.canbus.message_checks import MessageSpec, check_ids_unique, message_specs
from estimator.yamlfile import Section


@dataclass(frozen=True)
class InputKind:
    """What an estimator input is: the facade array it lands in and its physical quantity."""

    attribute: str          # name of the facade array (est.inputs.<attribute>)
    wheel: int | None       # index on the wheel axis, None for per-vehicle scalars
    quantity: str           # units.<quantity>
    required: bool
    dbc_stale_signal: str   # the stale bit's signal name in dbc/estimator.dbc


def _inputs() -> dict[str, InputKind]:
    """The mapping names of :data:`estimator.signals.INPUTS`: ``<name>`` for a per-vehicle
    input, ``<name>_fl .. <name>_rr`` for a per-wheel one, with their stale bits."""
    table: dict[str, InputKind] = {}
    for entry in signals.INPUTS:
        if entry.width == 1:
            table[entry.name] = InputKind(entry.name, None, entry.quantity, entry.required,
                                          f"Stale_{entry.dbc}")
            continue
        for i, (key, bit) in enumerate(zip(signals.per_wheel(entry.name),
                                           signals.per_wheel(f"Stale_{entry.dbc}", upper=True),
                                           strict=True)):
            table[key] = InputKind(entry.name, i, entry.quantity, entry.required, bit)
    return table


INPUTS: dict[str, InputKind] = _inputs()
"""Every estimator input by its mapping name, in *mapping order*: bit ``i`` of the stale-input
mask is ``list(INPUTS)[i]``.  Optional inputs (``required`` False) read 0 when not mapped."""

INPUT_BIT: dict[str, int] = {name: i for i, name in enumerate(INPUTS)}


@dataclass(frozen=True)
class InputSignal:
    """One mapped input: where it is on the bus and how it becomes SI.

    The decoder takes the DBC's physical value ``v`` of the signal (raw * DBC scale + DBC
    offset), makes it the *config's physical value* ``p = a * v + b`` (``a = 1, b = 0`` unless
    ``scale`` / ``offset`` replace the DBC's), checks ``p`` against ``[minimum|maximum]`` (the
    DBC's range or the config's ``range``; ``None``: no check) within half a resolution, and
    writes ``SI = gain * p`` (times -1 when the ``direction`` signal says backward)."""

    name: str               # estimator input name (a key of INPUTS)
    message: str            # DBC message name
    signal: str             # DBC signal name
    unit: str               # unit of the physical value, as the config states it
    dbc_unit: str           # the unit the DBC itself writes (for display; may be empty)
    gain: float             # SI value = gain * p (unit factor * factor * (-1 if invert))
    timeout: float          # s; older than this -> stale (NaN)
    minimum: float | None   # range of p checked per frame, None where not checked
    maximum: float | None
    kind: InputKind
    a: float = 1.0          # p = a * v + b (scale / offset overrides, else 1 and 0)
    b: float = 0.0
    resolution: float = 0.0  # |step of p| per raw count (0: float signal)
    key: str = ""           # the mapping entry's dotted key (inputs.signals.<name>)
    source: str = ""        # DBC file of the message
    range_from: str = "dbc"  # "dbc", "config" or "ignore": where minimum/maximum come from
    direction: tuple[str, frozenset, frozenset] | None = None
    """(signal, values meaning forward, values meaning backward) of the same message."""
    valid_when: tuple[str, frozenset] | None = None
    """(qualifier signal of the same message, its accepted values)."""


@dataclass(frozen=True)
class InputMapping:
    """The ``inputs:`` section, resolved against the loaded DBC files."""

    databases: tuple[tuple[str, cantools.database.can.Database], ...]
    signals: dict[str, InputSignal]      # in mapping order (INPUTS order)
    messages: dict[str, MessageSpec]     # by message name


# ---------------------------------------------------------------------------- inputs

def load_input_mapping(sec: Section, radius: float) -> InputMapping:
    """Resolve the ``inputs:`` section ``sec``; ``radius`` (m) converts linear wheel speeds."""
    databases = load_databases(sec)
    by_name: dict[str, list[tuple[str, cantools.database.can.Message]]] = {}
    for src, db in databases:
        for msg in db.messages:
            by_name.setdefault(msg.name, []).append((src, msg))

    sig_sec = sec.section("signals")
    for name in sig_sec.keys():
        if name not in INPUTS:
            close = difflib.get_close_matches(str(name), list(INPUTS), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else f"; inputs are {', '.join(INPUTS)}"
            raise sig_sec.error(name, f"unknown estimator input{hint}")
    signals: dict[str, InputSignal] = {}
    used: dict[str, tuple[str, cantools.database.can.Message]] = {}
    for name, kind in INPUTS.items():
        if name not in sig_sec:
            if kind.required:
                raise sig_sec.error(name, "required key is missing (optional inputs: " + ", ".join(
                    dict.fromkeys(k.attribute for k in INPUTS.values() if not k.required)) + ")")
            continue
        entry = sig_sec.section(name)
        src, msg = find_message(entry, by_name, databases)
        used[msg.name] = (src, msg)
        signals[name] = _input_signal(entry, name, kind, src, msg, radius)
        entry.done()
    sig_sec.done()

    messages = message_specs(sec.section("messages", None), used, signals)
    sec.done()
    check_ids_unique(sec, messages)
    return InputMapping(tuple(databases), signals, messages)


def _input_signal(entry: Section, name: str, kind: InputKind, src: str, msg,
                  radius: float) -> InputSignal:
    sig = find_signal(entry, "signal", msg, src)
    if sig.multiplexer_ids:
        raise entry.error("signal", f"{sig.name} is multiplexed; multiplexed inputs are "
                          "not supported")
    unit = entry.string("unit")
    try:
        unit_factor = units.si_factor(unit, kind.quantity, radius)
    except ValueError as exc:
        raise entry.error("unit", str(exc)) from None
    timeout = entry.positive("timeout", hi=60.0, unit="s")
    if "sign" in entry:
        raise entry.error("sign", "is no key any more: write invert: true for sign: -1 (and "
                          "factor: for what scale: multiplied before; scale: and offset: now "
                          "replace the DBC's)")
    invert = entry.boolean("invert", False)
    factor = entry.number("factor", 1.0)
    if factor == 0.0:
        raise entry.error("factor", "must not be 0")
    a, b, resolution = 1.0, 0.0, 0.0 if sig.is_float else abs(float(sig.scale))
    if "scale" in entry or "offset" in entry:
        if sig.is_float:
            raise entry.error("scale" if "scale" in entry else "offset",
                              f"{sig.name} is a float signal: it has no scale and offset")
        if sig.scale == 0:
            raise entry.error("scale", f"the DBC's scale of {sig.name} is 0; it cannot be "
                              "replaced")
        scale = entry.number("scale", float(sig.scale))
        if scale == 0.0:
            raise entry.error("scale", "must not be 0")
        offset = entry.number("offset", float(sig.offset))
        a = scale / float(sig.scale)           # p = raw * scale + offset, from v = raw * s + o
        b = offset - float(sig.offset) * a
        resolution = abs(scale)
    lo, hi, range_from = _range(entry, sig, a, b)
    return InputSignal(
        name=name, message=msg.name, signal=sig.name, unit=unit, dbc_unit=sig.unit or "",
        gain=unit_factor * factor * (-1.0 if invert else 1.0), timeout=timeout,
        minimum=lo, maximum=hi, kind=kind, a=a, b=b, resolution=resolution,
        key=entry.prefix, source=src, range_from=range_from,
        direction=_direction(entry, msg, src, sig), valid_when=_valid_when(entry, msg, src),
    )


def _range(entry: Section, sig, a: float, b: float) -> tuple[float | None, float | None, str]:
    """The checked range of p: ``range: [lo, hi]`` or ``ignore``, else the DBC's (through
    the scale/offset overrides)."""
    if "range" not in entry:
        lo = None if sig.minimum is None else a * float(sig.minimum) + b
        hi = None if sig.maximum is None else a * float(sig.maximum) + b
        if lo is not None and hi is not None and lo > hi:
            lo, hi = hi, lo                     # a negative scale override flips it
        return lo, hi, "dbc"
    value = entry.raw("range")
    if value == "ignore":
        return None, None, "ignore"
    if (not isinstance(value, list) or len(value) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                       and math.isfinite(v) for v in value) or not value[0] < value[1]):
        raise entry.error("range", f"must be [min, max] (finite numbers, min < max, in the "
                          f"unit of the entry) or ignore, got {value!r}")
    return float(value[0]), float(value[1]), "config"


def _choice_values(entry: Section, key: str, sig, values) -> frozenset:
    """Numbers (or names of the signal's DBC value table) -> the set of DBC values."""
    if not isinstance(values, list) or not values:
        raise entry.error(key, f"must be a list of values of {sig.name}, got {values!r}")
    names = {str(v): k for k, v in (sig.choices or {}).items()}
    out = set()
    for v in values:
        if isinstance(v, str):
            if v not in names:
                known = ", ".join(names) or "it has no value table"
                raise entry.error(key, f"{v!r} is not a value name of {sig.name} ({known})")
            out.add(float(sig.conversion.raw_to_scaled(names[v], decode_choices=False)))
        elif isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
            out.add(float(v))
        else:
            raise entry.error(key, f"{v!r} is not a number or value name of {sig.name}")
    return frozenset(out)


def _direction(entry: Section, msg, src: str, mapped) -> tuple[str, frozenset, frozenset] | None:
    if "direction" not in entry:
        return None
    sec = entry.section("direction")
    sig = find_signal(sec, "signal", msg, src)
    if sig.name == mapped.name:
        raise sec.error("signal", "must be another signal than the input's own")
    fwd = _choice_values(sec, "forward", sig, sec.raw("forward"))
    back = _choice_values(sec, "backward", sig, sec.raw("backward"))
    if fwd & back:
        raise sec.error("backward", f"values {sorted(fwd & back)} are also forward")
    sec.done()
    return sig.name, fwd, back


def _valid_when(entry: Section, msg, src: str) -> tuple[str, frozenset] | None:
    if "valid_when" not in entry:
        return None
    sec = entry.section("valid_when")
    sig = find_signal(sec, "signal", msg, src)
    values = _choice_values(sec, "values", sig, sec.raw("values"))
    sec.done()
    return sig.name, values


