"""Named state and parameters for compiled observers: one block of rows, one record.

State: an observer's per-vehicle state is one (width, n) float array whose rows are named by a
layout ``((name, width), ...)``.  A width-1 entry is the row (n,), a width-4 entry four rows
(4, n), wheel-major as the variants' per-wheel arrays.  Python reads and writes the named
views (``state.eps``); a kernel takes the whole block as one argument and indexes it with the
row constants of :func:`row_starts` (``state[EPS, k]``, ``state[VXI + i, k]``), so two entries
can no more be swapped at a call site than two attribute names.

Parameters: an observer's constants and gains are one numpy record (a structured array of one
element, :func:`record`) that kernels read by field name (``p = params[0]; p.slip_tol``).
numba types the fields (float, int, (4,) float arrays); the variants call the kernels through
:func:`estimator.jit.bind` (its docstring has the cost of each way of calling).
"""

from __future__ import annotations

import numpy as np

from estimator import jit


def row_starts(layout: tuple[tuple[str, int], ...]) -> tuple[int, ...]:
    """The first row of each entry of ``layout``, in order (the kernels' row constants)."""
    starts, row = [], 0
    for _, width in layout:
        starts.append(row)
        row += width
    return tuple(starts)


class Block:
    """Named views into one preallocated (width, n) float array ``rows``.

    ``initial`` maps entry names to the value they restart at (default 0); :meth:`restart`
    restores entries to it.  Attributes cannot be rebound: write in place."""

    def __init__(self, layout: tuple[tuple[str, int], ...], n: int,
                 initial: dict[str, float] | None = None) -> None:
        initial = dict(initial or {})
        names = tuple(name for name, _ in layout)
        unknown = set(initial) - set(names)
        if unknown:
            raise KeyError(f"initial values for entries not in the layout: {sorted(unknown)}")
        rows = np.zeros((sum(width for _, width in layout), n))
        views = {}
        for (name, width), start in zip(layout, row_starts(layout), strict=True):
            views[name] = rows[start] if width == 1 else rows[start:start + width]
        object.__setattr__(self, "rows", rows)
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "_initial", {name: float(initial.get(name, 0.0))
                                              for name in names})
        object.__setattr__(self, "_views", views)
        for name, view in views.items():
            object.__setattr__(self, name, view)
        self.restart()

    def restart(self, names: tuple[str, ...] | None = None, mask: np.ndarray | None = None,
                ) -> None:
        """Entries ``names`` (default all) back to their initial values, for every vehicle or
        where ``mask`` (n,) is True."""
        for name in self.names if names is None else names:
            view = self._views[name]
            if mask is None:
                view[...] = self._initial[name]
            else:
                view[..., mask] = self._initial[name]

    def __setattr__(self, name, value):
        raise AttributeError(f"{name}: write in place, e.g. state.{name}[...] = value")


def record(dtype: np.dtype, **values) -> np.ndarray:
    """A one-element structured array of ``dtype`` with every field set from ``values``
    (a field missing or not in the dtype is an error: a kernel would read a zero)."""
    fields = set(dtype.names)
    if set(values) != fields:
        raise KeyError(f"fields missing: {sorted(fields - set(values))}, "
                       f"unknown: {sorted(set(values) - fields)}")
    out = np.zeros(1, dtype=dtype)
    for name, value in values.items():
        out[name][0] = value
    # With NUMBA_DISABLE_JIT=1 the kernels run as plain Python, where ``params[0].field`` needs
    # numpy's record type; compiled, a plain structured array dispatches about 7x faster than
    # a recarray (0.9 against 6.6 us per call on a one-line kernel), so it stays plain then.
    return out.view(np.recarray) if jit.DISABLED else out


def wheels(values) -> np.ndarray:
    """Four per-wheel values as a (4,) float array (a record's per-wheel field)."""
    return np.asarray(values, dtype=float).reshape(4)
