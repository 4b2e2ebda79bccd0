"""The ``ertchd`` command line.

Every refused input ends the command with exit code 2 and one line on stderr,
``ertchd <command>: error: <what is wrong and what to do>``, without a traceback (see
:class:`~ertchd.cli._errors.OneLineErrors`); ``ertchd verify`` exits with 1 when a run folder
differs from its record.

The commands, by what they work on: :mod:`~ertchd.cli._scenes` (``scenes``, ``plan``),
:mod:`~ertchd.cli._run` (``run``, ``verify``; stopping a run: :mod:`~ertchd.cli._stop`) and
:mod:`~ertchd.cli._demos` (``demos``, ``track``, ``import``, ``experiences``), runs that exist:
:mod:`~ertchd.cli._runs` (``runs``, ``compare``, ``ui``, ``view``), and the worked example:
:mod:`~ertchd.cli._examples` (``example-demos``).  ``ertchd --version`` names the package
version and the git commit.
"""

from __future__ import annotations

# Each command imports the library rooms it uses inside its own function, on purpose: `ertchd
# --help` and a refused argument answer in under a second, while importing the whole library
# (numba kernels, PyBullet, Rerun, OMPL) takes about 6 s.  The layers are still checked: the
# import-linter contract in pyproject.toml counts function-local imports too.
from typing import Annotated

import typer

from ertchd.cli._demos import demos, experiences, import_tracks, track
from ertchd.cli._errors import OneLineErrors
from ertchd.cli._examples import example_demos
from ertchd.cli._run import run, verify
from ertchd.cli._runs import compare, runs, ui, view
from ertchd.cli._scenes import plan, scenes

__all__ = ["app"]

app = typer.Typer(help="ERTC-HD: robot motion in cluttered scenes from unreliable human "
                       "demonstrations.", no_args_is_help=True, add_completion=False, cls=OneLineErrors)


def _version(value: bool) -> None:
    if value:
        from ertchd._version import version_line

        typer.echo(version_line())
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="The package version and git commit, then exit.")]
    = False,
) -> None:
    """ERTC-HD: robot motion in cluttered scenes from unreliable human demonstrations."""


def _reflow(doc: str | None) -> str | None:
    """A docstring's paragraphs each on one line: the help then wraps at the terminal's width
    (rich keeps a docstring's own line breaks, so lines wrapped at 100 columns in the source
    would break again, raggedly, at 80)."""
    if not doc:
        return doc
    import inspect

    paragraphs = inspect.cleandoc(doc).split("\n\n")
    return "\n\n".join(" ".join(line.strip() for line in p.splitlines()) for p in paragraphs)


def _add(fn, name: str | None = None) -> None:
    app.command(name, help=_reflow(fn.__doc__))(fn)


# In the order `ertchd --help` lists them.
_add(scenes)
_add(run)
_add(verify)
_add(runs)
_add(compare)
_add(view)
_add(ui)
_add(demos)
_add(example_demos, "example-demos")
_add(track)
_add(import_tracks, "import")
_add(experiences)
_add(plan)
