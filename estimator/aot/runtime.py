"""Which kernels a process runs: the JIT's or the AOT build's, chosen once, before the first
kernel is defined (:mod:`estimator.jit` asks :func:`decision` when it is imported).

Modes (``ESTIMATOR_KERNELS``, else the default a command passes to :func:`choose`):

* ``jit``: numba compiles at first call (development, tests, benchmarks);
* ``auto``: the AOT build if it is present and not stale, else the JIT, with a log line
  saying why (a warning when the build is stale; ``estimator run``'s default);
* ``aot``: the AOT build, or a start-up error naming what is missing or stale (the systemd
  unit, whose ``MemoryDenyWriteExecute=yes`` would stop any JIT).

With the AOT build numba is never imported: importing it alone needs writable executable
memory.  The build's extension module holds machine code and its index is JSON
(:mod:`estimator.aot.index`); nothing is unpickled from a writable directory.
"""

from __future__ import annotations

import importlib.util
import logging
import os
from operator import is_
from pathlib import Path

from estimator.aot import DIRECTORY_ENV, EXTENSION, INDEX, KERNELS_ENV, MODES, index
from estimator.aot.signature import args_key
from estimator.errors import ConfigError

log = logging.getLogger("estimator.aot")

DIRECTORY = Path(__file__).resolve().parent
"""Where the build is looked for unless ``ESTIMATOR_AOT_DIR`` names a directory."""

_CACHE_SIZE = 16
"""Argument tuples remembered per kernel (the daemon passes the same arrays every call)."""


class Build:
    """The loaded AOT build: its entry points by kernel name and signature text."""

    def __init__(self, directory: Path, entries: dict[str, dict[str, object]]) -> None:
        self.directory = directory
        self.entries = entries

    def kernel(self, fn) -> AotKernel:
        return AotKernel(fn, self.entries.get(kernel_name(fn), {}), self.directory)


class AotKernel:
    """A kernel of the AOT build: called as the numba kernel it was compiled from, with the
    argument types of a call chosen by their signature text (:mod:`estimator.aot.signature`).
    A signature the build lacks is a ConfigError (exit code 2 at start): without numba there
    is nothing to compile it.  Argument types follow the service config (the DBC's layouts
    size some record fields), so the build traces the configs it is given (``--config``)."""

    def __init__(self, fn, entries: dict[str, object], directory: Path = DIRECTORY) -> None:
        self.py_func = fn
        self.entries = entries
        self.directory = directory
        self.__name__, self.__qualname__ = fn.__name__, fn.__qualname__
        self.__module__, self.__doc__ = fn.__module__, fn.__doc__
        self._seen: dict[tuple[int, ...], tuple[tuple, object]] = {}
        self._last: tuple = ()
        self._last_entry = None

    def entry(self, args: tuple):
        """The compiled entry point for ``args`` (ConfigError if the build has none)."""
        key = args_key(args)
        found = self.entries.get(key)
        if found is None:
            raise ConfigError(
                str(self.directory / INDEX), kernel_name(self.py_func),
                f"no entry point for these argument types ({_short(key)}): the build did "
                "not trace this service config (its DBC and mapping size the kernels' "
                "records); rebuild it with python -m estimator.aot.build --config SERVICE_YAML")
        return found

    def __call__(self, *args):
        if len(args) == len(self._last) and all(map(is_, args, self._last)):
            return self._last_entry(*args)          # the same objects as the last call
        ids = tuple(map(id, args))
        seen = self._seen.get(ids)       # the arguments are kept, so the ids are theirs
        if seen is None:
            if len(self._seen) >= _CACHE_SIZE:
                self._seen.clear()
            seen = self._seen[ids] = (args, self.entry(args))
        self._last, self._last_entry = seen
        return seen[1](*args)


def _short(text: str, most: int = 200) -> str:
    return text if len(text) <= most else f"{text[:most]}..."


def kernel_name(fn) -> str:
    """``module:qualname`` of a kernel's Python function (the index's name for it)."""
    return f"{fn.__module__}:{fn.__qualname__}"


def load(directory: Path = DIRECTORY) -> Build:
    """The build in ``directory``: ValueError/OSError saying why when absent or stale."""
    idx = index.read(directory)
    reason = index.stale_reason(directory, idx)
    if reason is not None:
        raise ValueError(f"the AOT build in {directory} is stale: {reason}")
    spec = importlib.util.spec_from_file_location(f"estimator.aot.{EXTENSION}",
                                                  directory / idx["extension"])
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    entries: dict[str, dict[str, object]] = {}
    for e in idx["entries"]:
        entries.setdefault(e["kernel"], {})[e["args"]] = getattr(module, e["symbol"])
    return Build(directory, entries)


_decision: list = []          # [Build or None] once chosen


def choose(default: str = "jit", directory: Path = DIRECTORY) -> Build | None:
    """Choose the kernels of this process (module doc) unless already chosen; the Build, or
    None for the JIT.  ConfigError when the AOT build is required and cannot be used."""
    if _decision:
        return _decision[0]
    mode = os.environ.get(KERNELS_ENV) or default
    if mode not in MODES:
        raise ConfigError(KERNELS_ENV, "", f"{mode!r} is not one of {', '.join(MODES)}")
    directory = Path(os.environ.get(DIRECTORY_ENV) or directory)
    build, said = None, (logging.DEBUG, "kernels: JIT (numba)")
    if mode != "jit":
        try:
            build = load(directory)
        except (OSError, ValueError) as exc:
            problem = f"{exc}" if isinstance(exc, ValueError) else f"no AOT build ({exc})"
            if mode == "aot":
                raise ConfigError(f"{KERNELS_ENV}=aot", "", f"{problem}; build it with "
                                  "python -m estimator.aot.build") from exc
            level = logging.WARNING if isinstance(exc, ValueError) else logging.INFO
            said = (level, f"kernels: JIT (numba), as {KERNELS_ENV}=auto and {problem}")
    if build is not None:
        said = (logging.INFO, f"kernels: AOT build in {build.directory} "
                              f"({len(build.entries)} kernels), no JIT")
    _decision.append(build)
    _said.append(said)
    return build


_said: list = []              # (level, message) of the choice, for log_choice


def log_choice() -> None:
    """Log which kernels this process runs and why (once logging is set up)."""
    for level, message in _said[:1]:
        log.log(level, "%s", message)


def decision() -> Build | None:
    """The choice of this process, made now with the default (JIT) if not made before."""
    return choose() if not _decision else _decision[0]
