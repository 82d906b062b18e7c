"""The systemd notification protocol (sd_notify(3)) over a unix datagram socket.

``NOTIFY_SOCKET`` names the socket: a filesystem path, or an abstract socket written with a
leading ``@`` (sent as a leading NUL byte).  Without it (not started by systemd with
``Type=notify``) every call is a no-op.  ``WATCHDOG_USEC`` (and ``WATCHDOG_PID``, when set, must
be this process) gives the watchdog timeout; the service pings at half of it.

A failing send is logged once and otherwise ignored: the notifier never stops the service.
Sends never block (``MSG_DONTWAIT``): a unix datagram queue holds only
``net.unix.max_dgram_qlen`` (10) datagrams, and a reader that falls behind must not stall the
loop; a datagram that does not fit is dropped.
"""

from __future__ import annotations

import logging
import os
import socket

log = logging.getLogger(__name__)


class Notifier:
    """Sends ``READY=1``, ``WATCHDOG=1``, ``STATUS=...`` and ``STOPPING=1`` to systemd."""

    def __init__(self, environ: dict[str, str] | None = None) -> None:
        env = os.environ if environ is None else environ
        self.address = _address(env.get("NOTIFY_SOCKET", ""))
        self.watchdog_interval = _watchdog_interval(env)
        self._sock: socket.socket | None = None
        self._warned = False
        if self.address is not None:
            try:
                self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM | socket.SOCK_CLOEXEC)
            except OSError as exc:  # pragma: no cover - AF_UNIX exists on Linux
                log.warning("sd_notify disabled: cannot create socket: %s", exc)

    @property
    def enabled(self) -> bool:
        """True when a notification socket was given."""
        return self._sock is not None

    def notify(self, *lines: str) -> bool:
        """Send ``lines`` (``KEY=VALUE``) in one datagram; False when not sent."""
        if self._sock is None:
            return False
        try:
            self._sock.sendto("\n".join(lines).encode("utf-8", "replace"), socket.MSG_DONTWAIT,
                              self.address)
        except OSError as exc:
            if not self._warned:
                log.warning("sd_notify to %r failed: %s (further failures not logged)",
                            self.address, exc)
                self._warned = True
            return False
        return True

    def ready(self, status: str = "") -> bool:
        return self.notify("READY=1", *([f"STATUS={_one_line(status)}"] if status else []))

    def watchdog(self) -> bool:
        return self.notify("WATCHDOG=1")

    def status(self, text: str) -> bool:
        return self.notify(f"STATUS={_one_line(text)}")

    def stopping(self, status: str = "") -> bool:
        return self.notify("STOPPING=1", *([f"STATUS={_one_line(status)}"] if status else []))

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None


def _address(value: str) -> str | bytes | None:
    if not value:
        return None
    if value.startswith("@"):
        return b"\0" + value[1:].encode()
    if value.startswith("/"):
        return value
    log.warning("NOTIFY_SOCKET=%r is neither a path nor an abstract '@' name; ignored", value)
    return None


def _watchdog_interval(env) -> float | None:
    """Seconds between pings (half of ``WATCHDOG_USEC``), None when no watchdog is asked."""
    usec = env.get("WATCHDOG_USEC", "")
    pid = env.get("WATCHDOG_PID", "")
    if not usec:
        return None
    if pid and pid != str(os.getpid()):
        return None
    try:
        value = int(usec)
    except ValueError:
        log.warning("WATCHDOG_USEC=%r is not an integer; watchdog disabled", usec)
        return None
    return value / 2e6 if value > 0 else None


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


__all__ = ["Notifier"]
