"""CAN edge in: frames of the mapped messages -> SI values in the estimator's input arrays.

:meth:`InputDecoder.feed` takes one frame (any frame: unmapped IDs are counted and ignored) and
never raises.  A frame of a mapped message is checked in this order and rejected, counted by
reason, on the first failure:

``length``    payload length differs from the DBC message length (classic and FD alike);
``checksum``  the checksum field differs from the configured algorithm's value
              (:class:`estimator.canbus.protection.Protection`);
``decode``    cantools could not decode it, its timestamp is not finite, or anything else
              went wrong with the frame object (messages of plain integer signals are
              decoded without cantools, to the same values: estimator/canbus/rawdecode.py);
``counter``   the alive counter did not advance by 1..max_delta modulo its counter_modulo
              (a repeat, a step back, or a longer jump);
``nonfinite`` a mapped signal decodes to NaN or inf (float signals), or its SI value overflows;
``range``     a mapped signal is outside its range (the DBC's ``[min|max]`` or the mapping's
              ``range``), by more than half its resolution (the DBC maximum itself, 32767 x 0.1
              = 3276.7000000000003 against 3276.7, is in range);
``qualifier`` an input's ``valid_when`` signal has a value not accepted;
``direction`` an input's ``direction`` signal has a value meaning neither forward nor backward.

A frame rejected for the first six reasons changes no input: the previous good values stay and
age out by their timeout.  ``qualifier`` and ``direction`` are per input: that input is stale
from the next publish on, the frame's other inputs are taken, and the frame counts once, under
the first such reason, not as accepted.  Every rejection is also counted by where it was found
(:attr:`DecoderStats.rejections_by_signal`: ``(reason, "MESSAGE.SIGNAL")``, or the message
alone for the reasons of the whole frame); :func:`format_rejections` writes them for logs and
summaries.
An accepted frame stamped earlier than the input's newest one sets the value but not its age
(out-of-order frames do not make an input stale).

**Late frames** (the live loop only): after :meth:`InputDecoder.reading` ``(now)``, a frame
stamped more than its message's timeout (the longest of its inputs') before ``now`` is counted
``late`` and not checked or decoded: it could not make any input fresh at a publish at ``now``
or later, so a loop that fell behind reads its backlog at the cost of the receive alone.  The
message's alive counter resynchronises on the next frame (the skipped ones are no counter
error).  Frame time (replay) never calls ``reading``: nothing is late there.

**Frames from the future** (the live loop only): a frame stamped more than its message's
timeout after ``now`` (a sender's or the receive path's clock ahead of the loop's) is decoded,
but its age is counted from ``now`` + timeout: otherwise its inputs would stay fresh for as long
as the clock is ahead, whether the sensor still sends or not.

:meth:`InputDecoder.feed_raw` is :meth:`feed` for a frame read from a raw SocketCAN socket
(estimator/service/socketcan.py), without a ``can.Message``: the same checks and counts.
:meth:`InputDecoder.publish` writes, before each estimator step, the latest accepted value of
every input (``SI = gain * DBC value + offset``) or NaN where it is older than its timeout or
was never received; the facade then holds the last good value and marks the dependent
estimates invalid (docs/architecture.md).
"""

from __future__ import annotations

import math

from estimator.canbus.decoder_stats import (  # noqa: F401 - imported from here by the service
    REASONS,
    DecoderStats,
    format_rejections,
)
from estimator.canbus.mapping import INPUT_BIT, INPUTS, InputMapping
from estimator.canbus.message_handler import MessageHandler
from estimator.canbus.protection import counter_ok
from estimator.canbus.rawdecode import extract

EXTENDED = 1 << 29
"""Added to an extended frame ID to key the handler table (IDs are at most 29 bits)."""
_EFF = 0x80000000
"""SocketCAN's CAN_EFF_FLAG in a raw can_id (extended frame format)."""
_RTR_OR_ERR = 0x40000000 | 0x20000000
"""SocketCAN's CAN_RTR_FLAG | CAN_ERR_FLAG (remote and error frames: never mapped)."""


