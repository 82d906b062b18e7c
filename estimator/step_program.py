"""An estimator step as one compiled call: the bound kernel calls of a step, in their order,
compiled into one numba function (the facade's, estimator.facade.Estimator._compile: its
own calls around the variant's).

Why: a variant's step is a sequence of kernels bound to their arrays (:func:`estimator.jit.bind`).
At a batch of one vehicle each call costs 0.4-1 us of Python dispatch and argument unboxing
(``fused``: 38 calls, about 19 us of its 25 us).  One numba function that makes the same calls
costs one dispatch; but it would still unbox each of the ~150 arrays at every call.  So the
program is given the arrays' addresses instead, once, in one int64 array, and rebuilds each
array inside the compiled code (``numba.carray`` over the address, shape and dtype recorded at
build): a step then unboxes five small arrays, whatever the number of kernels.

What :func:`compile_program` takes: the calls made by :func:`estimator.jit.bind` (each knows
its kernel and its arguments).  Arguments may be arrays that are C-contiguous or whose transpose
is (a wheel-major view ``inputs.wheel_speed.T``), one-element records (observers.block.record),
NamedTuples of these (rebuilt at each call: the records of ``ekf`` and ``wheel``), and floats,
ints and bools, which are read into three small arrays at build (a kernel's bound scalars are
constants: bind fixes them).  ``np.copyto(dst, src)`` is compiled as a copy.  A call
of any other function, or with an argument of another kind, cannot be compiled: then there is
no program, and the caller makes the calls one by one.  A call may be a guard (it returns a
bool; the program stops after it where it is False), and the program may have a loop over a
replay's cycles beside it (:class:`CyclesCall`).

Results: the same kernels, compiled for the same element types, on the same memory, in the
same order, with numba's numpy error model and no fast-math: bit for bit the bound calls'
(tests/test_step_program.py checks it over whole manoeuvres, for every variant).

Safety: the addresses are only valid while the arrays live and are not reallocated.  The
program keeps a reference to every array it addresses, and the variants allocate their
arrays once (the rule :func:`~estimator.jit.bind` already depends on).

The generated source is written to a file named by its hash (``estimator-steps/`` under
``NUMBA_CACHE_DIR`` where that is set, else ``estimator/__pycache__/steps/``), so that numba
caches its compiled code like any kernel's: the first start compiles it (about 9 s for
``fused``), later starts load it.  It depends on the calls, the arguments' kinds, dtypes and
number of dimensions, not on their sizes or values: a batch of one and of ten thousand share
it.  Where neither directory is writable it goes to a temporary directory, and compiles at
every start (a warning says so).

The AOT build (estimator.aot) traces the programs as it traces the kernels (a program's entry
point is recorded by :func:`estimator.jit.compile_entry`) and compiles them with them; a
process on the build looks its programs up by name and argument types, without numba, and
where the build has none (traced with other configs) runs the bound calls and says so in a
warning.  With ``NUMBA_DISABLE_JIT=1`` there is nothing to compile: the bound calls run.
``ESTIMATOR_STEP_PROGRAM=0`` switches the programs off (a comparison, or a fault in them).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import logging
import os
import sys
import tempfile
import types as types_module
from collections.abc import Callable
from pathlib import Path

import numpy as np

from estimator import jit
from estimator.aot.signature import args_key

log = logging.getLogger("estimator.step_program")

ENV = "ESTIMATOR_STEP_PROGRAM"
"""Set to 0 to run the bound calls one by one."""


def enabled() -> bool:
    """True when this process compiles steps into programs (module doc)."""
    return (not jit.DISABLED
            and os.environ.get(ENV, "1").strip().lower() not in ("0", "false", "no", "off"))


if jit.build() is None and not jit.DISABLED:
    from numba.core import cgutils, types
    from numba.extending import intrinsic

    @intrinsic
    def address_pointer(typingctx, address):
        """The int64 ``address`` as a void pointer (for numba.carray)."""
        sig = types.voidptr(address)

        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], cgutils.voidptr_t)

        return sig, codegen


@jit.kernel
def copy_into(dst, src):
    """np.copyto(dst, src) for arrays of one shape (the compiled twin of a bound copyto)."""
    dst[...] = src


BUILT: list[str] = []
"""The name (``module:qualname``) of every program this process runs, in order built."""

_SCALARS = (((float, np.floating), "floats"), ((bool, np.bool_), "flags"),
            ((int, np.integer), "ints"))
"""Python and numpy scalar types and the argument array they go into (bool before int: a
bool is an int)."""


class _Program:
    """The inputs of one generated function: its source, and the arrays it is called with."""

    def __init__(self) -> None:
        self.lines: list[str] = []
        self.imports: dict[str, str] = {}      # 'module:qualname' -> local name
        self.dtypes: dict[str, str] = {}       # dtype text -> local name
        self.addresses: list[int] = []
        self.sizes: list[int] = []
        self.scalars = {"floats": [], "flags": [], "ints": []}
        self.keep: list[np.ndarray] = []
        self._array_names: dict[tuple, str] = {}
        self.calls: list[tuple[str, int | None]] = []   # (call text, guard position)
        self.count = 0                          # calls in the program

    def kernel_name(self, dispatcher) -> str:
        py = dispatcher.py_func
        key = f"{py.__module__}:{py.__qualname__}"
        return self.imports.setdefault(key, f"k{len(self.imports)}")

    def dtype_name(self, dtype: np.dtype) -> str:
        text = repr(dtype.descr) if dtype.names else repr(dtype.str)
        return self.dtypes.setdefault(text, f"d{len(self.dtypes)}")

    def argument(self, value) -> str | None:
        """The expression of ``value`` in the generated function, or None if it has none."""
        if isinstance(value, np.ndarray):
            return self._array(value)
        if isinstance(value, tuple) and hasattr(value, "_fields"):      # a NamedTuple record
            cls = type(value)
            items = [self.argument(v) for v in value]
            if "<" in cls.__qualname__ or any(item is None for item in items):
                return None
            key = f"{cls.__module__}:{cls.__qualname__}"
            local = self.imports.setdefault(key, f"k{len(self.imports)}")
            return f"{local}({', '.join(items)})"
        for kinds, table in _SCALARS:
            if isinstance(value, kinds):
                self.scalars[table].append(value)
                return f"{table}[{len(self.scalars[table]) - 1}]"
        return None

    def _array(self, a: np.ndarray) -> str | None:
        if a.ndim == 0 or a.size == 0:
            return None
        if a.flags.c_contiguous:
            base, shape, suffix = a, a.shape, ""
        elif a.T.flags.c_contiguous:
            base, shape, suffix = a.T, a.T.shape, ".T"
        else:
            return None
        key = (base.__array_interface__["data"][0], shape, base.dtype.str, suffix,
               repr(base.dtype.descr) if base.dtype.names else None)
        name = self._array_names.get(key)
        if name is not None:
            return name
        name = f"a{len(self._array_names)}"
        self._array_names[key] = name
        self.keep.append(a)
        dims = ", ".join(f"sizes[{len(self.sizes) + j}]" for j in range(len(shape)))
        self.sizes.extend(shape)
        self.lines.append(f"    {name} = numba.carray(address_pointer(addresses["
                          f"{len(self.addresses)}]), ({dims},), {self.dtype_name(base.dtype)})"
                          f"{suffix}")
        self.addresses.append(base.__array_interface__["data"][0])
        return name

    def call(self, bound, guard: int | None = None) -> bool:
        """Add ``bound`` (a call made by estimator.jit.bind); False if it cannot be compiled
        (then this program is not to be used: what the call added stays).  With ``guard``,
        ``bound`` returns a bool and the program returns ``guard`` when it is False, making none
        of the later calls."""
        function, args = jit.bound_parts(bound)
        if function is np.copyto and len(args) == 2:
            target = "copy_into"
        elif jit.is_kernel(function) and "<" not in function.py_func.__qualname__:
            target = self.kernel_name(function)      # a kernel importable by its name
        else:
            return False
        names = [self.argument(a) for a in args]
        if any(name is None for name in names):
            return False
        self.calls.append((f"{target}({', '.join(names)})", guard))
        self.count += 1
        return True

    def array_name(self, a: np.ndarray) -> str:
        """The name of array ``a`` in the generated functions (added if no call takes it)."""
        name = self._array(a)
        if name is None:
            raise ValueError(f"an array of shape {a.shape} without an address layout")
        return name

    def source(self, cycles: tuple[str, str, str] | None = None) -> str:
        """The module: ``program`` and, with ``cycles`` (the names of the inputs, outputs and
        valid blocks), ``cycles`` (:class:`CyclesCall`)."""
        head = ["import numba", "import numpy as np",
                "from estimator.step_program import address_pointer, copy_into"]
        for key, local in self.imports.items():
            module, qualname = key.split(":")
            head.append(f"from {module} import {qualname} as {local}")
        for text, local in self.dtypes.items():
            head.append(f"{local} = np.dtype({text})")
        body = ["", "", "def program(addresses, sizes, floats, flags, ints):", *self.lines,
                *self._call_lines("    ", lambda guard: [f"return {guard}"]), "    return -1"]
        if cycles is not None:
            body += self._cycles(*cycles)
        return "\n".join(head + body + ["", ""])

    def _call_lines(self, indent: str, stop) -> list[str]:
        """The calls at ``indent``; at a guard, ``stop(position)``'s lines where it is False."""
        lines = []
        for text, guard in self.calls:
            if guard is None:
                lines.append(indent + text)
            else:
                lines += [f"{indent}if not {text}:"] + [f"{indent}    {s}" for s in stop(guard)]
        return lines

    def _cycles(self, inputs: str, outputs: str, valid: str) -> list[str]:
        lines = ["", "", "def cycles(addresses, sizes, floats, flags, ints, rows, stamps, first,",
                 "           last, t_out, values_out, flags_out, progress):", *self.lines,
                 "    j = progress[2]", "    k = first", "    while k < last:",
                 "        if progress[3] != 0 and j >= t_out.shape[0]:", "            break",
                 f"        {inputs}[:, :] = rows[k]"]
        lines += self._call_lines("        ", lambda guard: [
            f"progress[0], progress[1], progress[2] = k, {guard}, j", "return"])
        return lines + [
            "        if progress[3] != 0:", "            t_out[j] = stamps[k]",
            f"            for i in range({outputs}.shape[0]):",
            f"                values_out[j, i] = {outputs}[i, 0]",
            f"            for i in range({valid}.shape[0]):",
            f"                flags_out[j, i] = {valid}[i, 0]",
            "            j += 1",
            "        k += 1",
            "    progress[0], progress[1], progress[2] = k, -1, j"]

    def arrays(self) -> tuple:
        floats, flags, ints = (self.scalars[k] for k in ("floats", "flags", "ints"))
        pad = lambda values, dtype: np.array(values or [0], dtype=dtype)  # noqa: E731
        return (np.array(self.addresses, dtype=np.int64), np.array(self.sizes, dtype=np.int64),
                pad(floats, np.float64), pad(flags, np.bool_), pad(ints, np.int64))


