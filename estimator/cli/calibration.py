"""``estimator calibration show|reset``: the self-calibration kept across restarts.

What ``estimator run`` keeps (estimator.calibration.store; docs/service.md, Self-calibration).

The state directory is ``--state-dir DIR`` or the ``calibration.state_dir`` of ``--config FILE``
(``auto`` there is systemd's $STATE_DIRECTORY, which a shell does not have: the unit's is
``/var/lib/estimator/<interface>``).  The vehicle the stored calibration must match is the
config's vehicle file, else the file it was learnt on, as it is now.

``show`` prints every quantity (unit, value, nominal, validity), when it was saved and whether
the service would restore it; exit 0 when it would, 1 when there is none or it would be
ignored (damaged, another format version, other vehicle parameters: the line says why).

``reset`` deletes the stored file (one unlink: the old file or none, never part of one), so the
next start begins from nominal values; exit 0 (also when there was none).  A running service
would write its values back at its next save, so reset refuses (exit 1) while one holds the
directory's lock: ``systemctl stop estimator@can0`` first, then reset, then start it.
Exit 2: a bad config or a state directory that does not exist.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from estimator.calibration import store
from estimator.calibration.lock import StateLock
from estimator.calibration.schema import QUANTITIES, elements
from estimator.errors import ConfigError


def add_parser(sub) -> None:
    p = sub.add_parser("calibration", help="show or reset the stored self-calibration",
                       description=__doc__.splitlines()[0])
    actions = p.add_subparsers(dest="action", required=True, metavar="ACTION")
    for name, text in (("show", "print the stored self-calibration and whether it is used"),
                       ("reset", "delete it (the service stopped): the next start is nominal")):
        a = actions.add_parser(name, help=text, description=text)
        a.add_argument("--config", metavar="FILE", help="service config (its calibration "
                       "section names the state directory, its vehicle file the vehicle)")
        a.add_argument("--state-dir", metavar="DIR", help="the state directory (the unit's: "
                       "/var/lib/estimator/<interface>)")
        a.set_defaults(func=show if name == "show" else reset)


def _where(args) -> tuple[Path, object]:
    """The state directory and the config (None without --config)."""
    config = None
    if args.config is not None:
        from estimator.service_config import load_service_config

        config = load_service_config(args.config)
    if args.state_dir is not None:
        directory = Path(args.state_dir)
    elif config is not None:
        if config.calibration.state_dir is None:
            raise ConfigError(config.source, "calibration.state_dir",
                              f"names no directory here ({config.calibration.why}); give "
                              "--state-dir DIR (the unit's: /var/lib/estimator/<interface>)")
        directory = config.calibration.state_dir
    else:
        raise ConfigError("estimator calibration", "", "give --config FILE or --state-dir DIR")
    if not directory.is_dir():
        raise ConfigError(str(directory), "", "state directory not found" if not
                          directory.exists() else "not a directory")
    return directory, config


def show(args) -> int:
    directory, config = _where(args)
    path = directory / store.FILE_NAME
    out = sys.stdout
    lock = StateLock(directory)
    running = lock.holder() if lock.held() else None
    try:
        stored = store.load(path)
    except (store.Unusable, OSError) as exc:
        out.write(f"calibration {path}: not used ({exc}); the service starts from nominal "
                  "values and replaces it at its next save\n")
        return 1
    if stored is None:
        out.write(f"no stored calibration in {directory}: the service starts from nominal "
                  "values\n")
        return 1
    used, verdict = _verdict(stored, config)
    out.write(f"calibration {path}\n"
              f"  saved at  {stored.saved_at}  (learning since {stored.since})\n"
              f"  learnt on {stored.vehicle_file or '?'}  (mode {stored.mode}, dt "
              f"{stored.dt:g} s)\n"
              f"  vehicle   {verdict}\n")
    if running is not None:
        out.write(f"  in use by a running estimator (PID {running}): it saves its own values "
                  "over these\n")
    out.write(f"  {'quantity':22s} {'unit':6s} {'value':>10s} {'nominal':>8s}  valid\n")
    for q in QUANTITIES:
        values = np.ravel(stored.values[q.name][0])
        valid = "yes" if stored.valid[q.name][0] else "no"
        for part, value in zip(elements(q) or ("",), values, strict=True):
            name = f"{q.name} {part}".strip()
            out.write(f"  {name:22s} {q.unit:6s} {value:10.6g} {q.nominal:8g}  {valid}\n")
    return 0 if used else 1


def _verdict(stored: store.Stored, config) -> tuple[bool, str]:
    """Whether the service would restore ``stored``, and the line that says so."""
    if config is not None:
        vehicle, where = config.vehicle, f"{config.vehicle.source} (of {config.source})"
    else:
        from estimator.vehicle_config import load_vehicle

        try:
            vehicle = load_vehicle(stored.vehicle_file)
        except (ConfigError, OSError) as exc:
            return False, f"cannot tell: {exc}"
        where = f"{stored.vehicle_file} as it is now"
    if stored.matches(vehicle):
        return True, f"matches {where}: the service restores it"
    return False, (f"does NOT match {where}: its parameters changed, the service ignores "
                   "this calibration and starts from nominal values")


def reset(args) -> int:
    directory, _ = _where(args)
    path = directory / store.FILE_NAME
    lock = StateLock(directory)
    if not lock.acquire():
        sys.stdout.write(f"{directory} is in use by a running estimator (PID {lock.holder()}), "
                         "which would save its values again: stop it first (systemctl stop "
                         "estimator@<interface>), reset, then start it\n")
        return 1
    try:
        removed = store.remove(path)
    finally:
        lock.release()
    sys.stdout.write(f"removed {path}: the next start begins from nominal values\n" if removed
                     else f"nothing to reset: no stored calibration in {directory}\n")
    return 0
