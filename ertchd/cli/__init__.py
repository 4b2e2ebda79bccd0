"""The ``ertchd`` command line.

Every refused input ends the command with exit code 2 and one line on stderr,
``ertchd <command>: error: <what is wrong and what to do>``, without a traceback (see
:class:`~ertchd.cli._errors.OneLineErrors`); ``ertchd verify`` exits with 1 when a run folder
differs from its record.

The commands, by what they work on: :mod:`~ertchd.cli._scenes` (``scenes``, ``plan``),
:mod:`~ertchd.cli._run` (``run``, ``verify``; stopping a run: :mod:`~ertchd.cli._stop`) and
:mod:`~ertchd.cli._demos` (``demos``, ``track``, ``import``, ``experiences``).
"""

from __future__ import annotations

# Each command imports the library rooms it uses inside its own function, on purpose: `ertchd
# --help` and a refused argument answer in under a second, while importing the whole library
# (numba kernels, PyBullet, Rerun, OMPL) takes about 6 s.  The layers are still checked: the
# import-linter contract in pyproject.toml counts function-local imports too.
import typer

from ertchd.cli._demos import demos, experiences, import_tracks, track
from ertchd.cli._errors import OneLineErrors
from ertchd.cli._run import run, verify
from ertchd.cli._scenes import plan, scenes

__all__ = ["app"]

app = typer.Typer(help="ERTC-HD: robot motion in cluttered scenes from unreliable human "
                       "demonstrations.", no_args_is_help=True, add_completion=False, cls=OneLineErrors)

# In the order `ertchd --help` lists them.
app.command()(scenes)
app.command()(run)
app.command()(verify)
app.command()(demos)
app.command()(track)
app.command("import")(import_tracks)
app.command()(experiences)
app.command()(plan)
