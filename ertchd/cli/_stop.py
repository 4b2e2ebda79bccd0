"""Stopping ``ertchd run`` within seconds on Ctrl-C or ``kill``, with one line and exit code 130."""

from __future__ import annotations

import logging
import os
import sys
import threading
from collections.abc import Callable, Iterator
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


_terminal: list[int] = []
"""The stderr of the run, kept (as a duplicate descriptor) once :func:`_mute` pointed fd 2 at
/dev/null: the ``stopped:`` line goes there."""
_exit_lock = threading.Lock()


def _mute() -> int:
    """Point this process's stderr at /dev/null, once, and return a descriptor of the real one.

    From the first signal on nothing but the ``stopped:`` line may reach the terminal: not the
    traceback of an API call that fails because Prefect's server is being stopped or is slow
    under load (Prefect's client loggers have levels of their own, which no parent logger's
    level silences), not the Python traceback of whatever exception unwinds the flow, not a
    thread's or the interpreter's last words, not multiprocessing's warning that its resource
    tracker "died unexpectedly" while the children die.
    """
    if not _terminal:
        _terminal.append(os.dup(2))
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 2)
        os.close(devnull)
        logging.disable(logging.CRITICAL)
        sys.excepthook = lambda *args: None
        threading.excepthook = lambda args: None
        sys.unraisablehook = lambda unraisable: None
    return _terminal[0]


def _exit_stopped(message: str) -> NoReturn:
    """Kill the children, print ``message`` as the last line and exit with code 130.

    Nothing here waits for the Prefect API, another thread or a lock the main thread may hold
    (not even ``sys.stderr``'s: the line is written to the descriptor :func:`_mute` kept), so a
    stop takes the same few seconds under any load; called from two threads at once, the
    second waits for the first's exit."""
    with _exit_lock:
        terminal = _mute()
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


def run_stoppable(fn: Callable[[], Any], message: str, before_exit: Callable[[], None] = lambda: None) -> Any:
    """``fn()`` under :func:`_stop_on_signals`: its result, or, once SIGINT or SIGTERM came,
    ``message`` as the last line and exit code 130 (:func:`_exit_stopped`) however ``fn``
    ends — by ``KeyboardInterrupt``, Prefect's ``TerminationSignal``, or any other exception
    raised while it unwinds (an ``httpx.ConnectError`` of an API call that reports the crash
    to a server being stopped), or not at all within :data:`STOP_GRACE_S`.  ``before_exit``
    runs first (releasing the run's lock, sending the watchdog away)."""
    stop = threading.Event()
    try:
        with _stop_on_signals(message, stop):
            return fn()
    except BaseException:
        if not stop.is_set():
            raise
        _mute()
        try:
            before_exit()
        finally:
            _exit_stopped(message)


@contextmanager
def _stop_on_signals(message: str, stopping: threading.Event | None = None) -> Iterator[None]:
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
    From the first signal on, stderr is /dev/null and logging is off (:func:`_mute`): no API
    call that fails during the shutdown prints anything.  ``stopping`` (optional) is set on
    the first signal.
    """
    import signal

    stopping = threading.Event() if stopping is None else stopping

    def deadline() -> None:
        import time

        time.sleep(STOP_GRACE_S)
        _exit_stopped(message)

    def begin_stop() -> None:
        if stopping.is_set():
            return
        stopping.set()
        threading.Thread(target=deadline, daemon=True).start()  # first: nothing below may delay it
        _mute()
        _freeze_workers()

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
