"""Strict reading of YAML config files: every key known, every number finite and in range.

One :class:`Section` wraps a mapping read from a file and hands out typed values; whatever is
wrong raises :class:`~estimator.errors.ConfigError` naming the file and the dotted key.  Call
:meth:`Section.done` after taking all keys so that an unknown (misspelt) key is an error too.

Reading a file (:func:`read_yaml`) is strict too: the path must be a regular file of at most
:data:`MAX_BYTES` (``vehicle: /dev/zero`` is an error, not a read until memory runs out), the
bytes must be UTF-8, a document whose aliases (``*name``) would expand to more than
:data:`MAX_NODES` values is refused before it is built (an alias bomb), and a key given twice
in one mapping is an error naming it (YAML would keep the last silently).
Every such problem is a :class:`~estimator.errors.ConfigError` ``FILE: line N: PROBLEM``.
"""

from __future__ import annotations

import math
import os
import reprlib
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from estimator.errors import ConfigError

MAX_BYTES = 1 << 20
"""Largest YAML file read (bytes); the shipped configs are a few kB."""

MAX_NODES = 100_000
"""Most values a YAML document may hold once its aliases are expanded (the shipped configs
hold about a thousand); more is refused before anything is built from it."""


def read_yaml(path: str | Path) -> Section:
    """Read a YAML file whose top level is a mapping (module docstring: what is refused)."""
    path = Path(path)
    text = _read_text(path)
    loader = _StrictLoader(text)
    try:
        node = loader.get_single_node()
        if node is not None and _expanded_size(node, {}) > MAX_NODES:
            raise ConfigError(str(path), "", f"YAML aliases expand to more than {MAX_NODES} "
                              f"values (an alias bomb?)")
        data = loader.construct_document(node) if node is not None else None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "parse"
        why = getattr(exc, "problem", None) or exc
        raise ConfigError(str(path), where, f"not valid YAML ({why})") from None
    except RecursionError:
        raise ConfigError(str(path), "parse", "not valid YAML (nested too deeply)") from None
    finally:
        loader.dispose()
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(str(path), "", f"top level must be a mapping, got {type(data).__name__}")
    return Section(data, str(path), "")


def _expanded_size(node, sizes: dict) -> int:
    """Values under ``node`` with every alias expanded, counted up to just over MAX_NODES
    (``sizes`` memoises shared nodes, so the count costs one visit per distinct node)."""
    known = sizes.get(id(node))
    if known is not None:
        return known
    sizes[id(node)] = MAX_NODES + 1     # a node inside itself (a recursive alias) is refused
    total = 1
    if isinstance(node, yaml.SequenceNode):
        children = node.value
    elif isinstance(node, yaml.MappingNode):
        children = [n for pair in node.value for n in pair]
    else:
        children = ()
    for child in children:
        total += _expanded_size(child, sizes)
        if total > MAX_NODES:
            break
    sizes[id(node)] = total
    return total


def _read_text(path: Path) -> str:
    """The file's text: a regular file of at most MAX_BYTES of UTF-8, else a ConfigError."""
    try:
        with open(path, "rb") as fh:
            info = os.fstat(fh.fileno())
            if not stat.S_ISREG(info.st_mode):
                raise ConfigError(str(path), "", "not a regular file")
            if info.st_size > MAX_BYTES:
                raise ConfigError(str(path), "", f"file too large ({info.st_size} bytes; a "
                                  f"config file is at most {MAX_BYTES} bytes)")
            raw = fh.read(MAX_BYTES + 1)
    except OSError as exc:
        raise ConfigError(str(path), "", f"cannot read file ({exc.strerror or exc})") from None
    if len(raw) > MAX_BYTES:    # grew since the stat
        raise ConfigError(str(path), "", f"file too large (a config file is at most "
                          f"{MAX_BYTES} bytes)")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        column = exc.start - (raw.rfind(b"\n", 0, exc.start) + 1) + 1
        raise ConfigError(str(path), f"line {line}",
                          f"not UTF-8 text (byte 0x{raw[exc.start]:02x} at column {column}); "
                          f"save the file as UTF-8") from None


