"""OMPL benchmark logs and the Planner Arena SQLite database from the trial table.

Both follow OMPL (``ompl::tools::Benchmark::saveResultsToStream`` and
``ompl_benchmark_statistics.py``): one *experiment* per task x condition, one *planner* entry
per planner, one *run* per trial (problems x repeats runs per planner). The database is written
directly (no log round trip) with the script's schema: tables ``experiments``,
``plannerConfigs``, ``enums``, ``runs``, ``progress`` and the views
``bestPlannerConfigsPerExperiment`` / ``bestPlannerConfigs`` that Planner Arena reads.

Run properties (log name -> ``runs`` column): OMPL's ``time REAL``, ``memory REAL``,
``solved BOOLEAN`` (the planner claims an exact solution), ``approximate solution BOOLEAN``,
``correct solution BOOLEAN`` (our independent dense re-check), ``solution length REAL``,
``solution smoothness REAL``, ``solution segments INTEGER`` (these four only for solved runs, as
OMPL), ``graph states INTEGER`` (start + goal tree nodes), ``status ENUM``; plus ours:
``state checks``, ``motion checks``, ``path valid``, ``tree start``, ``tree goal``,
``experience index``, ``experience direct``, ``problem index``, ``repeat``, ``seed``.

Status enum: OMPL's ``PlannerStatus`` order. EXACT -> "Exact solution" (6), TIMEOUT ->
"Timeout" (4), INVALID_INPUT -> "Invalid start" (1; start *or* goal, see the run's message in
the Parquet table), FAILURE -> "Abort" (8).
"""

from __future__ import annotations

import datetime as _dt
import math
import os
import sqlite3
from collections.abc import Callable, Mapping
from importlib import metadata
from pathlib import Path
from typing import Any

import polars as pl

from ertchd._io import atomic_path, atomic_write_text

from ._profiles import CONDITIONS, PAPER_PLANNERS, TASKS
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


def _column(prop: str) -> tuple[str, str]:
    """``"solution length REAL"`` -> ``("solution_length", "REAL")`` as the statistics script does."""
    parts = prop.split()
    return "_".join(parts[:-1]), parts[-1]


