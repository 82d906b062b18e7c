"""The raw SocketCAN receive path against python-can's own, on kernel datagrams.

The build machines' kernel has no AF_CAN, so the frames travel as datagrams of a Unix socket
pair with ``SO_TIMESTAMPNS`` set, laid out by python-can's own ``build_can_frame`` (the kernel's
``struct can_frame`` / ``struct canfd_frame``): the kernel stamps them and hands back the same
``recvmsg`` results a CAN_RAW socket gives.  Each recorded result is read twice, by python-can's
``capture_message`` and by :class:`RawReader`, so both see the very same bytes and timestamp.
The real CAN_RAW socket is checked in the HIL lane (tests/hil/smoke_bus.py).
"""

import errno
import math
import socket
import time

import can
import pytest
from can.interfaces.socketcan import SocketcanBus
from can.interfaces.socketcan.socketcan import build_can_frame, capture_message

from estimator.canbus.decoder import InputDecoder
from estimator.facade import Estimator
from estimator.service.bus import BusLink
from estimator.service.socketcan import CANFD_MTU, RawReader, raw_reader

SO_TIMESTAMPNS = 35


def _decoder(config) -> InputDecoder:
    return InputDecoder(config.inputs, Estimator(config.vehicle, config.observer).inputs)


def _pair():
    tx, rx = socket.socketpair(socket.AF_UNIX, socket.SOCK_DGRAM)
    rx.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
    rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    tx.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4 << 20)
    return tx, rx


class Recorded:
    """Plays back recorded ``recvmsg`` results, then "nothing queued" (EAGAIN)."""

    def __init__(self, results):
        self.results = list(results)

    def recvmsg(self, *_args):
        if not self.results:
            raise BlockingIOError(errno.EAGAIN, "Resource temporarily unavailable")
        return self.results.pop(0)


def _record(frames):
    """The kernel's recvmsg results for ``frames`` sent as CAN_RAW datagrams."""
    tx, rx = _pair()
    try:
        out = []
        for f in frames:
            tx.send(build_can_frame(f))
            out.append(rx.recvmsg(CANFD_MTU, socket.CMSG_SPACE(16), socket.MSG_DONTWAIT))
        return out
    finally:
        tx.close()
        rx.close()


def _odd_frames():
    """Every kind the kernel delivers: standard, extended, remote, error, FD (BRS, ESI)."""
    m = can.Message
    return [
        m(arbitration_id=0x123, data=b"\x01\x02", is_extended_id=False),
        m(arbitration_id=0x7FF, data=bytes(8), is_extended_id=False),
        m(arbitration_id=0x1ABCDEF0, data=b"\xff" * 8, is_extended_id=True),
        m(arbitration_id=0x42, is_remote_frame=True, dlc=4, is_extended_id=False),
        m(arbitration_id=0x4, is_error_frame=True, data=bytes(8), is_extended_id=False),
        m(arbitration_id=0x55, data=bytes(range(24)), is_fd=True, bitrate_switch=True,
          is_extended_id=False),
        m(arbitration_id=0x1000, data=bytes(range(64)), is_fd=True, error_state_indicator=True,
          is_extended_id=True),
        m(arbitration_id=0x56, data=b"", is_fd=True, is_extended_id=False),
    ]


def _raw_read(results):
    got = []
    reader = RawReader(Recorded(results))
    assert reader.drain(lambda i, d, t: got.append((i, d, t)), time.monotonic, math.inf) is False
    assert reader.take_count() == len(results) and reader.take_count() == 0
    return got


def test_the_raw_reader_reads_what_python_can_reads_from_the_same_datagrams(weave):
    frames = _odd_frames() + weave.frames[:40]
    results = _record(frames)
    theirs = [capture_message(Recorded([r])) for r in results]
    mine = _raw_read(results)
    assert len(mine) == len(theirs) == len(frames)
    for (can_id, data, t), msg in zip(mine, theirs, strict=True):
        assert t == msg.timestamp                           # the same float, bit for bit
        # python-can keeps no payload for a remote frame (the decoder never maps one)
        assert isinstance(data, bytes) and (data == bytes(msg.data) or msg.is_remote_frame)
        assert bool(can_id & 0x80000000) == msg.is_extended_id
        assert bool(can_id & 0x40000000) == msg.is_remote_frame
        assert bool(can_id & 0x20000000) == msg.is_error_frame
        assert can_id & (0x1FFFFFFF if msg.is_extended_id else 0x7FF) == msg.arbitration_id


