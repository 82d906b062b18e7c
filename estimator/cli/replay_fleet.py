"""``estimator replay DIR|GLOB|LOG... --out-dir OUT``: a fleet of logs (estimator/fleet.py)."""

from __future__ import annotations

import logging
import sys
from pathlib import Path

from estimator.errors import ConfigError

log = logging.getLogger("estimator.replay")


def run_fleet_command(args) -> int:
    from estimator.canbus.lint import log_findings
    from estimator.cli.replay import EXIT_DATA_LOST
    from estimator.fleet import FORMATS, Job, config_fingerprint, find_logs
    from estimator.fleet_run import format_table, run_fleet
    from estimator.service.replay_modes import replay_configs

    if not args.out_dir:
        raise ConfigError(args.logs[0], "", "several logs, a directory or a glob need "
                          "--out-dir DIR for their outputs")
    for flag in ("out", "mdf", "truth", "plot"):
        if getattr(args, flag):
            raise ConfigError(args.out_dir, "", f"--{flag} is for one log; a fleet writes "
                              "DIR/NAME.csv (--format csv,mf4)")
    formats = tuple(f.strip() for f in args.format.split(",") if f.strip())
    bad = [f for f in formats if f not in FORMATS]
    if bad or not formats:
        raise ConfigError("--format", "", f"{args.format!r}: give csv, mf4 or csv,mf4")
    config, _ = replay_configs(args.config, args.mode)    # checked here: exit 2, not per log
    log_findings(config.findings, log)
    logs = find_logs(args.logs)
    out_dir = Path(args.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    fingerprint = config_fingerprint(config, args.mode)
    jobs = [Job(log=str(p), config=str(Path(args.config).resolve()), mode=args.mode,
                out_dir=str(out_dir.resolve()), formats=formats, strict=args.strict,
                fingerprint=fingerprint) for p in logs]

    def progress(summary: dict) -> None:
        if not args.no_progress:
            print(f"replay: {Path(summary['log']).name}: {summary['status']}", file=sys.stderr)

    summaries = run_fleet(jobs, scheduler=args.scheduler, workers=args.workers,
                          force=args.force, on_done=progress)
    print(format_table(summaries))
    skipped = sum(1 for s in summaries if s.get("skipped"))
    print(f"outputs in {out_dir} ({len(jobs) - skipped} replayed, {skipped} already complete)")
    if any(s["status"] != "ok" for s in summaries) and not args.lenient:
        return EXIT_DATA_LOST
    return 0
