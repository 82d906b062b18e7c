"""``estimator replay LOG``: the service on a recorded CAN log, in the log's time.

Writes one CSV row of estimates per cycle (docs/service.md has the columns), streamed as the
log is read; with ``--truth`` prints the RMS and maximum errors; with ``--plot`` draws them
(needs the ``plots`` extra).  The summary says what was read, decoded, rejected (by reason),
stepped and in how many segments.

Exit codes: 0 when every line of the log was read; 3 (:data:`EXIT_DATA_LOST`) when part of it
was not (bad lines skipped, a reader that stopped early, a truncated ``.blf``) unless
``--lenient``; 2 for a bad config, a log python-can cannot open or one without frames, and
with ``--strict`` for the first bad line.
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
    p = sub.add_parser("replay", help="run the service on a CAN log (candump .log, .asc, .blf)",
                       description=__doc__.splitlines()[0])
    p.add_argument("log", metavar="LOG", help="CAN log in any format python-can reads")
    p.add_argument("--config", default=str(DEFAULT_SERVICE), metavar="FILE",
                   help="service config (default: the reference car's, config/service.yaml)")
    p.add_argument("--out", required=True, metavar="CSV", help="estimates, one row per cycle")
    p.add_argument("--truth", metavar="CSV",
                   help="truth with a 't' column and estimate columns (vx, vy, beta, ...): "
                        "print the errors")
    p.add_argument("--skip", type=float, default=1.0, metavar="S",
                   help="seconds at the start left out of the errors (default 1)")
    p.add_argument("--plot", metavar="PNG", help="plot estimates (and truth) to a PNG")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_mode_argument(p)
    lost = p.add_mutually_exclusive_group()
    lost.add_argument("--strict", action="store_true",
                      help="stop at the first line that does not parse (exit 2)")
    lost.add_argument("--lenient", action="store_true",
                      help="exit 0 even when part of the log could not be read")
    p.set_defaults(func=run)


def run(args) -> int:
    from estimator.canbus.lint import log_findings
    from estimator.service.estimates import error_table, format_error_table, read_csv
    from estimator.service.replay import Progress, open_log, replay
    from estimator.service_config import load_service_config

    if args.plot:
        _require_matplotlib()
    config = load_service_config(args.config, mode=args.mode)
    log_findings(config.findings, log)
    truth = _read_truth(args.truth) if args.truth else None
    open_log(args.log).stop()           # fail early (exit 2) on a log python-can cannot read
    progress = None if args.no_progress else Progress(Path(args.log).stat().st_size)
    result = replay(args.log, config, out=args.out, strict=args.strict, progress=progress)
    print(summary(result))
    print(f"estimates written to {args.out} ({result.rows} rows)")
    if truth is not None or args.plot:
        est = read_csv(args.out)
        if truth is not None:
            print(format_error_table(error_table(est, truth, skip=args.skip)))
        if args.plot:
            plot_estimates(est, truth, args.plot)
            print(f"plot written to {args.plot}")
    if result.data_lost:
        read = result.read
        what = "; ".join(x for x in (f"{read.bad_lines} bad lines skipped (first: "
                                     f"{read.first_bad})" if read.bad_lines else "",
                                     read.stopped) if x)
        print(f"{args.log}: part of the log was not read: {what}", file=sys.stderr)
        if not args.lenient:
            return EXIT_DATA_LOST
    return 0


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
