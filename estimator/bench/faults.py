"""Fault matrix: every bad-input and lifecycle case of the reliability work, run for real.

Each case breaks one thing the way an integrator or a gateway would (a config file, a log, a
frame stream, a signal to the daemon) and runs the real parts on it: the shipped config and
DBCs, ``estimator check-config`` / ``replay`` / ``run`` as a user runs them (``run`` in a
subprocess on a python-can ``virtual`` bus), the plant simulator (``sim.run.simulate``) for the
frames.  A case is scored on four counts:

* **handled**: the outcome a user should get (exit code, a message naming file and key, the
  estimates) happened;
* **traceback**: an exception escaped (or a process printed a traceback);
* **data lost**: frames or estimate rows went missing without the exit code saying so;
* **flags wrong**: a validity or stale flag disagreed with what the inputs allow.

Target: every case handled, and 0 tracebacks, 0 data lost, 0 flags wrong.  ``--json FILE``
writes the cases and the totals.  The exit code is 0 when the target is met.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import tempfile
import time
import traceback
from pathlib import Path

from estimator.bench.fault_cases import CONFIG_CASES, LIFECYCLE_CASES, REPLAY_CASES
from estimator.bench.fault_context import FaultContext, Outcome

# ---------------------------------------------------------------------------- runner

def add_arguments(parser) -> None:
    parser.add_argument("--json", metavar="FILE", help="also write the cases and totals here")
    parser.add_argument("--no-lifecycle", action="store_true",
                        help="leave out the cases that start the daemon process")


def run_cases(include_lifecycle: bool = True) -> list[Outcome]:
    groups = [("config", CONFIG_CASES), ("replay", REPLAY_CASES)]
    if include_lifecycle:
        groups.append(("lifecycle", LIFECYCLE_CASES))
    outcomes = []
    with tempfile.TemporaryDirectory(prefix="estimator-faults-") as tmp:
        ctx = FaultContext(Path(tmp))
        for group, cases in groups:
            for name, case in cases.items():
                o = Outcome(name, group)
                started = time.perf_counter()
                try:
                    case(ctx, o)
                except BaseException as exc:  # noqa: BLE001 - an escape is what is counted
                    if isinstance(exc, KeyboardInterrupt):
                        raise
                    o.traceback = True
                    o.detail = traceback.format_exception_only(exc)[-1].strip()[:200]
                o.seconds = time.perf_counter() - started
                outcomes.append(o)
    return outcomes


def totals(outcomes: list[Outcome]) -> dict[str, int]:
    return {"cases": len(outcomes), "handled": sum(o.handled for o in outcomes),
            "tracebacks": sum(o.traceback for o in outcomes),
            "data_lost": sum(o.data_lost for o in outcomes),
            "flags_wrong": sum(o.flags_wrong for o in outcomes)}


def run(args) -> int:
    # the cases' own log lines (segments, stale inputs, restarts) are what they provoke, not
    # news: only errors pass (check-config's and replay's are captured per case by _cli)
    logging.getLogger().setLevel(logging.ERROR)
    outcomes = run_cases(not args.no_lifecycle)
    for o in outcomes:
        marks = "".join(m for m, on in (("T", o.traceback), ("D", o.data_lost),
                                        ("F", o.flags_wrong)) if on)
        status = "ok " if o.handled and not marks else "BAD"
        print(f"{status} {o.group:<9} {o.name:<42} {marks:<3} {o.seconds:6.1f} s  {o.detail}")
    t = totals(outcomes)
    print(f"cases {t['cases']}, handled {t['handled']}, tracebacks {t['tracebacks']}, "
          f"data lost {t['data_lost']}, flags wrong {t['flags_wrong']}")
    if args.json:
        Path(args.json).write_text(json.dumps(
            {"totals": t, "cases": [dataclasses.asdict(o) for o in outcomes],
             "load_average_1min": os.getloadavg()[0]}, indent=1) + "\n")
    ok = t["handled"] == t["cases"] and not (t["tracebacks"] or t["data_lost"]
                                             or t["flags_wrong"])
    return 0 if ok else 1
