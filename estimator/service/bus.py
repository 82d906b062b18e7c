"""The service's CAN bus: where its settings come from, and a link that survives the bus.

Settings, first found wins per key: command-line flags (``--interface``, ``--channel``), the
``bus:`` section of the service config, then python-can's own configuration
(:func:`can.util.load_config`: ``CAN_INTERFACE`` / ``CAN_CHANNEL`` / ``CAN_BITRATE``, then
``~/can.conf``, ``/etc/can.conf``, ``~/.can``, ``~/.canrc``).

:class:`BusLink` wraps whatever :func:`can.Bus` opens:

* receive filters (``set_filters``; SocketCAN applies them in the kernel) on every open;
* a receive error (``CanError``/``OSError``: ENETDOWN, a closed socket, a vanished device)
  closes the bus and reopens it with exponential backoff (``backoff_initial`` doubling up to
  ``backoff_max`` s) while the loop goes on; the caller is never raised at;
* a send that fails on a full queue (ENOBUFS, EAGAIN, "transmit buffer full") is retried a few
  times with a short growing pause, then the frame is dropped and counted; a send failing with
  a link-down error takes the bus down like a receive error.  Frames given while the bus is down
  are dropped and counted (``send_errors``).
* :meth:`BusLink.send_wire` sends a frame already packed as the SocketCAN frame struct (the
  output encoder's :meth:`~estimator.canbus.encoder.OutputEncoder.encode_wire`) with one
  ``send`` on the raw socket, with the same retries and counts (:attr:`BusLink.sends_wire`).

* :meth:`BusLink.drain` reads every frame queued without waiting (the live loop's read at each
  deadline); on python-can's SocketCAN bus it and :meth:`BusLink.send` use the bus's raw socket
  directly (:mod:`estimator.service.socketcan`: no ``can.Message`` per received frame, no
  ``select`` per frame sent; the same filters, error frames, timestamps and errors).

State changes are logged (one line each), never every failing frame.
"""

from __future__ import annotations

import errno
import logging
import socket
import threading
import time
from collections.abc import Callable
from typing import Any

import can

from estimator.errors import ConfigError
from estimator.service.socketcan import RawReader, raw_reader

log = logging.getLogger(__name__)

_LINK_DOWN = frozenset({errno.ENETDOWN, errno.ENODEV, errno.ENXIO, errno.EBADF, errno.ENETUNREACH,
                        errno.EIO})


def bus_settings(file_bus: dict[str, Any] | None, source: str = "", *,
                 interface: str | None = None, channel: str | None = None) -> dict[str, Any]:
    """Keyword arguments for :func:`can.Bus`, merged as the module says.

    ``source`` is the service config file (for the error message).  No interface anywhere, or
    one python-can does not know: :class:`ConfigError` on key ``bus.interface``.
    """
    given = dict(file_bus or {})
    if interface:
        given["interface"] = interface
    if channel:
        given["channel"] = channel
    try:
        settings = can.util.load_config(config=given)
    except can.CanInterfaceNotImplementedError as exc:
        if '"None"' in str(exc):    # python-can's words when no source named an interface
            raise ConfigError(source, "bus.interface", _NO_INTERFACE) from None
        raise ConfigError(source, "bus.interface", f"{exc} (known: "
                          f"{', '.join(sorted(can.interfaces.VALID_INTERFACES))})") from None
    except (ValueError, TypeError) as exc:
        raise ConfigError(source, "bus", str(exc)) from None
    if not settings.get("interface"):
        raise ConfigError(source, "bus.interface", _NO_INTERFACE)
    return dict(settings)


_NO_INTERFACE = ("no CAN interface given (set bus.interface in the config, --interface, "
                 "CAN_INTERFACE or python-can's ~/.canrc)")


