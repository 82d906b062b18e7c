"""The kernels compiled ahead of time: one native extension, so a process runs no JIT.

Why: numba compiles a kernel into memory it writes and then makes executable, and loads its
cache with pickle from a writable directory.  A service with ``MemoryDenyWriteExecute=yes``
(docs/service.md) can do neither; it imports the kernels as machine code instead.

* :mod:`estimator.aot.build` (``python -m estimator.aot.build``, or the install hook
  :mod:`estimator.aot.hook`) runs the facade of every variant under the JIT, takes every
  signature each :func:`estimator.jit.kernel` was compiled for (so a new kernel needs no list),
  and compiles them with ``numba.pycc`` into ``_kernels*.so`` beside ``kernels.json`` (the
  index: entry point per kernel and argument types, and a SHA-256 of every source file the
  kernels read).
* :mod:`estimator.aot.runtime` selects the kernels of a process: ``jit`` (the default, for
  development), ``auto`` (the build when it is present and not stale, else the JIT; the
  daemon's default), ``aot`` (the build or a start-up error).  The environment variable
  ``ESTIMATOR_KERNELS`` overrides the default.

This package imports nothing outside the standard library at import time (the install hook
imports it in a build environment that may lack numba).
"""

KERNELS_ENV = "ESTIMATOR_KERNELS"
"""Environment variable naming the kernels of a process: jit, auto or aot."""

DIRECTORY_ENV = "ESTIMATOR_AOT_DIR"
"""Environment variable naming the directory of the build (default: this package's)."""

MODES = ("jit", "auto", "aot")
"""The values of :data:`KERNELS_ENV` (module doc)."""

EXTENSION = "_kernels"
"""Module name of the compiled extension, in this package."""

INDEX = "kernels.json"
"""The extension's index, in this package's directory."""