def test_feed_raw_decodes_exactly_as_feed_of_python_cans_message(weave, service_config):
    # the weave's frames, a corrupted copy of each tenth (checksum), junk IDs and error frames
    frames = []
    for k, f in enumerate(weave.frames[:3000]):
        frames.append(f)
        if k % 10 == 0:
            bad = bytearray(f.data)
            bad[3] ^= 0x40
            frames.append(can.Message(arbitration_id=f.arbitration_id, data=bad,
                                      is_extended_id=False))
        if k % 97 == 0:
            frames += _odd_frames()
    results = _record(frames)
    est_a = Estimator(service_config.vehicle, service_config.observer)
    est_b = Estimator(service_config.vehicle, service_config.observer)
    a = InputDecoder(service_config.inputs, est_a.inputs)
    b = InputDecoder(service_config.inputs, est_b.inputs)
    for r in results:
        a.feed(capture_message(Recorded([r])))
    for can_id, data, t in _raw_read(results):
        b.feed_raw(can_id, data, t)
    assert a.stats == b.stats
    assert a.stats.accepted > 2500 and a.stats.checksum > 250 and a.stats.unmapped > 100
    assert a._value == b._value and a._time == b._time     # every input and its frame time
    now = max(a._time)
    a.publish(now)
    b.publish(now)
    assert a.stale_mask == b.stale_mask == 0


def test_feed_raw_masks_identifier_bits_above_the_frame_format_as_python_can_does(
        weave, service_config):
    f = weave.frames[0]
    dec = _decoder(service_config)
    dec.feed_raw(f.arbitration_id | 0x1000, bytes(f.data), 1.0)   # bit 12 of a standard ID
    dec.feed_raw(f.arbitration_id | 0x80000000, bytes(f.data), 1.0)  # extended: another ID
    dec.feed_raw(f.arbitration_id | 0x40000000, bytes(f.data), 1.0)  # remote
    assert dec.stats.accepted == 1 and dec.stats.unmapped == 2


class UnixSocketcanBus(SocketcanBus):
    """python-can's SocketCAN bus class on a Unix datagram socket (no AF_CAN here): the
    service sees a SocketcanBus whose ``socket`` is a real kernel socket with timestamps."""

    def __init__(self, rx):
        self.socket = rx
        self.channel = "unix"
        self.channel_info = "unix socket pair"
        self._bcm_sockets = {}
        self._is_filtered = False
        can.BusABC.__init__(self, channel="unix")

    def _apply_filters(self, filters):
        self._is_filtered = True            # the kernel's job on CAN_RAW; unmapped IDs pass


def test_bus_link_drains_a_socketcan_bus_through_the_raw_reader_and_survives_its_end(
        weave, service_config):
    tx, rx = _pair()
    opened = []

    def opener():
        if opened:
            raise OSError(errno.ENODEV, "No such device")
        opened.append(UnixSocketcanBus(rx))
        return opened[-1]

    link = BusLink(opener, [{"can_id": 0x100, "can_mask": 0x7FF}], backoff_initial=0.02)
    dec = _decoder(service_config)
    try:
        assert link.open() and link._raw is not None
        frames = weave.frames[:500]
        for f in frames:
            tx.send(build_can_frame(f))
        assert link.drain(dec, 0.0) is True                  # budget spent after one frame
        assert link.drain(dec, 10.0) is False                # then everything queued
        assert dec.stats.accepted == len(frames) and link.received == len(frames)
        assert link._proven
        rx.close()                                           # the socket is gone: EBADF
        assert link.drain(dec, 1.0) is False
        assert not link.up and link.recv_errors == 1 and link.reconnects == 1
        assert opened[0]._is_shutdown
    finally:
        link.shutdown()
        tx.close()


