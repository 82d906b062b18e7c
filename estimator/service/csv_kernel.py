"""The estimates table's rows as CSV bytes, one kernel call per chunk: each float as Python's
``repr`` writes it, without a Python float per value.

``repr(x)`` is the shortest decimal that reads back as ``x`` (the nearest of them, ties to
even), in fixed notation for decimal exponents -4 <= e < 16 (``.0`` after an integer) and
``d.ddde+XX`` outside; ``inf``, ``-inf``, ``nan``.  Its digits here come from Ryu (Ulf Adams,
"Ryu: fast float-to-string conversion", PLDI 2018), which finds that same shortest nearest
decimal with 64-bit integer arithmetic and two tables of 128-bit powers of 5
(:data:`POW5_SPLIT`, :data:`POW5_INV_SPLIT`, computed exactly at import with Python's
integers).  numba has no 128-bit integer, so the products are made of 32-bit halves.
tests/test_csv_kernel.py compares it with ``repr`` on random bit patterns, subnormals, powers
of two and ten, integers and halfway cases.

:func:`csv_rows` writes the rows of :class:`~estimator.service.replay_output.CsvSink`:
``t``, the mode's lead (``"fused,"`` or nothing), the estimates, the flags as ``1``/``0``,
``\\r\\n``; cycle by cycle, one row per mode.
"""

from __future__ import annotations

import numpy as np

from estimator.jit import kernel, scalar

_U = np.uint64
_M32 = _U(0xFFFFFFFF)
_ONE, _TWO, _FOUR, _FIVE, _TEN, _HUNDRED = _U(1), _U(2), _U(4), _U(5), _U(10), _U(100)
_INV5 = _U(14757395258967641293)          # 5 * _INV5 = 1 mod 2**64
_DIV5 = _U(3689348814741910323)           # 2**64 / 5
_MANTISSA_BITS = 52
_BIAS = 1023
_POW5_BITS = 125                          # bits of each table entry


def _tables() -> tuple[np.ndarray, np.ndarray]:
    """Ryu's DOUBLE_POW5_SPLIT (5**i in its top 125 bits, i < 326) and DOUBLE_POW5_INV_SPLIT
    (2**(bits(5**i) - 1 + 125) // 5**i + 1, i < 342), as (lo, hi) uint64 pairs."""
    split, inv = [], []
    for i in range(326):
        p = 5 ** i
        shift = p.bit_length() - _POW5_BITS
        v = p >> shift if shift > 0 else p << -shift
        split.append((v & (2 ** 64 - 1), v >> 64))
    for i in range(342):
        p = 5 ** i
        v = (1 << (p.bit_length() - 1 + _POW5_BITS)) // p + 1
        inv.append((v & (2 ** 64 - 1), v >> 64))
    return np.array(split, np.uint64), np.array(inv, np.uint64)


POW5_SPLIT, POW5_INV_SPLIT = _tables()
ROW_BYTES_PER_FLOAT = 25
"""A float's text is at most 24 bytes (``-2.2250738585072014e-308``), then a comma."""


@scalar
def _umul128(a, b):
    """(hi, lo) of the 128-bit product of uint64 a and b."""
    a_lo, a_hi, b_lo, b_hi = a & _M32, a >> 32, b & _M32, b >> 32
    b00, b01, b10, b11 = a_lo * b_lo, a_lo * b_hi, a_hi * b_lo, a_hi * b_hi
    mid1 = b10 + (b00 >> 32)
    mid2 = b01 + (mid1 & _M32)
    return b11 + (mid1 >> 32) + (mid2 >> 32), ((mid2 & _M32) << 32) | (b00 & _M32)


@scalar
def _mul_shift(m, lo, hi, j):
    """(m * (hi * 2**64 + lo)) >> j for 64 < j < 128 (m below 2**55)."""
    high1, low1 = _umul128(m, hi)
    high0, _ = _umul128(m, lo)
    s = high0 + low1
    if s < high0:
        high1 += _ONE
    dist = j - 64
    return (high1 << (64 - dist)) | (s >> dist)


@scalar
def _pow5_factor(v):
    count = 0
    while True:
        v = v * _INV5
        if v > _DIV5:
            return count
        count += 1


@scalar
def _pow5bits(e):
    return ((e * 1217359) >> 19) + 1


