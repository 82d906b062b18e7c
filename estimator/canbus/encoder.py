"""CAN edge out: the estimator's outputs as frames of ``dbc/estimator.dbc``.

Each cycle :meth:`OutputEncoder.encode` reads the facade's output and validity arrays of one
vehicle and the loop's :class:`ServiceStatus`, and returns one frame per message of the chosen
variant (classic CAN: EST_VELOCITY .. EST_DIAG; CAN FD: EST_ALL_FD), each with its alive counter
(+1 per frame modulo 16) and ``crc8_j1850_id`` checksum in byte 0, written by the same
:class:`estimator.canbus.protection.Protection` that checks input frames.

Value rules (docs/integration.md, "Output DBC"):

* a finite estimate is rounded to the signal's resolution and clipped to its DBC ``[min|max]``;
  a clipped value sets the estimate's ``Saturated_*`` bit (and counts in :attr:`clipped`);
* a non-finite estimate (NaN, inf) is sent as the invalid pattern, the most negative raw value
  of the signal (``VAL_ ... "Invalid"``, outside ``[min|max]``), and clears its ``Valid_*`` bit;
* ``Valid_*`` = the facade's validity flag and every value of the estimate finite;
* status counters are totals since start sent modulo their range (consumers take differences);
  the cycle time is clipped to its range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import can

from estimator.canbus.mapping import INPUT_BIT
from estimator.canbus.output_spec import (
    ESTIMATE_FLAGS,
    OUTPUT_ESTIMATES,
    STALE_BITS,
    STATUS_FIELDS,
    OutputSpec,
)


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
    """One output message: its signal plan and alive counter."""

    __slots__ = ("spec", "names", "counter", "counter_mod", "protection", "frame_id",
                 "extended", "fd", "length", "fields", "slots", "counter_slot")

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
        # Intel integer signals pack as (raw & mask) << start into one little-endian integer;
        # a message with any other kind of signal goes through cantools instead.
        simple = all(sg.byte_order == "little_endian" and not sg.is_float
                     and not sg.is_multiplexer and not sg.multiplexer_ids
                     for sg in msg.dbc.signals)
        self.fields = tuple((sg.name, (1 << sg.length) - 1, sg.start)
                            for sg in msg.dbc.signals) if simple else None


class OutputEncoder:
    """Encodes one vehicle's estimates into the output frames (see the module docstring).

    Every signal of every frame has a slot in one list of raw values, filled each cycle: the
    estimates from one ``tolist()`` of the vehicle's column of the output block (and of the
    validity block), the rest from the status; each frame then packs its slots."""

    def __init__(self, spec: OutputSpec, outputs, valid, vehicle_index: int = 0) -> None:
        self.spec = spec
        self.clipped = 0        # values clipped to their DBC range, total
        self.nonfinite = 0      # values sent as the invalid pattern, total
        self._frames = [_Frame(m) for m in spec.messages]
        names = list(dict.fromkeys(n for f in self._frames for n in f.names))
        slot = {n: i for i, n in enumerate(names)}
        self._vals = [0] * len(names)
        for f in self._frames:
            f.slots = tuple(slot[n] for n in f.names)
            f.counter_slot = slot[f.counter]
            if f.fields is not None:
                f.fields = tuple((slot[n], mask, start) for n, mask, start in f.fields)
        self._alive = [0] * len(self._frames)
        vi = vehicle_index
        self._out_col = outputs.rows[:, vi]         # the vehicle's outputs, block order
        self._valid_col = valid.rows[:, vi]
        groups = list(ESTIMATE_FLAGS.values())      # facade output name per flag group
        self._groups = len(groups)
        # estimate plan: (slot, row in the output block, scale, offset, raw_lo, raw_hi,
        # raw_invalid, group)
        self._estimates = []
        for name, (attr, wheel) in OUTPUT_ESTIMATES.items():
            if name not in slot:
                continue
            sig = _signal(spec, name)
            row = int(outputs.starts[outputs.names.index(attr)]) + (wheel or 0)
            lo = math.ceil((sig.minimum - sig.offset) / sig.scale - 1e-9)
            hi = math.floor((sig.maximum - sig.offset) / sig.scale + 1e-9)
            invalid = -(1 << (sig.length - 1)) if sig.is_signed else (1 << sig.length) - 1
            self._estimates.append((slot[name], row, sig.scale, sig.offset, lo, hi, invalid,
                                    groups.index(attr)))
        # flags: (Valid_ slot or None, Saturated_ slot or None, group, row in the valid block)
        self._flags = []
        for g, (suffix, attr) in enumerate(ESTIMATE_FLAGS.items()):
            v, s = slot.get(f"Valid_{suffix}"), slot.get(f"Saturated_{suffix}")
            if v is not None or s is not None:
                self._flags.append((v, s, g, int(valid.starts[valid.names.index(attr)])))
        self._status = []
        for name, attr in STATUS_FIELDS.items():
            if name in slot:
                sig = _signal(spec, name)
                hi = round((sig.maximum - sig.offset) / sig.scale)
                self._status.append((slot[name], attr, sig.scale, sig.offset, hi,
                                     attr == "cycle_time_s"))
        self._stale = [(slot[name], 1 << INPUT_BIT[inp]) for name, inp in STALE_BITS.items()
                       if name in slot]

    def encode(self, now: float, status: ServiceStatus) -> list[can.Message]:
        """The frames of this cycle, stamped ``now`` (s).  New Message objects each call."""
        vals = self._vals
        out = self._out_col.tolist()
        bad = [False] * self._groups
        sat = [False] * self._groups
        for k, row, scale, offset, lo, hi, invalid, group in self._estimates:
            v = out[row]
            x = (v - offset) / scale        # raw units; inf for a huge finite v
            if math.isfinite(v):
                if lo - 0.5 <= x <= hi + 0.5:
                    r = min(max(round(x), lo), hi)
                else:
                    r = lo if x < lo else hi
                    sat[group] = True
                    self.clipped += 1
            else:
                r = invalid
                bad[group] = True
                self.nonfinite += 1
            vals[k] = r
        if self._flags:
            valid = self._valid_col.tolist()
            for v_slot, s_slot, group, row in self._flags:
                if v_slot is not None:
                    vals[v_slot] = int(valid[row] and not bad[group])
                if s_slot is not None:
                    vals[s_slot] = int(sat[group])
        for k, attr, scale, offset, hi, clip in self._status:
            v = getattr(status, attr)
            if clip:
                x = (v - offset) / scale
                vals[k] = min(max(round(x), 0), hi) if math.isfinite(x) else hi
            else:
                vals[k] = int(v) % (hi + 1) if math.isfinite(v) else hi
        mask = int(status.stale_inputs)
        for k, bit in self._stale:
            vals[k] = 1 if mask & bit else 0

        frames = []
        for i, f in enumerate(self._frames):
            vals[f.counter_slot] = self._alive[i]
            self._alive[i] = (self._alive[i] + 1) % f.counter_mod
            if f.fields is not None:
                word = 0
                for k, m, start in f.fields:
                    word |= (vals[k] & m) << start
                data = bytearray(word.to_bytes(f.length, "little"))
            else:
                data = bytearray(f.spec.encode(
                    {n: vals[k] for n, k in zip(f.names, f.slots, strict=True)},
                    scaling=False, padding=False, strict=False))
            if f.protection is not None:
                f.protection.apply(f.frame_id, data)
            frames.append(can.Message(timestamp=now, arbitration_id=f.frame_id,
                                      is_extended_id=f.extended, is_fd=f.fd,
                                      bitrate_switch=f.fd, data=data, check=False))
        return frames


def _signal(spec: OutputSpec, name: str):
    for m in spec.messages:
        for s in m.dbc.signals:
            if s.name == name:
                return s
    raise KeyError(name)
