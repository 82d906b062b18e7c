"""``estimator replay LOG``: the service on a recorded CAN log, in the log's time.

Writes one row of estimates per cycle, streamed as the log is read: ``--out FILE`` (CSV, or
ASAM MDF 4 when it ends in ``.mf4``/``.mdf``) and ``--mdf FILE`` (MDF 4 as well); the columns
are in docs/service.md.  ``--mode all`` runs every observer mode over one decode of the log
and writes one table (a ``mode`` column after ``t``, one row per cycle and mode; in MDF one
channel group per mode).  With ``--truth`` it prints the RMS and maximum errors (per mode);
with ``--plot`` draws them (needs the ``plots`` extra).  The summary says what was read,
decoded, rejected (by reason), stepped and in how many segments.

Several logs, a directory or a glob (``'logs/*.blf'``) with ``--out-dir DIR`` replay a fleet
in parallel on a Dask cluster (estimator/fleet.py: all cores by default, ``--scheduler
ADDRESS`` for a running cluster), resumable (a log whose outputs are complete is skipped), and
print one table of errors and rejections per log.

Exit codes: 0 when every line of every log was read; 3 (:data:`EXIT_DATA_LOST`) when part of
one was not (bad lines skipped, a reader that stopped early, a truncated ``.blf``; in a fleet
also a log that could not be replayed) unless ``--lenient``; 2 for a bad config, a log
python-can cannot open or one without frames (a single log), and with ``--strict`` for the
first bad line.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

from estimator.cli import add_mode_argument
from estimator.errors import ConfigError
from estimator.service_config import DEFAULT_SERVICE

log = logging.getLogger("estimator.replay")

EXIT_DATA_LOST = 3
"""Exit code of a replay that could not read part of its log (without ``--lenient``)."""


def add_parser(sub) -> None:
    p = sub.add_parser("replay", help="run the service on CAN logs (candump .log, .asc, .blf)",
                       description=__doc__.splitlines()[0])
    p.add_argument("logs", nargs="+", metavar="LOG",
                   help="CAN log in any format python-can reads; several, a directory or a "
                        "glob: a fleet (--out-dir)")
    p.add_argument("--config", default=str(DEFAULT_SERVICE), metavar="FILE",
                   help="service config (default: the reference car's, config/service.yaml)")
    p.add_argument("--out", metavar="FILE",
                   help="estimates, one row per cycle: CSV, or MDF 4 for .mf4/.mdf")
    p.add_argument("--mdf", metavar="FILE", help="also write the estimates as ASAM MDF 4")
    p.add_argument("--truth", metavar="CSV",
                   help="truth with a 't' column and estimate columns (vx, vy, beta, ...): "
                        "print the errors")
    p.add_argument("--skip", type=float, default=1.0, metavar="S",
                   help="seconds at the start left out of the errors (default 1)")
    p.add_argument("--plot", metavar="PNG", help="plot estimates (and truth) to a PNG")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_mode_argument(p, also=("all",), also_help="; all: every mode over one decode, one "
                      "table with a mode column")
    fleet = p.add_argument_group("fleets (several logs, a directory or a glob)")
    fleet.add_argument("--out-dir", metavar="DIR", help="outputs of a fleet: DIR/NAME.csv "
                       "(and .mf4), DIR/NAME.done.json once complete")
    fleet.add_argument("--format", default="csv", metavar="F[,F]",
                       help="fleet outputs: csv, mf4 or csv,mf4 (default csv)")
    fleet.add_argument("--scheduler", metavar="ADDRESS",
                       help="a running Dask scheduler (default: a local cluster)")
    fleet.add_argument("--workers", type=int, metavar="N",
                       help="worker processes of the local cluster (default: one per core)")
    fleet.add_argument("--force", action="store_true",
                       help="replay every log, also those whose outputs are complete")
    lost = p.add_mutually_exclusive_group()
    lost.add_argument("--strict", action="store_true",
                      help="stop at the first line that does not parse (exit 2)")
    lost.add_argument("--lenient", action="store_true",
                      help="exit 0 even when part of the log could not be read")
    p.set_defaults(func=run)


def run(args) -> int:
    if args.out_dir or len(args.logs) > 1 or Path(args.logs[0]).is_dir() or any(
            c in args.logs[0] for c in "*?["):
        from estimator.cli.replay_fleet import run_fleet_command

        return run_fleet_command(args)
    return _run_one(args)


def _run_one(args) -> int:
    from estimator.canbus.lint import log_findings
    from estimator.service.replay import Progress, open_log, replay
    from estimator.service.replay_modes import replay_configs

    (log_path,) = args.logs
    if not args.out and not args.mdf:
        raise ConfigError(log_path, "", "give --out FILE (or --mdf FILE) for the estimates")
    if args.plot:
        _require_matplotlib()
        if args.mode == "all":
            raise ConfigError(log_path, "", "--plot draws one mode: give --mode MODE")
    config, also = replay_configs(args.config, args.mode)
    log_findings(config.findings, log)
    truth = _read_truth(args.truth) if args.truth else None
    open_log(log_path).stop()           # fail early (exit 2) on a log python-can cannot read
    progress = None if args.no_progress else Progress(Path(log_path).stat().st_size)
    outs = [x for x in (args.out, args.mdf) if x]
    result = replay(log_path, config, out=outs, strict=args.strict, progress=progress,
                    also=also)
    print(summary(result))
    print(f"estimates written to {', '.join(outs)} ({result.rows} rows"
          f"{f' x {1 + len(also)} modes' if also else ''})")
    if truth is not None or args.plot:
        _errors_and_plot(args, outs, truth, multi=also is not None)
    if result.data_lost:
        read = result.read
        what = "; ".join(x for x in (f"{read.bad_lines} bad lines skipped (first: "
                                     f"{read.first_bad})" if read.bad_lines else "",
                                     read.stopped) if x)
        print(f"{log_path}: part of the log was not read: {what}", file=sys.stderr)
        if not args.lenient:
            return EXIT_DATA_LOST
    return 0


def _errors_and_plot(args, outs: list[str], truth: dict | None, multi: bool) -> None:
    """The error tables (one per mode) against ``truth``, the plot; read back from the CSV
    (or the MDF file when no CSV was written)."""
    from estimator.service.estimates import error_table, format_error_table

    tables = _read_estimates(outs, multi)
    if truth is not None:
        for mode, est in tables.items():
            if multi:
                print(f"mode {mode}:")
            print(format_error_table(error_table(est, truth, skip=args.skip)))
    if args.plot:
        (est,) = tables.values()
        plot_estimates(est, truth, args.plot)
        print(f"plot written to {args.plot}")


def _read_estimates(outs: list[str], multi: bool) -> dict[str, dict]:
    from estimator.service.estimates import read_csv
    from estimator.service.replay_modes import read_mode_csv
    from estimator.service.replay_output import MDF_SUFFIXES, read_mdf

    csvs = [o for o in outs if Path(o).suffix.lower() not in MDF_SUFFIXES]
    if csvs:
        return read_mode_csv(csvs[0]) if multi else {"": read_csv(csvs[0])}
    return read_mdf(outs[0])


def summary(result) -> str:
    """What the replay read, decoded, rejected, stepped: the lines the command prints."""
    from estimator.canbus.decoder import REASONS

    svc, read = result.service, result.read
    dec = svc.dec.stats
    reasons = ", ".join(f"{r} {getattr(dec, r)}" for r in REASONS if getattr(dec, r))
    lines = [
        f"frames: {read.frames} read, {dec.accepted} decoded, {dec.rejected} rejected"
        f"{f' ({reasons})' if reasons else ''}, {dec.unmapped} unmapped; "
        f"{read.bad_lines} bad lines skipped"
        + (f"; reading stopped: {read.stopped}" if read.stopped else ""),
    ]
    lines += _rejection_detail(svc)
    lines.append(f"cycles: {result.cycles} stepped ({svc.steps} estimator steps, "
                 f"{svc.restarts} restarts) in {svc.segments} segment"
                 f"{'s' if svc.segments != 1 else ''}, {result.log_seconds:.2f} s of log in "
                 f"{result.wall_seconds:.2f} s ({result.speed:.0f}x real time)")
    if result.steady_cycles:
        lines.append(f"steady cycles run in one compiled loop: {result.steady_cycles} of "
                     f"{result.cycles}")
    return "\n".join(lines)


def _rejection_detail(service) -> list[str]:
    """Rejections by reason and message/signal (``range: STEERING.SteerAngle 495``)."""
    from estimator.canbus.decoder import format_rejections

    dec = service.dec.stats
    return [f"rejected by reason and signal: {format_rejections(dec, limit=20)}"] if (
        dec.rejected) else []


def _read_truth(path: str) -> dict:
    from estimator.service.estimates import read_csv

    try:
        truth = read_csv(path)
    except (OSError, ValueError, StopIteration) as exc:
        raise ConfigError(path, "", f"truth file unreadable ({exc})") from None
    if "t" not in truth:
        raise ConfigError(path, "t", "truth file needs a 't' column (s)")
    return truth


def _require_matplotlib() -> None:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        print("error: --plot needs matplotlib: pip install 'vse4wid[plots]'", file=sys.stderr)
        raise SystemExit(1) from None


def plot_estimates(est: dict, truth: dict | None, path: str) -> None:
    """Velocities, sideslip, yaw rate and roll against time (and the truth), one PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    rows = (("vx", "v_x [m/s]", 1.0), ("vy", "v_y [m/s]", 1.0),
            ("beta", "beta [deg]", 180 / np.pi), ("yaw_rate", "r [deg/s]", 180 / np.pi),
            ("roll", "roll [deg]", 180 / np.pi))
    fig, axes = plt.subplots(len(rows), 1, figsize=(9, 2.2 * len(rows)), sharex=True)
    for ax, (key, label, scale) in zip(axes, rows, strict=True):
        if truth is not None and key in truth:
            ax.plot(truth["t"], truth[key] * scale, color="black", lw=1.8, label="truth")
        ax.plot(est["t"], est[key] * scale, lw=1.0, label="estimate")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("log time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
