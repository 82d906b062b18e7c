"""SocketCAN frames read straight from the raw socket python-can opened, without can.Message.

python-can's ``SocketcanBus.recv`` costs, per frame, a ``select``, a ``recvmsg``, the parsing of
the frame into a :class:`can.Message` and the bus's software-filter bookkeeping.  That is cheap
on a gateway, but under QEMU's TCG (the HIL lane, docs/hil.md) it took ~1 ms of guest CPU per
frame, more than the 1000 frames/s of the car leave.  :class:`RawReader` reads the same socket
(same kernel receive filters, same error-frame mask, same ``SO_TIMESTAMPNS`` timestamps, all
set by python-can when it opened and filtered the bus) with non-blocking ``recvmsg`` calls, as
many as are queued, and hands each frame to ``feed_raw(can_id, data, timestamp)``:

``can_id``     the kernel's ``can_id`` word: the identifier with the ``CAN_EFF_FLAG`` (extended),
               ``CAN_RTR_FLAG`` (remote) and ``CAN_ERR_FLAG`` (error frame) bits;
``data``       the payload, ``bytes``, as long as python-can's ``Message.data`` would be (a
               CAN FD length that is no FD length is rounded up, as python-can does);
``timestamp``  s since the epoch, ``seconds + nanoseconds * 1e-9`` of the kernel's receive
               time, the same float python-can computes.

A read error (``ENETDOWN`` when the interface goes down, ``EBADF`` on a closed socket) raises
the ``OSError`` to the caller (:meth:`estimator.service.bus.BusLink.drain`), which takes the bus
down and reopens it exactly as for a python-can receive error.

:meth:`RawReader.send` writes a frame the same way: the bytes of python-can's own
``build_can_frame`` (packed here without its per-byte work), one non-blocking ``send``, no
``select`` first.  What the kernel refuses raises its ``OSError`` (``ENOBUFS`` on a full
transmit queue, ``EAGAIN`` on a full socket buffer, ``ENETDOWN``), which
:meth:`~estimator.service.bus.BusLink.send` retries, counts or takes the bus down on, as it
does python-can's ``CanOperationError`` with the same errno.
"""

from __future__ import annotations

import socket
import struct
import time
from collections.abc import Callable

CAN_EFF_FLAG = 0x80000000
CAN_RTR_FLAG = 0x40000000
CAN_ERR_FLAG = 0x20000000
CANFD_MTU = 72
"""Bytes of a ``struct canfd_frame``; a classic ``struct can_frame`` has 16."""

_HEAD = struct.Struct("=IB")
"""``can_id`` and ``len`` of ``struct can_frame`` / ``struct canfd_frame`` (python-can's too)."""
_STAMP = struct.Struct("@ll")
"""``struct timespec`` of the ``SO_TIMESTAMPNS`` control message (python-can's layout)."""
_ANCILLARY = socket.CMSG_SPACE(_STAMP.size)
_HEADER = struct.Struct("=IBB1xB")
"""``can_id``, ``len``, ``flags``, ``len8_dlc`` (python-can's ``CAN_FRAME_HEADER_STRUCT``)."""
CANFD_BRS, CANFD_ESI, CANFD_FDF = 0x01, 0x02, 0x04
_FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)
_DATA_LENGTH = tuple(min((n for n in _FD_LENGTHS if n >= k), default=64) for k in range(256))
"""``len`` field -> payload bytes python-can keeps (next CAN FD length; 64 at most)."""


def raw_reader(bus) -> RawReader | None:
    """A :class:`RawReader` of ``bus``'s socket when ``bus`` is python-can's SocketCAN bus with
    a blocking socket (as python-can opens it); None for any other bus."""
    try:
        from can.interfaces.socketcan import SocketcanBus
    except ImportError:                     # pragma: no cover - python-can ships it everywhere
        return None
    if not isinstance(bus, SocketcanBus):
        return None
    sock = getattr(bus, "socket", None)
    if not isinstance(sock, socket.socket) or sock.gettimeout() is not None:
        return None                         # a timeout would make recvmsg wait (and raise)
    if not getattr(bus, "channel", ""):
        return None                         # bound to every interface: sends need sendto
    return RawReader(sock)


def frame_bytes(msg) -> bytes:
    """``msg`` as the kernel's ``struct can_frame`` / ``canfd_frame``: the bytes python-can's
    ``build_can_frame`` makes (tests/test_service_socketcan.py compares them)."""
    can_id = msg.arbitration_id
    if msg.is_extended_id:
        can_id |= CAN_EFF_FLAG
    if msg.is_remote_frame:
        can_id |= CAN_RTR_FLAG
    if msg.is_error_frame:
        can_id |= CAN_ERR_FLAG
    data = bytes(msg.data)
    n = len(data)
    if n > 64:
        raise ValueError(f"{n} data bytes: a CAN FD frame holds 64 at most")
    flags = CANFD_FDF if msg.is_fd else 0
    if msg.bitrate_switch:
        flags |= CANFD_BRS
    if msg.error_state_indicator:
        flags |= CANFD_ESI
    size = 64 if msg.is_fd else 8
    return _HEADER.pack(can_id, msg.dlc if msg.is_remote_frame else _DATA_LENGTH[n], flags,
                        msg.dlc) + (data + bytes(size - n) if n < size else data)


class RawReader:
    """Non-blocking batch reads of one raw CAN socket (module docstring)."""

    def __init__(self, sock: socket.socket) -> None:
        self.sock = sock
        self.frames = 0
        """Frames read since the last :meth:`take_count`."""

    def send(self, msg) -> None:
        """Write ``msg`` without waiting; raises the kernel's ``OSError`` (module docstring)."""
        self.sock.send(frame_bytes(msg), socket.MSG_DONTWAIT)

    def take_count(self) -> int:
        n, self.frames = self.frames, 0
        return n

    def drain(self, feed_raw: Callable[[int, bytes, float], None], clock: Callable[[], float],
              until: float) -> bool:
        """Feed every queued frame until none is left (False) or ``clock()`` reaches ``until``
        (True: some may be left).  Raises the socket's ``OSError`` other than "nothing queued".
        """
        recvmsg = self.sock.recvmsg
        head, stamp, lengths = _HEAD.unpack_from, _STAMP.unpack_from, _DATA_LENGTH
        n = 0
        try:
            while True:
                try:
                    frame, ancillary, _flags, _addr = recvmsg(CANFD_MTU, _ANCILLARY,
                                                              socket.MSG_DONTWAIT)
                except BlockingIOError:
                    return False
                n += 1
                can_id, length = head(frame)
                if ancillary:
                    seconds, nanoseconds = stamp(ancillary[0][2])
                    t = seconds + nanoseconds * 1e-9
                else:                       # SO_TIMESTAMPNS off: never with python-can's bus
                    t = time.time()
                feed_raw(can_id, frame[8:8 + lengths[length]], t)
                if clock() >= until:
                    return True
        finally:
            self.frames += n


__all__ = ["CAN_EFF_FLAG", "CAN_ERR_FLAG", "CAN_RTR_FLAG", "RawReader", "frame_bytes",
           "raw_reader"]
