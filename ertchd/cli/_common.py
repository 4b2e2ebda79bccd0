"""What several commands share: the choices of their options and the checks of their paths."""

from __future__ import annotations

# The library rooms a command uses are imported inside its function, on purpose (see
# ertchd/cli/__init__.py): `ertchd --help` and a refused argument answer in under a second.
import datetime as _dt
import os
from enum import StrEnum
from pathlib import Path

import typer

from ertchd.cli._errors import CliError


class DemoChannel(StrEnum):
    """Channels of the default demonstrations."""

    mocap = "mocap"
    rgb = "rgb"


class TrackBackend(StrEnum):
    """Skeleton trackers for a user's own video."""

    marker = "marker"
    mediapipe = "mediapipe"


def _open_out(out: Path, command: str, force: bool, adopt=None):
    """``out`` checked against every command's rule (:mod:`ertchd._outdir`): new, empty or
    written by ``command`` before, else refused in one line (``--force`` writes into it)."""
    from ertchd._outdir import OutFolderError, open_out_folder

    try:
        return open_out_folder(out, command, force=force, adopt=adopt)
    except OutFolderError as exc:
        raise CliError(str(exc)) from None


def _check_out_file(out: Path, force: bool) -> None:
    """``out`` (a file to write) does not exist unless ``force``, and its folder is writable."""
    if out.is_dir():
        raise CliError(f"--out {out} is a folder; give the file to write, e.g. {out / 'tracks.parquet'}")
    if out.exists() and not force:
        raise CliError(f"--out {out} exists; add --force to replace it")
    folder = next((p for p in [out.parent, *out.parent.parents] if p.exists()), Path("."))
    if not folder.is_dir():
        raise CliError(f"--out {out}: {folder} is a file, not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise CliError(f"--out {out}: the folder {folder} is not writable; choose another --out")


def _run_dir(out: Path | None, name: str) -> Path:
    if out is not None:
        return out
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{name}-{stamp}"


def _check_task(task: str) -> str:
    from ertchd.tasks import TASK_NAMES

    if task not in TASK_NAMES:
        raise typer.BadParameter(f"unknown task {task!r}; choose one of {', '.join(TASK_NAMES)}",
                                 param_hint="--task")
    return task


def _check_exists(path: Path, what: str, hint: str) -> None:
    if not path.exists():
        raise typer.BadParameter(f"{what} not found: {path}", param_hint=hint)

