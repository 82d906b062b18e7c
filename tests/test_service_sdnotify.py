"""sd_notify messages received on a real unix datagram socket given as NOTIFY_SOCKET."""

import os
import socket
import threading
import uuid

import pytest

from estimator.service.sdnotify import Notifier


def test_ready_watchdog_status_stopping_on_a_notify_socket(notify_socket):
    path, sock = notify_socket.path, notify_socket.sock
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


def test_a_reader_that_falls_behind_never_blocks_the_sender(notify_socket):
    # bound, never read: its queue fills after ~10 datagrams
    path, sock = notify_socket.path, notify_socket.sock
    n = Notifier({"NOTIFY_SOCKET": path})
    sent = []
    pinger = threading.Thread(target=lambda: sent.extend(n.watchdog() for _ in range(50)))
    pinger.start()
    pinger.join(30.0)               # a blocking send would hang here for good
    assert not pinger.is_alive() and len(sent) == 50
    assert sent[0] and not all(sent)        # the first fit, the overflow was dropped
    assert sock.recv(4096) == b"WATCHDOG=1"


def test_the_loop_pings_only_while_healthy(notify_socket):
    """A live service whose estimator step starts raising: the loop goes on, the failures are
    counted, WATCHDOG=1 stops (systemd would restart it) and STATUS= goes on."""
    import can

    from estimator.service.loop import Service
    from estimator.service_config import load_service_config

    stop = threading.Event()
    # ping each 50 ms
    notifier = Notifier({"NOTIFY_SOCKET": notify_socket.path, "WATCHDOG_USEC": "100000"})
    svc = Service(load_service_config(), lambda: can.Bus(interface="virtual",
                                                         channel="sdnotify-health"),
                  stop=stop, notifier=notifier)
    real_step = svc.est.step
    # phases on the loop's own cycles, not the wall clock: healthy, failing, healthy again
    # (each cycle is at least a period, so 150 cycles span 30 ping intervals or more)
    failing = threading.Event()
    phases = {"healthy": [], "sick": [], "again": []}

    def step():
        if failing.is_set():
            raise FloatingPointError("injected")
        real_step()

    def phase_of(k):
        if 10 <= k < 160:
            return "healthy"
        if 162 <= k < 310:              # from two cycles after the first failure: the ping
            return "sick"               # decided before it may arrive in the first one
        if 312 <= k:
            return "again"
        return None

    def each(now):
        k = svc.cycles
        failing.set() if 160 <= k < 310 else failing.clear()
        got = notify_socket.drain()
        if phase_of(k) is not None:
            phases[phase_of(k)] += got
        if k >= 460:
            stop.set()

    svc.start_rule.ready = lambda now, mask: True    # step from the first cycle, inputs or not
    svc.est.step = step
    svc.on_cycle.append(each)
    runner = threading.Thread(target=svc.run)
    runner.start()
    runner.join(120.0)                                # 120 s only bounds a loop that hangs
    stop.set()
    runner.join(5.0)
    assert not runner.is_alive()
    healthy, sick, again = phases["healthy"], phases["sick"], phases["again"]
    assert sum(m == "WATCHDOG=1" for m in healthy) >= 5
    assert not any(m == "WATCHDOG=1" for m in sick)
    assert any(m.startswith("STATUS=") for m in sick)
    assert sum(m == "WATCHDOG=1" for m in again) >= 3
    assert svc.step_errors > 50
