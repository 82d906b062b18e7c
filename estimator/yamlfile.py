"""Strict reading of YAML config files: every key known, every number finite and in range.

One :class:`Section` wraps a mapping read from a file and hands out typed values; whatever is
wrong raises :class:`~estimator.errors.ConfigError` naming the file and the dotted key.  Call
:meth:`Section.done` after taking all keys so that an unknown (misspelt) key is an error too.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import yaml

from estimator.errors import ConfigError


def read_yaml(path: str | Path) -> Section:
    """Read a YAML file whose top level is a mapping."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(str(path), "", f"cannot read file ({exc.strerror or exc})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "parse"
        why = getattr(exc, "problem", exc)
        raise ConfigError(str(path), where, f"not valid YAML ({why})") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(str(path), "", f"top level must be a mapping, got {type(data).__name__}")
    return Section(data, str(path), "")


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


def _show(value: Any) -> str:
    if isinstance(value, str):
        return f"the string {value!r}"
    if value is None:
        return "nothing (null)"
    return f"{type(value).__name__} {value!r}"