@scalar
def _shortest(mantissa, exponent, split, inv):
    """Ryu's d2d: (digits, decimal exponent) of the shortest nearest decimal of the finite
    nonzero double with these IEEE fields."""
    if exponent == 0:
        e2 = 1 - _BIAS - _MANTISSA_BITS - 2
        m2 = mantissa
    else:
        e2 = exponent - _BIAS - _MANTISSA_BITS - 2
        m2 = (_ONE << 52) | mantissa
    accept = (m2 & _ONE) == _U(0)
    mv = _FOUR * m2
    mm_shift = _ONE if (mantissa != _U(0) or exponent <= 1) else _U(0)
    vm_zeros = False
    vr_zeros = False
    if e2 >= 0:
        q = ((e2 * 78913) >> 18) - (1 if e2 > 3 else 0)
        e10 = q
        k = _POW5_BITS + _pow5bits(q) - 1
        i = -e2 + q + k
        lo, hi = inv[q, 0], inv[q, 1]
        vr = _mul_shift(mv, lo, hi, i)
        vp = _mul_shift(mv + _TWO, lo, hi, i)
        vm = _mul_shift(mv - _ONE - mm_shift, lo, hi, i)
        if q <= 21:
            if mv % _FIVE == _U(0):
                vr_zeros = _pow5_factor(mv) >= q
            elif accept:
                vm_zeros = _pow5_factor(mv - _ONE - mm_shift) >= q
            elif _pow5_factor(mv + _TWO) >= q:
                vp -= _ONE
    else:
        q = ((-e2 * 732923) >> 20) - (1 if -e2 > 1 else 0)
        e10 = q + e2
        i = -e2 - q
        k = _pow5bits(i) - _POW5_BITS
        j = q - k
        lo, hi = split[i, 0], split[i, 1]
        vr = _mul_shift(mv, lo, hi, j)
        vp = _mul_shift(mv + _TWO, lo, hi, j)
        vm = _mul_shift(mv - _ONE - mm_shift, lo, hi, j)
        if q <= 1:
            vr_zeros = True
            if accept:
                vm_zeros = mm_shift == _ONE
            else:
                vp -= _ONE
        elif q < 63:
            vr_zeros = (mv & ((_ONE << q) - _ONE)) == _U(0)
    removed = 0
    last = _U(0)
    if vm_zeros or vr_zeros:
        while vp // _TEN > vm // _TEN:
            vm_zeros = vm_zeros and vm % _TEN == _U(0)
            vr_zeros = vr_zeros and last == _U(0)
            last = vr % _TEN
            vr, vp, vm = vr // _TEN, vp // _TEN, vm // _TEN
            removed += 1
        if vm_zeros:
            while vm % _TEN == _U(0):
                vr_zeros = vr_zeros and last == _U(0)
                last = vr % _TEN
                vr, vp, vm = vr // _TEN, vp // _TEN, vm // _TEN
                removed += 1
        if vr_zeros and last == _FIVE and vr % _TWO == _U(0):
            last = _FOUR                        # round to even: exactly ...50..0
        up = (vr == vm and (not accept or not vm_zeros)) or last >= _FIVE
    else:
        up = False
        if vp // _HUNDRED > vm // _HUNDRED:
            up = vr % _HUNDRED >= _U(50)
            vr, vp, vm = vr // _HUNDRED, vp // _HUNDRED, vm // _HUNDRED
            removed += 2
        while vp // _TEN > vm // _TEN:
            up = vr % _TEN >= _FIVE
            vr, vp, vm = vr // _TEN, vp // _TEN, vm // _TEN
            removed += 1
        up = vr == vm or up
    return vr + (_ONE if up else _U(0)), e10 + removed


@scalar
def _put(buf, pos, text):
    for k in range(text.shape[0]):
        buf[pos + k] = text[k]
    return pos + text.shape[0]