class _StrictLoader(yaml.SafeLoader):
    """yaml.SafeLoader that refuses a key given twice in one mapping."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen: dict = {}
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True)
                line = key_node.start_mark.line + 1
                try:
                    first = seen.get(key)
                except TypeError:
                    continue            # an unhashable key: the base class says so
                seen[key] = line
                if first is not None:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"key {_show_short(key)} given twice (lines {first} and "
                        f"{line}); YAML would keep the last one silently", key_node.start_mark)
        return super().construct_mapping(node, deep)


class Section:
    """A mapping from a config file, with the file name and key path for error messages."""

    def __init__(self, data: dict, file: str, prefix: str) -> None:
        self._data = data
        self.file = file
        self.prefix = prefix
        self._taken: set[str] = set()

    def key(self, name: str) -> str:
        """Dotted path of ``name`` inside the file, for messages."""
        return f"{self.prefix}.{name}" if self.prefix else str(name)

    def error(self, name: str, problem: str) -> ConfigError:
        return ConfigError(self.file, self.key(name), problem)

    def __contains__(self, name: str) -> bool:
        return name in self._data

    def keys(self) -> Iterator[str]:
        return iter(self._data)

    def raw(self, name: str, default: Any = ...) -> Any:
        """The value as YAML gave it; missing and no default -> error."""
        self._taken.add(name)
        if name not in self._data:
            if default is ...:
                raise self.error(name, "required key is missing")
            return default
        return self._data[name]

    def number(self, name: str, default: Any = ..., *, lo: float | None = None,
               hi: float | None = None, lo_open: bool = False, unit: str = "") -> float:
        """A finite real number, checked against ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``)."""
        value = self.raw(name, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(name, f"must be a number{_u(unit)}, got {_show(value)}")
        value = float(value)
        if not math.isfinite(value):
            raise self.error(name, f"must be finite, got {value}")
        if lo is not None and (value < lo or (lo_open and value == lo)):
            rel = ">" if lo_open else ">="
            raise self.error(name, f"must be {rel} {lo:g}{_u(unit)}, got {value:g}")
        if hi is not None and value > hi:
            raise self.error(name, f"must be <= {hi:g}{_u(unit)}, got {value:g}")
        return value

    def positive(self, name: str, default: Any = ..., *, hi: float | None = None,
                 unit: str = "") -> float:
        """A finite number > 0 (and <= ``hi``)."""
        return self.number(name, default, lo=0.0, lo_open=True, hi=hi, unit=unit)

    def front_rear(self, name: str, *, lo: float = 0.0, hi: float | None = None,
                   unit: str = "") -> np.ndarray:
        """A ``{front: X, rear: Y}`` sub-section, each number in ``(lo, hi]``, as a read-only
        per-wheel array ``[X, X, Y, Y]`` (wheel order FL, FR, RL, RR)."""
        sub = self.section(name)
        front = sub.number("front", lo=lo, hi=hi, lo_open=True, unit=unit)
        rear = sub.number("rear", lo=lo, hi=hi, lo_open=True, unit=unit)
        sub.done()
        arr = np.array([front, front, rear, rear])
        arr.setflags(write=False)
        return arr

    def integer(self, name: str, default: Any = ..., *, lo: int | None = None,
                hi: int | None = None) -> int:
        value = self.raw(name, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(name, f"must be an integer, got {_show(value)}")
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise self.error(name, f"must be in [{lo}, {hi}], got {value}")
        return value

    def string(self, name: str, default: Any = ..., *,
               choices: tuple[str, ...] | None = None) -> str:
        value = self.raw(name, default)
        if not isinstance(value, str):
            raise self.error(name, f"must be a string, got {_show(value)}")
        if choices is not None and value not in choices:
            raise self.error(name, f"must be one of {', '.join(choices)}; got {value!r}")
        return value

    def boolean(self, name: str, default: Any = ...) -> bool:
        value = self.raw(name, default)
        if not isinstance(value, bool):
            raise self.error(name, f"must be true or false, got {_show(value)}")
        return value

    def section(self, name: str, default: Any = ...) -> Section:
        value = self.raw(name, default)
        if value is None and default is not ...:
            value = {}
        if not isinstance(value, dict):
            raise self.error(name, f"must be a mapping, got {_show(value)}")
        return Section(value, self.file, self.key(name))

    def items(self, name: str, default: Any = ...) -> list[Any]:
        value = self.raw(name, default)
        if not isinstance(value, list):
            raise self.error(name, f"must be a list, got {_show(value)}")
        return value

    def done(self) -> None:
        """Raise on the first key that was never taken (unknown or misspelt)."""
        for name in self._data:
            if name not in self._taken:
                raise self.error(name, "unknown key")


def _u(unit: str) -> str:
    return f" {unit}" if unit else ""


SHOW_CHARS = 80
"""A value shown in an error message is cut to this many characters."""


def _show(value: Any) -> str:
    if isinstance(value, str):
        return f"the string {_show_short(value)}"
    if value is None:
        return "nothing (null)"
    return f"{type(value).__name__} {_show_short(value)}"


def _show_short(value: Any) -> str:
    """``repr(value)`` cut to SHOW_CHARS, never walking a large list or mapping whole."""
    text = _REPR.repr(value)
    return text if len(text) <= SHOW_CHARS else text[:SHOW_CHARS - 3] + "..."


_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxdict = 3, 8, 8
_REPR.maxstring = _REPR.maxother = SHOW_CHARS
