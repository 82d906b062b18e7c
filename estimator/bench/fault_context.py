"""What the fault cases of :mod:`estimator.bench.faults` share: the :class:`Outcome` a case
scores, the :class:`FaultContext` (a scratch directory, the simulator's frames, the shipped
config), the CLI run in this process with its output captured, and a frame time shift."""

from __future__ import annotations

import contextlib
import dataclasses
import io
import logging
import math
import shutil
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


@dataclasses.dataclass
class Outcome:
    """One case's score (the four counts of :mod:`estimator.bench.faults`)."""

    name: str
    group: str
    handled: bool = False
    traceback: bool = False
    data_lost: bool = False
    flags_wrong: bool = False
    detail: str = ""
    seconds: float = 0.0


class FaultContext:
    """What the cases share: a scratch directory, the simulator's frames, the config."""

    def __init__(self, tmp: Path) -> None:
        import can  # noqa: F401 - imported once here

        from estimator.service_config import DEFAULT_SERVICE, load_service_config
        from sim.maneuver import Sine, load_maneuver
        from sim.run import simulate

        self.tmp = tmp
        man = dataclasses.replace(load_maneuver("coast_down"), name="weave", duration=6.0,
                                  initial_speed=20.0,
                                  steering_wheel=Sine(math.radians(40.0), 1.0, 1.0, 5.0))
        self.frames = simulate(man, seed=0).frames
        self.config = load_service_config(DEFAULT_SERVICE)
        self.config_src = DEFAULT_SERVICE.parent
        self._n = 0
        self._plain_rows: int | None = None

    def dir(self) -> Path:
        """A fresh copy of config/ beside a link to dbc/ (the shipped relative paths work)."""
        self._n += 1
        base = self.tmp / f"case{self._n}"
        (base / "config").mkdir(parents=True)
        for f in self.config_src.glob("*.yaml"):
            shutil.copy(f, base / "config" / f.name)
        (base / "dbc").symlink_to(ROOT / "dbc")
        return base

    def log(self, name: str, frames) -> Path:
        import can

        path = self.dir() / name
        with can.Logger(str(path)) as writer:
            for f in frames:
                writer(f)
        return path

    def plain_rows(self) -> int:
        """Cycles of the service on the unbroken frames."""
        if self._plain_rows is None:
            from estimator.service.loop import Service

            svc = Service(self.config, None)
            svc.play_all(self.frames)
            self._plain_rows = svc.cycles
        return self._plain_rows


def cli_output(*argv: str) -> tuple[int, str]:
    """``estimator ARGV`` in this process: exit code and everything it printed or logged."""
    from estimator.cli import main

    out = io.StringIO()
    handler = logging.StreamHandler(out)
    handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    root.addHandler(handler)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            rc = main(list(argv))
    finally:
        root.removeHandler(handler)
    return rc, out.getvalue()


def shifted(frames, dt):
    """``frames`` stamped ``dt`` s later (new messages)."""
    import can

    return [can.Message(timestamp=f.timestamp + dt, arbitration_id=f.arbitration_id,
                        data=f.data, is_extended_id=f.is_extended_id) for f in frames]
