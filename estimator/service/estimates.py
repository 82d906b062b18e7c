"""The estimates of a service run as a table: recorded each cycle, written as CSV, compared
with a truth.

Columns (SI: m/s, rad, rad/s, N): ``t`` (s, the cycle's time on the frames' clock), then
:data:`ESTIMATES` (``vx vy beta yaw_rate roll grade bank fx_fl .. fx_rr fy_fl .. fy_rr``), then
one ``valid_<name>`` (0/1) per facade validity flag (:data:`FLAGS`).  Floats are written with
``repr`` so that a CSV read back is bit-for-bit the run that wrote it.  A replay streams the
same table in chunks (:class:`estimator.service.replay_output.CsvSink`).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from estimator.signals import OUTPUTS, columns

SCALARS: tuple[str, ...] = tuple(o.name for o in OUTPUTS if o.width == 1)
ESTIMATES: tuple[str, ...] = columns(OUTPUTS)
"""Estimate columns, in order (the facade's output block order)."""

FLAGS: tuple[str, ...] = tuple(o.name for o in OUTPUTS)
"""Facade validity flags (``est.valid.<name>``); column ``valid_<name>``."""

UNITS: dict[str, str] = {c: o.unit for o in OUTPUTS for c in columns((o,))}

COLUMNS: tuple[str, ...] = ("t",) + ESTIMATES + tuple(f"valid_{f}" for f in FLAGS)


_FLAG_OF = {c: o.name for o in OUTPUTS for c in columns((o,))}


def flag_of(column: str) -> str:
    """The validity flag that covers estimate ``column`` (``fx_fl`` -> ``fx``)."""
    return _FLAG_OF[column]


class EstimateRecorder:
    """``service.on_cycle`` callback: appends one row of vehicle ``index`` per cycle."""

    def __init__(self, est, index: int = 0) -> None:
        out, valid, i = est.outputs, est.valid, index
        self._reads = [(getattr(out, o.name), i if o.width == 1 else (i, k))
                       for o in OUTPUTS for k in range(o.width)]
        self._flags = [(getattr(valid, f), i) for f in FLAGS]
        self.rows: list[tuple] = []
        # the facade's blocks hold the columns in this order (docs/architecture.md): then one
        # tolist() of a column of each block reads them all (the same floats, a sixth the cost)
        self._out_col, self._valid_col = out.rows[:, i], valid.rows[:, i]
        if not (_in_order(self._reads, self._out_col) and _in_order(self._flags,
                                                                     self._valid_col)):
            self._out_col = None

    def __call__(self, now: float) -> None:
        self.rows.append(self.row(now))

    def row(self, now: float) -> tuple:
        """The row of the estimates as they are now, ``now`` (s) first."""
        if self._out_col is not None:
            return (now, *self._out_col.tolist(), *map(int, self._valid_col.tolist()))
        return (now, *(float(a[j]) for a, j in self._reads),
                *(int(bool(a[j])) for a, j in self._flags))

    def arrays(self) -> dict[str, np.ndarray]:
        """Column name -> array (``valid_*`` as bool)."""
        return rows_to_arrays(self.rows)

    def write_csv(self, path: str | Path) -> None:
        write_csv(path, self.rows)


def _address(a: np.ndarray, j) -> int:
    """Memory address of element ``a[j]``."""
    idx = j if isinstance(j, tuple) else (j,)
    return a.ctypes.data + sum(k * s for k, s in zip(idx, a.strides, strict=True))


def _in_order(reads, column: np.ndarray) -> bool:
    """True when the elements of ``reads`` are the elements of ``column``, in order."""
    return len(reads) == column.shape[0] and all(
        _address(a, j) == _address(column, r) for r, (a, j) in enumerate(reads))


def rows_to_arrays(rows: list[tuple]) -> dict[str, np.ndarray]:
    data = np.array(rows, dtype=float).reshape(len(rows), len(COLUMNS))
    out = {c: data[:, j] for j, c in enumerate(COLUMNS)}
    for f in FLAGS:
        out[f"valid_{f}"] = out[f"valid_{f}"] > 0.5
    return out


def write_csv(path: str | Path, rows: list[tuple]) -> None:
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        for row in rows:
            w.writerow([repr(v) if isinstance(v, float) else v for v in row])


def write_columns(path: str | Path, table: dict[str, np.ndarray]) -> None:
    """A table of equal-length columns (``t`` first, as a truth file) as CSV."""
    cols = list(table)
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for row in zip(*(np.asarray(table[c], float).tolist() for c in cols), strict=True):
            w.writerow([repr(v) for v in row])


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """A CSV with a header row and a ``t`` column (estimates or truth): name -> float array."""
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        rows = [[float(x) for x in r] for r in reader if r]
    data = np.array(rows, dtype=float).reshape(len(rows), len(header))
    return {name: data[:, j] for j, name in enumerate(header)}


def error_table(est: dict[str, np.ndarray], truth: dict[str, np.ndarray],
                skip: float = 0.0) -> list[tuple[str, str, float, float, int]]:
    """RMS and max |estimate - truth| per estimate the truth has a column for.

    The truth is interpolated linearly at the estimates' times; samples where the estimate is
    flagged invalid or not finite, before ``t[0] + skip`` (s, start-up transient) or outside
    the truth's time span are left out.  Rows: (name, unit, rms, max, samples used).
    """
    t = est["t"]
    tt = truth["t"]
    keep_t = (t >= t[0] + skip) & (t >= tt[0]) & (t <= tt[-1]) if len(t) else t.astype(bool)
    rows = []
    for name in ESTIMATES:
        if name not in truth:
            continue
        ref = np.interp(t, tt, truth[name])
        ok = keep_t & np.isfinite(est[name]) & est.get(f"valid_{flag_of(name)}",
                                                        np.ones_like(t, bool)).astype(bool)
        n = int(ok.sum())
        if n == 0:
            rows.append((name, UNITS[name], math.nan, math.nan, 0))
            continue
        err = est[name][ok] - ref[ok]
        rows.append((name, UNITS[name], float(np.sqrt(np.mean(err * err))),
                     float(np.max(np.abs(err))), n))
    return rows


def format_error_table(rows) -> str:
    """The error table as aligned text (angles also in degrees)."""
    lines = [f"{'estimate':<10} {'unit':<6} {'RMS':>12} {'max':>12} {'samples':>8}"]
    for name, unit, rms, mx, n in rows:
        extra = ""
        if unit in ("rad", "rad/s") and math.isfinite(rms):
            d = "deg" if unit == "rad" else "deg/s"
            extra = f"   ({math.degrees(rms):.3g} / {math.degrees(mx):.3g} {d})"
        lines.append(f"{name:<10} {unit:<6} {rms:>12.4g} {mx:>12.4g} {n:>8d}{extra}")
    return "\n".join(lines)


__all__ = ["COLUMNS", "ESTIMATES", "FLAGS", "EstimateRecorder", "error_table",
           "format_error_table", "read_csv", "write_columns", "write_csv"]
