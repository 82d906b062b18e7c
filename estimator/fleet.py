"""Fleet replay: many logs through :func:`estimator.service.replay.replay`, in parallel on Dask.

``estimator replay DIR|GLOB|LOG... --out-dir OUT`` (more than one log, a directory or a glob)
replays each log in a worker process of a Dask cluster: by default a
:class:`dask.distributed.LocalCluster` of one single-threaded worker process per core
(``--workers N`` to change it), or the cluster of ``--scheduler ADDRESS``.  A log is one task;
the workers load the service config themselves (once per process) from the path the client
checked, so a real cluster needs the config and the logs at the same paths on every worker.

Outputs, per log ``NAME`` (its file name, suffix included): ``OUT/NAME.csv`` and/or
``OUT/NAME.mf4`` (``--format``), then ``OUT/NAME.done.json``, the **completion record**.  The
outputs are written under temporary names and renamed into place when the replay has
finished; the record is written (also by rename) after them, and holds the log's size and
mtime, a fingerprint of the configuration (the mode and the bytes of service.yaml, the vehicle
and observer files and every DBC), the outputs' names and sizes, and the log's summary.  A
later run skips a log whose record matches all of these (``--force`` replays all), so an
interrupted fleet resumes where it stopped and a changed config or log is replayed again.
A log that could not be replayed (empty, unreadable) gets no record and is retried.
"""

from __future__ import annotations

import glob
import hashlib
import json
import os
from dataclasses import asdict, dataclass
from functools import lru_cache
from pathlib import Path

from estimator.errors import ConfigError

LOG_SUFFIXES = (".log", ".asc", ".blf", ".trc", ".mf4", ".csv")
"""The log formats python-can reads (a directory is searched for these, not recursively)."""

FORMATS = ("csv", "mf4")


def find_logs(specs: list[str]) -> list[Path]:
    """The logs named by ``specs``: files, directories (their logs by suffix) or glob patterns;
    in order, each once.  ConfigError for a spec that names no log, or two logs of one name."""
    found: dict[Path, None] = {}
    for spec in specs:
        if any(c in spec for c in "*?["):
            hits = [Path(p) for p in sorted(glob.glob(spec, recursive=True))
                    if Path(p).is_file()]
        elif Path(spec).is_dir():
            hits = sorted(p for p in Path(spec).iterdir()
                          if p.is_file() and p.suffix.lower() in LOG_SUFFIXES)
        else:
            hits = [Path(spec)]
        if not hits:
            raise ConfigError(spec, "", "no CAN logs there")
        found.update(dict.fromkeys(p.resolve() for p in hits))
    names: dict[str, Path] = {}
    for p in found:
        if p.name in names:
            raise ConfigError(str(p), "", f"two logs named {p.name} (also {names[p.name]}): "
                              "their outputs would collide in the output directory")
        names[p.name] = p
    return list(found)


@dataclass(frozen=True)
class Job:
    """One log's replay, as sent to a worker."""

    log: str
    config: str
    mode: str | None
    out_dir: str
    formats: tuple[str, ...]
    strict: bool = False
    fingerprint: str = ""


def config_fingerprint(config, mode: str | None) -> str:
    """sha256 of the mode and the bytes of every file the loaded ``config`` was read from."""
    files = {config.source, config.vehicle.source, config.observer.source,
             config.outputs.path} | {m.source for m in config.inputs.messages.values()}
    h = hashlib.sha256(f"mode={mode}\n".encode())
    for f in sorted(x for x in files if x):
        h.update(f.encode() + b"\n" + Path(f).read_bytes())
    return h.hexdigest()


def outputs_of(job: Job) -> list[Path]:
    name = Path(job.log).name
    return [Path(job.out_dir) / f"{name}.{fmt}" for fmt in job.formats]


def record_of(job: Job) -> Path:
    return Path(job.out_dir) / f"{Path(job.log).name}.done.json"


def _log_stamp(path: str) -> dict:
    st = os.stat(path)
    return {"path": path, "size": st.st_size, "mtime_ns": st.st_mtime_ns}


def is_complete(job: Job) -> dict | None:
    """The summary of the completion record of ``job`` if it is complete (module docstring),
    else None."""
    try:
        rec = json.loads(record_of(job).read_text(encoding="utf-8"))
        if rec["log"] != _log_stamp(job.log) or rec["fingerprint"] != job.fingerprint:
            return None
        outs = {Path(job.out_dir, n): size for n, size in rec["outputs"].items()}
        if set(outs) != set(outputs_of(job)):
            return None
        if any(not p.is_file() or p.stat().st_size != size for p, size in outs.items()):
            return None
        return rec["summary"]
    except (OSError, ValueError, KeyError, TypeError):
        return None


@lru_cache(maxsize=8)
def _configs(path: str, mode: str | None):
    from estimator.service.replay_modes import replay_configs

    return replay_configs(path, mode)


def replay_job(job: Job) -> dict:
    """Replay one log (in a worker): outputs, then the completion record; the log's summary
    (:func:`summary_of`).  A log that cannot be replayed is a summary with ``status`` error."""
    from estimator.service.replay import replay

    finals = outputs_of(job)
    temps = [p.with_name(f".{p.stem}.partial{p.suffix}") for p in finals]
    try:
        config, also = _configs(job.config, job.mode)
        result = replay(job.log, config, out=temps, strict=job.strict, also=also)
    except ConfigError as exc:
        for t in temps:
            t.unlink(missing_ok=True)
        return {"log": job.log, "status": "error", "error": str(exc)}
    for t, f in zip(temps, finals, strict=True):
        os.replace(t, f)
    summary = summary_of(job.log, result)
    record = {"log": _log_stamp(job.log), "fingerprint": job.fingerprint,
              "outputs": {f.name: f.stat().st_size for f in finals}, "summary": summary,
              "job": asdict(job)}
    tmp = record_of(job).with_suffix(".partial")
    tmp.write_text(json.dumps(record, indent=1), encoding="utf-8")
    os.replace(tmp, record_of(job))
    return summary


def summary_of(log: str, result) -> dict:
    """One log's row of the fleet table: what was read, decoded, rejected (by reason), stepped."""
    from estimator.canbus.decoder import REASONS

    dec, read, svc = result.service.dec.stats, result.read, result.service
    return {"log": log, "status": "data lost" if result.data_lost else "ok",
            "frames": read.frames, "decoded": dec.accepted, "rejected": dec.rejected,
            "reasons": {r: getattr(dec, r) for r in REASONS if getattr(dec, r)},
            "unmapped": dec.unmapped, "bad_lines": read.bad_lines, "first_bad": read.first_bad,
            "stopped": read.stopped, "cycles": result.cycles, "steps": svc.steps,
            "restarts": svc.restarts, "segments": svc.segments,
            "log_seconds": result.log_seconds, "wall_seconds": result.wall_seconds}


__all__ = ["FORMATS", "LOG_SUFFIXES", "Job", "config_fingerprint", "find_logs",
           "is_complete", "replay_job", "summary_of"]
