"""Commands on runs that exist: ``runs`` (list them), ``compare`` (two summaries side by side),
``ui`` (the Prefect UI on a run's history) and ``view`` (a run's recordings in Rerun).

What they read from a run folder is in :mod:`ertchd.cli._runinfo`.  Tables are rich tables in
a terminal and plain aligned text otherwise (a pipe, a file, a test).
"""

from __future__ import annotations

import shutil
import socket
import subprocess
import sys
from pathlib import Path
from typing import Annotated

import typer

from ertchd.cli._errors import CliError
from ertchd.cli._runinfo import (
    RunInfoError,
    compare_runs,
    find_runs,
    flow_run_url,
    prefect_home,
    recordings,
    ui_command,
)


def _terminal() -> bool:
    return bool(getattr(sys.stdout, "isatty", lambda: False)())


def _table(headers: list[str], rows: list[list[str]], right: set[int] = frozenset()) -> None:
    """``rows`` under ``headers``: a rich table in a terminal, aligned columns otherwise
    (columns in ``right`` aligned right)."""
    if _terminal():
        from rich.console import Console
        from rich.table import Table

        table = Table(box=None, header_style="bold", pad_edge=False)
        for i, h in enumerate(headers):
            table.add_column(h, justify="right" if i in right else "left",
                             overflow="fold", no_wrap=i != len(headers) - 1)
        for row in rows:
            table.add_row(*row)
        Console().print(table)
        return
    widths = [max(len(r[i]) for r in [headers, *rows]) for i in range(len(headers))]
    for row in [headers, *rows]:
        cells = [c.rjust(w) if i in right else c.ljust(w)
                 for i, (c, w) in enumerate(zip(row, widths, strict=True))]
        typer.echo("  ".join(cells).rstrip())


# -------------------------------------------------------------------------------------- runs
def runs(
    folder: Annotated[Path, typer.Argument(help="A folder of run folders, or one run "
                                                "folder.")] = Path("runs"),
) -> None:
    """List the runs in a folder: profile, start, commit, status.

    Status: complete, incomplete (stopped or killed: `ertchd run --resume`
    continues it), failed (with the error), running.
    """
    try:
        found = find_runs(folder)
    except RunInfoError as exc:
        raise CliError(str(exc)) from None
    if not found:
        typer.echo(f"{folder}: no runs (a run folder holds .ertchd-run.json; `ertchd run --out "
                   "DIR` makes one)")
        return
    rows = []
    for r in found:
        when = r.started.astimezone().strftime("%Y-%m-%d %H:%M") if r.started else "-"
        commit = (r.commit[:9] + ("*" if r.dirty else "")) if r.commit else "-"
        rows.append([r.path.name if r.path != Path(folder) else str(r.path), r.profile, when, commit,
                     r.status, r.note])
    _table(["run", "profile", "started", "commit", "status", "note"], rows)
    if any(r.dirty for r in found):
        typer.echo("* the code had uncommitted changes")


# ----------------------------------------------------------------------------------- compare
def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.0f} %"


def _secs(x: float | None) -> str:
    return "-" if x is None else f"{x:.3g} s"


def _time_change(a: float | None, b: float | None) -> str:
    if a is None or b is None:
        return "-"
    if a <= 0 or b <= 0:
        return f"{b - a:+.3g} s"
    ratio = b / a
    if abs(ratio - 1) < 0.005:
        return "same"
    return f"{ratio:.2g}× slower" if ratio > 1 else f"{1 / ratio:.2g}× faster"


