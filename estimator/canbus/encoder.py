"""CAN edge out: the estimator's outputs as frames of ``dbc/estimator.dbc``.

Each cycle :meth:`OutputEncoder.encode` reads the facade's output and validity arrays of one
vehicle, the self-calibration's values and validity (``est.variant.calibration`` of ``fused``;
for the other modes nominal values, never valid) and the loop's :class:`ServiceStatus`, and
returns one frame per message of the chosen variant due at this cycle (classic CAN:
EST_VELOCITY .. EST_MU every cycle, EST_CALIB_SCALE and EST_CALIB_BIAS every 10th; CAN FD:
EST_ALL_FD; the rule: estimator.canbus.output_spec), each with its alive counter (+1 per frame
modulo 16) and ``crc8_j1850_id`` checksum in byte 0, written by the same
:class:`estimator.canbus.protection.Protection` that checks input frames.

Value rules (docs/integration.md, "Output DBC"):

* a finite estimate is rounded to the signal's resolution and clipped to its DBC ``[min|max]``;
  a clipped value sets the estimate's ``Saturated_*`` bit (and counts in :attr:`clipped`);
* a non-finite estimate (NaN, inf) is sent as the invalid pattern, the most negative raw value
  of the signal (``VAL_ ... "Invalid"``, outside ``[min|max]``), and clears its ``Valid_*`` bit;
* ``Valid_*`` = the facade's validity flag and every value of the estimate finite;
* status counters are totals since start sent modulo their range (consumers take differences);
  the cycle time is clipped to its range.

The rules run in one compiled kernel call per cycle (:mod:`estimator.canbus.encode_kernels`),
which packs every frame into a buffer of SocketCAN frame structs: :meth:`OutputEncoder.
encode_wire` returns them for one ``send`` each on a raw socket, :meth:`OutputEncoder.encode`
as ``can.Message`` objects for any other bus and for logs.  A frame with a float or multiplexed
signal would be packed by cantools instead (dbc/estimator.dbc has none).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import can

from estimator.calibration.schema import QUANTITIES
from estimator.canbus.encode_kernels import HEADER, encode
from estimator.canbus.encode_plan import (
    STATUS_ORDER,
    encode_plan,
    encode_state,
    frame_rows,
)
from estimator.canbus.mapping import INPUT_BIT
from estimator.canbus.output_spec import (
    CALIBRATION_FLAGS,
    CALIBRATION_VALUES,
    ESTIMATE_FLAGS,
    OUTPUT_ESTIMATES,
    STALE_BITS,
    STATUS_FIELDS,
    OutputSpec,
)
from estimator.jit import bind
from estimator.observers.block import row_starts
from estimator.observers.calibration import LAYOUT, SelfCalibration


@dataclass
class ServiceStatus:
    """What the loop reports in the status messages; filled by the loop each cycle."""

    cycle_time_s: float = 0.0   # s, duration of the last cycle's work
    overruns: int = 0           # total since start
    late_cycles: int = 0        # total since start
    rejected_frames: int = 0    # total since start (decoder stats.rejected)
    stale_inputs: int = 0       # bit INPUT_BIT[name] set for each stale input (mapping order)
    send_errors: int = 0        # total since start


class _Frame:
    """One output message: its signals' slots, alive counter and place in the wire buffer."""

    __slots__ = ("spec", "names", "counter", "counter_mod", "protection", "frame_id",
                 "extended", "fd", "length", "fields", "slots", "python_checksum", "wire",
                 "payload", "every")

    def __init__(self, msg) -> None:
        self.spec = msg.dbc
        self.names = tuple(s.name for s in msg.dbc.signals)
        self.counter = msg.counter
        self.counter_mod = 1 << msg.counter_bits
        self.protection = msg.protection
        self.frame_id = msg.dbc.frame_id
        self.extended = msg.dbc.is_extended_frame
        self.fd = bool(msg.dbc.is_fd)
        self.length = msg.dbc.length
        self.every = msg.every
        self.fields: bool | None = None     # True: the kernel packs it; None: cantools does
        self.python_checksum = False


