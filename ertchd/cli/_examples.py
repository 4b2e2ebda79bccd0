"""``ertchd example-demos``: the worked example of ``ertchd run --demos DIR`` for a pip user
(the command behind ``datasets/make_user_demos.py``)."""

from __future__ import annotations

# The library rooms a command uses are imported inside its function, on purpose (see
# ertchd/cli/__init__.py): `ertchd --help` and a refused argument answer in under a second.
from pathlib import Path
from typing import Annotated

import typer

from ertchd.cli._common import _check_task, _open_out
from ertchd.cli._errors import CliError


def example_demos(
    out: Annotated[Path, typer.Option(help="Folder to write (new, empty, or this command's): one "
                                           "sub-folder per task.")],
    task: Annotated[list[str] | None, typer.Option(help="Task(s) to demonstrate (default: all "
                                                        "three).")] = None,
    demos: Annotated[int, typer.Option(help="Demonstrations per task.")] = 5,
    videos: Annotated[int, typer.Option(help="How many of them as videos with camera.json (the "
                                             "rest: CSV files).")] = 2,
    seed: Annotated[int, typer.Option(min=0, help="The one seed every random choice flows "
                                                  "from.")] = 0,
    force: Annotated[bool, typer.Option("--force", help="Write into an --out that holds other "
                                                        "files (the task folders are "
                                                        "replaced).")] = False,
) -> None:
    """Write example demonstrations laid out as your own, for `ertchd run --demos`.

    The built-in synthetic person performs each task: the first --videos takes
    as RGB videos with the camera's calibration (tracked when the run starts),
    the rest as task-frame CSV files, as another tracker exports them; and
    demos.json with each take's target.  Then:
    `ertchd run --demos OUT --task TASK --until experiences`.
    """
    if demos < 1:
        raise CliError(f"--demos must be a positive number of demonstrations per task, got {demos}")
    if not 0 <= videos <= demos:
        raise CliError(f"--videos must be between 0 and --demos ({demos}), got {videos}")
    for t in task or ():
        _check_task(t)
    from ertchd._outdir import OutFolderError
    from ertchd.tasks import TASK_NAMES

    tasks = list(dict.fromkeys(task)) if task else list(TASK_NAMES)
    folder = _open_out(out, "example-demos", force)
    try:
        folder.check_free([f"{t}/" for t in tasks])
    except OutFolderError as exc:
        raise CliError(str(exc)) from None
    from ertchd.demo import write_user_demos

    for t in tasks:
        # a rerun with fewer takes leaves none of the earlier ones behind
        for rel in sorted(r for r in folder.owned if r.startswith(f"{t}/")):
            (out / rel).unlink(missing_ok=True)
        folder.owned = {r for r in folder.owned if not r.startswith(f"{t}/")}
        folder.claim([f"{t}/demos.json"])
        try:
            files = write_user_demos(out, t, demos, videos, seed)
        except OSError as exc:
            raise CliError(f"cannot write into --out {out} ({exc.strerror or exc}); choose another "
                           "--out") from None
        folder.claim_tree(t)
        typer.echo(f"{t}: {len(files)} files in {out / t}")
    shown = " ".join(f"--task {t}" for t in tasks)
    typer.echo(f"next: ertchd run --demos {out} {shown} --until experiences --out runs/mine")