def _value(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return "" if not math.isfinite(v) else repr(v)
    return str(v)


def _sql_value(v: Any) -> Any:
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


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
    rt = _rank([c[0] for c in cells], TASKS)
    rc = _rank([c[1] for c in cells], CONDITIONS)
    return sorted(cells, key=lambda c: (rt[c[0]], rc[c[1]]))


def _planners(cell: pl.DataFrame) -> list[str]:
    names = cell["planner"].unique().to_list()
    r = _rank(names, PAPER_PLANNERS)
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


_SCHEMA_SQL = """
CREATE TABLE IF NOT EXISTS experiments
    (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512), totaltime REAL, timelimit REAL,
     memorylimit REAL, runcount INTEGER, version VARCHAR(128), hostname VARCHAR(1024), cpuinfo TEXT,
     date DATETIME, seed VARCHAR(24), setup TEXT);
CREATE TABLE IF NOT EXISTS plannerConfigs
    (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512) NOT NULL, settings TEXT);
CREATE TABLE IF NOT EXISTS enums
    (name VARCHAR(512), value INTEGER, description TEXT, PRIMARY KEY (name, value));
CREATE TABLE IF NOT EXISTS runs
    (id INTEGER PRIMARY KEY AUTOINCREMENT, experimentid INTEGER, plannerid INTEGER,
     FOREIGN KEY (experimentid) REFERENCES experiments(id) ON DELETE CASCADE,
     FOREIGN KEY (plannerid) REFERENCES plannerConfigs(id) ON DELETE CASCADE);
CREATE TABLE IF NOT EXISTS progress
    (runid INTEGER, time REAL, PRIMARY KEY (runid, time),
     FOREIGN KEY (runid) REFERENCES runs(id) ON DELETE CASCADE);
"""

_BASE_RUNS = """SELECT plannerid, plannerConfigs.name AS plannerName, experimentid, solved, time AS total_time
    FROM plannerConfigs INNER JOIN experiments INNER JOIN runs
    ON plannerConfigs.id = runs.plannerid AND experiments.id = runs.experimentid"""

_VIEWS_SQL = f"""
CREATE VIEW bestPlannerConfigsPerExperiment AS
    SELECT plannerid, experimentid, MIN(avg_solved) AS avg_solved, avg_total_time FROM
    (SELECT plannerid, plannerName, experimentid, AVG(solved) AS avg_solved, AVG(total_time) AS avg_total_time
     FROM ({_BASE_RUNS}) GROUP BY plannerid, experimentid)
    GROUP BY plannerName, experimentid ORDER BY avg_solved DESC, avg_total_time ASC;
CREATE VIEW bestPlannerConfigs AS
    SELECT plannerid, MIN(avg_solved) AS avg_solved, avg_total_time FROM
    (SELECT plannerid, plannerName, AVG(solved) AS avg_solved, AVG(total_time) AS avg_total_time
     FROM ({_BASE_RUNS}) GROUP BY plannerid)
    GROUP BY plannerName ORDER BY avg_solved DESC, avg_total_time ASC;
"""


def write_arena_db(
    path: str | os.PathLike[str], table: pl.DataFrame, meta: Mapping[str, Any] | None = None
) -> Path:
    """Write the Planner Arena database of ``table`` to ``path`` atomically (replacing it).

    One ``experiments`` row per task x condition (with the experiment properties task,
    condition, profile, problems, repeats as extra columns), one ``plannerConfigs`` row per
    planner and settings, one ``runs`` row per trial with the columns of `RUN_PROPERTIES`,
    the ``status`` enum, an empty ``progress`` table and Planner Arena's two views.
    """
    meta = meta or {}
    target = Path(path)
    with atomic_path(target) as tmp:
        conn = sqlite3.connect(tmp)
        try:
            c = conn.cursor()
            c.execute("PRAGMA foreign_keys = ON")
            c.executescript(_SCHEMA_SQL)
            c.executemany(
                "INSERT INTO enums VALUES (?, ?, ?)",
                [("status", i, d) for i, d in enumerate(OMPL_STATUS_NAMES)],
            )
            cols = [_column(p) for p, _ in RUN_PROPERTIES]
            for name, typ in cols:
                c.execute(f"ALTER TABLE runs ADD {name} {typ}")
            exp_cols_added: set[str] = set()
            planner_ids: dict[tuple[str, str], int] = {}
            insert_run = (
                f"INSERT INTO runs (experimentid, plannerid, {', '.join(n for n, _ in cols)}) "
                f"VALUES ({', '.join('?' * (len(cols) + 2))})"
            )
            for task, cond in _cells(table):
                cell = table.filter((pl.col("task") == task) & (pl.col("condition") == cond)).sort("key")
                exp = _experiment(cell, task, cond, meta)
                props = {}
                for k, v in exp["properties"].items():
                    name, typ = _column(k)
                    if name not in exp_cols_added:
                        c.execute(f"ALTER TABLE experiments ADD {name} {typ}")
                        exp_cols_added.add(name)
                    props[name] = v
                names = [
                    "name",
                    "totaltime",
                    "timelimit",
                    "memorylimit",
                    "runcount",
                    "version",
                    "hostname",
                    "cpuinfo",
                    "date",
                    "seed",
                    "setup",
                    *props,
                ]
                values = [exp[n] for n in names[:11]] + list(props.values())
                c.execute(
                    f"INSERT INTO experiments ({', '.join(names)}) VALUES ({', '.join('?' * len(names))})",
                    values,
                )
                exp_id = c.lastrowid
                for planner in _planners(cell):
                    settings = "".join(f"{k} = {v}\n;" for k, v in _settings(meta, planner).items())
                    pid = planner_ids.get((planner, settings))
                    if pid is None:
                        c.execute(
                            "INSERT INTO plannerConfigs (name, settings) VALUES (?, ?)", (planner, settings)
                        )
                        pid = planner_ids[(planner, settings)] = int(c.lastrowid)
                    rows = cell.filter(pl.col("planner") == planner).to_dicts()
                    c.executemany(
                        insert_run,
                        [[exp_id, pid, *(_sql_value(f(r)) for _, f in RUN_PROPERTIES)] for r in rows],
                    )
            c.executescript(_VIEWS_SQL)
            conn.commit()
        finally:
            conn.close()
    return target
