"""Where a replay's estimates go: rows gathered in fixed-size chunks, written streaming as CSV
and/or ASAM MDF 4.

:class:`RowChunks` is the ``service.on_cycle`` callback: each cycle copies the estimator's
output and validity columns into a preallocated chunk (two numpy copies, no Python per value);
a full chunk is handed to every sink and reused, so memory does not grow with the log.

Sinks (``write(t, values, flags, mode)`` per chunk, ``close()``):

* :class:`CsvSink`: the estimates table of :mod:`estimator.service.estimates` (header
  :data:`~estimator.service.estimates.COLUMNS`, floats as ``repr`` writes them, flags 0/1,
  ``\\r\\n``), byte for byte what :func:`~estimator.service.estimates.write_csv` writes of
  the same rows, formatted by one kernel call per chunk (:mod:`estimator.service.csv_kernel`).
  With several modes (``replay --mode all``) a ``mode`` column (the mode's name) follows
  ``t`` and each cycle has one row per mode, in :data:`estimator.variants.VARIANTS` order;
* :class:`MdfSink`: one MDF 4 file (asammdf), one channel group per mode (its name the group's
  comment and acquisition name), master channel ``t`` (s), a channel per estimate with its SI
  unit and a ``valid_<flag>`` channel (uint8) per flag; data blocks are appended per chunk
  (``MDF.extend``) and written to ``path`` at :meth:`MdfSink.close`.

:func:`sinks_for` picks them from paths: ``.mf4``/``.mdf`` is MDF 4, anything else CSV.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from estimator.service.csv_kernel import POW5_INV_SPLIT, POW5_SPLIT, csv_rows, row_capacity
from estimator.service.estimates import COLUMNS, ESTIMATES, FLAGS, UNITS

CHUNK = 4096
"""Rows per chunk (cycles): 4096 x 37 floats is about 1.2 MB."""

MDF_SUFFIXES = (".mf4", ".mdf")


class CsvSink:
    """The estimates table as CSV (module docstring); ``multi_mode`` adds the ``mode`` column."""

    def __init__(self, path: str | Path, multi_mode: bool = False) -> None:
        self.path = Path(path)
        self._fh = open(self.path, "wb")  # noqa: SIM115 - close()
        header = COLUMNS[:1] + (("mode",) if multi_mode else ()) + COLUMNS[1:]
        self._fh.write((",".join(header) + "\r\n").encode())     # csv.writer's header line
        self._multi = multi_mode
        self._out = np.zeros(0, np.uint8)

    def interleave(self, parts: list[tuple[str, np.ndarray, np.ndarray, np.ndarray]]) -> None:
        """``(mode, t, values, flags)`` chunks of the same cycles, one per mode: ``t`` (k,),
        ``values`` (k, len(ESTIMATES)), ``flags`` (k, len(FLAGS)) bool; one row per cycle
        and mode, formatted by one kernel call (:mod:`estimator.service.csv_kernel`: each
        float as ``repr`` writes it)."""
        t = np.ascontiguousarray(parts[0][1], np.float64)
        if not t.shape[0]:
            return
        values = np.ascontiguousarray(np.stack([p[2] for p in parts]), np.float64)
        flags = np.ascontiguousarray(np.stack([p[3] for p in parts]), np.bool_)
        leads = [f"{p[0]},".encode() if self._multi else b"" for p in parts]
        width = max(len(x) for x in leads)
        lead = np.zeros((len(parts), max(width, 1)), np.uint8)
        for m, x in enumerate(leads):
            lead[m, :len(x)] = np.frombuffer(x, np.uint8)
        sizes = np.array([len(x) for x in leads], np.int64)
        need = row_capacity(t.shape[0] * len(parts), values.shape[2], flags.shape[2], width)
        if self._out.shape[0] < need:
            self._out = np.zeros(need, np.uint8)
        n = csv_rows(t.view(np.uint64), values.view(np.uint64), flags, lead, sizes, self._out,
                     POW5_SPLIT, POW5_INV_SPLIT)
        self._fh.write(self._out[:n].tobytes())

    def close(self) -> None:
        self._fh.close()


class MdfSink:
    """The estimates as ASAM MDF 4 through asammdf (module docstring)."""

    def __init__(self, path: str | Path) -> None:
        MDF = require_extra("asammdf", path).MDF

        self.path = Path(path)
        self._mdf = MDF(version="4.10")
        self._groups: dict[str, int] = {}

    def write(self, t: np.ndarray, values: np.ndarray, flags: np.ndarray, mode: str) -> None:
        columns = [np.ascontiguousarray(values[:, j]) for j in range(values.shape[1])]
        columns += [flags[:, j].astype(np.uint8) for j in range(flags.shape[1])]
        t = np.ascontiguousarray(t)
        index = self._groups.get(mode)
        if index is None:
            self._groups[mode] = self._append_group(t, columns, mode)
            return
        self._mdf.extend(index, [(t, None)] + [(c, None) for c in columns])

    def _append_group(self, t: np.ndarray, columns: list[np.ndarray], mode: str) -> int:
        from asammdf import Signal

        names = list(ESTIMATES) + [f"valid_{f}" for f in FLAGS]
        signals = [Signal(samples=c, timestamps=t, name=name, unit=UNITS.get(name, ""),
                          comment=f"{mode}: {name}")
                   for name, c in zip(names, columns, strict=True)]
        self._mdf.append(signals, acq_name=mode, comment=f"vse4wid estimates, mode {mode}")
        return len(self._mdf.groups) - 1

    def interleave(self, parts) -> None:
        for mode, t, values, flags in parts:
            self.write(t, values, flags, mode)

    def close(self) -> None:
        if not self._groups:         # a replay with no cycle: the channels, without samples
            self.write(np.zeros(0), np.zeros((0, len(ESTIMATES))),
                       np.zeros((0, len(FLAGS)), bool), "estimates")
        self._mdf.save(self.path, overwrite=True)
        self._mdf.close()


def require_extra(module: str, what):
    """Import ``module`` of the ``replay`` extra; a ConfigError on ``what`` naming the extra."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        from estimator.errors import ConfigError

        raise ConfigError(str(what), "", f"needs {module}: pip install 'vse4wid[replay]'"
                          ) from None


