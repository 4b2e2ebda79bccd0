"""The one writer of a store entry: an ``flock`` on ``<store>/<stage>/.<key>.lock``.

The kernel drops the lock when its process dies (even by ``kill -9``), so a killed run never
blocks the next writer of its entries.
"""

from __future__ import annotations

import errno
import fcntl
import os
import time
from collections.abc import Callable
from pathlib import Path

LOCK_WAIT_LOG_SECONDS = 30.0
"""While waiting for an entry's lock, a line at least this often."""


class EntryLock:
    """Exclusive ``flock`` on ``<stage>/.<key>.lock``, the one writer of a store entry.

    Each :meth:`acquire` opens the file anew, so two runs conflict whether they are two
    processes or two threads of one.  The file holds the holder's PID (for the wait message)
    and is never deleted: deleting it would let a third run lock a new file while the second
    still waits on the old one.
    """

    def __init__(self, final: str | os.PathLike, log: Callable[[str], None] | None = None) -> None:
        self.final = Path(final)
        self.path = self.final.with_name(f".{self.final.name}.lock")
        self.log = log
        self._fd: int | None = None

    def acquire(self, poll: float = 0.25) -> EntryLock:
        """Take the lock, waiting while another run holds it (a line to ``log`` at once and
        then every :data:`LOCK_WAIT_LOG_SECONDS`)."""
        log = self.log
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        t0 = time.monotonic()
        next_log = t0
        try:
            while True:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    break
                except OSError as exc:
                    if exc.errno not in (errno.EAGAIN, errno.EACCES):
                        raise
                now = time.monotonic()
                if log is not None and now >= next_log:
                    pid = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
                    log(f"waiting for store entry {self.final.parent.name}/{self.final.name}: another "
                        f"run (PID {pid}) is writing it ({now - t0:.0f} s so far)")
                    next_log = now + LOCK_WAIT_LOG_SECONDS
                time.sleep(poll)
        except BaseException:
            os.close(fd)
            raise
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is not None:
            fd, self._fd = self._fd, None
            os.close(fd)  # closing the last descriptor drops the flock

    def __enter__(self) -> EntryLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()