@scalar
def _float(bits, buf, pos, split, inv):
    """Write ``repr(x)`` at ``buf[pos:]`` of the double ``x`` whose IEEE bits are ``bits``
    (uint64); the position after it."""
    negative = (bits >> 63) != _U(0)
    mantissa = bits & ((_ONE << 52) - _ONE)
    exponent = np.int64((bits >> 52) & _U(0x7FF))
    if exponent == 0x7FF:
        if mantissa != _U(0):
            buf[pos], buf[pos + 1], buf[pos + 2] = 110, 97, 110            # nan
            return pos + 3
        if negative:
            buf[pos] = 45
            pos += 1
        buf[pos], buf[pos + 1], buf[pos + 2] = 105, 110, 102               # inf
        return pos + 3
    if negative:
        buf[pos] = 45                                                       # '-'
        pos += 1
    if exponent == 0 and mantissa == _U(0):
        buf[pos], buf[pos + 1], buf[pos + 2] = 48, 46, 48                  # 0.0
        return pos + 3
    udigits, e10 = _shortest(mantissa, exponent, split, inv)
    digits = np.int64(udigits)                  # at most 17 digits
    # the digits, least significant first, after the row's slack; then their count
    base = pos + 30
    n = 0
    while True:
        q = digits // 10
        buf[base + 19 - n] = 48 + (digits - 10 * q)
        n += 1
        digits = q
        if digits == 0:
            break
    base += 20 - n                              # the most significant digit
    decpt = e10 + n                             # the point after decpt digits
    if -4 < decpt <= 16:
        if decpt <= 0:
            buf[pos], buf[pos + 1] = 48, 46     # 0.000ddd
            pos += 2
            for _ in range(-decpt):
                buf[pos] = 48
                pos += 1
            for k in range(n):
                buf[pos + k] = buf[base + k]
            return pos + n
        if decpt >= n:                          # ddd000.0
            for k in range(n):
                buf[pos + k] = buf[base + k]
            pos += n
            for _ in range(decpt - n):
                buf[pos] = 48
                pos += 1
            buf[pos], buf[pos + 1] = 46, 48
            return pos + 2
        for k in range(decpt):                  # ddd.ddd
            buf[pos + k] = buf[base + k]
        buf[pos + decpt] = 46
        for k in range(decpt, n):
            buf[pos + k + 1] = buf[base + k]
        return pos + n + 1
    buf[pos] = buf[base]                        # d.ddde+XX
    pos += 1
    if n > 1:
        buf[pos] = 46
        pos += 1
        for k in range(1, n):
            buf[pos] = buf[base + k]
            pos += 1
    e = decpt - 1
    buf[pos] = 101                              # 'e'
    buf[pos + 1] = 45 if e < 0 else 43
    pos += 2
    e = -e if e < 0 else e
    if e >= 100:
        buf[pos] = 48 + e // 100
        pos += 1
    buf[pos], buf[pos + 1] = 48 + (e // 10) % 10, 48 + e % 10
    return pos + 2


@kernel
def csv_rows(t, values, flags, leads, lead_sizes, out, split, inv):
    """Write the rows of ``t`` (k,) s, ``values`` (modes, k, n) and ``flags`` (modes, k, f)
    (``t`` and ``values`` as their bits: ``.view(np.uint64)`` of the float64 arrays) into
    ``out`` (uint8, at least :func:`row_capacity` bytes): cycle by cycle, per mode its
    lead ``leads[mode, :lead_sizes[mode]]``, then the values and the flags (module
    docstring); the number of bytes written.  ``split`` and ``inv`` are :data:`POW5_SPLIT`
    and :data:`POW5_INV_SPLIT`."""
    pos = 0
    for k in range(t.shape[0]):
        for m in range(values.shape[0]):
            pos = _float(t[k], out, pos, split, inv)
            out[pos] = 44                       # ','
            pos = _put(out, pos + 1, leads[m, :lead_sizes[m]])
            for j in range(values.shape[2]):
                pos = _float(values[m, k, j], out, pos, split, inv)
                out[pos] = 44
                pos += 1
            for j in range(flags.shape[2]):
                out[pos] = 49 if flags[m, k, j] else 48
                out[pos + 1] = 44
                pos += 2
            out[pos - 1] = 13                   # the last comma: '\r\n'
            out[pos] = 10
            pos += 1
    return pos


def row_capacity(rows: int, values: int, flags: int, lead: int) -> int:
    """Bytes :func:`csv_rows` may need for ``rows`` rows (and the slack it writes digits in)."""
    return rows * (lead + ROW_BYTES_PER_FLOAT * (1 + values) + 2 * flags + 2) + 64


__all__ = ["POW5_INV_SPLIT", "POW5_SPLIT", "csv_rows", "row_capacity"]
