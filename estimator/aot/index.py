"""The index of a build (``kernels.json``): what was compiled, from which sources, for whom.

    {"format": 1, "python": "3.11", "numpy": "2.4.6", "numba": "0.68.1",
     "extension": "_kernels.cpython-311-x86_64-linux-gnu.so", "extension_sha256": "...",
     "sources": {"estimator/observers/roll.py": "<sha256>", ...},
     "entries": [{"kernel": "estimator.observers.roll:_step", "args": "<signature text>",
                  "symbol": "k007"}, ...]}

A build is stale when any of its sources differs from the file beside this package now, the
extension is not the one indexed, or Python, numpy or numba are not the versions it was built
with: :func:`stale_reason` says which, and the process runs the JIT instead (or stops, when
the AOT kernels are required).  JSON, not pickle: reading it runs no code.
"""

from __future__ import annotations

import hashlib
import json
import sys
from importlib import metadata
from pathlib import Path

FORMAT = 1

ROOT = Path(__file__).resolve().parents[2]
"""The directory holding the ``estimator`` package (source names are relative to it)."""


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def versions() -> dict[str, str]:
    """Python (major.minor), numpy and numba versions, read without importing numba."""
    return {"python": f"{sys.version_info[0]}.{sys.version_info[1]}",
            "numpy": metadata.version("numpy"), "numba": metadata.version("numba")}


def source_hashes(names) -> dict[str, str]:
    """SHA-256 of each source file ``names`` (relative to :data:`ROOT`)."""
    return {name: sha256(ROOT / name) for name in sorted(names)}


def write(directory: Path, extension: Path, sources, entries: list[dict]) -> Path:
    """Write the index of ``extension`` (in ``directory``) and return its path."""
    from estimator.aot import INDEX

    index = {"format": FORMAT, **versions(), "extension": extension.name,
             "extension_sha256": sha256(extension), "sources": source_hashes(sources),
             "entries": entries}
    path = directory / INDEX
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(index, indent=1) + "\n")
    tmp.replace(path)
    return path


def read(directory: Path) -> dict:
    """The index in ``directory`` (OSError or ValueError when missing or unreadable)."""
    from estimator.aot import INDEX

    index = json.loads((directory / INDEX).read_text())
    if not isinstance(index, dict) or index.get("format") != FORMAT:
        raise ValueError(f"{directory / INDEX}: not an index of format {FORMAT}")
    return index


def stale_reason(directory: Path, index: dict) -> str | None:
    """Why the build in ``directory`` does not match this install, or None if it does."""
    for key, now in versions().items():
        if index.get(key) != now:
            return f"built for {key} {index.get(key)}, this is {now}"
    extension = directory / index["extension"]
    if not extension.is_file():
        return f"{extension} is missing"
    if sha256(extension) != index["extension_sha256"]:
        return f"{extension} is not the extension the index was written for"
    changed = []
    for name, digest in index["sources"].items():
        path = ROOT / name
        if not path.is_file() or sha256(path) != digest:
            changed.append(name)
    if changed:
        more = f" and {len(changed) - 3} more" if len(changed) > 3 else ""
        return f"{', '.join(changed[:3])}{more} changed since it was built"
    return None
