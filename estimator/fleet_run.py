"""Running a fleet of replay jobs (:mod:`estimator.fleet`) on Dask, and its summary table.

:func:`run_fleet` submits one task per log that is not complete yet to a
:class:`dask.distributed.LocalCluster` (``workers`` single-threaded worker processes, one per
core by default) or to the scheduler at ``scheduler`` (``tcp://host:8786``), and returns the
summaries in the jobs' order, the skipped ones from their completion records.  A task that
raises (a bug: :func:`~estimator.fleet.replay_job` turns every bad log into a summary) is
reported as that log's error; the other logs go on.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable
from pathlib import Path

from estimator.fleet import Job, is_complete, replay_job

log = logging.getLogger("estimator.fleet")


def run_fleet(jobs: list[Job], *, scheduler: str | None = None, workers: int | None = None,
              force: bool = False,
              on_done: Callable[[dict], None] | None = None) -> list[dict]:
    """Every job's summary (``skipped`` True for a log whose outputs were complete)."""
    results: dict[str, dict] = {}
    todo = []
    for job in jobs:
        done = None if force else is_complete(job)
        if done is None:
            todo.append(job)
        else:
            results[job.log] = dict(done, skipped=True)
    if todo:
        _submit(todo, results, scheduler, workers, on_done)
    return [results[job.log] for job in jobs]


def _submit(todo: list[Job], results: dict, scheduler: str | None, workers: int | None,
            on_done) -> None:
    from estimator.service.replay_output import require_extra

    dd = require_extra("dask.distributed", scheduler or "fleet replay")
    Client, LocalCluster, as_completed = dd.Client, dd.LocalCluster, dd.as_completed

    cluster = None
    logging.getLogger("distributed").setLevel(logging.WARNING)  # its INFO: every start/stop
    if scheduler is None:
        n = workers or _cores()
        cluster = LocalCluster(n_workers=min(n, len(todo)), threads_per_worker=1,
                               processes=True, dashboard_address=None, memory_limit=0,
                               silence_logs=logging.WARNING)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        log.info("replaying %d logs on %s", len(todo), client.scheduler_info().get(
            "address", scheduler))
        futures = {client.submit(replay_job, job, key=f"replay-{job.log}", pure=False): job
                   for job in todo}
        for fut in as_completed(futures):
            job = futures[fut]
            try:
                summary = fut.result()
            except Exception as exc:  # noqa: BLE001 - one log's failure is that log's row
                summary = {"log": job.log, "status": "error",
                           "error": f"replay failed: {type(exc).__name__}: {exc}"}
            results[job.log] = dict(summary, skipped=False)
            if on_done is not None:
                on_done(results[job.log])
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _cores() -> int:
    """The cores this process may run on (its CPU affinity), one at least."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:          # not on Linux
        return os.cpu_count() or 1


def format_table(summaries: list[dict]) -> str:
    """One line per log: status, frames read/decoded/rejected (by reason), bad lines, cycles,
    segments, speed; then the totals."""
    head = (f"{'log':<28} {'status':<10} {'frames':>9} {'decoded':>9} {'rejected':>8} "
            f"{'bad':>5} {'cycles':>8} {'seg':>4} {'speed':>7}  detail")
    lines = [head]
    total = {"frames": 0, "decoded": 0, "rejected": 0, "bad_lines": 0, "cycles": 0}
    for s in summaries:
        name = Path(s["log"]).name
        status = s["status"] + (" (done)" if s.get("skipped") else "")
        if s["status"] == "error":
            lines.append(f"{name:<28} {status:<10} {s['error']}")
            continue
        for k in total:
            total[k] += s[k]
        speed = s["log_seconds"] / s["wall_seconds"] if s["wall_seconds"] > 0 else 0.0
        detail = "; ".join(x for x in (
            ", ".join(f"{r} {n}" for r, n in s["reasons"].items()),
            f"first bad {s['first_bad']}" if s["bad_lines"] else "",
            f"stopped: {s['stopped']}" if s["stopped"] else "") if x)
        lines.append(f"{name:<28} {status:<10} {s['frames']:>9} {s['decoded']:>9} "
                     f"{s['rejected']:>8} {s['bad_lines']:>5} {s['cycles']:>8} "
                     f"{s['segments']:>4} {speed:>6.0f}x  {detail}")
    n_bad = sum(1 for s in summaries if s["status"] != "ok")
    lines.append(f"{len(summaries)} logs, {n_bad} with errors or data lost: "
                 f"{total['frames']} frames, {total['decoded']} decoded, "
                 f"{total['rejected']} rejected, {total['bad_lines']} bad lines, "
                 f"{total['cycles']} cycles")
    return "\n".join(lines)


__all__ = ["format_table", "run_fleet"]
