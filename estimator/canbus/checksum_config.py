"""The checksum of a mapped message from its config: the ``algorithm`` key (a name, or a
mapping with ``name`` and options) and the :class:`~estimator.canbus.protection.Protection` it
builds over a DBC signal (docs/integration.md, "Counters and checksums"); every problem is a
:class:`~estimator.errors.ConfigError` naming the file, the key and the problem."""

from __future__ import annotations

import difflib

from estimator.canbus import e2e
from estimator.canbus.protection import Field, Layout, Protection
from estimator.errors import ConfigError
from estimator.yamlfile import Section


def algorithm(entry: Section) -> tuple[str, Section]:
    """The ``algorithm`` key: a name, or a mapping with ``name`` and the algorithm's options."""
    known = e2e.algorithms()
    if isinstance(entry.raw("algorithm"), dict):
        options = entry.section("algorithm")
        name, key = options.string("name"), options.key("name")
    else:
        name, key = entry.string("algorithm"), entry.key("algorithm")
        options = Section({}, entry.file, entry.key("algorithm"))
    if name not in known:
        close = difflib.get_close_matches(name, list(known), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ConfigError(entry.file, key, f"unknown checksum algorithm {name!r}{hint}; known: "
                          f"{', '.join(known)}; more can come from entry points of the group "
                          f"{e2e.ENTRY_POINT_GROUP!r}")
    return name, options


def protection(name: str, options: Section, sig, length: int, counter: Field | None,
               sig_key: str) -> Protection | None:
    """The checksum check of signal ``sig`` (config key ``sig_key``) by algorithm ``name``
    (None for ``none``) over the bytes ``options.bytes`` (``[first, last]``, default all) of a
    ``length``-byte payload; the algorithm reads its options from ``options``."""
    if sig.is_float or sig.is_signed or sig.scale != 1 or sig.offset != 0 or sig.length > 64:
        raise ConfigError(options.file, sig_key, f"{sig.name} must be an unsigned integer "
                          "signal of at most 64 bits with scale 1 and offset 0")
    first, last = 0, length - 1
    if "bytes" in options:
        span = options.items("bytes")
        if len(span) != 2 or not all(isinstance(v, int) and not isinstance(v, bool)
                                     for v in span):
            raise options.error("bytes", "must be [first, last], two byte indices")
        first, last = span
    try:
        layout = Layout.of(length, Field.of(sig), counter, first, last)
    except ValueError as exc:
        raise options.error("bytes", str(exc)) from None
    try:
        make = e2e.factory(name)
    except (ImportError, AttributeError, TypeError) as exc:
        raise options.error("name", f"checksum algorithm {name!r} does not load "
                            f"({type(exc).__name__}: {exc})") from None
    fn = make(options, layout)
    options.done()
    return None if fn is None else Protection(layout, fn)
