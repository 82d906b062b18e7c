"""sd_notify messages received on a real unix datagram socket given as NOTIFY_SOCKET."""

import os
import socket
import time
import uuid

import pytest

from estimator.service.sdnotify import Notifier


@pytest.fixture
def path_socket(tmp_path):
    path = str(tmp_path / "notify.sock")
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sock.bind(path)
    sock.settimeout(2.0)
    yield path, sock
    sock.close()


def test_ready_watchdog_status_stopping_on_a_path_socket(path_socket):
    path, sock = path_socket
    n = Notifier({"NOTIFY_SOCKET": path})
    assert n.enabled
    assert n.ready("bus can0 open")
    assert sock.recv(4096) == b"READY=1\nSTATUS=bus can0 open"
    assert n.watchdog()
    assert sock.recv(4096) == b"WATCHDOG=1"
    assert n.status("line one\nline two")
    assert sock.recv(4096) == b"STATUS=line one line two"
    assert n.stopping()
    assert sock.recv(4096) == b"STOPPING=1"
    n.close()


def test_abstract_socket_written_with_at_sign():
    name = f"estimator-test-{uuid.uuid4().hex}"
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sock.bind(b"\0" + name.encode())
    sock.settimeout(2.0)
    try:
        n = Notifier({"NOTIFY_SOCKET": "@" + name})
        assert n.ready()
        assert sock.recv(4096) == b"READY=1"
    finally:
        sock.close()


def test_without_notify_socket_nothing_is_sent():
    n = Notifier({})
    assert not n.enabled
    assert not n.ready()
    assert n.watchdog_interval is None


def test_watchdog_interval_is_half_of_watchdog_usec_for_this_pid():
    assert Notifier({"WATCHDOG_USEC": "3000000"}).watchdog_interval == pytest.approx(1.5)
    mine = {"WATCHDOG_USEC": "3000000", "WATCHDOG_PID": str(os.getpid())}
    assert Notifier(mine).watchdog_interval == pytest.approx(1.5)
    other = {"WATCHDOG_USEC": "3000000", "WATCHDOG_PID": str(os.getpid() + 1)}
    assert Notifier(other).watchdog_interval is None
    assert Notifier({"WATCHDOG_USEC": "x"}).watchdog_interval is None


def test_a_vanished_socket_does_not_raise(tmp_path):
    n = Notifier({"NOTIFY_SOCKET": str(tmp_path / "nobody-listens.sock")})
    assert n.enabled
    assert not n.ready()
    assert not n.watchdog()


def test_a_reader_that_falls_behind_never_blocks_the_sender(path_socket):
    path, sock = path_socket        # bound, never read: its queue fills after ~10 datagrams
    n = Notifier({"NOTIFY_SOCKET": path})
    t = time.monotonic()
    sent = [n.watchdog() for _ in range(50)]
    assert time.monotonic() - t < 0.5
    assert sent[0] and not all(sent)        # the first fit, the overflow was dropped
    assert sock.recv(4096) == b"WATCHDOG=1"


def test_the_loop_pings_only_while_healthy(path_socket):
    """A live service whose estimator step starts raising: the loop goes on, the failures are
    counted, WATCHDOG=1 stops (systemd would restart it) and STATUS= goes on."""
    import threading

    import can

    from estimator.service.loop import Service
    from estimator.service_config import load_service_config

    path, sock = path_socket
    stop = threading.Event()
    notifier = Notifier({"NOTIFY_SOCKET": path, "WATCHDOG_USEC": "100000"})   # ping each 50 ms
    svc = Service(load_service_config(), lambda: can.Bus(interface="virtual",
                                                         channel="sdnotify-health"),
                  stop=stop, notifier=notifier)
    real_step = svc.est.step
    failing = threading.Event()

    def step():
        if failing.is_set():
            raise FloatingPointError("injected")
        real_step()

    svc._ready_to_step = lambda now, mask: True      # step from the first cycle, inputs or not
    svc.est.step = step
    runner = threading.Thread(target=svc.run)
    runner.start()
    sock.settimeout(0.05)

    def collect(seconds):
        got, end = [], time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                got.append(sock.recv(4096).decode())
            except TimeoutError:
                pass
        return got

    try:
        healthy = collect(0.6)
        failing.set()
        collect(0.1)                                  # the ping in flight when it broke
        sick = collect(1.5)
        failing.clear()
        again = collect(0.6)
    finally:
        stop.set()
        runner.join(2.0)
    assert not runner.is_alive()
    assert sum(m == "WATCHDOG=1" for m in healthy) >= 5
    assert not any(m == "WATCHDOG=1" for m in sick)
    assert any(m.startswith("STATUS=") for m in sick)
    assert sum(m == "WATCHDOG=1" for m in again) >= 3
    assert svc.step_errors > 50
