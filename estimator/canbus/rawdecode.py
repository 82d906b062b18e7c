"""Fast decoding of plain integer signals: shifts and masks on the payload as one integer.

cantools' ``Message.decode`` unpacks every signal of a message into a new dict on each call
(about 3-4 us per frame here).  For the signals the decoder needs, when each one is a plain
integer field (Intel or Motorola, signed or unsigned, linear scale and offset, not
multiplexed, in a message that is neither multiplexed nor a container), :func:`plan` precomputes
at start-up where it lies in ``int.from_bytes(payload, "little" | "big")``; :func:`extract`
then gives the same values, bit for bit and of the same type, as
``message.decode(payload, decode_choices=False, scaling=True)[name]``: ``raw * scale +
offset`` with cantools' own conversion constants (an int for identity and integer
conversions, a float otherwise).  Anything else (float signals, multiplexed messages, odd
layouts) gets no plan and stays on cantools (tests/test_canbus_rawdecode.py compares the two
on random payloads for every signal of the DBC files in use and in the tests).  The compiled
decoder (estimator/canbus/decode_plan.py) takes its fields from these plans.
"""

from __future__ import annotations

from cantools.database.conversion import (
    IdentityConversion,
    LinearConversion,
    LinearIntegerConversion,
    NamedSignalConversion,
)

_PLAIN = (IdentityConversion, LinearIntegerConversion, LinearConversion)

Field = tuple[bool, int, int, int, int, "int | float", "int | float"]
"""(big endian, shift, mask, sign bit or 0, 2**length, scale, offset) of one signal."""


def _conversion(signal):
    conv = signal.conversion
    if type(conv) is NamedSignalConversion:     # choices: decode_choices=False skips them
        conv = conv._conversion
    return conv if type(conv) in _PLAIN else None


def plan_signal(message, name: str, length: int) -> Field | None:
    """The field of signal ``name`` in a payload of ``length`` bytes, or None (use cantools)."""
    sig = message.get_signal_by_name(name)
    conv = _conversion(sig)
    if (conv is None or sig.is_float or sig.multiplexer_ids or sig.is_multiplexer
            or sig.length < 1):
        return None
    if type(conv) is IdentityConversion:
        scale, offset = 1, 0
    else:
        scale, offset = conv.scale, conv.offset
    if sig.byte_order == "little_endian":
        big, shift = False, sig.start
    else:                                       # start = MSB in the DBC's sawtooth numbering
        msb = (length - 1 - sig.start // 8) * 8 + sig.start % 8
        big, shift = True, msb - sig.length + 1
    if shift < 0 or shift + sig.length > 8 * length:
        return None
    full = 1 << sig.length
    return (big, shift, full - 1, (full >> 1) if sig.is_signed else 0, full, scale, offset)


def plan(message, names) -> tuple[bool, bool, tuple[Field, ...]] | None:
    """(needs the little-endian word, needs the big-endian word, fields of ``names``) for a
    frame of ``message``, or None when one of them (or the message) needs cantools."""
    if message.is_multiplexed() or message.is_container:
        return None
    fields = []
    for name in names:
        f = plan_signal(message, name, message.length)
        if f is None:
            return None
        fields.append(f)
    p = (any(not f[0] for f in fields), any(f[0] for f in fields), tuple(fields))
    out = [None] * len(fields)
    for byte in (0x00, 0xFF, 0x5A, 0xA5):       # a message cantools cannot decode (overlapping
        data = bytes([byte]) * message.length   # signals, in a DBC loaded non-strictly) or
        try:                                    # any disagreement: leave it to cantools
            ref = message.decode(data, decode_choices=False, scaling=True)
        except Exception:  # noqa: BLE001 - cantools raises several kinds
            return None
        extract(p, data, out)
        if any(type(v) is not type(ref[n]) or v != ref[n] for n, v in zip(names, out, strict=True)):
            return None
    return p


def extract(p, data, out: list) -> None:
    """Write the values of plan ``p``'s fields of payload ``data`` into ``out`` (in order).

    ``data`` must have the message's length (the decoder checks it first).  Raises what
    ``int.from_bytes`` raises on something that is no payload."""
    le = int.from_bytes(data, "little") if p[0] else 0
    be = int.from_bytes(data, "big") if p[1] else 0
    for i, (big, shift, mask, sign, full, scale, offset) in enumerate(p[2]):
        raw = ((be if big else le) >> shift) & mask
        if raw & sign:
            raw -= full
        out[i] = raw * scale + offset