def sinks_for(paths, multi_mode: bool = False) -> list:
    """A sink per path: MDF 4 for ``.mf4``/``.mdf``, CSV otherwise."""
    return [MdfSink(p) if Path(p).suffix.lower() in MDF_SUFFIXES else CsvSink(p, multi_mode)
            for p in paths]


def read_mdf(path: str | Path) -> dict[str, dict[str, np.ndarray]]:
    """An MDF 4 file of :class:`MdfSink`: mode -> column (``t`` first) -> float array."""
    from asammdf import MDF

    names = list(ESTIMATES) + [f"valid_{f}" for f in FLAGS]
    out = {}
    with MDF(path) as mdf:
        for index, group in enumerate(mdf.groups):
            mode = group.channel_group.acq_name or str(index)
            sigs = [mdf.get(name, group=index) for name in names]
            table = {"t": np.asarray(sigs[0].timestamps, float)}
            table.update({name: np.asarray(sig.samples, float)
                          for name, sig in zip(names, sigs, strict=True)})
            out[mode] = table
    return out


class RowChunks:
    """``service.on_cycle`` callback: one row per estimator in ``ests`` ((mode, Estimator),
    vehicle 0) per cycle into preallocated chunks, flushed to ``sinks`` when full."""

    def __init__(self, ests, sinks, chunk: int = CHUNK) -> None:
        self.ests = list(ests)
        self.sinks = list(sinks)
        self.rows = 0                   # cycles recorded
        self.seconds = 0.0
        """Time (perf_counter) spent in the sinks."""
        self._k = 0
        self._chunk = chunk
        self._t = np.zeros(chunk)
        n_out, n_flag = len(ESTIMATES), len(FLAGS)
        self._values = [np.zeros((chunk, n_out)) for _ in self.ests]
        self._flags = [np.zeros((chunk, n_flag), bool) for _ in self.ests]
        self._columns = []
        for mode, est in self.ests:
            out, valid = est.outputs.rows[:, 0], est.valid.rows[:, 0]
            if out.shape[0] != n_out or valid.shape[0] != n_flag:
                raise ValueError(f"{mode}: the facade's blocks are not the estimates table")
            self._columns.append((out, valid))

    def __call__(self, now: float) -> None:
        k = self._k
        self._t[k] = now
        for (out, valid), values, flags in zip(self._columns, self._values, self._flags,
                                               strict=True):
            values[k] = out
            flags[k] = valid
        self.filled(k + 1)

    def chunk(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        """The chunk of the one estimator (t, values, flags) and its next free row, for a
        caller that writes rows itself (estimator.service.replay_cycles), then :meth:`filled`."""
        if len(self.ests) != 1:
            raise ValueError("the chunk of one estimator: this one records several")
        return self._t, self._values[0], self._flags[0], self._k

    def filled(self, row: int) -> None:
        """The rows up to ``row`` are written: counted, and the chunk flushed when full."""
        self.rows += row - self._k
        self._k = row
        if row == self._chunk:
            self.flush()

    def flush(self) -> None:
        k = self._k
        if k == 0:
            return
        parts = [(mode, self._t[:k], values[:k], flags[:k])
                 for (mode, _), values, flags in zip(self.ests, self._values, self._flags,
                                                     strict=True)]
        started = time.perf_counter()
        for sink in self.sinks:
            sink.interleave(parts)
        self.seconds += time.perf_counter() - started
        self._k = 0

    def close(self) -> None:
        """Write what is left, then close every sink."""
        try:
            self.flush()
        finally:
            for sink in self.sinks:
                sink.close()


__all__ = ["CHUNK", "CsvSink", "MdfSink", "RowChunks", "read_mdf", "require_extra", "sinks_for"]
