"""The input decoder's per-message work, prepared at start-up from a
:class:`~estimator.canbus.message_checks.MessageSpec`: its checks, the DBC values it needs (the
counter, one per input slot, then the direction and qualifier signals) and each slot's
conversion and widened range (:class:`MessageHandler`)."""

from __future__ import annotations

import math

from estimator.canbus.rawdecode import plan


class MessageHandler:
    """Precomputed per-ID work: the DBC message, its checks and the input slots it fills."""

    __slots__ = ("message", "length", "frame_id", "protection", "counter", "counter_bits",
                 "counter_modulo", "max_delta", "timeout", "slots", "names", "raw", "fast",
                 "where", "index", "compiled", "python_checksum")

    def __init__(self, spec, slots) -> None:
        self.message = spec.dbc
        self.length = spec.length
        self.frame_id = spec.frame_id
        self.protection = spec.protection
        self.counter = spec.counter
        self.counter_bits = spec.counter_bits
        self.counter_modulo = spec.counter_modulo or (1 << spec.counter_bits)
        self.max_delta = spec.max_delta
        self.timeout = spec.timeout
        self.where = spec.name              # where a rejection of the whole frame is counted
        # the DBC values it needs: the counter (if checked) first, then one per slot, then
        # the direction and qualifier signals of the slots
        names = ((spec.counter,) if spec.counter is not None else ()) + tuple(
            s.signal for _, s in slots)
        extra = [n for _, s in slots for n in (s.direction[0] if s.direction else None,
                                               s.valid_when[0] if s.valid_when else None)
                 if n is not None]
        names += tuple(dict.fromkeys(n for n in extra if n not in names))
        # (input slot index, "MESSAGE.SIGNAL", InputSignal, lo, hi)
        self.slots = tuple((k, f"{spec.name}.{s.signal}", s, *_limits(s)) for k, s in slots)
        self.names = names
        self.raw = [0] * len(self.names)     # their DBC values in the frame being checked
        self.fast = plan(spec.dbc, self.names)  # None: decode with cantools
        self.index = 0                      # row in the decode plan
        self.compiled = False               # the plan extracts its fields (decode_plan)
        self.python_checksum = False        # its checksum is checked in Python


def _limits(s) -> tuple[float, float]:
    """The range of p checked per frame: the input's range widened by half a resolution."""
    tol = 0.5 * s.resolution
    lo = -math.inf if s.minimum is None else s.minimum - tol
    hi = math.inf if s.maximum is None else s.maximum + tol
    return lo, hi
