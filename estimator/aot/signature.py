"""The argument types of a kernel call, as text, from numpy alone.

The same text is written by the build (which has numba) and read by a process without numba,
so it is made here from what numba's ``typeof`` reads of each value: an array's dtype (a
structured dtype with its field offsets), number of dimensions, layout, writeability and
alignment; a scalar's numpy dtype (a Python float is float64, an int int64, as in numba); a
tuple's class and its items.  Two calls with the same text get the same numba types, so the
compiled entry point of one is the right one for the other.
"""

from __future__ import annotations

import numpy as np


def _layout(a: np.ndarray) -> str:
    """numba's layout letter: C if C-contiguous, else F if Fortran-contiguous, else A."""
    if a.flags.c_contiguous:
        return "C"
    return "F" if a.flags.f_contiguous else "A"


def value_key(value) -> str:
    """The type text of one argument (TypeError for a kind a kernel does not take)."""
    if isinstance(value, np.ndarray):
        flags = ("" if value.flags.writeable else "readonly ") + (
            "" if value.flags.aligned else "unaligned ")
        dtype = value.dtype
        text = dtype.str if dtype.names is None else repr(dtype.descr) + (
            " aligned" if dtype.isalignedstruct else "")
        return f"{flags}array({text}, {value.ndim}d, {_layout(value)})"
    if isinstance(value, tuple):
        cls = type(value)
        items = ", ".join(value_key(v) for v in value)
        return f"{cls.__module__}.{cls.__qualname__}({items})"
    if isinstance(value, (bool, int, float, complex, np.number, np.bool_)):
        return np.asarray(value).dtype.str
    raise TypeError(f"no compiled kernel takes a {type(value).__name__}")


def args_key(args: tuple) -> str:
    """The type text of a call's arguments, in order."""
    return "; ".join(value_key(a) for a in args)
