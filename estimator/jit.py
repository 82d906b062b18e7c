"""Compilation of the observers' per-element arithmetic (numba), in one place.

Why: at a batch of one vehicle (the daemon) a numpy call costs about 0.5 us whatever the
array size, and an observer step written as whole-array numpy calls was ~300 of them
(docs/performance.md).  The same equations written once per element and compiled run a step
in a few microseconds, and at ten thousand vehicles as fast as numpy or faster.

Two decorators, both with numpy's floating-point semantics (``error_model="numpy"``: x/0 is
inf or nan, never an exception; no fast-math, so NaN and inf propagate as in numpy; the
:func:`maximum` / :func:`minimum` below propagate NaN as np.maximum / np.minimum do):

* :func:`scalar` for an equation on floats (one wheel, one vehicle), called from kernels;
* :func:`kernel` for a step over arrays: loops over the batch (and the wheels), writes its
  output arrays in place, allocates nothing.  Arrays are wheel-major, per-wheel (4, n) and
  per-vehicle (n,); per-wheel constants (4,).  Every equation is written once, as a
  :func:`scalar` or inside one kernel, and the variants call the same kernels.

How a kernel takes its state and parameters (by name, never a long positional list):

* ``paper``, ``fused`` and the observers of estimator.observers: state as one (rows, n) float
  array with named rows (observers.block.Block: ``state[EPS, k]`` in the kernel,
  ``state.eps`` in Python), constants and gains as one numpy structured record
  (observers.block.record: ``p = params[0]; p.slip_tol``).  A step is a dozen to twenty such
  kernels, each an observer's, composed by the variant.
* ``ekf`` and ``wheel``: one kernel per step over NamedTuple records of arrays and floats
  (estimator.variants.records, model.geometry.Geometry, model.ekf_vehicle), which hold
  several arrays per record (per-wheel (4, n) and (n,) state together, the facade's buffers).

Either way every variant calls its kernels through :func:`bind` (the compiled entry point,
bound once to its arguments), not through numba's dispatcher.  Measured per call of a
kernel that updates two (n,) rows from one input and three parameters (perf_counter over
200,000 calls at N = 1 and 2,000 at N = 10,000, tracemalloc over 100 calls; the script is in
the commit message that added this table; 2 shared cores, load 2.6):

    ======================  =========  ===========  =====================
    arguments               N = 1      N = 10,000   allocated per 100
    ======================  =========  ===========  =====================
    record + rows, dispatch 1.17 us    6.37 us      192 B peak, 0 kept
    record + rows, bind     0.42 us    5.68 us      192 B peak, 0 kept
    NamedTuples, dispatch   3.81 us    8.95 us      413 B peak, 173 kept
    NamedTuples, bind       0.54 us    6.03 us      240 B peak, 0 kept
    ======================  =========  ===========  =====================

With :func:`bind` the two schemes cost the same to call (0.1 us apart at N = 1), so neither
was moved to the other: the structured record suits an observer with scalars and (4,)
constants (a record cannot hold an (n,) array, so the state is the Block beside it), the
NamedTuple a whole-step kernel that takes many arrays.  What a step costs: ``estimator bench
step`` (docs/performance.md has its figures, with the machine and its load).

The facade goes one step further: a step's bound calls, its own and the variant's, are compiled
into one program (estimator.step_program), so a step costs one call from Python.

Compiled code is cached next to the sources (``__pycache__``), or in ``NUMBA_CACHE_DIR`` where
that is set.  The first start after an install compiles (seconds); later starts load the cache.
``NUMBA_CPU_NAME=generic`` makes the cache portable across CPUs (the HIL lane's emulated CPU
reads the host's cache).

Ahead of time (estimator.aot): a process may instead run the kernels of a native extension
built at install (``python -m estimator.aot.build``), chosen before this module is imported
(:func:`estimator.aot.runtime.choose`; ``ESTIMATOR_KERNELS``).  Then numba is not imported:
:func:`kernel` returns the build's :class:`~estimator.aot.runtime.AotKernel`, :func:`scalar`
the plain function (only kernels call scalars, and they are compiled), and :func:`bind` the
extension's entry point.  The build finds the kernels by :func:`trace` (every call from
Python of every :func:`kernel`, with the types of its arguments): no list to keep.
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Callable

from estimator.aot import runtime
from estimator.aot.signature import args_key

log = logging.getLogger("estimator.jit")

_BUILD = runtime.decision()
"""The AOT build this process runs (estimator.aot.runtime), or None for numba's JIT."""

if _BUILD is None:
    import numba

DISABLED = False if _BUILD is not None else bool(numba.config.DISABLE_JIT)
"""True when the kernels run as plain Python (``NUMBA_DISABLE_JIT=1``)."""

KERNELS: list = []
"""Every :func:`kernel` made by numba in this process, in definition order."""

_trace: list | None = None      # (dispatcher, signature text, numba types) while tracing

_OPTIONS = dict(nogil=True, error_model="numpy", fastmath=False)


_cache_warned = False


def _cached(make):
    """``make(cache)`` with the cache on; without it where no cache directory is writable
    (numba raises then), so a read-only install still runs, compiling at every start.  The
    first function without a cache logs one warning; the others (about 40) say nothing."""
    global _cache_warned
    try:
        return make(True)
    except RuntimeError as exc:
        if "cannot cache" not in str(exc):
            raise
        if not _cache_warned:
            _cache_warned = True
            log.warning("compiled-code cache unavailable (%s); every function compiles at each "
                        "start: set NUMBA_CACHE_DIR to a writable directory to start faster", exc)
        return make(False)


