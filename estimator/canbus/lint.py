"""DBC lint: what in a car's DBC files will make the mapped inputs lose data, and the fix.

Run on the resolved mapping (every mapped signal and its message, after the mapping's
overrides), at start-up by ``load_service_config``: ``check-config`` prints the findings,
``run`` and ``replay`` log them as warnings.  Each :class:`Finding` names the DBC file, the
message and signal, the service.yaml key that maps it, what is wrong and what to do, with the
mapping key that fixes it without an edit of the DBC file (docs/integration.md):

``range``      a declared ``[min|max]`` that the field's length, signedness, scale and offset
               contradict (a signed field whose range excludes every negative value), that no
               encodable value reaches, or that clips values of normal driving
               (:data:`NORMAL`) -> ``range: [lo, hi]`` or ``range: ignore``; and a field
               whose length, scale and offset cannot encode normal driving values -> check
               ``scale:`` / ``offset:``;
``fd``         a message longer than 8 bytes without an FD frame format in the DBC: taken as
               CAN FD (and ``bus.fd: false`` is then an error, :func:`errors`);
``cycle``      no cycle time in the DBC (the timeout check was skipped), or a ``timeout`` that
               is not 2-10 cycles;
``unit``       a DBC unit spelling not known, or one that disagrees with the mapping's ``unit``.

:func:`errors` lists what stops the service: an input message on the frame ID of an output
message, and FD input messages on a bus opened classic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from estimator.canbus import units
from estimator.canbus.mapping import InputMapping, InputSignal
from estimator.canbus.output_spec import OutputSpec

NORMAL: dict[str, tuple[float, float]] = {
    units.ANGULAR_SPEED: (-0.7, 0.7),                        # rad/s, about +-40 deg/s
    units.ANGLE: (-math.radians(450.0), math.radians(450.0)),  # rad, steering wheel
    units.ACCELERATION: (-7.5, 7.5),                         # m/s^2, about +-0.76 g
    units.TORQUE: (-100.0, 100.0),                           # N*m: both signs (drive, regen)
    units.PRESSURE: (0.0, 100.0e5),                          # Pa, 0..100 bar
}
"""SI values that normal driving reaches, per quantity: a range that does not cover them clips
inputs.  A wheel speed's is 0..50 m/s (180 km/h) over the effective radius (:func:`normal`)."""

WHEEL_SPEED_MAX = 50.0
"""m/s: the highest wheel speed of normal driving (180 km/h)."""


@dataclass(frozen=True)
class Finding:
    """One lint finding: ``level`` "warning" or "error"; ``file`` the DBC file; ``key`` the
    service.yaml key that maps it; ``where`` MESSAGE or MESSAGE.SIGNAL; ``kind`` one of the
    module docstring's; ``problem`` and ``fix`` in words (the fix names the override)."""

    level: str
    file: str
    key: str
    where: str
    kind: str
    problem: str
    fix: str

    def __str__(self) -> str:
        return f"{self.file}: {self.where}: {self.problem}; fix: {self.fix} [{self.key}]"


def log_findings(findings, logger) -> None:
    """One warning line per finding, ``DBC lint: FILE: WHERE: PROBLEM; fix: ... [KEY]``
    (``run`` and ``replay`` at start)."""
    for f in findings:
        logger.warning("DBC lint: %s", f)


def normal(quantity: str, radius: float) -> tuple[float, float]:
    """The SI interval normal driving reaches for ``quantity`` (``radius``: m, wheel speeds)."""
    if quantity == units.WHEEL_SPEED:
        return 0.0, WHEEL_SPEED_MAX / radius
    return NORMAL[quantity]


