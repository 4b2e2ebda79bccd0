"""OMPL benchmark logs and the Planner Arena SQLite database from the trial table.

Both follow OMPL (``ompl::tools::Benchmark::saveResultsToStream`` and
``ompl_benchmark_statistics.py``): one *experiment* per task x condition, one *planner* entry
per planner, one *run* per trial (problems x repeats runs per planner). The database is made
from the logs by OMPL's own reader (``ompl.tools.readBenchmarkLog``, ``computeViews``): tables
``experiments``, ``plannerConfigs``, ``enums``, ``runs``, ``progress`` and the views
``bestPlannerConfigsPerExperiment`` / ``bestPlannerConfigs`` that Planner Arena reads.

Run properties (log name -> ``runs`` column): OMPL's ``time REAL``, ``memory REAL``,
``solved BOOLEAN`` (the planner claims an exact solution), ``approximate solution BOOLEAN``,
``correct solution BOOLEAN`` (our independent dense re-check), ``solution length REAL``,
``solution smoothness REAL``, ``solution segments INTEGER`` (these four only for solved runs, as
OMPL), ``graph states INTEGER`` (start + goal tree nodes), ``status ENUM``, OMPL's
``simplification time REAL``, ``simplified solution length REAL`` (the length after
simplification: the simplified path when it passed the re-check, else the raw one) and
``simplified correct solution BOOLEAN`` (the re-check of the simplified candidate), empty
without a simplification; plus ours:
``state checks``, ``motion checks``, ``path valid``, ``tree start``, ``tree goal``,
``experience index``, ``experience direct``, ``problem index``, ``repeat``, ``seed``.

Status enum: OMPL's ``PlannerStatus`` order. EXACT -> "Exact solution" (6), TIMEOUT ->
"Timeout" (4), INVALID_INPUT -> "Invalid start" (1; start *or* goal, see the run's message in
the Parquet table), FAILURE -> "Abort" (8).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import io
import math
import os
import tempfile
from collections.abc import Callable, Mapping
from importlib import metadata
from pathlib import Path
from typing import Any

import polars as pl

from ertchd._io import atomic_path, atomic_write_text
from ertchd.tasks import CONDITIONS, TASK_NAMES

from ._profiles import PLANNERS
from ._stats import _rank

__all__ = [
    "OMPL_STATUS_NAMES",
    "RUN_PROPERTIES",
    "STATUS_TO_OMPL",
    "experiment_name",
    "format_log",
    "write_arena_db",
    "write_logs",
]

#: ``PlannerStatus::StatusType`` descriptions in enum order (OMPL 2.0.1 has 10 values).
OMPL_STATUS_NAMES: tuple[str, ...] = (
    "Unknown status",
    "Invalid start",
    "Invalid goal",
    "Unrecognized goal type",
    "Timeout",
    "Approximate solution",
    "Exact solution",
    "Crash",
    "Abort",
    "Infeasible",
)
#: Our status -> OMPL status enum value.
STATUS_TO_OMPL: dict[str, int] = {"EXACT": 6, "TIMEOUT": 4, "INVALID_INPUT": 1, "FAILURE": 8}


def _solved_only(col: str) -> Callable[[Mapping[str, Any]], Any]:
    return lambda r: r[col] if r["solved"] else None


#: ``(log property "name TYPE", value of a trial row)``, sorted by name as OMPL writes them.
RUN_PROPERTIES: tuple[tuple[str, Callable[[Mapping[str, Any]], Any]], ...] = tuple(
    sorted(
        {
            "approximate solution BOOLEAN": lambda r: False if r["solved"] else None,
            "correct solution BOOLEAN": _solved_only("path_valid"),
            "experience direct BOOLEAN": lambda r: r["experience_direct"],
            "experience index INTEGER": lambda r: r["experience_index"],
            "graph states INTEGER": lambda r: r["tree_start"] + r["tree_goal"],
            "memory REAL": lambda r: r["memory_mb"],
            "motion checks INTEGER": lambda r: r["motion_checks"],
            "path valid BOOLEAN": lambda r: r["path_valid"],
            "problem index INTEGER": lambda r: r["problem_index"],
            "repeat INTEGER": lambda r: r["repeat"],
            "seed INTEGER": lambda r: r["seed"],
            "simplification time REAL": _solved_only("simplify_time_s"),
            "simplified correct solution BOOLEAN": _solved_only("simplified_valid"),
            "simplified solution length REAL": _solved_only("simplified_length"),
            "solution length REAL": _solved_only("path_length"),
            "solution segments INTEGER": lambda r: r["n_waypoints"] - 1 if r["solved"] else None,
            "solution smoothness REAL": _solved_only("smoothness"),
            "solved BOOLEAN": lambda r: r["solved"],
            "state checks INTEGER": lambda r: r["state_checks"],
            "status ENUM": lambda r: STATUS_TO_OMPL[r["status"]],
            "time REAL": lambda r: r["time_s"],
            "tree goal INTEGER": lambda r: r["tree_goal"],
            "tree start INTEGER": lambda r: r["tree_start"],
        }.items()
    )
)


def _value(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return "" if not math.isfinite(v) else repr(v)
    return str(v)


def experiment_name(task: str, condition: str) -> str:
    """Experiment (and log file stem) of a task x condition, e.g. ``shelf_pick-condition1``."""
    return f"{task}-{condition}"


def _version() -> str:
    try:
        return metadata.version("ertchd")
    except metadata.PackageNotFoundError:  # pragma: no cover
        return "0.0.0"


def _cells(table: pl.DataFrame) -> list[tuple[str, str]]:
    cells = table.select("task", "condition").unique().rows()
    rt = _rank([c[0] for c in cells], TASK_NAMES)
    rc = _rank([c[1] for c in cells], CONDITIONS)
    return sorted(cells, key=lambda c: (rt[c[0]], rc[c[1]]))


def _planners(cell: pl.DataFrame) -> list[str]:
    names = cell["planner"].unique().to_list()
    r = _rank(names, PLANNERS)
    return sorted(names, key=r.__getitem__)


def _experiment(cell: pl.DataFrame, task: str, condition: str, meta: Mapping[str, Any]) -> dict[str, Any]:
    """Experiment-level fields of one task x condition."""
    hosts = cell["hostname"].unique().sort().to_list()
    start = cell["started_at"].min()
    date = start.strftime("%Y-%m-%d %H:%M:%S") if isinstance(start, _dt.datetime) else "UNKNOWN"
    runs = cell.group_by("planner").len()["len"].max() if cell.height else 0
    profile = meta.get("profile") or "custom"
    profile = str(profile.get("name", "custom")) if isinstance(profile, Mapping) else str(profile)
    profile = "_".join(profile.split()) or "custom"  # one token: the log parser splits on spaces
    setup = meta.get("setup") or (
        f"ertchd {_version()} benchmark, profile {profile}: task {task}, {condition}, "
        f"{cell['problem_id'].n_unique()} problems x {cell['repeat'].n_unique()} repeats per planner\n"
        f"planners: {', '.join(_planners(cell))}\n"
        "time: planning wall-clock seconds; correct solution: independent dense re-check of the path\n"
    )
    return {
        "name": experiment_name(task, condition),
        "version": f"ertchd {_version()}",
        "hostname": str(
            meta.get("hostname") or (hosts[0] if len(hosts) == 1 else ",".join(hosts) or "UNKNOWN")
        ),
        "cpuinfo": str(meta.get("cpuinfo") or meta.get("cpu") or ""),
        "date": date,
        "seed": str(int(meta.get("seed", 0))),
        "timelimit": float(cell["time_limit_s"].max()),
        "memorylimit": 0.0,
        "runcount": int(runs or 0),
        "totaltime": float(cell["time_s"].sum()),
        "setup": setup if setup.endswith("\n") else setup + "\n",
        "properties": {
            "task TEXT": task,
            "condition TEXT": condition,
            "profile TEXT": profile,
            "problems INTEGER": int(cell["problem_id"].n_unique()),
            "repeats INTEGER": int(cell["repeat"].n_unique()),
        },
    }


def _settings(meta: Mapping[str, Any], planner: str) -> dict[str, str]:
    s = (meta.get("planner_settings") or {}).get(planner, {})
    return {str(k): str(v) for k, v in sorted(s.items())}


def format_log(table: pl.DataFrame, task: str, condition: str, meta: Mapping[str, Any] | None = None) -> str:
    """The OMPL benchmark log of one task x condition experiment.

    Parameters
    ----------
    table : polars.DataFrame
        Trial rows (all cells; the function selects ``task`` and ``condition``).
    meta : mapping, optional
        ``seed`` (root seed), ``profile``, ``hostname``, ``cpuinfo``, ``setup`` and
        ``planner_settings`` (``{planner: {name: value}}``, OMPL's common properties).
    """
    meta = meta or {}
    cell = table.filter((pl.col("task") == task) & (pl.col("condition") == condition)).sort("key")
    if cell.height == 0:
        raise ValueError(f"no trials for {task} / {condition}")
    exp = _experiment(cell, task, condition, meta)
    lines = [
        f"ertchd version {_version()}",
        f"Experiment {exp['name']}",
        f"{len(exp['properties'])} experiment properties",
    ]
    lines += [f"{k} = {v}" for k, v in exp["properties"].items()]
    lines += [f"Running on {exp['hostname']}", f"Starting at {exp['date']}", "<<<|"]
    text = "\n".join(lines) + "\n" + exp["setup"] + "|>>>\n<<<|\n"
    cpu = exp["cpuinfo"]
    text += cpu + ("" if not cpu or cpu.endswith("\n") else "\n") + "|>>>\n"
    lines = [
        f"{exp['seed']} is the random seed",
        f"{exp['timelimit']!r} seconds per run",
        f"{exp['memorylimit']!r} MB per run",
        f"{exp['runcount']} runs per planner",
        f"{exp['totaltime']!r} seconds spent to collect the data",
        "1 enum type",
        "status|" + "|".join(OMPL_STATUS_NAMES),
    ]
    planners = _planners(cell)
    lines.append(f"{len(planners)} planners")
    for name in planners:
        rows = cell.filter(pl.col("planner") == name).to_dicts()
        settings = _settings(meta, name)
        lines += [name, f"{len(settings)} common properties"] + [f"{k} = {v}" for k, v in settings.items()]
        lines.append(f"{len(RUN_PROPERTIES)} properties for each run")
        lines += [p for p, _ in RUN_PROPERTIES]
        lines.append(f"{len(rows)} runs")
        lines += ["".join(_value(f(r)) + "; " for _, f in RUN_PROPERTIES) for r in rows]
        lines.append(".")
    return text + "\n".join(lines) + "\n"


def write_logs(
    folder: str | os.PathLike[str], table: pl.DataFrame, meta: Mapping[str, Any] | None = None
) -> list[Path]:
    """Write ``<task>-<condition>.log`` for every cell of ``table`` atomically; returns the paths."""
    out = []
    for task, cond in _cells(table):
        path = Path(folder) / f"{experiment_name(task, cond)}.log"
        out.append(atomic_write_text(path, format_log(table, task, cond, meta)))
    return out


def write_arena_db(
    path: str | os.PathLike[str], table: pl.DataFrame, meta: Mapping[str, Any] | None = None
) -> Path:
    """Write the Planner Arena database of ``table`` to ``path`` atomically (replacing it).

    The database is OMPL's own: the benchmark logs of :func:`write_logs` are read by
    ``ompl.tools.readBenchmarkLog`` and Planner Arena's views made by ``computeViews`` — what
    ``ompl_benchmark_statistics.py -d arena.db *.log`` does — so the schema is never a second,
    hand-written copy.  One ``experiments`` row per task x condition (with the experiment
    properties task, condition, profile, problems, repeats as extra columns), one
    ``plannerConfigs`` row per planner and settings, one ``runs`` row per trial with the
    columns of `RUN_PROPERTIES`, the ``status`` enum, an empty ``progress`` table and the two
    views ``bestPlannerConfigsPerExperiment`` / ``bestPlannerConfigs``.
    """
    from ompl.tools import computeViews, readBenchmarkLog  # OMPL's Python bindings: heavy import

    target = Path(path)
    with tempfile.TemporaryDirectory(prefix=".arena-", dir=target.parent) as logs_dir:
        logs = write_logs(logs_dir, table, meta)
        with atomic_path(target) as tmp:
            tmp.unlink()  # the reader creates the database; an empty file is no SQLite database
            with contextlib.redirect_stdout(io.StringIO()):  # the reader prints one line per log
                readBenchmarkLog(str(tmp), [str(f) for f in logs], False)
                computeViews(str(tmp), False)
    return target
