"""CAN edge in: frames of the mapped messages -> SI values in the estimator's input arrays.

:meth:`InputDecoder.feed` takes one frame (any frame: unmapped IDs are counted and ignored) and
never raises.  A frame of a mapped message is checked in this order and rejected, counted by
reason, on the first failure:

``length``    payload length differs from the DBC message length (classic and FD alike);
``checksum``  the checksum field differs from the configured algorithm's value
              (:class:`estimator.canbus.protection.Protection`);
``decode``    cantools could not decode it, its timestamp is not finite, or anything else
              went wrong with the frame object (messages of plain integer signals are
              decoded by the compiled kernel, to cantools' values bit for bit:
              estimator/canbus/decode_kernels.py; a float or multiplexed one by cantools);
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

import numpy as np

from estimator.canbus.decode_kernels import REASON_CODES, check_frame, publish
from estimator.canbus.decode_plan import MAX_PAYLOAD, decode_plan, decode_state
from estimator.canbus.decoder_stats import (  # noqa: F401 - imported from here by the service
    REASONS,
    DecoderStats,
    format_rejections,
)
from estimator.canbus.mapping import INPUT_BIT, INPUTS, InputMapping
from estimator.canbus.message_handler import MessageHandler
from estimator.canbus.rawdecode import extract
from estimator.jit import bind_leading

EXTENDED = 1 << 29
"""Added to an extended frame ID to key the handler table (IDs are at most 29 bits)."""
_EFF = 0x80000000
"""SocketCAN's CAN_EFF_FLAG in a raw can_id (extended frame format)."""
_RTR_OR_ERR = 0x40000000 | 0x20000000
"""SocketCAN's CAN_RTR_FLAG | CAN_ERR_FLAG (remote and error frames: never mapped)."""