def lint(mapping: InputMapping, radius: float, bus_fd: bool | None = None) -> list[Finding]:
    """Warnings about the mapped signals and messages of ``mapping``, in mapping order.
    ``bus_fd``: the config's ``bus.fd`` (None: not given); an FD message by its length is
    worth a warning only while the config does not say ``fd: true``."""
    out: list[Finding] = []
    for s in mapping.signals.values():
        spec = mapping.messages[s.message]
        sig = spec.dbc.get_signal_by_name(s.signal)
        out += _range(s, sig, radius)
        out += _unit(s)
    for spec in mapping.messages.values():
        first = mapping.signals[spec.inputs[0]]
        if spec.length > 8 and not spec.dbc.is_fd and bus_fd is not True:
            out.append(Finding(
                "warning", spec.source, "bus.fd", spec.name, "fd",
                f"is {spec.length} bytes but the DBC gives no CAN FD frame format "
                "(VFrameFormat): taken as CAN FD", "open the bus with bus.fd: true (CAN FD "
                "frames longer than 8 bytes need it); nothing to change in the DBC"))
        cycle = (spec.dbc.cycle_time or 0) * 1e-3           # s, GenMsgCycleTime
        if cycle <= 0:
            out.append(Finding(
                "warning", spec.source, f"{first.key}.timeout", spec.name, "cycle",
                "the DBC gives no cycle time (GenMsgCycleTime): the timeout check was skipped",
                f"measure the message's period on the bus (candump -td) and set the timeout "
                f"of {', '.join(spec.inputs)} to 3-5 periods"))
            continue
        for n in spec.inputs:
            s = mapping.signals[n]
            if not 2 * cycle <= s.timeout <= 10 * cycle:
                out.append(Finding(
                    "warning", spec.source, f"{s.key}.timeout", f"{spec.name}.{s.signal}",
                    "cycle", f"timeout {s.timeout * 1e3:g} ms is not 2-10 cycles of "
                    f"{spec.name} ({cycle * 1e3:g} ms)",
                    f"timeout: {3 * cycle:g} .. {5 * cycle:g} (3-5 cycles is usual)"))
    return out


def _encodable(s: InputSignal, sig) -> tuple[float, float] | None:
    """[min, max] of the config's physical value over every raw value of the field."""
    if sig.is_float:
        return None
    n = sig.length
    rmin, rmax = (-(1 << (n - 1)), (1 << (n - 1)) - 1) if sig.is_signed else (0, (1 << n) - 1)
    ends = [s.a * (r * float(sig.scale) + float(sig.offset)) + s.b for r in (rmin, rmax)]
    return min(ends), max(ends)


def _g(x: float) -> str:
    return f"{x:.6g}"


