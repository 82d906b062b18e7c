"""``estimator`` command line.  Each subcommand is its own module in this package with an
``add_parser(subparsers)`` hook that registers its arguments and sets ``func(args) -> int``.
A new subcommand is one module and one line in :data:`SUBCOMMANDS`.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from estimator.errors import EXIT_CONFIG, ConfigError

SUBCOMMANDS: tuple[str, ...] = (
    "bench",
    "calibration",
    "check_config",
    "config_export",
    "demo",
    "gains",
    "run",
    "replay",
    "sim",
)
"""Module names under ``estimator.cli``, in the order ``--help`` lists them."""


def add_mode_argument(parser: argparse.ArgumentParser, *, also: tuple[str, ...] = (),
                      also_help: str = "") -> None:
    """``--mode MODE``: the observer mode to run instead of the observer file's (run, replay,
    demo, check-config pass it to ``load_service_config(mode=...)``); ``also``: more choices
    (replay's ``all``), described by ``also_help``."""
    from estimator.variants import VARIANTS

    parser.add_argument("--mode", choices=(*VARIANTS, *also), metavar="MODE",
                        help="observer mode to run instead of the observer file's mode: "
                             f"{', '.join(VARIANTS)} (only that mode's gains are read and "
                             f"checked){also_help}")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="estimator",
        description="Vehicle state estimator for 4WID electric vehicles, as a CAN-bus service.",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in SUBCOMMANDS:
        importlib.import_module(f"estimator.cli.{name}").add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    from estimator.aot import runtime

    argv = list(sys.argv[1:] if argv is None else argv)
    command = next((a for a in argv if not a.startswith("-")), None)
    if command == "run":    # before python-can is imported (the subcommands import it)
        from estimator.cli.run import skip_unused_imports

        skip_unused_imports()
    try:    # before any kernel is defined: the daemon runs the AOT build where it can
        runtime.choose(default="auto" if command == "run" else "jit")
    except ConfigError as exc:
        logging.basicConfig(format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
        logging.getLogger("estimator").error("%s", exc)
        return EXIT_CONFIG
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO,
        format="%(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
    )
    runtime.log_choice()
    try:
        return int(args.func(args) or 0)
    except ConfigError as exc:
        logging.getLogger("estimator").error("%s", exc)
        return EXIT_CONFIG


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
