"""The arrays of the compiled input decoder (:mod:`estimator.canbus.decode_kernels`), built
once from the mapping's message handlers and the facade's input block.

A message's fields are compiled when every DBC value it needs has a plan of
:mod:`estimator.canbus.rawdecode` (plain integer signals, checked against cantools at start-up)
whose arithmetic is exact here: an integer conversion whose values fit in int64, an identity, or
a float scale.  A message with a float or multiplexed signal (or an odd layout) keeps
``compiled`` False: Python decodes it with cantools into ``state.values`` and the kernel does the
rest.  A checksum the plan cannot hold (a third-party algorithm) is checked in Python likewise
(:class:`~estimator.canbus.checksum_plan.ChecksumPlan`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from estimator.canbus.checksum_plan import ChecksumPlan, checksum_plan
from estimator.canbus.payload_kernels import kernel_array

MSG = np.dtype([("length", np.int64), ("timeout", np.float64), ("has_counter", np.bool_),
                ("counter_modulo", np.int64), ("max_delta", np.int64), ("n_values", np.int64),
                ("field0", np.int64), ("slot0", np.int64), ("n_slots", np.int64)])
FIELD = np.dtype([("big", np.bool_), ("shift", np.int64), ("length", np.int64),
                  ("sign", np.uint64), ("extend", np.uint64), ("kind", np.int64),
                  ("iscale", np.int64), ("ioffset", np.int64), ("fscale", np.float64),
                  ("foffset", np.float64)])
"""kind 0: identity, 1: integer scale and offset (int64), 2: float arithmetic; ``extend``: the
bits above the field, set to sign-extend a negative value."""
SLOT = np.dtype([("input", np.int64), ("value", np.int64), ("a", np.float64),
                 ("b", np.float64), ("gain", np.float64), ("lo", np.float64),
                 ("hi", np.float64), ("qi", np.int64), ("q0", np.int64), ("qn", np.int64),
                 ("di", np.int64), ("f0", np.int64), ("fn", np.int64), ("b0", np.int64),
                 ("bn", np.int64)])
"""One input of a message: its DBC value index, p = a v + b, SI = gain p, range [lo, hi];
qualifier value index qi and accepted values choices[q0:q0+qn]; direction index di, forward
f0/fn, backward b0/bn (-1: none)."""
TARGET = np.dtype([("row", np.int64), ("col", np.int64), ("bit", np.int64),
                   ("timeout", np.float64)])
MAX_PAYLOAD = 64


class DecodePlan(NamedTuple):
    msgs: np.ndarray            # (m,) MSG, in handler order
    fields: np.ndarray          # FIELD, each message's n_values from field0
    slots: np.ndarray           # SLOT, each message's n_slots from slot0
    choices: np.ndarray         # float64, the qualifier / direction value sets
    targets: np.ndarray         # (inputs,) TARGET: where each mapped input is published
    zeros: np.ndarray           # (k, 2) int64: row, col of the unmapped optional inputs
    checksums: ChecksumPlan     # kernels take checksums.rows


def state_dtype(m: int, inputs: int, values: int, slots: int) -> np.dtype:
    """The decoder's state as one record (one array to pass per kernel call): the frame being
    checked (payload, its DBC values, SI values and per-slot qualifier / direction failures),
    per message the last counter (-1: none, resync) and its time, per input the latest
    accepted SI value and its frame time, the clock (frames older than clock[0] - timeout are
    late, ahead of clock[1] + timeout from the future) and where the last rejection was."""
    return np.dtype([("payload", np.uint8, (MAX_PAYLOAD,)), ("values", np.float64, (values,)),
                     ("si", np.float64, (slots,)), ("failed", np.int64, (slots,)),
                     ("last_counter", np.int64, (m,)), ("last_time", np.float64, (m,)),
                     ("value", np.float64, (inputs,)), ("time", np.float64, (inputs,)),
                     ("clock", np.float64, (2,)), ("where", np.int64)])


def _field(f) -> tuple | None:
    """A rawdecode field as a FIELD row, or None when its arithmetic is not exact here."""
    big, shift, mask, sign, full, scale, offset = f
    length = mask.bit_length()
    extend = ((1 << 64) - 1) & ~mask if sign else 0
    top = full if not sign else full >> 1
    if type(scale) is int and type(offset) is int:
        if scale == 1 and offset == 0 and (sign or length <= 64):
            return (big, shift, length, sign, extend, 0, 1, 0, 1.0, 0.0)
        if length <= 62 and top * abs(scale) + abs(offset) < 1 << 53:
            return (big, shift, length, sign, extend, 1, scale, offset, 1.0, 0.0)
        return None
    if type(scale) is int and top * abs(scale) >= 1 << 53:
        return None                             # raw * int scale would be exact in Python
    return (big, shift, length, sign, extend, 2, 0, 0, float(scale), float(offset))


def field_rows(fast) -> np.ndarray | None:
    """The FIELD rows of a rawdecode plan, or None when one is not exact here."""
    rows = [_field(f) for f in fast[2]]
    return None if any(r is None for r in rows) else kernel_array(np.array(rows, FIELD))


def _choices(out: list, values) -> tuple[int, int]:
    first = len(out)
    out.extend(sorted(values))
    return first, len(values)


def _slot_row(k: int, value: int, s, index: dict, choices: list, limits) -> tuple:
    qi = di = -1
    q = f = b = (0, 0)
    if s.valid_when is not None:
        qi, q = index[s.valid_when[0]], _choices(choices, s.valid_when[1])
    if s.direction is not None:
        di = index[s.direction[0]]
        f, b = _choices(choices, s.direction[1]), _choices(choices, s.direction[2])
    return (k, value, s.a, s.b, s.gain, *limits, qi, *q, di, *f, *b)


def decode_plan(handlers, targets, zeros) -> DecodePlan:
    """The plan of ``handlers`` (MessageHandler, in order), ``targets`` (row, col, bit,
    timeout) per mapped input, ``zeros`` (row, col) pairs.  Sets each handler's ``index``,
    ``compiled`` (its fields are in the plan) and ``python_checksum``."""
    msgs, fields, slots, choices = [], [], [], []
    for i, h in enumerate(handlers):
        h.index = i
        rows = None if h.fast is None else field_rows(h.fast)
        h.compiled = rows is not None
        index = {n: i for i, n in enumerate(h.names)}
        msgs.append((h.length, h.timeout, h.counter is not None, h.counter_modulo,
                     h.max_delta, len(h.names), len(fields), len(slots), len(h.slots)))
        if h.compiled:
            fields.extend(np.asarray(rows).tolist())
        else:
            fields.extend([(False, 0, 1, 0, 0, 0, 1, 0, 1.0, 0.0)] * len(h.names))
        base = 1 if h.counter is not None else 0
        for k, (slot, _where, s, lo, hi) in enumerate(h.slots):
            slots.append(_slot_row(slot, base + k, s, index, choices, (lo, hi)))
    sums = checksum_plan([h.protection for h in handlers], [h.frame_id for h in handlers])
    for h in handlers:
        h.python_checksum = bool(sums.python[h.index])
    return DecodePlan(
        kernel_array(np.array(msgs, MSG)), kernel_array(np.array(fields, FIELD)),
        kernel_array(np.array(slots, SLOT)), np.array(choices + [math.nan], np.float64),
        kernel_array(np.array(targets, TARGET)),
        np.array(zeros, np.int64).reshape(-1, 2), sums)


def decode_state(plan: DecodePlan) -> np.ndarray:
    """A fresh (1,) state record for ``plan``: nothing received yet."""
    m, n = len(plan.msgs), len(plan.targets)
    width = max([int(x) for x in plan.msgs["n_values"]] + [1])
    slots = max([int(x) for x in plan.msgs["n_slots"]] + [1])
    state = np.zeros(1, state_dtype(m, n, width, slots))
    state["last_counter"] = -1
    state["last_time"] = state["time"] = -np.inf
    state["value"] = np.nan
    state["clock"] = (-np.inf, np.inf)
    return kernel_array(state)