def _steps_dir() -> Path | None:
    """Where the generated sources go (module doc), or None if nowhere is writable."""
    candidates = []
    if os.environ.get("NUMBA_CACHE_DIR"):
        candidates.append(Path(os.environ["NUMBA_CACHE_DIR"]) / "estimator-steps")
    candidates.append(Path(__file__).resolve().parent / "__pycache__" / "steps")
    for path in candidates:
        try:
            path.mkdir(parents=True, exist_ok=True)
            probe = path / f".probe-{os.getpid()}"
            probe.write_text("")
            probe.unlink()
            return path
        except OSError:
            continue
    return None


@functools.lru_cache(maxsize=64)
def _load(source: str):
    """The generated module's compiled ``program`` and ``cycles`` (None if it has none), once
    per source in a process."""
    name = program_name(source)
    directory = _steps_dir()
    if directory is None:
        path = Path(tempfile.mkdtemp(prefix="estimator-steps-")) / f"{name}.py"
        log.warning("no writable directory for the compiled step's source: it compiles at "
                    "every start (set NUMBA_CACHE_DIR to a writable directory)")
    else:
        path = directory / f"{name}.py"
    if not path.exists() or path.read_text() != source:
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(source)
        os.replace(tmp, path)                       # atomic: another process may read it
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    cycles = getattr(module, "cycles", None)
    return types_module.SimpleNamespace(
        program=jit.compile_function(module.program),
        cycles=None if cycles is None else jit.compile_function(cycles))


