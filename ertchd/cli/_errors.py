"""Refused inputs as one line: exit code 2, ``ertchd <command>: error: <what and the fix>``;
a disk that is full, read-only or forbidden (:mod:`ertchd._disk`) as one line too, exit code 1."""

from __future__ import annotations

import sys
from typing import Any

import click
import typer
from typer.core import TyperGroup

from ertchd._disk import disk_error, disk_error_message

try:  # typer >= 0.16 carries its own copy of click: its exceptions are not click's
    from typer import _click as _typer_click
except ImportError:  # pragma: no cover - older typer uses click itself
    _typer_click = click
_CLICK_ERRORS = (click.ClickException, _typer_click.ClickException)
_NO_ARGS = tuple(getattr(m.exceptions, "NoArgsIsHelpError", ()) for m in (click, _typer_click)
                 if hasattr(m.exceptions, "NoArgsIsHelpError"))
_ABORT = (click.exceptions.Abort, typer.Abort)


class OneLineErrors(TyperGroup):
    """Usage and input errors as one line on stderr instead of a usage text and a box.

    Click prints "Usage: ...", "Try ... --help" and the error in a panel; a refused input
    deserves one line that names the value and the fix, like the library's messages.  An
    ``OSError`` of a full, read-only or forbidden file system, however deep in a stage it was
    raised (:func:`ertchd._disk.disk_error`), ends the command with exit code 1 and one line
    naming the path, the cause and the fix (:func:`ertchd._disk.disk_error_message`).
    """

    def main(self, args: Any = None, prog_name: str | None = None, complete_var: str | None = None,
             standalone_mode: bool = True, **extra: Any) -> Any:
        try:
            rv = super().main(args=args, prog_name=prog_name, complete_var=complete_var,
                              standalone_mode=False, **extra)
        except _NO_ARGS as exc:
            exc.show()  # no arguments at all: the help text is the answer
            code = exc.exit_code
        except _CLICK_ERRORS as exc:
            ctx = getattr(exc, "ctx", None)
            where = ctx.command_path if ctx is not None else "ertchd"
            message = " ".join(exc.format_message().split())
            click.echo(f"{where}: error: {message}", err=True)
            code = exc.exit_code
        except _ABORT:
            click.echo("aborted", err=True)
            code = 1
        except Exception as exc:  # a full, read-only or forbidden disk: one line, not a traceback
            err = disk_error(exc)
            if err is None:
                raise
            click.echo(f"{_command(args)}: error: {disk_error_message(err)}", err=True)
            code = 1
        else:
            code = rv if isinstance(rv, int) else 0
        if not standalone_mode:
            return code
        sys.exit(code)


def _command(args: Any) -> str:
    """``ertchd <command>`` of the command line ``args`` (``sys.argv`` when None)."""
    words = list(sys.argv[1:] if args is None else args)
    name = next((w for w in words if not str(w).startswith("-")), None)
    return f"ertchd {name}" if name else "ertchd"


class CliError(click.ClickException):
    """A refused input: exit code 2, one line (prefixed with the command, e.g. ``ertchd run``)."""

    exit_code = 2

    def __init__(self, message: str) -> None:
        super().__init__(message)
        try:  # the running command's context, for the "ertchd run: error:" prefix
            from typer._click.globals import get_current_context
        except ImportError:  # pragma: no cover - older typer
            get_current_context = click.get_current_context
        self.ctx = get_current_context(silent=True)