class BusLink:
    """A CAN bus that is reopened when it fails; ``recv``/``send`` never raise.

    ``opener()`` returns a new open bus (``lambda: can.Bus(**settings)``); ``filters`` are
    python-can filter dicts applied on each open (``None``: receive everything).  ``stop`` is
    waited on instead of sleeping, so a stop request ends any backoff pause at once.
    """

    def __init__(self, opener: Callable[[], can.BusABC], filters: list[dict] | None = None, *,
                 stop: threading.Event | None = None, backoff_initial: float = 0.1,
                 backoff_max: float = 5.0, send_retries: int = 3, send_pause: float = 2e-4,
                 clock: Callable[[], float] = time.monotonic, name: str = "",
                 raw_socketcan: bool = True) -> None:
        self.opener = opener
        self.filters = filters
        self.stop = stop if stop is not None else threading.Event()
        self.backoff_initial = backoff_initial
        self.backoff_max = backoff_max
        self.send_retries = send_retries
        self.send_pause = send_pause
        self.clock = clock
        self.name = name
        self.bus: can.BusABC | None = None
        self._backoff = backoff_initial
        self._proven = False
        self._next_attempt = 0.0
        self._last_error = ""
        self.opens = 0
        """Successful opens (the first one included)."""
        self.reconnects = 0
        """Times the bus went down after being up."""
        self.recv_errors = 0
        self.send_errors = 0
        """Frames not sent: dropped after retries, failed, or given while the bus was down."""
        self.send_retries_done = 0
        self.received = 0
        self.raw_socketcan = raw_socketcan
        """Read and write a SocketCAN bus through its raw socket in :meth:`drain` and
        :meth:`send` (:mod:`estimator.service.socketcan`), not python-can's recv and send."""
        self._raw: RawReader | None = None
        self._exact: frozenset | None = None
        """The filters as a set when they are all exact IDs (a set lookup per frame in
        :meth:`drain` instead of python-can's loop over them; the same frames pass)."""

    @property
    def up(self) -> bool:
        return self.bus is not None

    @property
    def last_error(self) -> str:
        return self._last_error

    def retry_in(self) -> float:
        """Seconds until the next reopen attempt (0 when up or due)."""
        return 0.0 if self.bus is not None else max(0.0, self._next_attempt - self.clock())

    def open(self, raise_setup_errors: bool = False) -> bool:
        """Try to open the bus now (if down); True when it is up afterwards.

        ``raise_setup_errors``: let the errors that no retry can fix propagate (python-can's
        ``CanInterfaceNotImplementedError``, a missing driver or optional package, and a
        ``TypeError`` from arguments the interface does not take); the service turns them
        into a configuration error at start-up.
        """
        if self.bus is not None:
            return True
        try:
            bus = self.opener()
        except (can.CanInterfaceNotImplementedError, TypeError) as exc:
            if raise_setup_errors:
                raise
            self._down_for(f"open failed: {exc}")
            return False
        except (can.CanError, OSError, ValueError) as exc:
            self._down_for(f"open failed: {exc}")
            return False
        self._exact = None
        try:
            if self.filters is not None:
                bus.set_filters(self.filters)
                self._exact = exact_filter(self.filters)
        except (can.CanError, OSError) as exc:
            log.warning("bus %s: receive filters not applied (%s); filtering in software",
                        self.name, exc)
        self.bus = bus
        self._raw = raw_reader(bus) if self.raw_socketcan else None
        self.opens += 1
        # The backoff is reset only once the reopened bus has carried a frame (_proven):
        # a SocketCAN socket bound to an interface that is still down opens fine and then
        # fails its first recv with ENETDOWN, which would otherwise reopen it every cycle.
        self._proven = False
        self._last_error = ""
        if self.opens > 1:
            log.info("bus %s: up again (%s)", self.name, bus.channel_info)
        else:
            log.info("bus %s: open (%s)", self.name, bus.channel_info)
        return True

    def _carried_a_frame(self) -> None:
        """The bus opened last has received or sent a frame: it works, so the backoff restarts."""
        self._proven = True
        self._backoff = self.backoff_initial

    def _down_for(self, why: str) -> None:
        if self.bus is not None:
            self.reconnects += 1
            self._close()
            log.warning("bus %s: down (%s); reopening with backoff", self.name, why)
        elif why != self._last_error:
            log.warning("bus %s: %s; retrying in %.2g s", self.name, why, self._backoff)
        self._last_error = why
        self._next_attempt = self.clock() + self._backoff
        self._backoff = min(self._backoff * 2.0, self.backoff_max)

    def _close(self) -> None:
        bus, self.bus, self._raw = self.bus, None, None
        if bus is not None:
            try:
                bus.shutdown()
            except Exception as exc:  # noqa: BLE001 - a dying bus may raise anything
                log.debug("bus %s: shutdown raised %s", self.name, exc)

    def recv(self, timeout: float) -> can.Message | None:
        """A frame, or None after ``timeout`` s (at most) without one or while down."""
        if self.bus is None:
            wait = self._next_attempt - self.clock()
            if wait > 0:
                self.stop.wait(min(wait, max(timeout, 0.0)))
                return None
            if not self.open():
                return None
        try:
            msg = self.bus.recv(max(timeout, 0.0))
        except (can.CanError, OSError) as exc:
            self.recv_errors += 1
            self._down_for(f"receive failed: {exc}")
            return None
        if msg is not None:
            self.received += 1
            if not self._proven:
                self._carried_a_frame()
        return msg

    def drain(self, sink, budget: float) -> bool:
        """Feed the frames queued now to ``sink`` without waiting; True if some may be left.

        Reads until nothing is queued or ``budget`` s (on :attr:`clock`) have passed, whichever
        comes first: ``sink.feed(msg)`` gets each python-can message, except on SocketCAN,
        where the raw reader gives ``sink.feed_raw(can_id, data, timestamp)`` and makes no
        message object (:mod:`estimator.service.socketcan`).  While down it only tries the
        reopen that is due.  A receive error takes the bus down as in :meth:`recv`; nothing
        raises.
        """
        if self.bus is None and (self._next_attempt > self.clock() or not self.open()):
            return False
        received, raw, error = self.received, self._raw, None
        try:
            if raw is not None:
                more = raw.drain(sink.feed_raw, self.clock, self.clock() + budget)
            else:
                more = self._drain_messages(sink.feed, self.clock() + budget)
        except (can.CanError, OSError) as exc:
            error, more = exc, False
        if raw is not None:
            self.received += raw.take_count()
        if self.received != received and not self._proven:
            self._carried_a_frame()
        if error is not None:
            self.recv_errors += 1
            self._down_for(f"receive failed: {error}")
        return more

    def _drain_messages(self, feed, until: float) -> bool:
        """python-can's own receive path, without waiting.  ``recv(0)`` cannot tell "nothing
        queued" from "a frame the software filter dropped" (both return None), so this calls
        what ``recv`` calls: the interface's ``_recv_internal(0)`` and the bus's filter."""
        bus, clock = self.bus, self.clock
        if type(bus)._recv_internal is can.BusABC._recv_internal:    # an interface that
            while (msg := bus.recv(0.0)) is not None:                 # overrides recv only
                self.received += 1
                feed(msg)
                if clock() >= until:
                    return True
            return False
        recv, matches, exact = bus._recv_internal, bus._matches_filters, self._exact
        while True:
            msg, filtered = recv(0.0)
            if msg is None:
                return False
            if filtered or (matches(msg) if exact is None else (
                    msg.arbitration_id & (0x1FFFFFFF if msg.is_extended_id else 0x7FF),
                    msg.is_extended_id) in exact):
                self.received += 1
                feed(msg)
            if clock() >= until:
                return True

    def send(self, msg: can.Message) -> bool:
        """Send ``msg``; False (and counted) when it could not be sent."""
        if self.bus is None:
            self.send_errors += 1
            return False
        raw = self._raw
        return self._deliver(raw.send if raw is not None else self._send_message, msg)

    @property
    def sends_wire(self) -> bool:
        """True when :meth:`send_wire` can write frame structs straight to a raw socket."""
        return self._raw is not None

    def send_wire(self, frame) -> bool:
        """Send one SocketCAN ``can_frame`` / ``canfd_frame`` struct (bytes-like, e.g. a frame
        of :meth:`OutputEncoder.encode_wire`) with one ``send`` on the raw socket; as
        :meth:`send` otherwise (False and counted; also while not on a raw socket)."""
        raw = self._raw
        if self.bus is None or raw is None:
            self.send_errors += 1
            return False
        return self._deliver(self._send_struct, frame)

    def _send_struct(self, frame) -> None:
        self._raw.sock.send(frame, socket.MSG_DONTWAIT)

    def _send_message(self, msg: can.Message) -> None:
        self.bus.send(msg, timeout=0)

    def _deliver(self, write, frame) -> bool:
        """``write(frame)`` with the retries of the module docstring."""
        pause = self.send_pause
        for attempt in range(self.send_retries + 1):
            try:
                write(frame)
                if not self._proven:
                    self._carried_a_frame()
                return True
            except (can.CanError, OSError, ValueError) as exc:
                code = _errno(exc)
                if code in _LINK_DOWN or _closed(exc):
                    self.send_errors += 1
                    self._down_for(f"send failed: {exc}")
                    return False
                if attempt == self.send_retries:
                    self.send_errors += 1
                    return False
                self.send_retries_done += 1
                time.sleep(pause)
                pause *= 2.0
        return False  # pragma: no cover - the loop always returns

    def shutdown(self) -> None:
        self._close()


