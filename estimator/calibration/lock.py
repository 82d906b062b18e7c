"""One writer per state directory: an advisory ``flock`` on :data:`LOCK_NAME`, held by the
daemon that persists its calibration there for as long as it runs (the kernel drops it when
the process ends, however it ends).  ``estimator calibration reset`` takes it too, so that it
cannot delete a file a running daemon would write again at its next save; a second daemon
configured on the same directory does not persist (it would overwrite the first one's).
The holder writes its PID into the file, for the messages.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from pathlib import Path

LOCK_NAME = "calibration.lock"


class StateLock:
    """The lock of ``directory``; :meth:`acquire` does not wait."""

    def __init__(self, directory: Path) -> None:
        self.path = Path(directory) / LOCK_NAME
        self._fd: int | None = None

    def acquire(self) -> bool:
        """Take the lock; False when another process holds it (OSError: cannot open)."""
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            return False
        except BaseException:
            os.close(fd)
            raise
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd = fd
        return True

    def held(self) -> bool:
        """True when a process holds the lock now (nothing is written)."""
        try:
            fd = os.open(self.path, os.O_RDONLY | os.O_CLOEXEC)
        except FileNotFoundError:
            return False
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        finally:
            os.close(fd)
        return False

    def holder(self) -> str:
        """The PID the file names (``?`` when it names none)."""
        with contextlib.suppress(OSError, ValueError):
            return str(int(self.path.read_text().split()[0]))
        return "?"

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)      # closing the descriptor drops the flock
            self._fd = None
