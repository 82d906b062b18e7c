"""The common candump line parsed by one kernel call over a block of lines (bulk replay).

:func:`parse_lines` reads every line of a block of a candump ``.log`` (bytes, lines given by
their start and end offsets, the ``\\n`` excluded) and classifies it:

``BLANK``   only spaces, tabs and carriage returns: no frame, not a bad line;
``FRAME``   ``(T) CHANNEL ID#DATA`` with an optional ``R``/``r``/``T``/``t``: a classic data
            frame of at most 8 bytes without the error flag, whose timestamp ``T`` is digits
            with at most one point, at most 22 after it, and a value below 2**53 read as an
            integer (then ``M / 10**k`` is exactly Python's ``float(T)``: both operands are
            exact doubles and IEEE division rounds correctly); its timestamp (s), identifier
            (masked to 29 bits), extended flag (more than 3 ID digits), length and payload are
            written to the outputs;
``PYTHON``  anything else (FD, remote and error frames, another timestamp, odd bytes, a line
            that does not parse): the caller reads it with the per-line reader of
            :mod:`estimator.service.replay`, which decides what it is.

Every line taken as ``FRAME`` is one the per-line reader takes on its own fast path, with the
same values (tests/test_replay_bulk.py compares them line by line).
"""

from __future__ import annotations

import numpy as np

from estimator.jit import kernel, scalar

BLANK, FRAME, PYTHON = 0, 1, 2
MAX_DATA = 8
"""Payload bytes a FRAME line holds at most (a longer one goes to Python)."""

POW10 = np.array([10.0 ** k for k in range(23)])
"""10**0 .. 10**22, each exact in a double."""
_MANTISSA_MAX = (1 << 53) - 1
_ERR_FLAG = 0x20000000


@scalar
def _space(b):
    return b == 32 or b == 9 or b == 13


@scalar
def _hex(b):
    """The value of an ASCII hex digit, or -1."""
    if 48 <= b <= 57:
        return b - 48
    if 65 <= b <= 70:
        return b - 55
    if 97 <= b <= 102:
        return b - 87
    return -1


@scalar
def _line(buf, i, end, row, t, can_id, extended, size, data, pow10):
    """Parse the line buf[i:end] into output row ``row``: its kind."""
    while i < end and _space(buf[i]):
        i += 1
    if i == end:
        return BLANK
    if buf[i] != 40:                            # '('
        return PYTHON
    i += 1
    mantissa, digits, after, point = 0, 0, 0, False
    while i < end and buf[i] != 41:             # ')'
        b = buf[i]
        if b == 46 and not point:               # '.'
            point = True
        elif 48 <= b <= 57:
            d = b - 48
            if mantissa > (_MANTISSA_MAX - d) // 10:
                return PYTHON
            mantissa = mantissa * 10 + d
            digits += 1
            if point:
                after += 1
        else:
            return PYTHON
        i += 1
    if i == end or digits == 0 or after > 22:
        return PYTHON
    i += 1
    if i == end or not _space(buf[i]):
        return PYTHON
    while i < end and _space(buf[i]):
        i += 1
    first = i                                   # the channel: any printable token
    while i < end and 33 <= buf[i] <= 126:
        i += 1
    if i == first or i == end or not _space(buf[i]):
        return PYTHON
    while i < end and _space(buf[i]):
        i += 1
    ident, n_id = 0, 0
    while i < end and _hex(buf[i]) >= 0:
        ident = ident * 16 + _hex(buf[i])
        n_id += 1
        i += 1
    if n_id == 0 or n_id > 8 or i == end or buf[i] != 35 or ident & _ERR_FLAG:  # '#'
        return PYTHON
    i += 1
    n = 0
    while i + 1 < end and _hex(buf[i]) >= 0 and _hex(buf[i + 1]) >= 0:
        if n == MAX_DATA:
            return PYTHON
        data[row, n] = _hex(buf[i]) * 16 + _hex(buf[i + 1])
        n += 1
        i += 2
    if i < end and not _space(buf[i]):
        return PYTHON                           # an odd digit, '#', 'R' or anything else
    while i < end and _space(buf[i]):
        i += 1
    if i < end:                                 # the direction: one of R r T t alone
        b = buf[i]
        if not (b == 82 or b == 114 or b == 84 or b == 116):
            return PYTHON
        i += 1
        if i < end and not _space(buf[i]):
            return PYTHON
        while i < end and _space(buf[i]):
            i += 1
        if i < end:
            return PYTHON
    t[row] = np.float64(mantissa) / pow10[after] if after else np.float64(mantissa)
    can_id[row] = ident & 0x1FFFFFFF
    extended[row] = n_id > 3
    size[row] = n
    for k in range(n, MAX_DATA):
        data[row, k] = 0
    return FRAME


@kernel
def parse_lines(buf, starts, ends, kind, t, can_id, extended, size, data, pow10):
    """Classify and parse each line ``buf[starts[j]:ends[j]]`` (module docstring): ``kind``,
    and for FRAME lines ``t`` (s), ``can_id``, ``extended``, ``size`` and ``data`` (rows of
    MAX_DATA bytes, zero after the payload); ``pow10`` is :data:`POW10`."""
    for j in range(starts.shape[0]):
        kind[j] = _line(buf, starts[j], ends[j], j, t, can_id, extended, size, data, pow10)


__all__ = ["BLANK", "FRAME", "MAX_DATA", "POW10", "PYTHON", "parse_lines"]