class OutputEncoder:
    """Encodes one vehicle's estimates into the output frames (see the module docstring).

    Every signal of every frame has a slot in one array of raw values, filled each cycle by
    the kernel from the vehicle's column of the output block (and of the validity block), of
    the calibration's blocks and from the status; each frame is then packed from its slots.
    ``calibration``: a SelfCalibration (None: nominal values, never valid)."""

    def __init__(self, spec: OutputSpec, outputs, valid, vehicle_index: int = 0,
                 calibration: SelfCalibration | None = None) -> None:
        if calibration is None:
            calibration = SelfCalibration(outputs.rows.shape[1], enabled=False)
        self.spec = spec
        self._frames = [_Frame(m) for m in spec.messages]
        names = list(dict.fromkeys(n for f in self._frames for n in f.names))
        slot = {n: i for i, n in enumerate(names)}
        for f in self._frames:
            f.slots = tuple(slot[n] for n in f.names)
        groups = list(ESTIMATE_FLAGS.values())      # facade output name per flag group
        estimates = []
        for name, (attr, wheel) in OUTPUT_ESTIMATES.items():
            if name not in slot:
                continue
            sig = _signal(spec, name)
            row = int(outputs.starts[outputs.names.index(attr)]) + (wheel or 0)
            lo, hi, invalid = _raw_range(sig)
            estimates.append((slot[name], row, sig.scale, sig.offset, lo, hi, invalid,
                              groups.index(attr)))
        flags = []      # (Valid_ slot or -1, Saturated_ slot or -1, group, row in valid)
        for g, (suffix, attr) in enumerate(ESTIMATE_FLAGS.items()):
            v, s = slot.get(f"Valid_{suffix}", -1), slot.get(f"Saturated_{suffix}", -1)
            if v >= 0 or s >= 0:
                flags.append((v, s, g, int(valid.starts[valid.names.index(attr)])))
        status = []
        for name, attr in STATUS_FIELDS.items():
            if name in slot:
                sig = _signal(spec, name)
                hi = round((sig.maximum - sig.offset) / sig.scale)
                status.append((slot[name], STATUS_ORDER.index(attr), sig.scale, sig.offset, hi,
                               attr == "cycle_time_s"))
        stale = [(slot[name], 1 << INPUT_BIT[inp]) for name, inp in STALE_BITS.items()
                 if name in slot]
        first_row = dict(zip((name for name, _ in LAYOUT), row_starts(LAYOUT), strict=True))
        cal = []
        for name, (quantity, element) in CALIBRATION_VALUES.items():
            if name in slot:
                sig = _signal(spec, name)
                lo, hi, invalid = _raw_range(sig)
                cal.append((slot[name], first_row[quantity] + element, sig.scale, sig.offset,
                            lo, hi, invalid, 0))
        order = [q.name for q in QUANTITIES]
        cal_flags = [(slot[name], order.index(q)) for name, q in CALIBRATION_FLAGS.items()
                     if name in slot]
        protections = [f.protection for f in self._frames]
        rows, fields, wire = frame_rows(self._frames, slot, protections)
        self._plan = plan = encode_plan(estimates, flags, status, stale, cal, cal_flags, rows,
                                        fields, protections, [f.frame_id for f in self._frames])
        self._state = state = encode_state(plan, len(names), len(groups), wire)
        wire_buf = state["wire"][0]
        buf = memoryview(wire_buf)
        for i, (f, r) in enumerate(zip(self._frames, plan.frames, strict=True)):
            f.fields = True if r["compiled"] else None
            f.python_checksum = bool(plan.checksums.python[i])
            off = int(r["offset"])
            f.wire = buf[off:off + HEADER + (64 if f.fd else 8)]
            f.payload = wire_buf[off + HEADER:off + HEADER + f.length]
        # the frames due at each cycle of the schedule (cycle k: those whose every divides k)
        period = math.lcm(*(f.every for f in self._frames)) if self._frames else 1
        due = [tuple(f for f in self._frames if k % f.every == 0) for k in range(period)]
        self._due = tuple(tuple(f.wire for f in frames) for frames in due)
        self._due_frames = tuple(due)
        self._python = tuple(tuple(f for f in frames if f.fields is None or f.python_checksum)
                             for frames in due)
        self._cycle = 0
        self._status = state["status"][0]
        self._vals = state["vals"][0]
        self._kernel = bind(encode, plan.estimates, plan.flags, plan.status, plan.stale,
                            plan.calibration, plan.calibration_flags, plan.frames, plan.fields,
                            plan.checksums.rows, state, outputs.rows, valid.rows,
                            calibration.values.rows, calibration.valid.rows, vehicle_index)

    def frames_in(self, cycles: int) -> int:
        """Frames the first ``cycles`` cycles send (every message every ``every`` cycles)."""
        return sum(-(-cycles // f.every) for f in self._frames)

    @property
    def clipped(self) -> int:
        """Values clipped to their DBC range, total."""
        return int(self._state["clipped"][0])

    @property
    def nonfinite(self) -> int:
        """Values sent as the invalid pattern, total."""
        return int(self._state["nonfinite"][0])

    def encode_wire(self, now: float, status: ServiceStatus) -> tuple[memoryview, ...]:
        """This cycle's frames as SocketCAN ``can_frame`` / ``canfd_frame`` structs, one
        memoryview each, overwritten by the next call (``now`` is not in them)."""
        values = self._status
        for i, attr in enumerate(STATUS_ORDER):
            values[i] = getattr(status, attr)
        phase = self._cycle % len(self._due)
        self._cycle += 1
        self._kernel()
        for f in self._python[phase]:
            self._pack_in_python(f)
        return self._due[phase]

    def encode(self, now: float, status: ServiceStatus) -> list[can.Message]:
        """The frames of this cycle, stamped ``now`` (s).  New Message objects each call."""
        phase = self._cycle % len(self._due)
        self.encode_wire(now, status)
        return [can.Message(timestamp=now, arbitration_id=f.frame_id, is_extended_id=f.extended,
                            is_fd=f.fd, bitrate_switch=f.fd, data=bytearray(f.payload),
                            check=False) for f in self._due_frames[phase]]

    def _pack_in_python(self, f: _Frame) -> None:
        """cantools packs a frame the kernel does not, or Python applies its checksum."""
        vals = self._vals
        if f.fields is None:
            data = bytearray(f.spec.encode(
                {n: int(vals[k]) for n, k in zip(f.names, f.slots, strict=True)},
                scaling=False, padding=False, strict=False))
        else:
            data = bytearray(f.payload)
        if f.protection is not None:
            f.protection.apply(f.frame_id, data)
        f.payload[:] = memoryview(data)


def _raw_range(sig) -> tuple[int, int, int]:
    """Raw lo, hi of the DBC range of ``sig`` and its invalid pattern (the most negative raw
    value, all ones unsigned)."""
    lo = math.ceil((sig.minimum - sig.offset) / sig.scale - 1e-9)
    hi = math.floor((sig.maximum - sig.offset) / sig.scale + 1e-9)
    invalid = -(1 << (sig.length - 1)) if sig.is_signed else (1 << sig.length) - 1
    return lo, hi, invalid


def _signal(spec: OutputSpec, name: str):
    for m in spec.messages:
        for s in m.dbc.signals:
            if s.name == name:
                return s
    raise KeyError(name)
