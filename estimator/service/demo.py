"""The demo: the plant simulator and the service on one python-can ``virtual`` bus, one process.

Three parties share the bus, as they would a car's:

* the **player** sends the simulator's frames (``dbc/vehicle.dbc``);
* the **service** runs its loop on them and sends its outputs (``dbc/estimator.dbc``);
* the **listener** decodes the outputs with cantools from the output DBC alone, as another ECU
  would, and the errors against the simulator's truth are tabulated.

Simulated time (default): the player sends as fast as it can with the frames' own timestamps
(``preserve_timestamps``) and the service is clocked by them
(:meth:`~estimator.service.loop.Service.run_frame_time`), so a 20 s manoeuvre takes a few
seconds and the result is deterministic.  ``realtime=True``: the player sends each frame at its
time on the wall clock and the service runs its live loop on monotonic deadlines.
"""

from __future__ import annotations

import itertools
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import can
import cantools
import numpy as np

from estimator.canbus.output_spec import ESTIMATE_FLAGS, OUTPUT_ESTIMATES
from estimator.service.estimates import ESTIMATES, FLAGS, error_table
from estimator.service.loop import Service
from estimator.service_config import ServiceConfig

_channels = itertools.count()


def _estimate_column(signal: str) -> str | None:
    """Output DBC signal name -> estimates column (``Fx_FL`` -> ``fx_fl``)."""
    if signal in OUTPUT_ESTIMATES:
        attr, wheel = OUTPUT_ESTIMATES[signal]
        return attr if wheel is None else f"{attr}_{signal.split('_')[1].lower()}"
    return None


class OutputListener:
    """Decodes the service's output frames with cantools into per-cycle rows.

    Only the output DBC is used (no estimator code), so this is what a consumer sees.
    Rows are keyed by the frames' timestamp (the cycle's time); a row is complete when every
    output message of the cycle has arrived.
    """

    def __init__(self, dbc_path: str | Path) -> None:
        self.db = cantools.database.load_file(str(dbc_path))
        self.ids = {m.frame_id for m in self.db.messages}
        self.rows: dict[float, dict[str, float]] = {}
        self.frames = 0
        self.decode_errors = 0

    def add(self, msg: can.Message) -> None:
        if msg.arbitration_id not in self.ids:
            return
        try:
            values = self.db.decode_message(msg.arbitration_id, msg.data, decode_choices=False)
        except Exception:  # noqa: BLE001 - counted; the demo reports it
            self.decode_errors += 1
            return
        self.frames += 1
        self.rows.setdefault(round(msg.timestamp, 6), {}).update(values)

    def arrays(self, t_offset: float = 0.0) -> dict[str, np.ndarray]:
        """Column name -> array in the layout of :mod:`estimator.service.estimates`."""
        times = sorted(self.rows)
        out: dict[str, np.ndarray] = {"t": np.array(times) - t_offset}
        for col in ESTIMATES:
            out[col] = np.full(len(times), np.nan)
        for flag in FLAGS:
            out[f"valid_{flag}"] = np.zeros(len(times), bool)
        valid_of = {f"Valid_{g}": f"valid_{attr}" for g, attr in ESTIMATE_FLAGS.items()}
        for i, t in enumerate(times):
            for name, value in self.rows[t].items():
                col = _estimate_column(name)
                if col is not None:
                    out[col][i] = value
                elif name in valid_of:
                    out[valid_of[name]][i] = bool(value)
        return out


@dataclass
class DemoResult:
    maneuver: str
    sim_seconds: float
    wall_seconds: float
    frames_in: int
    outputs: dict[str, np.ndarray]      # decoded by the listener
    truth: dict[str, np.ndarray]
    errors: list                        # estimates.error_table rows
    service: Service
    listener: OutputListener


def truth_table(truth: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The simulator's truth under the estimates' column names (``fx`` (n, 4) -> fx_fl ..)."""
    out = {"t": np.asarray(truth["t"], float)}
    for col in ESTIMATES:
        if col in truth:
            out[col] = np.asarray(truth[col], float)
        elif col[:3] in ("fx_", "fy_") and col[:2] in truth:
            wheel = ("fl", "fr", "rl", "rr").index(col[3:])
            arr = np.asarray(truth[col[:2]], float)
            out[col] = arr[:, wheel] if arr.ndim == 2 else arr
    return out


def run_demo(config: ServiceConfig, frames: list[can.Message], truth: dict[str, np.ndarray],
             *, maneuver: str = "", realtime: bool = False, skip: float = 1.0,
             log_path: str | Path | None = None,
             on_service: Callable[[Service], None] | None = None) -> DemoResult:
    """Play ``frames`` to the service over a fresh ``virtual`` channel; decode; compare.

    ``skip``: seconds of start-up transient left out of the errors.  ``log_path``: also write
    the service's output frames as a python-can log (any suffix :class:`can.Logger` knows).
    ``on_service``: called with the service before it runs (to attach ``on_cycle`` recorders).
    """
    channel = f"estimator-demo-{os.getpid()}-{next(_channels)}"
    keep = not realtime
    stop, done = threading.Event(), threading.Event()
    # the service's frames keep the encoder's stamp (the cycle's time) in both modes, so the
    # listener can group the messages of one cycle
    service = Service(config, lambda: can.Bus(interface="virtual", channel=channel,
                                              preserve_timestamps=True),
                      stop=stop, name="demo")
    listener = OutputListener(config.outputs.path)
    listen = can.Bus(interface="virtual", channel=channel)     # sees inputs too: add() filters
    player = can.Bus(interface="virtual", channel=channel, preserve_timestamps=keep)
    writer = can.Logger(str(log_path)) if log_path is not None else None
    if on_service is not None:
        on_service(service)
    service.link.open()
    t_wall0 = time.time() + 0.05

    def play() -> None:
        try:
            for f in frames:
                if realtime:
                    delay = t_wall0 + f.timestamp - time.time()
                    if delay > 0:
                        time.sleep(delay)
                player.send(f)
        finally:
            done.set()

    def drain() -> None:
        while True:
            msg = listen.recv(0.0)
            if msg is None:
                return
            listener.add(msg)
            if writer is not None and msg.arbitration_id in listener.ids:
                writer(msg)                 # the service's frames only, not the inputs

    started = time.perf_counter()
    thread = threading.Thread(target=play, name="demo-player", daemon=True)
    thread.start()
    try:
        if realtime:
            svc = threading.Thread(target=service.run, name="demo-service", daemon=True)
            svc.start()
            while not done.is_set():
                drain()
                done.wait(0.05)
            time.sleep(3 * service.period)
            stop.set()
            svc.join(5.0)
        else:
            service.run_frame_time(done, poll=0.05)
        thread.join(5.0)
        drain()
    finally:
        stop.set()
        service.close()
        listen.shutdown()
        player.shutdown()
        if writer is not None:
            writer.stop()
    wall = time.perf_counter() - started
    outputs = listener.arrays(t_offset=t_wall0 if realtime else 0.0)
    ref = truth_table(truth)
    span = float(frames[-1].timestamp - frames[0].timestamp) if frames else 0.0
    return DemoResult(maneuver=maneuver, sim_seconds=span, wall_seconds=wall,
                      frames_in=len(frames), outputs=outputs, truth=ref,
                      errors=error_table(outputs, ref, skip=skip), service=service,
                      listener=listener)


__all__ = ["DemoResult", "OutputListener", "run_demo", "truth_table"]
