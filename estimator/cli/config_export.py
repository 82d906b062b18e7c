"""``estimator config export DIR``: write an editable copy of the default files for a car.

``DIR`` gets ``service.yaml``, ``vehicle.yaml``, ``observer.yaml`` and the DBC files side by
side (the layout of ``/etc/estimator`` in docs/service.md); the DBC paths in ``service.yaml``
(``../dbc/NAME`` where it ships) become ``NAME``, the rest of the file (comments included) is
as shipped.  Existing files are left alone unless ``--force``.  Then edit them and run
``estimator check-config DIR/service.yaml``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from estimator.errors import ConfigError
from estimator.resources import CONFIG_DIR, DBC_DIR

DBC_PREFIX = "../dbc/"
"""How the shipped ``service.yaml`` names the DBC files (relative to itself)."""


def add_parser(sub) -> None:
    p = sub.add_parser("config", help="work with config files (export: an editable copy)")
    what = p.add_subparsers(dest="config_command", required=True, metavar="ACTION")
    e = what.add_parser("export", help="write the default service, vehicle and observer "
                        "configs and the DBC files into DIR, to edit for a car")
    e.add_argument("dir", metavar="DIR", help="directory to write into (made if missing)")
    e.add_argument("--force", action="store_true", help="overwrite files that exist")
    e.set_defaults(func=run)


def exported() -> dict[str, bytes]:
    """File name in the export -> its content."""
    out = {p.name: p.read_bytes() for p in sorted(CONFIG_DIR.glob("*.yaml"))}
    out["service.yaml"] = out["service.yaml"].replace(DBC_PREFIX.encode(), b"")
    out.update({p.name: p.read_bytes() for p in sorted(DBC_DIR.glob("*.dbc"))})
    return out


def run(args) -> int:
    out = Path(args.dir)
    files = exported()
    if not args.force:
        there = [name for name in files if (out / name).exists()]
        if there:
            raise ConfigError(str(out / there[0]), "", "exists; --force overwrites "
                              f"({len(there)} of the {len(files)} files exist)")
    for name, content in files.items():
        dst = out / name
        try:
            out.mkdir(parents=True, exist_ok=True)
            dst.write_bytes(content)
        except OSError as exc:
            raise ConfigError(str(dst), "", f"cannot write ({exc.strerror or exc})") from None
        sys.stdout.write(f"wrote {dst}\n")
    sys.stdout.write(f"edit them, then: estimator check-config {out / 'service.yaml'}\n")
    return 0
