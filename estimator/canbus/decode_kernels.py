"""The compiled input decoder: one kernel call checks and decodes a frame, one publishes.

:func:`check_frame` runs the checks of estimator/canbus/decoder.py (its module docstring says
what each reason means) in their order on the payload in ``state.payload``: late, length,
checksum, decode (timestamp), counter, then per input slot qualifier / direction, nonfinite and
range, and stores the accepted SI values and their times.  It returns a reason code
(:data:`REASON_CODES`; 0 accepted) and writes where a rejection was found to the state's
``where`` (a slot of ``plan.slots``, -1 for the whole message).  Each kernel takes a handful
of arrays (the state is one record): a call costs the unboxing of each array it takes.

What Python did first is passed in: ``checksum_state`` 0 (check it here), 1 (passed or none), 2
(failed); ``values_state`` 0 (extract the fields here), 1 (``state.values`` holds the DBC
values, from cantools), 2 (they could not be decoded).  :func:`publish` writes every mapped
input of one vehicle (NaN where older than its timeout) and 0 into the unmapped optional ones,
and returns the stale mask.  The arrays are :mod:`estimator.canbus.decode_plan`'s.
"""

from __future__ import annotations

import math

import numpy as np

from estimator.canbus.payload_kernels import checksum_ok, get_bits
from estimator.jit import kernel, scalar

REASON_CODES = (None, "late", "length", "checksum", "decode", "counter", "nonfinite", "range",
                "qualifier", "direction")
"""Reason code -> reason name (None: accepted)."""
LATE, LENGTH, CHECKSUM, DECODE, COUNTER, NONFINITE, RANGE, QUALIFIER, DIRECTION = range(1, 10)


@scalar
def _field_value(f, data, size):
    """The DBC value of field ``f`` (raw * scale + offset, as cantools computes it)."""
    raw = get_bits(data, size, f.big, f.shift, f.length)
    neg = (raw & f.sign) != np.uint64(0)
    if f.kind == 1:                             # integer scale and offset: exact in int64
        i = np.int64(raw | f.extend) if neg else np.int64(raw)
        return np.float64(i * f.iscale + f.ioffset)
    r = np.float64(np.int64(raw | f.extend)) if neg else np.float64(raw)
    if f.kind == 0:                             # identity
        return r
    return r * f.fscale + f.foffset


@kernel
def decode_fields(fields, first, count, data, size, out):
    """``out[k]`` = the DBC value of ``fields[first + k]`` in ``data``, k < ``count``."""
    for k in range(count):
        out[k] = _field_value(fields[first + k], data, size)


@scalar
def _member(x, choices, first, count):
    for k in range(first, first + count):
        if choices[k] == x:
            return True
    return False


@scalar
def _counter(m, state, h, t):
    """The alive counter check (estimator.canbus.protection.counter_ok): COUNTER or 0."""
    cur = np.int64(state.values[0])
    prev = state.last_counter[h]
    if t - state.last_time[h] > m.timeout:
        prev = -1                               # after a gap longer than the timeout: resync
    state.last_time[h] = t
    ok = cur < m.counter_modulo
    if ok and prev >= 0:
        delta = (cur - prev) % m.counter_modulo
        ok = 1 <= delta <= m.max_delta
    if not ok:
        if cur != prev and cur < m.counter_modulo:
            state.last_counter[h] = cur         # a jump: the new value is the next reference
        return COUNTER
    state.last_counter[h] = cur
    return 0


@scalar
def _slots(m, slots, choices, state, t):
    """Convert and check every slot of message ``m``, then store them: the reason or 0."""
    values, si, failed = state.values, state.si, state.failed
    first, first_where = 0, -1
    for k in range(m.n_slots):
        s = slots[m.slot0 + k]
        failed[k] = 0
        gain = s.gain
        if s.qi >= 0 and not _member(values[s.qi], choices, s.q0, s.qn):
            failed[k] = QUALIFIER
        elif s.di >= 0 and _member(values[s.di], choices, s.b0, s.bn):
            gain = -gain
        elif s.di >= 0 and not _member(values[s.di], choices, s.f0, s.fn):
            failed[k] = DIRECTION
        if failed[k] != 0:
            if first == 0:
                first, first_where = failed[k], m.slot0 + k
            continue
        v = values[s.value]
        p = s.a * v + s.b
        x = gain * p
        si[k] = x
        if not (math.isfinite(v) and math.isfinite(x)):
            state.where = m.slot0 + k
            return NONFINITE
        if p < s.lo or p > s.hi:
            state.where = m.slot0 + k
            return RANGE
    for k in range(m.n_slots):
        i = slots[m.slot0 + k].input
        if failed[k] != 0:
            state.time[i] = -np.inf
            continue
        state.value[i] = si[k]
        if t > state.time[i]:                   # a frame stamped earlier does not age it back
            state.time[i] = t
    state.where = first_where
    return first


@kernel
def check_frame(msgs, fields, slots, choices, checksums, states, h, size, t, checksum_state,
                values_state):
    """Check and decode the frame of message ``h`` in the state's payload (module docstring);
    the arrays are a DecodePlan's (``checksums``: its ``checksums.rows``), ``states`` the
    decoder's (1,) state record."""
    m = msgs[h]
    state = states[0]
    state.where = -1
    if state.clock[0] - t > m.timeout:
        state.last_counter[h] = -1              # frames skipped: the counter resyncs
        return LATE
    if size != m.length:
        return LENGTH
    if checksum_state == 2 or (checksum_state == 0
                               and not checksum_ok(checksums[h], state.payload, size)):
        return CHECKSUM
    if not math.isfinite(t) or values_state == 2:
        return DECODE
    t = min(t, state.clock[1] + m.timeout)      # from the future: see decoder.py
    if values_state == 0:
        decode_fields(fields, m.field0, m.n_values, state.payload, size, state.values)
    if m.has_counter:
        bad = _counter(m, state, h, t)
        if bad != 0:
            return bad
    return _slots(m, slots, choices, state, t)


@kernel
def publish(targets, zeros, states, rows, now):
    """Write every input into ``rows`` (the facade's input block) for the step at ``now``:
    ``targets`` and ``zeros`` are a DecodePlan's; the stale mask."""
    state = states[0]
    mask = 0
    for i in range(targets.shape[0]):
        g = targets[i]
        if now - state.time[i] > g.timeout:
            rows[g.row, g.col] = np.nan
            mask |= g.bit
        else:
            rows[g.row, g.col] = state.value[i]
    for k in range(zeros.shape[0]):
        rows[zeros[k, 0], zeros[k, 1]] = 0.0
    return mask
