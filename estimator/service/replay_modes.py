"""``replay --mode all``: every observer mode over one decode of the log.

One :class:`~estimator.service.loop.Service` decodes the frames and runs its own mode; the
other modes' estimators (:class:`ModeFollowers`, a ``service.on_cycle`` callback registered
before the rows are recorded) take the same input block after every cycle in which the service
attempted a step, and are reset whenever the service restarts its estimator (a new segment, an
outage: the start-up rule of :mod:`estimator.service.loop`).  Since the decoder, the frame
clock and the start-up rule depend on the frames alone, each mode's rows are those of
``replay --mode MODE`` on the same log, bit for bit (tests/test_replay_modes.py), as long as
no step of the service's own mode raises (a failing step is counted, not followed).
"""

from __future__ import annotations

import logging

import numpy as np

from estimator.facade import Estimator
from estimator.observer_config import ObserverConfig

log = logging.getLogger("estimator.replay")


class ModeFollowers:
    """The estimators of ``configs`` (mode -> observer config, at the service's rate) stepped
    on the service's inputs (module docstring); ``ests`` is ``[(mode, Estimator)]``."""

    def __init__(self, service, configs: dict[str, ObserverConfig]) -> None:
        for mode, cfg in configs.items():
            if cfg.dt != service.est.dt:
                raise ValueError(f"{mode}: dt {cfg.dt} s differs from the service's "
                                 f"{service.est.dt} s")
        self.service = service
        self.ests = [(mode, Estimator(service.config.vehicle, cfg, n=1))
                     for mode, cfg in configs.items()]
        self.step_errors = {mode: 0 for mode in configs}
        self._attempts = service.steps + service.step_errors
        self._restarts = service.restarts

    def __call__(self, now: float) -> None:
        svc = self.service
        if svc.restarts != self._restarts:
            self._restarts = svc.restarts
            for _, est in self.ests:
                est.reset()
        attempts = svc.steps + svc.step_errors
        if attempts == self._attempts:
            return
        self._attempts = attempts
        raw = svc.est.inputs.rows
        for mode, est in self.ests:
            np.copyto(est.inputs.rows, raw)
            try:
                est.step()
            except Exception:  # noqa: BLE001 - one mode failing must not stop the others
                self.step_errors[mode] += 1
                if self.step_errors[mode] == 1:
                    log.exception("%s: estimator step failed (outputs hold their last values)",
                                  mode)



ALL = "all"
"""``--mode all``: every mode of :data:`estimator.variants.VARIANTS`."""


def replay_configs(path, mode: str | None):
    """``(service config, also)`` for :func:`estimator.service.replay.replay` of ``mode``:
    with ``mode == "all"`` the service runs the first mode of VARIANTS and ``also`` holds the
    others' observer configs (each checked as ``--mode MODE`` checks it); else ``also`` is
    None."""
    from estimator.service_config import load_service_config
    from estimator.variants import VARIANTS

    if mode != ALL:
        return load_service_config(path, mode=mode), None
    first, *rest = VARIANTS
    return load_service_config(path, mode=first), {
        m: load_service_config(path, mode=m).observer for m in rest}


def read_mode_csv(path) -> dict[str, dict[str, np.ndarray]]:
    """A table with a ``mode`` column (``replay --mode all``): mode -> column -> array."""
    import csv

    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        j = header.index("mode")
        rows: dict[str, list] = {}
        for r in reader:
            if r:
                rows.setdefault(r[j], []).append([float(x) for k, x in enumerate(r) if k != j])
    names = [h for k, h in enumerate(header) if k != j]
    out = {}
    for mode, data in rows.items():
        a = np.array(data, dtype=float).reshape(len(data), len(names))
        out[mode] = {name: a[:, k] for k, name in enumerate(names)}
    return out


__all__ = ["ALL", "ModeFollowers", "read_mode_csv", "replay_configs"]