def test_only_pythons_socketcan_bus_gets_the_raw_reader():
    bus = can.Bus(interface="virtual", channel="raw-reader-none")
    try:
        assert raw_reader(bus) is None
    finally:
        bus.shutdown()
    tx, rx = _pair()
    bus = UnixSocketcanBus(rx)
    try:
        assert isinstance(raw_reader(bus), RawReader)
        rx.settimeout(0.5)                  # recvmsg would wait: python-can's path instead
        assert raw_reader(bus) is None
        link = BusLink(lambda: bus, raw_socketcan=False)
        assert link.open() and link._raw is None
    finally:
        bus.shutdown()
        tx.close()


@pytest.mark.parametrize("nanoseconds", [0, 999_999_999])
def test_the_timestamp_is_python_cans_float(nanoseconds):
    import struct
    cf = build_can_frame(can.Message(arbitration_id=1, data=b"\x00", is_extended_id=False))
    anc = [(socket.SOL_SOCKET, SO_TIMESTAMPNS, struct.pack("@ll", 1765000000, nanoseconds))]
    result = (cf, anc, 0, None)
    assert _raw_read([result])[0][2] == capture_message(Recorded([result])).timestamp


def test_frame_bytes_are_python_cans_build_can_frame(weave):
    from estimator.service.socketcan import frame_bytes
    frames = _odd_frames() + weave.frames[:20] + [
        can.Message(arbitration_id=0x10, data=bytes(range(n)), is_fd=True, is_extended_id=False)
        for n in (9, 13, 33, 50)] + [
        can.Message(arbitration_id=0x10, data=bytes(range(n)), is_extended_id=False)
        for n in range(9)]
    for f in frames:
        assert frame_bytes(f) == build_can_frame(f), f
    with pytest.raises(ValueError):
        frame_bytes(can.Message(arbitration_id=1, data=bytes(65), is_fd=True, check=False))


def test_bus_link_sends_through_the_raw_socket_and_maps_its_errors(weave):
    tx, rx = _pair()
    bus = UnixSocketcanBus(tx)              # the service's end: it sends on tx
    link = BusLink(lambda: bus, send_pause=1e-5)
    try:
        assert link.open() and link._raw is not None
        out = weave.frames[:7]
        assert all(link.send(f) for f in out)
        got = [rx.recv(CANFD_MTU) for _ in out]
        assert got == [build_can_frame(f) for f in out]
        rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1)   # the peer stops reading: the
        sent = 0                                                # socket fills (EAGAIN)
        while link.send(out[0]) and sent < 100000:
            sent += 1
        assert link.send_errors == 1 and link.send_retries_done == 3 and link.up
        rx.close()                          # the other end is gone: ECONNREFUSED, retried too
        tx.close()                          # our socket closed: EBADF takes the link down
        assert not link.send(out[0])
        assert not link.up and link.reconnects == 1
    finally:
        link.shutdown()


def test_the_service_sends_each_output_frame_as_one_struct_on_the_raw_socket(service_config):
    """On a raw socket the cycle sends the encoder's wire structs (``send_wire``): the bytes
    python-can's ``build_can_frame`` makes of the frames ``encode`` gives, one datagram each."""
    from estimator.service.loop import Service

    tx, rx = _pair()
    service = Service(service_config, UnixSocketcanBus(tx))
    try:
        assert service.link.open() and service.link.sends_wire
        service.cycle(0.01)
        sent = [rx.recv(CANFD_MTU) for _ in range(service.sent)]
        enc = service.enc
        enc._state["alive"] = 0             # the same cycle again: the same counters
        enc._state["cycle"], enc._cycle = 0, 0
        assert sent == [build_can_frame(m) for m in enc.encode(0.01, service.status)]
        assert service.sent == len(service_config.outputs.messages) == 11   # all at cycle 0
        rx.close()
        tx.close()                          # our socket closed: EBADF takes the link down
        assert not service.link.send_wire(sent[0]) and not service.link.up
        assert service.link.send_errors == 1
        assert not service.link.send_wire(sent[0]) and service.link.send_errors == 2
    finally:
        service.link.shutdown()
