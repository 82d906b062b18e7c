"""Section ``calibration`` of the service config: where ``estimator run`` keeps the
self-calibration it learnt and how often it saves it (docs/service.md, Self-calibration)::

    calibration:
      state_dir: auto      # auto: $STATE_DIRECTORY (systemd's StateDirectory=), else none;
                           # a directory (relative to the service config); none: not kept
      save_every: 60       # s between saves while the learnt values change (1..3600)

``auto`` is the default, so that the unit (``StateDirectory=estimator/%i``) persists without a
setting, while ``estimator run`` by hand, a test or a bench writes nothing unless told where.
A ``state_dir`` named explicitly must be an existing directory (a ConfigError otherwise);
whether the service can write there is found when it takes the directory's lock at start (a
WARNING, and nothing kept) and at each save (logged and counted); never fatal.  Only the
``fused`` mode with ``fused.calibration.enabled`` uses the setting.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from estimator.calibration.store import FILE_NAME
from estimator.yamlfile import Section

ENV = "STATE_DIRECTORY"


@dataclass(frozen=True)
class Persistence:
    state_dir: Path | None      # None: the calibration is not kept across restarts
    save_every: float           # s
    why: str                    # where state_dir comes from, or why there is none

    @property
    def file(self) -> Path | None:
        return None if self.state_dir is None else self.state_dir / FILE_NAME


def parse_persistence(sec: Section, base: Path,
                      environ: Mapping[str, str] = os.environ) -> Persistence:
    """The ``calibration`` section ``sec`` (empty: the defaults); ``base`` the directory of the
    service config."""
    raw = sec.string("state_dir", "auto")
    every = sec.number("save_every", 60.0, lo=1.0, hi=3600.0, unit="s")
    sec.done()
    if raw == "none":
        return Persistence(None, every, f"{sec.key('state_dir')} is none")
    if raw == "auto":
        env = environ.get(ENV, "")
        if not env:
            return Persistence(None, every, f"{sec.key('state_dir')} is auto and ${ENV} is not "
                               "set: systemd's StateDirectory= sets it")
        path, why = Path(env.split(":")[0]), f"{sec.key('state_dir')} auto: ${ENV}"
    else:
        path = Path(raw) if Path(raw).is_absolute() else base / raw
        why = sec.key("state_dir")
    if not path.is_dir():
        raise sec.error("state_dir", f"{path} is not a directory" if path.exists()
                        else f"directory not found: {path}")
    return Persistence(path, every, why)
