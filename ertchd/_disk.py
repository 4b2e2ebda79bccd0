"""Disks that fill or refuse: one line naming the path and the cause, never a traceback
(issue 25, item 7).

A full file system (``ENOSPC``, ``EDQUOT``, ``EFBIG``), a read-only one (``EROFS``) or a folder
without permission (``EACCES``, ``EPERM``) is not a bug of the program and not a refused
input: it is the machine's state, and the user needs the path, the cause and what to do.
:func:`disk_error` finds such an ``OSError`` in an exception (also as the cause or context of
another one, or inside an exception group, as Prefect and Dask re-raise a stage's error), and
:func:`disk_error_message` says it in one line; the command line prints that line and exits
with code 1 (:class:`ertchd.cli._errors.OneLineErrors`).  :func:`quiet_disk_errors` keeps
Prefect's console handlers from printing the same error as a traceback first (the Prefect
API still gets the record).

This module imports nothing from ``ertchd``.
"""

from __future__ import annotations

import errno
import logging
import os
from pathlib import Path

__all__ = ["DISK_ERRNOS", "DropDiskErrors", "disk_error", "disk_error_message", "quiet_disk_errors"]

_FULL = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)
_READ_ONLY = (errno.EROFS,)
_DENIED = (errno.EACCES, errno.EPERM)
DISK_ERRNOS = frozenset(_FULL + _READ_ONLY + _DENIED)
"""The errors of a file system that fills or refuses, by ``errno``."""
_IN_MESSAGE = tuple(f"[Errno {n}]" for n in sorted(DISK_ERRNOS))


def disk_error(exc: BaseException | None) -> OSError | None:
    """The ``OSError`` of a full, read-only or forbidden file system in ``exc``: ``exc`` itself,
    its cause or context (at any depth), or one of an exception group's; None if there is none."""
    seen: set[int] = set()
    todo = [exc]
    while todo:
        e = todo.pop()
        if e is None or id(e) in seen:
            continue
        seen.add(id(e))
        if isinstance(e, OSError) and e.errno in DISK_ERRNOS:
            return e
        todo += [e.__cause__, e.__context__, *getattr(e, "exceptions", ())]
    return None


def _under(path: str, root: str | None) -> bool:
    if not root or "://" in root:
        return False
    try:
        Path(path).absolute().relative_to(Path(root).absolute())
        return True
    except ValueError:
        return False


def _which_option(path: str | None) -> str:
    """The option or variable that chose ``path``'s place: ``--store``, ``ERTCHD_HOME`` or ``--out``."""
    if path:
        if _under(path, os.environ.get("ERTCHD_STORE")):
            return "--store"
        if _under(path, os.environ.get("PREFECT_HOME")) or _under(path, os.environ.get("ERTCHD_HOME")):
            return "ERTCHD_HOME"
    return "--out"


def disk_error_message(err: OSError) -> str:
    """One line: the path, the cause (with its errno) and the fix, e.g. ``cannot write
    /x/store/feature/ab12: No space left on device (errno 28 ENOSPC); free space on its file
    system or pass --store elsewhere``."""
    path = err.filename if err.filename is not None else err.filename2
    name = errno.errorcode.get(err.errno, "?")
    cause = f"{err.strerror or os.strerror(err.errno)} (errno {err.errno} {name})"
    option = _which_option(str(path) if path is not None else None)
    where = f"{option} elsewhere" if option != "ERTCHD_HOME" else "ERTCHD_HOME=<a writable folder>"
    if err.errno in _FULL:
        fix = f"free space on its file system or pass {where}"
    elif err.errno in _READ_ONLY:
        fix = f"the file system is read-only: pass {where}"
    else:
        fix = f"make it writable for this user or pass {where}"
    verb = "cannot access" if err.errno in _DENIED else "cannot write"
    return f"{verb} {path if path is not None else 'a file'}: {cause}; {fix}"


class DropDiskErrors(logging.Filter):
    """A handler filter that drops the records of a disk error (its traceback, and Prefect's
    "Finished in state Failed(... [Errno 28] ...)" lines): the command line says it in one line."""

    def filter(self, record: logging.LogRecord) -> bool:
        if record.exc_info and disk_error(record.exc_info[1]) is not None:
            return False
        try:
            text = record.getMessage()
        except Exception:  # noqa: BLE001 - a record that cannot be formatted is not ours to judge
            return True
        return not any(n in text for n in _IN_MESSAGE)


_FILTER = DropDiskErrors()


def quiet_disk_errors() -> None:
    """Add :class:`DropDiskErrors` to every console handler (a stream to stdout or stderr) of
    the root logger and of Prefect's and Dask's loggers; handlers that send records elsewhere
    (Prefect's API) keep them.  Idempotent."""
    names = [n for n in list(logging.root.manager.loggerDict)
             if n.split(".")[0] in ("prefect", "distributed")]
    loggers = [logging.getLogger(), *map(logging.getLogger, names)]
    for logger in loggers:
        for handler in logger.handlers:
            if isinstance(handler, logging.StreamHandler) and not isinstance(handler, logging.FileHandler) \
                    and _FILTER not in handler.filters:
                handler.addFilter(_FILTER)
