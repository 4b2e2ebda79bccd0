"""Stopping ``ertchd run`` within seconds on Ctrl-C or ``kill``, with one line and exit code 130."""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, NoReturn

STOP_GRACE_S = 4.0
"""Seconds a stopped run may take to unwind before it exits without waiting any longer."""


def _kill_children() -> None:
    """Kill this process's children and everything they started (the local Dask cluster's
    workers, Prefect's temporary server)."""
    import psutil

    for child in psutil.Process().children(recursive=False):
        try:
            for p in [*child.children(recursive=True), child]:
                p.kill()
        except psutil.Error:
            pass


def _exit_stopped(message: str) -> NoReturn:
    """Kill the children, print ``message`` as the last line and exit with code 130.

    This process's stderr is pointed at /dev/null first: while the children die, a Dask
    nanny thread here may restart a worker, and multiprocessing then warns that its resource
    tracker "died unexpectedly" — on this stderr, and on that of any process started now."""
    sys.stderr.flush()
    terminal = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 2)
    _kill_children()
    os.write(terminal, (message + "\n").encode())
    os._exit(130)


def _freeze_workers() -> None:
    """SIGSTOP the local Dask workers (multiprocessing children) and what they started."""
    import psutil

    for child in psutil.Process().children(recursive=False):
        try:
            if "multiprocessing.spawn" in " ".join(child.cmdline()):
                for p in [child, *child.children(recursive=True)]:
                    p.suspend()
        except psutil.Error:
            pass


@contextmanager
def _stop_on_signals(message: str) -> Iterator[None]:
    """Ctrl-C (SIGINT) and ``kill`` (SIGTERM) stop a run within seconds.

    On the first signal Prefect's and Dask's log lines are silenced and the local workers are
    frozen (SIGSTOP: a nanny restarts a dead worker, and a live one logs errors when the
    scheduler goes away; a worker busy in a planner's C loop would take many seconds to
    notice a shutdown, and its unfinished chunk is lost either way, finished chunks are
    stored).  KeyboardInterrupt (SIGINT) or Prefect's own TerminationSignal (SIGTERM: Prefect
    installs its handler while a flow runs; ours runs first through its bridge) unwinds the
    flow, so Prefect records the run as crashed.  After at most :data:`STOP_GRACE_S` every
    child process — workers, Prefect's temporary server — is killed and the process exits
    (code 130) with ``message``; the run lock is a ``flock``, released with the process.
    """
    import logging
    import signal
    import threading

    stopping = threading.Event()

    def deadline() -> None:
        import time

        time.sleep(STOP_GRACE_S)
        _exit_stopped(message)

    def begin_stop() -> None:
        if stopping.is_set():
            return
        stopping.set()
        for name in ("prefect", "distributed", "asyncio", "concurrent"):
            logging.getLogger(name).setLevel(logging.CRITICAL + 1)
        _freeze_workers()
        threading.Thread(target=deadline, daemon=True).start()

    def interrupt(signum: int, frame: Any) -> None:
        begin_stop()
        raise KeyboardInterrupt

    try:  # Prefect's SIGTERM handler, installed while a flow runs, calls ours first
        import prefect.utilities.engine as prefect_engine

        prefect_handler = prefect_engine._prefect_sigterm_handler

        def bridged(signum: int, *args: object) -> None:
            begin_stop()
            prefect_handler(signum, *args)

        prefect_engine._prefect_sigterm_handler = bridged
    except (ImportError, AttributeError):  # another Prefect: its handler runs unbridged
        prefect_engine = None
    previous = {sig: signal.signal(sig, interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if prefect_engine is not None:
            prefect_engine._prefect_sigterm_handler = prefect_handler
