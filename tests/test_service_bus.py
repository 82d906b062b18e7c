"""The bus link: settings precedence, receive filters, reconnect with backoff, send retries.

The ``flaky_bus`` fixture (tests/conftest.py) is a real python-can bus (a ``BusABC`` subclass
over the ``virtual`` interface) that fails on command, the way SocketCAN does: ENOBUFS on a full
queue, ENETDOWN when the interface goes down, a refused open while the device is absent.
"""

import errno
import threading

import can
import pytest

from estimator.errors import ConfigError
from estimator.service.bus import BusLink, bus_settings


def _msg(i=0x100):
    return can.Message(arbitration_id=i, data=b"\x01\x02", is_extended_id=False)


def test_cli_overrides_file_which_overrides_python_can_environment(monkeypatch):
    monkeypatch.setenv("CAN_INTERFACE", "udp_multicast")
    monkeypatch.setenv("CAN_CHANNEL", "239.74.163.9")
    assert bus_settings(None)["interface"] == "udp_multicast"
    assert bus_settings(None)["channel"] == "239.74.163.9"
    file_bus = {"interface": "virtual", "channel": "from-file", "fd": False}
    s = bus_settings(file_bus)
    assert (s["interface"], s["channel"], s["fd"]) == ("virtual", "from-file", False)
    s = bus_settings(file_bus, interface="socketcan", channel="vcan7")
    assert (s["interface"], s["channel"]) == ("socketcan", "vcan7")
    # the file names only the interface: the channel comes from the environment
    assert bus_settings({"interface": "virtual"})["channel"] == "239.74.163.9"


def test_python_can_config_file_fills_what_flags_and_file_leave_open(monkeypatch, tmp_path):
    monkeypatch.delenv("CAN_INTERFACE", raising=False)
    monkeypatch.delenv("CAN_CHANNEL", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    (tmp_path / ".canrc").write_text("[default]\ninterface = virtual\nchannel = from-canrc\n"
                                     "bitrate = 500000\n")
    s = bus_settings(None)
    assert (s["interface"], s["channel"], s["bitrate"]) == ("virtual", "from-canrc", 500000)
    s = bus_settings({"channel": "from-service-yaml"}, channel=None)
    assert (s["interface"], s["channel"]) == ("virtual", "from-service-yaml")


def test_unknown_or_missing_interface_is_a_config_error(monkeypatch, tmp_path):
    monkeypatch.delenv("CAN_INTERFACE", raising=False)
    monkeypatch.delenv("CAN_CHANNEL", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))   # no ~/.canrc
    with pytest.raises(ConfigError) as err:
        bus_settings({"interface": "nosuchbus"}, "service.yaml")
    assert (err.value.file, err.value.key) == ("service.yaml", "bus.interface")
    if not __import__("os").path.exists("/etc/can.conf"):
        with pytest.raises(ConfigError) as err:
            bus_settings({}, "service.yaml")
        assert "no CAN interface" in err.value.problem


def test_filters_are_applied_on_open_and_unmapped_ids_do_not_arrive():
    link = BusLink(lambda: can.Bus(interface="virtual", channel="bus-filters"),
                   [{"can_id": 0x100, "can_mask": 0x7FF, "extended": False}])
    peer = can.Bus(interface="virtual", channel="bus-filters")
    try:
        assert link.open()
        peer.send(_msg(0x200))
        peer.send(_msg(0x100))
        got = link.recv(0.5)
        assert got is not None and got.arbitration_id == 0x100
        assert link.recv(0.05) is None
    finally:
        link.shutdown()
        peer.shutdown()


def test_enobufs_is_retried_then_sent(flaky_bus):
    faults = {"send": errno.ENOBUFS, "send_times": 2}
    link = BusLink(lambda: flaky_bus("bus-enobufs", faults))
    peer = can.Bus(interface="virtual", channel="bus-enobufs")
    try:
        assert link.open()
        assert link.send(_msg())
        assert link.send_retries_done == 2 and link.send_errors == 0
        assert peer.recv(0.5) is not None
        faults.update(send=errno.ENOBUFS, send_times=None)   # the queue stays full
        assert not link.send(_msg())
        assert link.send_errors == 1 and link.up   # dropped and counted, bus still up
    finally:
        link.shutdown()
        peer.shutdown()


def test_enetdown_on_recv_closes_reopens_with_backoff_and_resumes(flaky_bus):
    faults = {}
    opened = []

    def opener():
        bus = flaky_bus("bus-down", faults)
        opened.append(bus)
        return bus

    link = BusLink(opener, backoff_initial=0.02, backoff_max=0.08)
    peer = can.Bus(interface="virtual", channel="bus-down")
    try:
        assert link.open()
        faults["recv"] = errno.ENETDOWN
        assert link.recv(0.01) is None
        assert not link.up and link.reconnects == 1 and link.recv_errors == 1
        faults["recv"] = None
        faults["open"] = errno.ENODEV          # the device is gone for a while
        for _ in range(20):
            link.recv(0.01)
        assert not link.up
        assert not link.send(_msg())           # while down: dropped and counted
        assert link.send_errors == 1
        faults["open"] = None                  # back
        for _ in range(30):
            link.recv(0.01)
            if link.up:
                break
        assert link.up and link.opens == 2
        assert opened[0]._is_shutdown
        peer.send(_msg(0x123))
        got = None
        for _ in range(10):
            got = got or link.recv(0.05)
        assert got is not None and got.arbitration_id == 0x123
    finally:
        link.shutdown()
        peer.shutdown()