class InputDecoder:
    """Decodes mapped frames into the facade's input arrays of vehicle ``vehicle_index``.

    The checks, conversions and stores run in one compiled kernel call per frame
    (:mod:`estimator.canbus.decode_kernels`); Python finds the message, copies the payload,
    decodes it with cantools when its fields are not compiled, checks a third-party checksum,
    and counts.  ``inputs`` is the facade's input :class:`~estimator.facade.Buffer`."""

    def __init__(self, mapping: InputMapping, inputs, vehicle_index: int = 0) -> None:
        self.mapping = mapping
        self.stats = DecoderStats()
        self.names = tuple(mapping.signals)
        self.stale: dict[str, bool] = dict.fromkeys(self.names, True)
        self._bits = [1 << INPUT_BIT[k] for k in self.names]
        vi = vehicle_index
        def row(kind) -> int:
            return int(inputs.starts[inputs.names.index(kind.attribute)]) + (kind.wheel or 0)
        # (row, col, stale bit, timeout) per mapped input; unmapped optional inputs: written 0
        targets = [(row(mapping.signals[k].kind), vi, 1 << INPUT_BIT[k],
                    mapping.signals[k].timeout) for k in self.names]
        zeros = [(row(kind), vi) for k, kind in INPUTS.items() if k not in mapping.signals]
        self._handlers: dict[int, MessageHandler] = {}
        slot = {k: i for i, k in enumerate(self.names)}
        for spec in mapping.messages.values():
            slots = [(slot[k], mapping.signals[k]) for k in spec.inputs]
            key = spec.frame_id + (EXTENDED if spec.extended else 0)
            self._handlers[key] = MessageHandler(spec, tuple(slots))
        # the same handlers keyed by the SocketCAN can_id word of their frames (feed_raw)
        self._raw_handlers = {(k - EXTENDED) | _EFF if k >= EXTENDED else k: h
                              for k, h in self._handlers.items()}
        handlers = list(self._handlers.values())
        self._plan = decode_plan(handlers, targets, zeros)
        self._state = decode_state(self._plan)
        self._slot_where = tuple(w for h in handlers for _, w, *_ in h.slots)
        self._rows = inputs.rows
        state, plan = self._state, self._plan
        self._payload = memoryview(state["payload"][0])
        self._values = state["values"][0]
        i64, f64 = np.int64(0), np.float64(0.0)      # the types of the per-frame arguments
        self._kernel = bind_leading(check_frame, (plan.msgs, plan.fields, plan.slots,
                                                  plan.choices, plan.checksums.rows, state),
                                    (i64, i64, f64, i64, i64))
        self._publish = bind_leading(publish, (plan.targets, plan.zeros, state, inputs.rows),
                                     (f64,))
        self.stale_mask = sum(self._bits)
        self._where = ""                    # where the frame being checked was rejected

    @property
    def _value(self) -> list[float]:
        """The latest accepted SI value of every mapped input (NaN: none yet)."""
        return self._state["value"][0].tolist()

    @property
    def _time(self) -> list[float]:
        """Their frame times, s (-inf: none yet)."""
        return self._state["time"][0].tolist()

    def reading(self, now: float) -> None:
        """Frames fed from now on are read at ``now`` (s, frame clock): see *late frames*."""
        self._state["clock"] = now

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
            h = None if msg.is_error_frame or msg.is_remote_frame else self._handlers.get(
                msg.arbitration_id + (EXTENDED if msg.is_extended_id else 0))
            if h is not None:
                data, timestamp = msg.data, msg.timestamp
        except Exception:  # noqa: BLE001 - not a frame object: nothing to look a handler up by
            self._where = "frame"
            self._count("decode")
            return
        if h is None:
            stats.unmapped += 1
            return
        self._checked(h, data, timestamp)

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
        self._checked(h, data, timestamp)

    def _checked(self, h: MessageHandler, data, timestamp) -> None:
        """Check one frame's payload and time for handler ``h``; count the outcome (whatever
        raises counts as ``decode`` of the message)."""
        self._where = h.where
        try:
            reason = self._check(h, data, timestamp)
        except Exception:  # noqa: BLE001 - a malformed frame must not reach the loop
            reason = "decode"
        if reason is None:
            self.stats.accepted += 1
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
        """Copy the payload, do what the kernel cannot, run it: the reason or None."""
        self._where = h.where
        size = len(data)
        copied = True
        if size <= MAX_PAYLOAD:
            try:
                self._payload[:size] = data
            except (TypeError, ValueError):     # not bytes-like: a list of ints, or junk
                try:
                    self._payload[:size] = bytes(data)
                except (TypeError, ValueError):
                    copied = False
        checksum, values = self.python_checks(h, data, size, copied, self._values)
        reason = REASON_CODES[self._kernel(h.index, size, float(timestamp), checksum, values)]
        if reason is not None:
            where = int(self._state["where"][0])
            self._where = h.where if where < 0 else self._slot_where[where]
        return reason

    @staticmethod
    def python_checks(h: MessageHandler, data, size: int, copied: bool,
                      out: np.ndarray) -> tuple[int, int]:
        """What Python does before the kernel for a frame of ``h`` (payload ``data`` of
        ``size`` bytes; ``copied`` False when it was not bytes-like): the kernel's
        ``checksum_state`` and ``values_state`` (decode_kernels); the DBC values go to ``out``
        when the kernel does not extract them (values_state 1)."""
        values = (0 if h.compiled and h.fast is not None else 1) if copied else 2
        checksum = 1 if h.protection is None else 0
        if size == h.length and values != 2 and (values == 1 or h.python_checksum):
            try:
                if values == 1:
                    InputDecoder._python_values(h, data, out)
                if checksum == 0 and h.python_checksum:
                    checksum = 1 if h.protection.ok(h.frame_id, data) else 2
            except Exception:  # noqa: BLE001 - cantools and third-party checks raise anything
                values, checksum = 2, 1
        return checksum, values

    @staticmethod
    def _python_values(h: MessageHandler, data, out: np.ndarray) -> None:
        """The DBC values of a message whose fields the kernel does not extract, into
        ``out``."""
        raw = h.raw
        if h.fast is not None:
            extract(h.fast, data, raw)
            out[:len(raw)] = raw
            return
        values = h.message.decode(bytes(data), decode_choices=False, scaling=True)
        for i, name in enumerate(h.names):
            out[i] = values[name]

    def clock_restarted(self) -> None:
        """The frames' clock restarted (a new segment in frame time): every input's age and
        every alive counter reference is forgotten; the inputs are stale until fed again."""
        state = self._state
        state["time"] = -math.inf
        state["last_counter"] = -1
        state["last_time"] = -math.inf

    def publish(self, now: float) -> None:
        """Write every input for the step at ``now`` (s, the frames' timestamp clock)."""
        self.published(self._publish(now))

    def published(self, mask: int) -> None:
        """The inputs were written with stale mask ``mask`` (publish, or the bulk replay's
        kernel): the stale flags follow it."""
        if mask != self.stale_mask:
            stale = self.stale
            for name, bit in zip(self.names, self._bits, strict=True):
                stale[name] = bool(mask & bit)
            self.stale_mask = mask
