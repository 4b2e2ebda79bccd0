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

Between the driver's death and the watchdog's SIGTERM (up to :data:`POLL_SECONDS`, and the
time a process takes to act on it) a worker could still finish and publish an entry.  So
:func:`watch_parent` also names the driver to every process it starts from then on (the
:data:`DRIVER_ENV` variable: its pid and start time), and the writers that publish — a store
entry (``flows._store.publish_dir``) and a trial part (``ertchd.bench.ResultStore.write``) —
call :func:`check_driver_alive` just before they make their work visible: a dead run's worker
publishes nothing.  A process that was not started by a driver (a hand-started Dask worker, a
test, a notebook) has no such variable and is never refused.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

import psutil

__all__ = ["DRIVER_ENV", "GRACE_SECONDS", "POLL_SECONDS", "DriverGone", "check_driver_alive",
           "driver_alive", "reap_after", "watch_parent"]

POLL_SECONDS = 0.5
"""How often the watchdog records the driver's descendants and checks that it lives."""
GRACE_SECONDS = 3.0
"""SIGTERM first; what still runs this long after it gets SIGKILL."""


DRIVER_ENV = "ERTCHD_DRIVER"
"""Environment variable naming a run's driver to the processes it starts: ``"<pid>:<start time>"``."""


class DriverGone(RuntimeError):
    """The run's driver has died: what this process finished is not published."""


def _is_alive(pid: int, started: float) -> bool:
    try:
        p = psutil.Process(pid)
        return p.is_running() and abs(p.create_time() - started) < 1e-3 \
            and p.status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def driver_alive() -> bool:
    """Whether the driver named in :data:`DRIVER_ENV` still runs (True when none is named, or
    when the variable or the process table cannot be read: never refuse on a doubt)."""
    value = os.environ.get(DRIVER_ENV, "")
    pid, _, started = value.partition(":")
    try:
        return _is_alive(int(pid), float(started))
    except (ValueError, psutil.Error):
        return True


def check_driver_alive(what: str) -> None:
    """Raise :class:`DriverGone` naming ``what`` when this process's run driver has died."""
    if not driver_alive():
        raise DriverGone(f"the run's driver (pid {os.environ[DRIVER_ENV].partition(':')[0]}) has "
                         f"died: {what} is not published")


def watch_parent(pid: int | None = None) -> subprocess.Popen:
    """Start the watchdog of process ``pid`` (default: this one) and return its handle.

    This process is then named as the driver (:data:`DRIVER_ENV`) to the processes it starts.
    """
    target = os.getpid() if pid is None else int(pid)
    me = psutil.Process(target)
    os.environ[DRIVER_ENV] = f"{target}:{me.create_time():.6f}"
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
