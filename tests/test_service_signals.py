"""Signals to the real daemon process: SIGTERM while it compiles, SIGHUP with a bad and a good
new config.  The process runs ``estimator run`` on a python-can ``virtual`` bus with a real
sd_notify socket; what is checked is what it did (exit code, log lines, notifications)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from estimator.cli.run import EXIT_RELOAD


class Daemon:
    """``estimator run`` in a subprocess; its stderr lines and notify datagrams collected."""

    def __init__(self, config, sock_path, channel, env=None) -> None:
        full = dict(os.environ, NOTIFY_SOCKET=sock_path, **(env or {}))
        full.pop("WATCHDOG_USEC", None)
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "estimator", "run", "--config", str(config),
             "--interface", "virtual", "--channel", channel],
            env=full, stderr=subprocess.PIPE, text=True)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stderr:
            self.lines.append(line.rstrip("\n"))

    def wait_line(self, part: str, timeout: float = 120.0) -> bool:
        until = time.monotonic() + timeout
        while time.monotonic() < until:
            if any(part in ln for ln in self.lines):
                return True
            if self.proc.poll() is not None:
                self._reader.join(5.0)
                return any(part in ln for ln in self.lines)
            time.sleep(0.02)
        return False

    @property
    def text(self) -> str:
        return "\n".join(self.lines)

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()


@pytest.fixture
def notify(notify_socket):
    """``(path, drain)``: ``drain()`` reads what has come and returns every datagram so far."""
    got: list[str] = []

    def drain():
        got.extend(notify_socket.drain())
        return got

    return notify_socket.path, drain


def test_sigterm_during_the_first_compilation_stops_at_once(tmp_path, service_yaml, notify):
    """An empty compile cache: the kernels compile for seconds (6.4 s on an idle core) before
    READY=1; a SIGTERM in that time stopped the process only after it."""
    sock_path, drain = notify
    cache = tmp_path / "numba-cache"
    cache.mkdir()
    d = Daemon(service_yaml(), sock_path, "sigterm-compile",      # the JIT, not an AOT build
               env={"NUMBA_CACHE_DIR": str(cache), "ESTIMATOR_KERNELS": "jit"})
    try:
        assert d.wait_line("INFO estimator.run: config "), d.text
        time.sleep(0.5)                 # now inside Service(): the estimator compiles
        d.proc.send_signal(signal.SIGTERM)
        # it stops before READY=1, not after the whole compilation (checked below); how soon
        # is a benchmark figure (estimator bench faults: "SIGTERM while compiling on first
        # start"); 300 s only bounds a process that does not stop
        rc = d.proc.wait(300.0)
        d._reader.join(5.0)
    finally:
        d.close()
    msgs = drain()
    assert rc == 0, d.text
    assert "SIGTERM: stopping" in d.text and "stopped while starting" in d.text
    assert "Traceback" not in d.text and "running at" not in d.text
    assert not any("READY=1" in m for m in msgs)
    assert any("STOPPING=1" in m for m in msgs), msgs


def test_sighup_checks_the_new_config_keeps_running_on_a_bad_one_and_restarts_on_a_good_one(
        tmp_path, service_yaml, notify):
    sock_path, drain = notify
    config = service_yaml()
    good = config.read_text()
    d = Daemon(config, sock_path, "sighup")
    try:
        assert d.wait_line("running at "), d.text
        config.write_text(good.replace("signal: AccelX", "signal: AccelXX", 1))
        d.proc.send_signal(signal.SIGHUP)
        assert d.wait_line("SIGHUP: the new config is not used"), d.text
        assert d.proc.poll() is None                        # still running on the old one
        bad_line = next(ln for ln in d.lines if "SIGHUP: the new config" in ln)
        assert f"{config}: inputs.signals.ax.signal" in bad_line and "AccelXX" in bad_line
        seen = len(drain())                                 # drain() keeps what came
        until = time.monotonic() + 30.0                     # 30 s only bounds a dead loop
        status_again = False
        while not status_again and time.monotonic() < until:
            status_again = any("STATUS=" in m for m in drain()[seen:])
        assert status_again                                 # the loop runs on
        config.write_text(good)
        d.proc.send_signal(signal.SIGHUP)
        rc = d.proc.wait(30.0)
        d._reader.join(5.0)
    finally:
        d.close()
    assert rc == EXIT_RELOAD, d.text
    assert "is valid: stopping to restart on it" in d.text and "Traceback" not in d.text
    assert any("STOPPING=1" in m for m in drain())
