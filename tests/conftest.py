"""Shared test fixtures: the shipped config copied or edited, one fault-injecting bus, one
frame player for the live loop.

Tests take these as fixtures: ``config_dir``, ``service_yaml``, ``service_config``, ``weave``
(the simulator's frames and truth), ``notify_socket`` (where sd_notify datagrams arrive),
``flaky_bus`` (a bus that fails on command) and ``live`` (the live loop in a thread with a frame
player); no test imports from another test module.
"""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
import socket
import sys
import threading
import time
from functools import lru_cache
from pathlib import Path

import can
import pytest
import yaml

from estimator.service_config import load_service_config
from sim.maneuver import Sine, load_maneuver
from sim.run import simulate

sys.path.insert(0, str(Path(__file__).resolve().parent / "hil"))
import bounds  # noqa: E402  (tests/hil/bounds.py: the seed and bounds shared with the HIL lane)
from canbus_frames import service_dict  # noqa: E402  (the shipped config, absolute paths)

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "config"
SERVICE_YAML = CONFIG / "service.yaml"
VEHICLE_DBC = ROOT / "dbc" / "vehicle.dbc"
WEAVE_SECONDS = 6.0


@lru_cache(maxsize=1)
def _weave():
    man = dataclasses.replace(load_maneuver("coast_down"), name="weave", duration=WEAVE_SECONDS,
                              initial_speed=20.0,
                              steering_wheel=Sine(math.radians(40.0), 1.0, 1.0, 5.0))
    return simulate(man, seed=bounds.SEED)


@pytest.fixture(scope="session")
def weave():
    """The real simulator: 6 s at 20 m/s with a 1 Hz, 40 deg steering-wheel weave from 1 s to
    5 s (flat road); ``.frames`` (dbc/vehicle.dbc, every message each 10 ms), ``.truth``."""
    return _weave()


@pytest.fixture(scope="session")
def service_config():
    """The shipped config/service.yaml, loaded."""
    return load_service_config()


@pytest.fixture
def config_dir(tmp_path) -> Path:
    """A copy of config/ (service, vehicle, observer YAML) beside a link to the real dbc/, so
    the shipped relative paths resolve; edit the copies' text freely."""
    out = tmp_path / "config"
    out.mkdir()
    for f in CONFIG.glob("*.yaml"):
        shutil.copy(f, out / f.name)
    (tmp_path / "dbc").symlink_to(ROOT / "dbc")
    return out


@pytest.fixture
def service_yaml(tmp_path):
    """``service_yaml(edit=None, name="service.yaml") -> Path``: the shipped service config
    with absolute paths, changed in place by ``edit(dict)``, written under ``tmp_path``."""

    def write(edit=None, name: str = "service.yaml") -> Path:
        data = service_dict()
        if edit is not None:
            edit(data)
        path = tmp_path / name
        path.write_text(yaml.safe_dump(data, sort_keys=False))
        return path

    return write


@pytest.fixture
def edited(tmp_path):
    """``edited(src, old, new, unique=False) -> Path``: a copy of the file ``src`` under
    ``tmp_path`` (same name) with the first ``old`` in its text, which must stand in it (exactly
    once with ``unique``), replaced by ``new``."""

    def write(src: Path, old: str, new: str, unique: bool = False) -> Path:
        text = Path(src).read_text()
        assert text.count(old) == 1 if unique else old in text, (src, old)
        path = tmp_path / Path(src).name
        path.write_text(text.replace(old, new, 1))
        return path

    return write


class NotifySocket:
    """A unix datagram socket bound at ``path`` for ``NOTIFY_SOCKET`` (what systemd listens
    on); ``sock`` has a 2 s receive timeout."""

    def __init__(self, path: str) -> None:
        self.path = path
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self.sock.bind(path)
        self.sock.settimeout(2.0)

    def until(self, wanted: str, seconds: float) -> list[str]:
        """Datagrams until one contains ``wanted`` or ``seconds`` pass."""
        got: list[str] = []
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.sock.settimeout(max(0.01, end - time.monotonic()))
            try:
                got.append(self.sock.recv(4096).decode())
            except TimeoutError:
                break
            if wanted in got[-1]:
                break
        return got

    def drain(self) -> list[str]:
        """The datagrams queued now, without waiting."""
        got: list[str] = []
        timeout = self.sock.gettimeout()
        self.sock.setblocking(False)
        try:
            while True:
                got.append(self.sock.recv(4096).decode())
        except BlockingIOError:
            return got
        finally:
            self.sock.settimeout(timeout)