def test_enetdown_on_send_takes_the_link_down_and_stop_ends_the_backoff_wait(flaky_bus):
    faults = {}
    stop = threading.Event()
    link = BusLink(lambda: flaky_bus("bus-send-down", faults), stop=stop,
                   backoff_initial=30.0, backoff_max=30.0)
    try:
        assert link.open()
        faults["send"] = errno.ENETDOWN
        assert not link.send(_msg())
        assert not link.up and link.send_errors == 1
        stop.set()
        import time
        t = time.monotonic()
        link.recv(60.0)                        # the 30 s backoff would block without stop
        assert time.monotonic() - t < 20.0     # ended by stop at all, not how soon
    finally:
        link.shutdown()


class _Sink:
    """Collects what :meth:`BusLink.drain` feeds (the decoder's two entry points)."""

    def __init__(self):
        self.msgs, self.raw = [], []

    def feed(self, msg):
        self.msgs.append(msg)

    def feed_raw(self, can_id, data, t):
        self.raw.append((can_id, data, t))


def test_drain_reads_every_queued_frame_past_the_software_filter_without_waiting():
    # recv(0) returns None on a frame the software filter drops even when more are queued;
    # drain must read on to the end of the queue
    import time
    link = BusLink(lambda: can.Bus(interface="virtual", channel="bus-drain"),
                   [{"can_id": 0x100, "can_mask": 0x7FF, "extended": False}])
    peer = can.Bus(interface="virtual", channel="bus-drain")
    sink = _Sink()
    try:
        assert link.open()
        for i in range(50):
            peer.send(_msg(0x200 if i % 2 else 0x100))
        t = time.monotonic()
        assert link.drain(sink, 60.0) is False         # the queue is empty afterwards
        assert time.monotonic() - t < 20.0             # it did not wait out its budget
        assert [m.arbitration_id for m in sink.msgs] == [0x100] * 25 and link.received == 25
        assert link.drain(sink, 1.0) is False and len(sink.msgs) == 25   # nothing waits
    finally:
        link.shutdown()
        peer.shutdown()


def test_drain_stops_on_its_budget_and_the_rest_stays_queued():
    link = BusLink(lambda: can.Bus(interface="virtual", channel="bus-budget"))
    peer = can.Bus(interface="virtual", channel="bus-budget")
    sink = _Sink()
    try:
        assert link.open()
        for _ in range(20):
            peer.send(_msg())
        assert link.drain(sink, 0.0) is True           # one frame, then the budget is spent
        assert len(sink.msgs) == 1
        assert link.drain(sink, 60.0) is False and len(sink.msgs) == 20
    finally:
        link.shutdown()
        peer.shutdown()


def test_drain_on_enetdown_takes_the_link_down_and_reopens_as_recv_does(flaky_bus):
    faults = {}
    clock = [0.0]                       # the link's clock, stepped here: the backoff is exact
    link = BusLink(lambda: flaky_bus("bus-drain-down", faults), backoff_initial=0.02,
                   clock=lambda: clock[0])
    peer = can.Bus(interface="virtual", channel="bus-drain-down")
    sink = _Sink()
    try:
        assert link.open()
        faults["recv"] = errno.ENETDOWN
        assert link.drain(sink, 0.01) is False
        assert not link.up and link.reconnects == 1 and link.recv_errors == 1
        faults["recv"] = None
        assert link.drain(sink, 0.01) is False and not link.up   # backoff: not yet
        clock[0] += 0.03
        peer.send(_msg(0x321))
        link.drain(sink, 0.01)                                  # reopened (the frame sent
        assert link.up and link.opens == 2                      # before it is not seen)
        peer.send(_msg(0x321))
        link.drain(sink, 0.01)
        assert [m.arbitration_id for m in sink.msgs] == [0x321]
        assert link._backoff == link.backoff_initial            # proven by that frame
    finally:
        link.shutdown()
        peer.shutdown()


def test_the_exact_filter_set_passes_what_python_cans_filters_pass():
    import random

    from estimator.service.bus import exact_filter
    filters = [{"can_id": 0x100, "can_mask": 0x7FF, "extended": False},
               {"can_id": 0x1ABCDE23, "can_mask": 0x1FFFFFFF, "extended": True},
               {"can_id": 0x0B0, "can_mask": 0x7FF, "extended": False}]
    exact = exact_filter(filters)
    bus = can.Bus(interface="virtual", channel="bus-exact", can_filters=filters)
    rng = random.Random(4)
    try:
        ids = [0x100, 0x0B0, 0x1ABCDE23, 0x900, 0x8B0, 0x100 | 0x800, 0x0ABCDE23, 0x123]
        ids += [rng.randrange(0x20000000) for _ in range(2000)]
        for i in ids:
            for ext in (False, True):
                m = can.Message(arbitration_id=i, is_extended_id=ext, check=False)
                mine = (i & (0x1FFFFFFF if ext else 0x7FF), ext) in exact
                assert mine == bus._matches_filters(m), (hex(i), ext)
    finally:
        bus.shutdown()
    assert exact_filter([{"can_id": 0x100, "can_mask": 0x700, "extended": False}]) is None
    assert exact_filter([{"can_id": 0x100, "can_mask": 0x7FF}]) is None
    assert exact_filter([{"can_id": 0x100, "can_mask": 0xFFFFFFFF, "extended": False}]) is None
