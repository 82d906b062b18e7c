"""The DBC files of the signal mapping: loading them (``load_dbc``, ``load_databases``) and
finding a message or signal a config entry names (``find_message``, ``find_signal``); every
problem is a :class:`~estimator.errors.ConfigError` naming the file, the key and the problem."""

from __future__ import annotations

import difflib
from pathlib import Path

import cantools

from estimator.errors import ConfigError
from estimator.yamlfile import Section


def load_dbc(path: Path, strict: bool, key: str) -> cantools.database.can.Database:
    """Load one CAN database; ConfigError(file=the DBC path, key, problem) when it does not."""
    if not path.is_file():
        raise ConfigError(str(path), key, "DBC file not found")
    try:
        db = cantools.database.load_file(str(path), strict=strict)
    except Exception as exc:  # noqa: BLE001 - cantools raises many kinds; all mean "unusable"
        problem = f"does not load in cantools ({type(exc).__name__}: {exc})"
        if strict and _loads_non_strict(path):
            problem += "; it loads with strict: false (overlapping or out-of-frame signals)"
        raise ConfigError(str(path), key, problem) from None
    if not isinstance(db, cantools.database.can.Database):
        raise ConfigError(str(path), key, "is not a CAN database")
    return db


def _loads_non_strict(path: Path) -> bool:
    try:
        cantools.database.load_file(str(path), strict=False)
    except Exception:  # noqa: BLE001
        return False
    return True


def resolve_path(sec: Section, raw: str) -> Path:
    """``raw`` as a path; a relative one is relative to the config file of ``sec``."""
    p = Path(raw)
    return p if p.is_absolute() else (Path(sec.file).resolve().parent / p).resolve()


def is_fd(msg) -> bool:
    """A CAN FD message: the DBC says so (VFrameFormat), or it is longer than 8 bytes."""
    return bool(msg.is_fd) or msg.length > 8


def load_databases(sec: Section) -> list[tuple[str, cantools.database.can.Database]]:
    """The ``dbc:`` list of the inputs section ``sec``: (path, database) per file."""
    items = sec.items("dbc")
    if not items:
        raise sec.error("dbc", "must list at least one DBC file")
    out = []
    for i, item in enumerate(items):
        key = f"dbc[{i}]"
        if not isinstance(item, dict):
            raise sec.error(key, "must be a mapping with path (and optional strict)")
        entry = Section(item, sec.file, sec.key(key))
        path = resolve_path(sec, entry.string("path"))
        strict = entry.boolean("strict", True)
        entry.done()
        out.append((str(path), load_dbc(path, strict, entry.key("path"))))
    return out


def find_message(entry: Section, by_name, databases) -> tuple[str, cantools.database.can.Message]:
    """The message named by ``entry.message`` in ``by_name`` (message name -> [(DBC file,
    message)]) of ``databases``; a ConfigError on that key when it is in none or several."""
    name = entry.string("message")
    found = by_name.get(name, [])
    if not found:
        close = difflib.get_close_matches(name, list(by_name), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        files = ", ".join(src for src, _ in databases)
        raise entry.error("message", f"no message {name!r} in {files}{hint}")
    if len(found) > 1:
        raise entry.error("message", f"message {name!r} is in more than one DBC: "
                          f"{', '.join(src for src, _ in found)}")
    return found[0]


def find_signal(entry: Section, key: str, msg, src: str):
    """The signal named by ``entry[key]`` in message ``msg`` (of DBC file ``src``); a
    ConfigError on that key, with the closest name, when there is none."""
    name = entry.string(key)
    try:
        return msg.get_signal_by_name(name)
    except KeyError:
        names = [s.name for s in msg.signals]
        close = difflib.get_close_matches(name, names, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else f"; it has {', '.join(names)}"
        raise entry.error(key, f"no signal {name!r} in message {msg.name} ({src}){hint}") from None