@pytest.fixture
def notify_socket(tmp_path):
    """A :class:`NotifySocket` at ``tmp_path/notify.sock``; closed after the test."""
    notify = NotifySocket(str(tmp_path / "notify.sock"))
    yield notify
    notify.sock.close()


class FlakyBus(can.BusABC):
    """A real python-can bus (``virtual`` on ``channel``) whose open, send and recv fail while
    the shared dict ``faults`` says so, the way SocketCAN fails.

    ``faults`` keys: ``open`` (errno raised on construction: the device is absent), ``send``
    (errno raised on send: ENOBUFS a full queue, ENETDOWN the interface down), ``send_times``
    (how many sends fail before ``send`` clears itself; None: until cleared), ``recv`` (errno
    raised on recv).  ``faults["opens"]`` counts the buses made.
    """

    def __init__(self, channel, faults, **kwargs):
        if faults.get("open"):
            raise can.CanOperationError(f"cannot open: {os.strerror(faults['open'])}",
                                        faults["open"])
        self.inner = can.Bus(interface="virtual", channel=channel, **kwargs)
        self.faults = faults
        self.channel_info = f"flaky {channel}"
        faults["opens"] = faults.get("opens", 0) + 1
        super().__init__(channel=channel)

    def _recv_internal(self, timeout):
        code = self.faults.get("recv")
        if code:
            raise can.CanOperationError(f"Failed to receive: {os.strerror(code)}", code)
        return self.inner._recv_internal(timeout)

    def send(self, msg, timeout=None):
        code = self.faults.get("send")
        if code:
            left = self.faults.get("send_times")
            if left is not None:
                self.faults["send_times"] = left - 1
                if left - 1 <= 0:
                    self.faults["send"] = None
            raise can.CanOperationError(f"Failed to transmit: {os.strerror(code)}", code)
        self.inner.send(msg, timeout)

    def shutdown(self):
        super().shutdown()
        self.inner.shutdown()


@pytest.fixture
def flaky_bus():
    """The :class:`FlakyBus` class (``flaky_bus(channel, faults)`` makes one)."""
    return FlakyBus


class LiveRun:
    """``svc.run()`` (the live loop) in a thread, and a player bus on ``channel`` that sends
    frames in their own time (``play``).  ``svc`` must open a ``virtual`` bus on ``channel``."""

    def __init__(self, svc, channel: str, **bus_kwargs) -> None:
        self.svc = svc
        self.player = can.Bus(interface="virtual", channel=channel, **bus_kwargs)
        self.sent = 0
        self.runner = threading.Thread(target=svc.run, name=f"live-{channel}", daemon=True)
        self.runner.start()
        until = time.monotonic() + 60.0
        while not (svc.link.up or not self.runner.is_alive()) and time.monotonic() < until:
            time.sleep(0.005)
        assert svc.link.up, "the live loop did not open its bus"

    def play(self, frames, until: float = math.inf, each=None, stop_when=None) -> int:
        """Send ``frames`` (stamps s from the first) at their times from now, up to stamp
        ``until`` or until ``stop_when()``; ``each(elapsed_s, frame)`` runs before each send.
        Returns the frames sent."""
        t0 = time.monotonic()
        for f in frames:
            if f.timestamp > until or (stop_when is not None and stop_when()):
                break
            delay = t0 + f.timestamp - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            if each is not None:
                each(time.monotonic() - t0, f)
            self.player.send(f)
            self.sent += 1
        return self.sent

    def stop(self) -> None:
        self.svc.stop.set()
        self.runner.join(5.0)
        self.player.shutdown()


@pytest.fixture
def live():
    """``live(svc, channel) -> LiveRun``; every run started is stopped after the test."""
    runs: list[LiveRun] = []

    def start(svc, channel: str, **bus_kwargs) -> LiveRun:
        runs.append(LiveRun(svc, channel, **bus_kwargs))
        return runs[-1]

    yield start
    for run in runs:
        run.stop()