def scalar(fn):
    """An equation on floats, inlined into the kernels that call it."""
    if _BUILD is not None:
        return fn
    return _cached(lambda cache: numba.njit(inline="always", cache=cache, **_OPTIONS)(fn))


def kernel(fn):
    """A step over arrays with a leading batch axis, in place; compiled at its first call
    (or the AOT build's compiled code, module doc)."""
    if _BUILD is not None:
        return _BUILD.kernel(fn)
    dispatcher = _cached(lambda cache: numba.njit(cache=cache, **_OPTIONS)(fn))
    if DISABLED:                        # NUMBA_DISABLE_JIT=1: the plain function
        return dispatcher
    KERNELS.append(dispatcher)
    compile_for_args = dispatcher._compile_for_args     # numba calls it for new arg types

    def traced_compile_for_args(*args, **kws):
        _record(dispatcher, args)
        return compile_for_args(*args, **kws)

    dispatcher._compile_for_args = traced_compile_for_args
    return dispatcher


def _record(dispatcher, args: tuple) -> None:
    if _trace is not None:
        _trace.append((dispatcher, args_key(args), tuple(numba.typeof(a) for a in args)))


def trace(run: Callable[[], None]) -> list[tuple]:
    """``run()``, and the calls it made from Python of every :func:`kernel` with arguments of
    new types: (dispatcher, signature text, numba types) each (the AOT build's list)."""
    global _trace
    if _BUILD is not None:
        raise RuntimeError("the kernels of this process are the AOT build's: nothing to trace")
    _trace = []
    try:
        run()
        return _trace
    finally:
        _trace = None


def _maximum(a: float, b: float) -> float:
    """np.maximum on floats: NaN if either is NaN."""
    if a != a or b != b:
        return a + b
    return a if a >= b else b


def _minimum(a: float, b: float) -> float:
    """np.minimum on floats: NaN if either is NaN."""
    if a != a or b != b:
        return a + b
    return a if a <= b else b


maximum = scalar(_maximum)
minimum = scalar(_minimum)


def bind(function, *args) -> Callable[[], None]:
    """``function(*args)`` as a call without arguments: a :func:`kernel` compiled for the
    types of ``args`` and bound to its compiled entry point, any other function (np.copyto)
    with functools.partial.

    Why: a kernel called through numba's dispatcher types every argument at each call, about
    0.75 us per call with arrays and records, 3.3 us and a few hundred bytes allocated (some
    kept) with NamedTuples (module doc); the entry point unboxes the same arguments without
    typing them.  The arguments must stay the same objects: arrays and records allocated once.
    """
    return bind_leading(function, args, ())


def bind_leading(function, fixed: tuple, rest: tuple) -> Callable:
    """``function`` with ``fixed`` bound as its first arguments, called with the others: a
    :func:`kernel` compiled (or taken from the AOT build) for the types of ``fixed`` and of the
    example values ``rest`` (e.g. ``np.int64(0)``, ``np.float64(0.0)``), as :func:`bind` for
    kernels whose last arguments change per call (the CAN decoder's frame fields)."""
    if isinstance(function, runtime.AotKernel):
        entry = function.entry(fixed + rest)
    elif _BUILD is None and isinstance(function, numba.core.registry.CPUDispatcher):
        _record(function, fixed + rest)
        entry = function.compile(tuple(numba.typeof(a) for a in fixed + rest))
    else:
        return functools.partial(function, *fixed)
    bound = _Bound(entry, *fixed)
    bound.kernel = function
    return bound


class _Bound(functools.partial):
    """A kernel's compiled entry point with its arguments (a functools.partial: called as
    fast), that also knows the kernel (``kernel``) for estimator.step_program."""


def bound_parts(call) -> tuple[Callable | None, tuple]:
    """The kernel (numba's dispatcher, or the AOT build's kernel) and the bound arguments of
    a call made by :func:`bind`; for another function bound by :func:`bind`, that function;
    (None, ()) for anything else."""
    if not isinstance(call, functools.partial):
        return None, ()
    return getattr(call, "kernel", call.func), call.args


def is_kernel(function) -> bool:
    """True for a :func:`kernel` of this process (the JIT's or the AOT build's)."""
    if _BUILD is not None:
        return isinstance(function, runtime.AotKernel)
    return not DISABLED and isinstance(function, numba.core.registry.CPUDispatcher)


def compile_function(fn):
    """``fn`` compiled by numba with the kernels' options, cached where a cache can be
    (estimator.step_program's programs: not a :func:`kernel`, so not traced by its calls)."""
    return _cached(lambda cache: numba.njit(cache=cache, **_OPTIONS)(fn))


def compile_entry(dispatcher, args: tuple):
    """The compiled entry point of ``dispatcher`` (a numba function made outside
    :func:`kernel`: estimator.step_program's programs) for the types of ``args``, recorded for
    the AOT build's trace (:func:`trace`) as a kernel's call is.  JIT only."""
    _record(dispatcher, args)
    return dispatcher.compile(tuple(numba.typeof(a) for a in args))


def build() -> runtime.Build | None:
    """The AOT build this process runs, or None for numba's JIT."""
    return _BUILD