def compare(
    run_a: Annotated[Path, typer.Argument(help="The first run folder (the baseline).")],
    run_b: Annotated[Path, typer.Argument(help="The second run folder.")],
) -> None:
    """Two runs' report summaries side by side, per task, condition and planner.

    Success (and its change in percentage points) and mean time over successful
    runs (and how much slower or faster B is), with n for each run.  Only the
    cells both runs have are shown.
    """
    try:
        cmp = compare_runs(run_a, run_b)
    except RunInfoError as exc:
        raise CliError(str(exc)) from None
    typer.echo(f"A: {run_a}\nB: {run_b}")
    rows = []
    for (task, condition, planner), a, b in cmp.rows:
        d_success = ("-" if a.success is None or b.success is None
                     else f"{100 * (b.success - a.success):+.0f} pp")
        rows.append([task, condition.removeprefix("condition"), planner, str(a.n), str(b.n),
                     _pct(a.success), _pct(b.success), d_success, _secs(a.time), _secs(b.time),
                     _time_change(a.time, b.time)])
    _table(["task", "cond", "planner", "n A", "n B", "succ A", "succ B", "Δ succ", "time A", "time B",
            "B's time"], rows, right=set(range(3, 10)))
    typer.echo("time: mean over successful runs (s); Δ succ: B - A in percentage points")
    for side, cells in (("A", cmp.only_a), ("B", cmp.only_b)):
        if cells:
            shown = ", ".join("/".join(k) for k in cells[:4]) + (", ..." if len(cells) > 4 else "")
            typer.echo(f"only in {side} ({len(cells)} cell(s), not compared): {shown}")


# ----------------------------------------------------------------------------------------- ui
def _check_port(host: str, port: int) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, port))
        except OSError:
            raise CliError(f"port {port} on {host} is in use (another Prefect server?); open its URL "
                           f"http://{host}:{port}, or add --port {port + 1}") from None


def ui(
    run: Annotated[Path | None, typer.Argument(help="A run folder: the UI on its Prefect history "
                                                    "(default: the history of runs started "
                                                    "here).")] = None,
    port: Annotated[int, typer.Option(min=1, max=65535, help="Port on 127.0.0.1.")] = 4200,
) -> None:
    """The Prefect UI on a run's Prefect history, on 127.0.0.1; Ctrl-C stops it.

    The server only reads the history (no scheduler or other services run) and
    listens on this machine only.
    """
    try:
        home = prefect_home(run)
    except RunInfoError as exc:
        raise CliError(str(exc)) from None
    _check_port("127.0.0.1", port)
    cmd, env, url = ui_command(home, port)
    typer.echo(f"Prefect UI: {url}  (history in {home}; Ctrl-C stops the server)")
    if run is not None and (page := flow_run_url(home, run, url)):
        typer.echo(f"this run:   {page}")
    try:
        code = subprocess.call(cmd, env=env)
    except KeyboardInterrupt:
        code = 0
    if code not in (0, -2, 130):
        raise CliError(f"the Prefect server exited with code {code}; run `{' '.join(cmd[2:])}` with "
                       f"PREFECT_HOME={home} to see why")


# --------------------------------------------------------------------------------------- view
def _rerun_command() -> list[str] | None:
    exe = shutil.which("rerun")
    if exe:
        return [exe]
    import importlib.util

    return [sys.executable, "-m", "rerun"] if importlib.util.find_spec("rerun") else None


def view(
    run: Annotated[Path, typer.Argument(help="A run folder written by `ertchd run`.")],
    print_only: Annotated[bool, typer.Option("--print", help="Only list the recordings; start no "
                                                             "viewer.")] = False,
) -> None:
    """Open every Rerun recording of a run in the Rerun viewer, listed by name.

    Demonstrations, feature and experiences per task and channel, the
    statistics and the plans, in the pipeline's order.
    """
    try:
        found = recordings(run)
    except RunInfoError as exc:
        raise CliError(str(exc)) from None
    width = max(len(r.name) for r in found)
    for r in found:
        typer.echo(f"{r.name.ljust(width)}  {r.path}")
    if print_only:
        return
    cmd = _rerun_command()
    if cmd is None:
        raise CliError("the Rerun viewer is not installed; `pip install rerun-sdk` (or use --print "
                       "and open the files elsewhere)")
    typer.echo(f"opening {len(found)} recording(s) in the Rerun viewer …", err=True)
    try:
        code = subprocess.call([*cmd, *(str(r.path) for r in found)])
    except KeyboardInterrupt:
        code = 0
    if code not in (0, -2, 130):
        raise CliError(f"the Rerun viewer exited with code {code}; open one recording with "
                       f"`rerun {found[0].path}` to see why, or use --print")
