"""The CSV kernel (estimator.service.csv_kernel) writes every float as ``repr`` does, and the
CSV sink's rows are csv.writer's rows of the same values, one mode or several."""

from __future__ import annotations

import csv
import io
import math

import numpy as np

from estimator.service.csv_kernel import POW5_INV_SPLIT, POW5_SPLIT, csv_rows, row_capacity
from estimator.service.estimates import COLUMNS, ESTIMATES, FLAGS
from estimator.service.replay_output import CsvSink


def _reprs(xs) -> list[str]:
    """The kernel's text of each float of ``xs`` (one row each, no values, no flags)."""
    t = np.ascontiguousarray(xs, np.float64)
    out = np.zeros(row_capacity(len(t), 0, 0, 0), np.uint8)
    n = csv_rows(t.view(np.uint64), np.zeros((1, len(t), 0), np.uint64),
                 np.zeros((1, len(t), 0), np.bool_), np.zeros((1, 1), np.uint8),
                 np.zeros(1, np.int64), out, POW5_SPLIT, POW5_INV_SPLIT)
    return out[:n].tobytes().decode().split("\r\n")[:-1]


def _cases() -> np.ndarray:
    rng = np.random.default_rng(0)
    special = [0.0, -0.0, math.inf, -math.inf, math.nan, 5e-324, -5e-324,
               2.2250738585072014e-308, 2.225073858507201e-308, 1.7976931348623157e308,
               0.1, 0.2, 0.3, 1 / 3, 2 / 3, 1e-4, 9.999999999999999e-05, 1e-5, 1e15, 1e16,
               9999999999999998.0, 1e17, 1e22, 1e23, 9007199254740991.0, 9007199254740992.0,
               123456789012345680.0, 100.0, 0.5, 1.5, 2.5]
    powers = [2.0 ** k for k in range(-1074, 1024)] + [10.0 ** k for k in range(-323, 309)]
    near = [np.nextafter(x, d) for x in powers[::3] for d in (0.0, math.inf)]
    decimals = [float(f"{m}e{e}") for m in range(1, 1000, 13) for e in range(-25, 25)]
    bits = rng.integers(0, 1 << 64, 200_000, dtype=np.uint64).view(np.float64)  # NaNs too
    scaled = rng.normal(size=50_000) * 10.0 ** rng.integers(-12, 12, 50_000)
    rounded = np.concatenate([np.round(rng.normal(size=10_000) * 100, d) for d in range(6)])
    halves = np.arange(-4000, 4000) / 8
    ints = rng.integers(0, 1 << 53, 20_000).astype(float) + 2.0 ** 53 * (rng.random(20_000)
                                                                         < 0.5)
    return np.concatenate([special, powers, near, decimals, bits, scaled, rounded,
                           halves, ints])


def test_every_float_is_written_as_repr_writes_it():
    xs = _cases()
    assert _reprs(xs) == [repr(x) for x in xs.tolist()]


def _sink_text(tmp_path, parts, multi):
    sink = CsvSink(tmp_path / "k.csv", multi_mode=multi)
    sink.interleave(parts)
    sink.interleave([(m, t[:0], v[:0], f[:0]) for m, t, v, f in parts])    # nothing
    sink.close()
    return (tmp_path / "k.csv").read_bytes()


def _writer_text(parts, multi):
    fh = io.StringIO(newline="")
    w = csv.writer(fh)
    w.writerow(COLUMNS[:1] + (("mode",) if multi else ()) + COLUMNS[1:])
    for k, now in enumerate(parts[0][1].tolist()):
        for mode, _, values, flags in parts:
            w.writerow([repr(now)] + ([mode] if multi else [])
                       + [repr(v) for v in values[k].tolist()] + [int(b) for b in flags[k]])
    return fh.getvalue().encode()


def test_the_sinks_rows_are_csv_writers_rows_one_mode_or_several(tmp_path):
    rng = np.random.default_rng(1)
    k = 300
    t = np.arange(k) * 0.01 + 0.0002
    parts = []
    for mode in ("fused", "paper", "ekf"):
        values = rng.normal(size=(k, len(ESTIMATES))) * 10.0 ** rng.integers(-6, 6)
        values[::7, 3] = np.nan
        values[::11, 5] = -0.0
        parts.append((mode, t, values, rng.random((k, len(FLAGS))) < 0.5))
    assert _sink_text(tmp_path, parts[:1], False) == _writer_text(parts[:1], False)
    assert _sink_text(tmp_path, parts, True) == _writer_text(parts, True)
