"""The compiled output encoder: one kernel call turns a vehicle's estimates and the service
status into every output frame, packed, counted and checksummed, in the wire buffer.

:func:`encode` applies the value rules of estimator/canbus/encoder.py (its module docstring) to
raw values ``state.vals`` (one per signal of the output messages): estimates rounded to their
resolution (half to even, as Python's ``round``) and clipped to their raw range, the invalid
pattern for a non-finite one, the ``Valid_*`` / ``Saturated_*`` bits, status counters modulo
their range, the cycle time clipped, the stale bits, the self-calibration's values (the same
rules, without a Saturated_ bit: the schema bounds them inside the DBC range) and validity
bits; then per frame due at this cycle (``state.cycle`` a multiple of its ``every``) the alive
counter, the fields packed into the frame's data bytes of ``state.wire`` (little or big endian,
signed as two's complement) and its checksum.  The arrays are
:mod:`estimator.canbus.encode_plan`'s; a frame whose ``compiled`` is False is packed (and
checksummed) by Python with cantools after.
"""

from __future__ import annotations

import math

import numpy as np

from estimator.canbus.payload_kernels import checksum_apply, put_bits
from estimator.jit import kernel, scalar

HEADER = 8
"""Bytes of ``struct can_frame`` / ``canfd_frame`` before the data."""
STATUS_ORDER = ("cycle_time_s", "overruns", "late_cycles", "rejected_frames", "send_errors",
                "stale_inputs")
"""ServiceStatus attributes in the order of the state's ``status``."""
_STALE = STATUS_ORDER.index("stale_inputs")


@scalar
def _raw(e, v):
    """The raw value of ``v`` for signal row ``e`` (ESTIMATE) and 0, 1 clipped, 2 not finite."""
    x = (v - e.offset) / e.scale                # raw units; inf for a huge finite v
    if not math.isfinite(v):
        return e.invalid, 2
    if e.lo - 0.5 <= x <= e.hi + 0.5:
        return min(max(np.int64(np.rint(x)), e.lo), e.hi), 0
    return (e.lo if x < e.lo else e.hi), 1


@scalar
def _estimates(estimates, state, out, col):
    vals, bad, sat = state.vals, state.bad, state.sat
    bad[:] = 0
    sat[:] = 0
    for k in range(estimates.shape[0]):
        e = estimates[k]
        r, how = _raw(e, out[e.row, col])
        if how == 1:
            sat[e.group] = 1
            state.clipped += 1
        elif how == 2:
            bad[e.group] = 1
            state.nonfinite += 1
        vals[e.slot] = r


@scalar
def _calibration(calibration, calibration_flags, state, values, valid, col):
    vals = state.vals
    for k in range(calibration.shape[0]):
        e = calibration[k]
        r, how = _raw(e, values[e.row, col])
        if how == 1:
            state.clipped += 1
        elif how == 2:
            state.nonfinite += 1
        vals[e.slot] = r
    for k in range(calibration_flags.shape[0]):
        vals[calibration_flags[k, 0]] = 1 if valid[calibration_flags[k, 1], col] > 0.5 else 0


@scalar
def _status(flags, status, stale, state, valid, col):
    vals = state.vals
    for k in range(flags.shape[0]):
        f = flags[k]
        if f.valid_slot >= 0:
            vals[f.valid_slot] = 1 if valid[f.row, col] and state.bad[f.group] == 0 else 0
        if f.saturated_slot >= 0:
            vals[f.saturated_slot] = 1 if state.sat[f.group] != 0 else 0
    for k in range(status.shape[0]):
        s = status[k]
        v = state.status[s.index]
        if s.clip:
            x = (v - s.offset) / s.scale
            vals[s.slot] = min(max(np.int64(np.rint(x)), 0), s.hi) if math.isfinite(x) else s.hi
        else:
            vals[s.slot] = np.int64(v) % (s.hi + 1) if math.isfinite(v) else s.hi
    mask = np.int64(state.status[_STALE])
    for k in range(stale.shape[0]):
        vals[stale[k, 0]] = 1 if mask & stale[k, 1] else 0


@kernel
def pack_fields(fields, first, count, vals, data, size):
    """Zero ``data`` and pack ``vals[fields[k].slot]`` into each field ``k`` of
    ``first .. first + count - 1`` (two's complement, modulo 2**length)."""
    data[:size] = 0
    for k in range(first, first + count):
        g = fields[k]
        put_bits(data, size, g.big, g.shift, g.length, np.uint64(vals[g.slot]))


@kernel
def encode(estimates, flags, status, stale, calibration, calibration_flags, frames, fields,
           checksums, states, out, valid, cal_values, cal_valid, col):
    """Every output frame of vehicle ``col`` due at this cycle into the state's wire buffer
    (module docstring); the arrays are an EncodePlan's (``checksums``: its ``checksums.rows``),
    ``states`` the encoder's (1,) state record, ``out`` / ``valid`` the facade's output and
    validity rows, ``cal_values`` / ``cal_valid`` the self-calibration's value and validity
    rows (estimator.observers.calibration)."""
    state = states[0]
    _estimates(estimates, state, out, col)
    _status(flags, status, stale, state, valid, col)
    _calibration(calibration, calibration_flags, state, cal_values, cal_valid, col)
    vals, wire = state.vals, state.wire
    cycle = state.cycle
    state.cycle += 1
    for i in range(frames.shape[0]):
        f = frames[i]
        if cycle % f.every != 0:
            continue
        vals[f.counter_slot] = state.alive[i]
        state.alive[i] = (state.alive[i] + 1) % f.counter_mod
        if not f.compiled:
            continue
        data = wire[f.offset + HEADER:f.offset + HEADER + f.length]
        pack_fields(fields, f.field0, f.n_fields, vals, data, f.length)
        if f.checksum:
            checksum_apply(checksums[i], data, f.length)