def _range(s: InputSignal, sig, radius: float) -> list[Finding]:
    if s.minimum is None or s.maximum is None:
        return []
    lo, hi = s.minimum, s.maximum
    where, key = f"{s.message}.{s.signal}", f"{s.key}.range"
    whose = "the mapping's range" if s.range_from == "config" else "the DBC's range"
    what = f"{whose} [{_g(lo)}|{_g(hi)}] {s.unit}"
    tol = 0.5 * s.resolution
    enc = _encodable(s, sig)

    def finding(problem: str, fix: str, key: str = key) -> Finding:
        return Finding("warning", s.source, key, where, "range", problem, fix)

    ignore = "range: ignore (no range check)"
    if enc is not None:
        pmin, pmax = enc
        full = f"range: [{_g(pmin)}, {_g(pmax)}] (what the field encodes)"
        if hi < pmin - tol or lo > pmax + tol:
            return [finding(f"{what} contains no value the {sig.length}-bit field encodes "
                            f"([{_g(pmin)}|{_g(pmax)}]): every frame is rejected",
                            f"{full} or {ignore}")]
        neg = [s.a * (r * float(sig.scale) + float(sig.offset)) + s.b
               for r in (-(1 << (sig.length - 1)), -1)] if sig.is_signed else []
        if neg and (max(neg) < lo - tol or min(neg) > hi + tol):
            return [finding(f"{what} excludes every negative value of this signed "
                            f"{sig.length}-bit field: those frames are rejected as range",
                            f"{full} or {ignore}")]
        if hi > pmax + tol or lo < pmin - tol:
            found = [finding(f"{what} cannot be reached: the {sig.length}-bit field at scale "
                             f"{_g(sig.scale)}, offset {_g(sig.offset)} encodes "
                             f"[{_g(pmin)}|{_g(pmax)}] (a raw range written as physical?)",
                             f"check the quantity's real range; {full}")]
        else:
            found = []
    else:
        found = []
    nlo, nhi = normal(s.kind.quantity, radius)
    if s.direction is not None:
        nlo, nhi = 0.0, max(abs(nlo), abs(nhi))             # p is a magnitude
    want = sorted((nlo / s.gain, nhi / s.gain))      # normal driving in the entry's unit
    normal_text = f"normal driving values (about [{_g(want[0])}|{_g(want[1])}] {s.unit})"
    if enc is not None and not _covers(enc, want, tol):
        found.append(finding(
            f"the {sig.length}-bit field itself encodes only [{_g(enc[0])}|{_g(enc[1])}] "
            f"{s.unit}, less than {normal_text}",
            "check the DBC's scale and offset against the sensor (scale: / offset: replace "
            "them); if they are right, this input saturates in hard driving", f"{s.key}.scale"))
    elif not _covers((lo, hi), want, tol):
        cover = [min(want[0], lo), max(want[1], hi)]
        found.append(finding(
            f"{what} clips {normal_text}: frames beyond it are rejected as range",
            f"range: [{_g(cover[0])}, {_g(cover[1])}] or {ignore}"))
    return found


def _covers(have: tuple[float, float], want: list[float], tol: float) -> bool:
    return have[0] <= want[0] + tol and have[1] >= want[1] - tol


def _unit(s: InputSignal) -> list[Finding]:
    if not s.dbc_unit:
        return []
    where, key = f"{s.message}.{s.signal}", f"{s.key}.unit"
    dbc = units.canonical(s.dbc_unit)
    if dbc is None:
        return [Finding("warning", s.source, key, where, "unit",
                        f"the DBC's unit {s.dbc_unit!r} is not a spelling the estimator knows; "
                        f"the mapping's unit {s.unit!r} is used",
                        f"check that {s.signal} is in {s.unit}; nothing to change if so")]
    if dbc != units.canonical(s.unit):
        return [Finding("warning", s.source, key, where, "unit",
                        f"the mapping says unit {s.unit!r}, the DBC writes {s.dbc_unit!r}; "
                        f"the mapping's unit is used",
                        f"unit: {dbc} if the DBC is right")]
    return []


def errors(mapping: InputMapping, outputs: OutputSpec, bus_fd: bool | None) -> list[Finding]:
    """What stops the service: an input message on an output frame ID (whatever the frame
    format: the bus would carry both); FD input messages when ``bus_fd`` is False (None: the
    bus's setting is not known yet)."""
    out: list[Finding] = []
    sent = {(m.dbc.frame_id, bool(m.dbc.is_extended_frame)): m.dbc.name
            for m in outputs.messages}
    for spec in mapping.messages.values():
        first = mapping.signals[spec.inputs[0]]
        clash = sent.get((spec.frame_id, spec.extended))
        if clash is not None:
            out.append(Finding(
                "error", spec.source, f"{first.key}.message", spec.name, "id",
                f"frame ID 0x{spec.frame_id:X} is also the ID of output message {clash} "
                f"({outputs.path})", "map an input message on another ID, or give the "
                "estimator other output IDs (a copy of its output DBC in outputs.dbc)"))
        if bus_fd is False and spec.is_fd:
            why = ("its DBC frame format is FD" if spec.dbc.is_fd
                   else f"it is {spec.length} bytes (more than 8: CAN FD)")
            out.append(Finding(
                "error", spec.source, "bus.fd", spec.name, "fd",
                f"input message {spec.name} is CAN FD ({why}) and the bus is classic",
                "bus.fd: true"))
    return out