class InputDecoder:
    """Decodes mapped frames into the facade's input arrays of vehicle ``vehicle_index``."""

    def __init__(self, mapping: InputMapping, inputs, vehicle_index: int = 0) -> None:
        self.mapping = mapping
        self.stats = DecoderStats()
        self.names = tuple(mapping.signals)
        self.stale: dict[str, bool] = dict.fromkeys(self.names, True)
        n = len(self.names)
        self._value = [math.nan] * n        # latest accepted SI value per mapped input
        self._time = [-math.inf] * n        # its frame timestamp, s
        self._timeout = [mapping.signals[k].timeout for k in self.names]
        self._bits = [1 << INPUT_BIT[k] for k in self.names]
        vi = vehicle_index
        self._targets = []                  # (array, index) per mapped input
        for k in self.names:
            kind = mapping.signals[k].kind
            arr = getattr(inputs, kind.attribute)
            self._targets.append((arr, vi if kind.wheel is None else (vi, kind.wheel)))
        self._zero = []                     # unmapped optional inputs: written 0 each publish
        for k, kind in INPUTS.items():
            if k not in mapping.signals:
                arr = getattr(inputs, kind.attribute)
                self._zero.append((arr, vi if kind.wheel is None else (vi, kind.wheel)))
        self._handlers: dict[int, MessageHandler] = {}
        slot = {k: i for i, k in enumerate(self.names)}
        for spec in mapping.messages.values():
            slots = [(slot[k], mapping.signals[k]) for k in spec.inputs]
            key = spec.frame_id + (EXTENDED if spec.extended else 0)
            self._handlers[key] = MessageHandler(spec, tuple(slots))
        # the same handlers keyed by the SocketCAN can_id word of their frames (feed_raw)
        self._raw_handlers = {(k - EXTENDED) | _EFF if k >= EXTENDED else k: h
                              for k, h in self._handlers.items()}
        self.stale_mask = sum(self._bits)
        self._read_at = -math.inf           # frames older than this less their timeout: late
        self._read_limit = math.inf         # ... and ahead of this plus their timeout: future
        self._where = ""                    # where the frame being checked was rejected

    def reading(self, now: float) -> None:
        """Frames fed from now on are read at ``now`` (s, frame clock): see *late frames*."""
        self._read_at = self._read_limit = now

    @property
    def can_filters(self) -> list[dict]:
        """One exact-match filter per mapped message, for ``bus.set_filters``."""
        return [{"can_id": s.frame_id, "can_mask": 0x1FFFFFFF if s.extended else 0x7FF,
                 "extended": s.extended} for s in self.mapping.messages.values()]

    def feed(self, msg) -> None:
        """Check and decode one frame; count it.  Never raises."""
        stats = self.stats
        stats.frames += 1
        try:
            if msg.is_error_frame or msg.is_remote_frame:
                stats.unmapped += 1
                return
            h = self._handlers.get(msg.arbitration_id + (EXTENDED if msg.is_extended_id else 0))
            if h is None:
                stats.unmapped += 1
                return
            reason = self._check(h, msg.data, msg.timestamp)
        except Exception:  # noqa: BLE001 - a malformed frame object must not reach the loop
            reason = "decode"
            self._where = h.where
        if reason is None:
            stats.accepted += 1
        else:
            self._count(reason)

    def feed_raw(self, can_id: int, data: bytes, timestamp: float) -> None:
        """:meth:`feed` for a frame read from a raw SocketCAN socket, without a message object.

        ``can_id`` is the kernel's word (identifier plus ``CAN_EFF_FLAG``, ``CAN_RTR_FLAG``,
        ``CAN_ERR_FLAG``), ``data`` the payload, ``timestamp`` s: the same checks, counters
        and values as :meth:`feed` of the :class:`can.Message` python-can makes of that frame
        (estimator/service/socketcan.py).  Never raises.
        """
        stats = self.stats
        stats.frames += 1
        h = self._raw_handlers.get(can_id)
        if h is None:
            # not the common word of a mapped frame: an error or remote frame, or identifier
            # bits above the frame format's (python-can masks them off)
            if can_id & _RTR_OR_ERR or (h := self._raw_handlers.get(
                    (can_id & 0x1FFFFFFF) | _EFF if can_id & _EFF else can_id & 0x7FF)) is None:
                stats.unmapped += 1
                return
        try:
            reason = self._check(h, data, timestamp)
        except Exception:  # noqa: BLE001 - as feed: nothing reaches the loop
            reason = "decode"
            self._where = h.where
        if reason is None:
            stats.accepted += 1
        else:
            self._count(reason)

    def _count(self, reason: str) -> None:
        stats = self.stats
        setattr(stats, reason, getattr(stats, reason) + 1)
        if reason != "late":
            by = stats.rejections_by_signal
            key = (reason, self._where)
            by[key] = by.get(key, 0) + 1

    def _check(self, h: MessageHandler, data, timestamp) -> str | None:
        self._where = h.where
        if self._read_at - timestamp > h.timeout:
            h.last_counter = None           # frames skipped: the counter resyncs on the next
            return "late"
        if len(data) != h.length:
            return "length"
        if h.protection is not None and not h.protection.ok(h.frame_id, data):
            return "checksum"
        t = float(timestamp)
        if not math.isfinite(t):
            return "decode"                 # an age from it would never run out
        t = min(t, self._read_limit + h.timeout)     # from the future: see the module doc
        raw = h.raw
        try:
            if h.fast is not None:          # plain integer signals: bit-identical to cantools
                extract(h.fast, data, raw)
            else:
                values = h.message.decode(bytes(data), decode_choices=False, scaling=True)
                for i, name in enumerate(h.names):
                    raw[i] = values[name]
        except Exception:  # noqa: BLE001 - cantools raises several kinds
            return "decode"
        i = 0
        if h.counter is not None:
            cur = int(raw[0])
            i = 1
            prev = h.last_counter
            if t - h.last_time > h.timeout:
                prev = None                 # after a gap longer than the timeout: resync
            h.last_time = t
            if not counter_ok(prev, cur, h.counter_bits, h.max_delta, h.counter_modulo):
                if cur != prev and cur < h.counter_modulo:
                    h.last_counter = cur    # a jump: the new value is the next reference
                return "counter"            # (a repeat or a value past the modulo keeps it)
            h.last_counter = cur
        si = h.si
        if h.per_input:
            return self._take_per_input(h, raw, i, t)
        for k, (_, where, a, b, gain, lo, hi, _) in enumerate(h.slots):
            bad = self._to_si(si, k, raw[i + k], a, b, gain, lo, hi, where)
            if bad is not None:
                return bad
        self._store(h, t, None)
        return None

    def _to_si(self, si, k: int, v: float, a: float, b: float, gain: float, lo: float,
               hi: float, where: str) -> str | None:
        """Slot ``k``'s SI value from the DBC value ``v`` into ``si[k]`` (the config's physical
        value p = a v + b, SI = gain p); the reason when it is not finite or p is out of
        [lo, hi] (already widened by half a resolution), else None."""
        p = a * v + b
        si[k] = x = gain * p                # inf when a huge float signal overflows
        if not (math.isfinite(v) and math.isfinite(x)):
            self._where = where
            return "nonfinite"
        if p < lo or p > hi:
            self._where = where
            return "range"
        return None

    def _store(self, h: MessageHandler, t: float, failed: list[str | None] | None) -> None:
        """Take the frame's SI values (stamped ``t``) into the inputs; an input whose
        qualifier or direction ``failed`` is stale from the next publish on instead."""
        value, time, si = self._value, self._time, h.si
        for k, slot in enumerate(h.slots):
            if failed is not None and failed[k] is not None:
                time[slot[0]] = -math.inf
                continue
            value[slot[0]] = si[k]
            if t > time[slot[0]]:           # a frame stamped earlier does not age it back
                time[slot[0]] = t

    def _take_per_input(self, h: MessageHandler, raw, i: int, t: float) -> str | None:
        """The slot loop of :meth:`_check` for a message with ``valid_when`` or ``direction``
        inputs: a failing qualifier or direction drops that input alone (see the module doc)."""
        si = h.si
        failed: list[str | None] = [None] * len(h.slots)
        first: tuple[str, str] | None = None
        for k, (_, where, a, b, gain, lo, hi, checks) in enumerate(h.slots):
            if checks is not None:
                qi, accepted, di, forward, backward = checks
                if qi >= 0 and raw[qi] not in accepted:
                    failed[k] = "qualifier"
                elif di >= 0 and raw[di] in backward:
                    gain = -gain
                elif di >= 0 and raw[di] not in forward:
                    failed[k] = "direction"
                if failed[k] is not None:
                    first = first or (failed[k], where)
                    continue
            bad = self._to_si(si, k, raw[i + k], a, b, gain, lo, hi, where)
            if bad is not None:
                return bad
        self._store(h, t, failed)
        if first is None:
            return None
        self._where = first[1]
        return first[0]

    def clock_restarted(self) -> None:
        """The frames' clock restarted (a new segment in frame time): every input's age and
        every alive counter reference is forgotten; the inputs are stale until fed again."""
        self._time[:] = [-math.inf] * len(self.names)
        for h in self._handlers.values():
            h.last_counter, h.last_time = None, -math.inf

    def publish(self, now: float) -> None:
        """Write every input for the step at ``now`` (s, the frames' timestamp clock)."""
        stale = self.stale
        mask = 0
        for i, name in enumerate(self.names):
            arr, idx = self._targets[i]
            if now - self._time[i] > self._timeout[i]:
                arr[idx] = math.nan
                stale[name] = True
                mask |= self._bits[i]
            else:
                arr[idx] = self._value[i]
                stale[name] = False
        for arr, idx in self._zero:
            arr[idx] = 0.0
        self.stale_mask = mask
