"""A run's processes end with it: a watchdog that outlives the driver by seconds (issue 25, item 4).

A run's driver (``ertchd run``) starts children of its own — Prefect's API server, the stage
worker processes, a local Dask cluster — and a ``kill -9`` of the driver leaves them running
(they are re-parented to init and keep writing store entries).  Nothing in a killed process
runs, so the clean-up lives in another one: :func:`watch_parent` starts ``python -m
ertchd._watchdog PID`` in a session of its own (a terminal's Ctrl-C does not reach it).  Every
:data:`POLL_SECONDS` it records the driver's descendants (pid and start time, so a recycled pid
is never touched); once the driver is gone it terminates every recorded process still alive,
kills those left after :data:`GRACE_SECONDS`, and exits.  A driver that ends normally has
stopped its children itself: the watchdog then finds none and leaves.

Linux and macOS (``psutil``); the watchdog is a plain process, so it also covers children that
set up their own process groups (Dask's nannies do).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

import psutil

__all__ = ["GRACE_SECONDS", "POLL_SECONDS", "reap_after", "watch_parent"]

POLL_SECONDS = 0.5
"""How often the watchdog records the driver's descendants and checks that it lives."""
GRACE_SECONDS = 3.0
"""SIGTERM first; what still runs this long after it gets SIGKILL."""


def watch_parent(pid: int | None = None) -> subprocess.Popen:
    """Start the watchdog of process ``pid`` (default: this one) and return its handle."""
    target = os.getpid() if pid is None else int(pid)
    return subprocess.Popen([sys.executable, "-m", "ertchd._watchdog", str(target)],
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True, close_fds=True)


def _family(driver: psutil.Process) -> dict[int, float]:
    """Descendants of ``driver`` as pid → start time (empty when it cannot be read)."""
    try:
        return {p.pid: p.create_time() for p in driver.children(recursive=True)}
    except psutil.Error:
        return {}


def reap_after(pid: int, poll: float = POLL_SECONDS, grace: float = GRACE_SECONDS) -> list[int]:
    """Watch ``pid`` until it ends, then end the descendants it had; returns their pids.

    The watchdog itself (this process) is never among them.
    """
    try:
        driver = psutil.Process(pid)
        started = driver.create_time()
    except psutil.Error:
        return []
    me = os.getpid()
    known: dict[int, float] = {}
    while True:
        try:
            alive = driver.is_running() and driver.create_time() == started \
                and driver.status() != psutil.STATUS_ZOMBIE
        except psutil.Error:
            alive = False
        if not alive:
            break
        known.update(_family(driver))
        known.pop(me, None)
        time.sleep(poll)
    procs = []
    for p_id, t0 in known.items():
        try:
            p = psutil.Process(p_id)
            if p.create_time() == t0:
                procs.append(p)
        except psutil.Error:
            continue
    for p in procs:
        try:
            p.terminate()
        except psutil.Error:
            pass
    _, left = psutil.wait_procs(procs, timeout=grace)
    for p in left:
        try:
            p.kill()
        except psutil.Error:
            pass
    return [p.pid for p in procs]


if __name__ == "__main__":  # pragma: no cover - run as its own process by watch_parent
    reap_after(int(sys.argv[1]))