def program_name(source: str) -> str:
    """The generated module's name for ``source``, and of its function: ``module:program``."""
    return f"estimator_step_{hashlib.sha256(source.encode()).hexdigest()[:20]}"


def _compiled(program: _Program, cycles: tuple[str, str, str] | None = None,
              ) -> Callable[[], int] | None:
    """The program as a call without arguments (with ``cycles``, its ``cycles`` attribute a
    :class:`CyclesCall`); None under the AOT build if the build has no entry point for it
    (the build was traced with other configs)."""
    args, source = program.arrays(), program.source(cycles)
    module = program_name(source)
    build = jit.build()
    if build is None:
        functions = _load(source)
        entry = jit.compile_entry(functions.program, args)
    else:
        functions = None
        entry = build.entries.get(f"{module}:program", {}).get(args_key(args))
        if entry is None:
            log.warning("the AOT build has no compiled step %s (it was not traced with this "
                        "config): its %d kernels run one call each", module, program.count)
            return None
    call = functools.partial(entry, *args)
    call.keep = program.keep                # the arrays the addresses point into
    call.source = source
    if cycles is not None:
        call.cycles = CyclesCall(module, functions.cycles if functions else None, args)
    BUILT.append(f"{module}:program")
    return call


class CyclesCall:
    """A program's ``cycles``: the step over cycles ``first`` to ``last`` of a replay, each
    cycle's inputs copied in from ``rows`` (cycles, inputs, n) and vehicle 0's outputs and
    flags written to rows of ``t_out``, ``values_out``, ``flags_out`` (a chunk of the replay's
    output).  ``progress`` (4,) int64: in [first, -1, the chunk's next row, 1 to record the
    rows]; out [the cycle reached, the guard that stopped it or -1, the chunk's next row].
    The cycle reached is where a guard stopped it (that cycle's step is as the program leaves
    it, :func:`compile_program`), ``last``, or the first cycle the chunk had no row for.
    Returns False where the AOT build has no entry point for these arguments (nothing ran)."""

    def __init__(self, module: str, dispatcher, fixed: tuple) -> None:
        self.name = f"{module}:cycles"
        self._dispatcher, self._fixed = dispatcher, fixed
        self._entries: dict[str, object] = {}

    def __call__(self, rows, stamps, first: int, last: int, t_out, values_out, flags_out,
                 progress) -> bool:
        rest = (rows, stamps, np.int64(first), np.int64(last), t_out, values_out, flags_out,
                progress)
        key = args_key(rest)
        entry = self._entries.get(key)
        if entry is None:
            build = jit.build()
            if build is None:
                entry = jit.compile_entry(self._dispatcher, self._fixed + rest)
            else:
                entry = build.entries.get(self.name, {}).get(args_key(self._fixed + rest))
                if entry is None:
                    return False
            self._entries[key] = entry
        entry(*self._fixed, *rest)
        return True


def compile_program(calls: tuple[Callable[[], None], ...], guards: frozenset[int] = frozenset(),
                    cycles: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
                    ) -> Callable[[], int] | None:
    """All of ``calls`` (made by estimator.jit.bind) as one program, or None where it is off or
    a call cannot be compiled.  The calls at the positions ``guards`` return a bool: where one
    returns False the program stops there and returns its position; else it returns -1.
    ``cycles`` (the facade's inputs, outputs and valid blocks, (rows, n) each) adds the
    program's loop over a replay's cycles as its ``cycles`` attribute (:class:`CyclesCall`)."""
    if not enabled() or not calls:
        return None
    program = _Program()
    for j, call in enumerate(calls):
        if not program.call(call, j if j in guards else None):
            return None
    names = None if cycles is None else tuple(program.array_name(a) for a in cycles)
    return _compiled(program, names)
