"""``estimator bench TARGET``: benchmarks that print figures (never unit tests).

Each target is a module ``estimator.bench.TARGET`` with ``add_arguments(parser)`` and
``run(args) -> int``.  A new benchmark is one module and one line in :data:`TARGETS`.
"""

from __future__ import annotations

import importlib

TARGETS: tuple[str, ...] = (
    "loop",
    "accuracy",
    "robustness",
    "canbus",
    "sim",
    "step",
    "report",
    "faults",
    "sensors",
    "replay",
)


def add_parser(sub) -> None:
    parser = sub.add_parser("bench", help="run a benchmark and print its figures")
    targets = parser.add_subparsers(dest="target", required=True, metavar="TARGET")
    for name in TARGETS:
        module = importlib.import_module(f"estimator.bench.{name}")
        p = targets.add_parser(name, help=(module.__doc__ or "").strip().splitlines()[0])
        module.add_arguments(p)
        p.set_defaults(func=module.run)