def exact_filter(filters: list[dict]) -> frozenset | None:
    """``{(can_id, extended)}`` when every filter matches one ID of a stated format with the
    format's full mask (the decoder's filters), so that a message passes python-can's
    ``_matches_filters`` exactly when ``(arbitration_id & mask, is_extended_id)`` is in the set;
    None for any other filter list."""
    keys = set()
    for f in filters:
        if "extended" not in f:
            return None
        extended = bool(f["extended"])
        mask = 0x1FFFFFFF if extended else 0x7FF
        if f["can_mask"] != mask:
            return None
        keys.add((f["can_id"] & mask, extended))
    return frozenset(keys)


def _errno(exc: BaseException) -> int | None:
    code = getattr(exc, "error_code", None)
    if code is None:
        code = getattr(exc, "errno", None)
    if code is None and exc.__cause__ is not None:
        code = getattr(exc.__cause__, "errno", None)
    return code


def _closed(exc: BaseException) -> bool:
    return "closed bus" in str(exc).lower()




BusLike = can.BusABC | Callable[[], can.BusABC] | BusLink | None
"""What a service takes as its bus (:func:`link_for`)."""


def link_for(bus: BusLike, filters, stop, name) -> BusLink | None:
    """The :class:`BusLink` of a service's ``bus`` argument: an open bus (used once, not
    reopened), a function that opens one, a ready link (given ``filters`` and ``stop``), or
    None."""
    if bus is None or isinstance(bus, BusLink):
        if isinstance(bus, BusLink):
            bus.filters = filters
            bus.stop = stop
        return bus
    if isinstance(bus, can.BusABC):
        opened = bus

        def reuse() -> can.BusABC:
            nonlocal opened
            if opened is None:
                raise can.CanOperationError("this bus was given open and cannot be reopened")
            b, opened = opened, None
            return b

        return BusLink(reuse, filters, stop=stop, name=name or str(bus.channel_info))
    return BusLink(bus, filters, stop=stop, name=name or "can")


__all__ = ["BusLike", "BusLink", "bus_settings", "link_for"]
