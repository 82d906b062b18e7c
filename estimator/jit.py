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
NamedTuple a whole-step kernel that takes many arrays.  ``estimator bench step`` at N = 1
(median; 2 shared cores, load 1.1): fused 27.6 us, paper 28.6 us, ekf 19.4 us, wheel 7.0 us.

Compiled code is cached next to the sources (``__pycache__``), or in ``NUMBA_CACHE_DIR`` where
that is set (the systemd unit points it at its CacheDirectory=).  The first start after an
install compiles (seconds); later starts load the cache.  ``NUMBA_CPU_NAME=generic`` makes the
cache portable across CPUs (the HIL lane's emulated CPU reads the host's cache).
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Callable

import numba

log = logging.getLogger("estimator.jit")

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
    return _cached(lambda cache: numba.njit(inline="always", cache=cache, **_OPTIONS)(fn))


def kernel(fn):
    """A step over arrays with a leading batch axis, in place; compiled at its first call."""
    return _cached(lambda cache: numba.njit(cache=cache, **_OPTIONS)(fn))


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
    if isinstance(function, numba.core.registry.CPUDispatcher):
        entry = function.compile(tuple(numba.typeof(a) for a in args))
        return functools.partial(entry, *args)
    return functools.partial(function, *args)
