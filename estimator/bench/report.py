"""Tables of benchmark figures from their JSON files, with the machine they ran on.

Every benchmark's ``--json FILE`` goes through :func:`write_json`, which adds a ``machine``
block (CPU, cores, load average before the run, versions, commit, UTC time), so a figure in
the docs can name the machine and its load.  ``estimator bench report FILE.json ...`` prints a
Markdown table of the scalar figures of each file under a line naming that machine; the docs'
performance tables are this output, regenerated rather than edited.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import time
from pathlib import Path

_LOAD_AT_IMPORT = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3


def _cpu_model() -> str:
    try:
        text = Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace")
        for line in text.splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, timeout=5, cwd=Path(__file__).resolve().parent)
    except (OSError, subprocess.SubprocessError):
        return ""
    return out.stdout.strip() if out.returncode == 0 else ""


def machine() -> dict:
    """What the figures were measured on: CPU model, cores, 1-minute load average when the
    benchmark started and when it ended, versions and commit, UTC time."""
    import numba
    import numpy

    return {
        "cpu": _cpu_model(),
        "cores": os.cpu_count(),
        "load_1min_start": round(_LOAD_AT_IMPORT[0], 2),
        "load_1min_end": round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None,
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "numba": numba.__version__,
        "commit": _commit(),
        "utc": time.strftime("%Y-%m-%d %H:%M", time.gmtime()),
    }


def write_json(path: str | Path, figures: dict) -> None:
    """``figures`` with a ``machine`` block, as indented JSON in ``path``."""
    doc = dict(figures)
    doc["machine"] = machine()
    Path(path).write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")


def _flatten(doc, prefix: str = "") -> list[tuple[str, object]]:
    rows: list[tuple[str, object]] = []
    for key, value in doc.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            rows.extend(_flatten(value, name + "."))
        elif isinstance(value, (int, float, str, bool)) or value is None:
            rows.append((name, value))
    return rows


def _cell(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def machine_line(m: dict) -> str:
    """One line naming the machine, its load and the code of a run."""
    return (f"{m.get('utc', '?')} UTC, commit {m.get('commit') or '?'}, {m.get('cpu', '?')}, "
            f"{m.get('cores', '?')} cores, load {m.get('load_1min_start', '?')} -> "
            f"{m.get('load_1min_end', '?')}, Python {m.get('python', '?')}, numba "
            f"{m.get('numba', '?')}")


def table(doc: dict, title: str) -> str:
    """A Markdown table of every scalar figure of ``doc`` (nested keys joined by dots)."""
    lines = [f"### {title}", ""]
    if "machine" in doc:
        lines += [f"Measured {machine_line(doc['machine'])}.", ""]
    lines += ["| figure | value |", "| --- | --- |"]
    lines += [f"| {k} | {_cell(v)} |" for k, v in _flatten(
        {k: v for k, v in doc.items() if k != "machine"})]
    return "\n".join(lines) + "\n"


def add_arguments(parser) -> None:
    parser.add_argument("files", nargs="+", metavar="FILE.json",
                        help="JSON files written by the benchmarks' --json")


def run(args) -> int:
    for path in args.files:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
        print(table(doc, Path(path).stem))
    return 0
