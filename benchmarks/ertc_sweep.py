"""ERTC's settings swept on a run's databases: tubular radius and micro-experience fractions.

For each task, ERTC runs on the first ``--problems`` problems of condition 1 (the RGB-channel
database, ``problem_set(task, "condition1", seed=S)``) and/or condition 2 (the motion-capture
database), once per setting of the grid, through the trial executor itself
(`ertchd.bench.TrialExecutor`: ``planner_problem``, a fresh ``World`` and ``PathAuditor`` per
trial, the same trial seeds for every setting).  A success is a returned path that passes the
independent dense re-check; the mean time counts failures at the time limit.

    python benchmarks/ertc_sweep.py runs/standard-<time>
    python benchmarks/ertc_sweep.py runs/quick-<time> --tasks box_place --problems 3 --time-scale 0.25
    python benchmarks/ertc_sweep.py --database box_place/mocap=db.parquet --conditions condition2 \\
        --radii 5,10 --fracs 0.05:0.10 --grid cross

Databases come from a run folder (``experiences/<task>-<channel>/database.parquet``, or with
``--rrtc`` ERTC-RRTC's ``rrtc-experiences/<task>/database.parquet``) or from ``--database
KEY=PATH`` (KEY ``task/channel``, or ``task`` with ``--rrtc``).  The default grid is every
radius in {5, 10, 20} with every fraction pair in {(0.05, 0.10), (0.02, 0.05), (0.10, 0.20)}
(9 settings); ``--grid axes`` varies one at a time around the authors' (10, 0.05-0.10).
Worst case: settings x problems x repeats x time limit, per task and condition.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import threading
import time
from collections.abc import Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from ertchd.bench import (
    CHANNEL_OF_CONDITION,
    PAPER_TIME_LIMITS,
    TrialContext,
    TrialExecutor,
    TrialSpec,
    trial_seed,
)
from ertchd.bench._profiles import ERTC_MAX_FRAC, ERTC_MIN_FRAC, ERTC_RADIUS
from ertchd.tasks import CONDITIONS, TASK_NAMES

RADII = (5.0, 10.0, 20.0)
FRACS = ((0.05, 0.10), (0.02, 0.05), (0.10, 0.20))


@dataclasses.dataclass(frozen=True)
class Setting:
    """One ERTC configuration: tubular radius and micro-experience length fractions."""

    radius: float
    min_frac: float
    max_frac: float

    @property
    def label(self) -> str:
        """``"R=10 f=0.05-0.10"``."""
        return f"R={self.radius:g} f={self.min_frac:.2f}-{self.max_frac:.2f}"


def grid(radii: Sequence[float], fracs: Sequence[tuple[float, float]], kind: str = "cross") -> list[Setting]:
    """The settings to run.

    Parameters
    ----------
    radii : sequence of float
    fracs : sequence of (float, float)
        (min_frac, max_frac) pairs.
    kind : {"cross", "axes"}
        ``cross``: every radius with every pair; ``axes``: every radius with the default pair
        (0.05, 0.10) plus every pair with the default radius 10 (duplicates dropped).

    Returns
    -------
    list of Setting
    """
    if kind == "cross":
        out = [Setting(r, lo, hi) for r in radii for lo, hi in fracs]
    elif kind == "axes":
        out = [Setting(r, ERTC_MIN_FRAC, ERTC_MAX_FRAC) for r in radii]
        out += [Setting(ERTC_RADIUS, lo, hi) for lo, hi in fracs]
    else:
        raise ValueError(f"grid must be 'cross' or 'axes', got {kind!r}")
    return list(dict.fromkeys(out))


def _floats(text: str, what: str) -> list[float]:
    try:
        vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what}: comma-separated numbers expected, got {text!r}") from None
    if not vals or any(not v > 0 for v in vals):
        raise argparse.ArgumentTypeError(f"{what}: positive numbers expected, got {text!r}")
    return vals


def _radii(text: str) -> list[float]:
    return _floats(text, "--radii")


def _fracs(text: str) -> list[tuple[float, float]]:
    out = []
    for pair in (p for p in text.split(",") if p.strip()):
        try:
            lo, hi = (float(v) for v in pair.split(":"))
        except ValueError:
            raise argparse.ArgumentTypeError(f"--fracs: MIN:MAX pairs expected, got {pair!r}") from None
        if not 0 < lo < hi <= 1:
            raise argparse.ArgumentTypeError(f"--fracs: need 0 < MIN < MAX <= 1, got {pair!r}")
        out.append((lo, hi))
    if not out:
        raise argparse.ArgumentTypeError("--fracs: at least one MIN:MAX pair")
    return out


def databases(run: Path | None, extra: Iterable[str], rrtc: bool) -> dict[str, str]:
    """Database paths by key (``task/channel``, or ``task`` for ERTC-RRTC's)."""
    found: dict[str, str] = {}
    if run is not None:
        if rrtc:
            for p in sorted((run / "rrtc-experiences").glob("*/database.parquet")):
                found[p.parent.name] = str(p)
        else:
            for p in sorted((run / "experiences").glob("*/database.parquet")):
                task, _, channel = p.parent.name.rpartition("-")
                found[f"{task}/{channel}"] = str(p)
    for item in extra:
        key, sep, path = item.partition("=")
        if not sep or not key or not path:
            raise SystemExit(f"--database expects KEY=PATH, got {item!r}")
        if not Path(path).is_file():
            raise SystemExit(f"--database {key}: no file {path}")
        found[key] = path
    return found


# one executor per worker process; only its context's ERTC fields change between settings, so
# its caches of problems and databases stay valid
_EXECUTOR: TrialExecutor | None = None


def run_trial(context: TrialContext, spec: TrialSpec) -> dict[str, Any]:
    """One trial of ``spec`` under ``context`` (its ERTC settings), in this process."""
    global _EXECUTOR
    if _EXECUTOR is None:
        _EXECUTOR = TrialExecutor(context)
    _EXECUTOR.context = context
    return _EXECUTOR(spec)


def _job(args: tuple[TrialContext, TrialSpec]) -> dict[str, Any]:
    return run_trial(*args)


def summarise(results: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows of the printed table: one per task, condition and setting, in first-seen order.

    Each result needs ``task``, ``condition``, ``setting``, ``time_limit``, ``status``,
    ``solved``, ``path_valid`` and ``time_s``.  Success: solved and the re-check did not fail;
    ``mean_all`` / ``median_all`` count every other run at its time limit.
    """
    groups: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for r in results:
        groups.setdefault((r["task"], r["condition"], r["setting"]), []).append(r)
    rows = []
    for (task, cond, setting), rs in groups.items():
        ok = [bool(r["solved"]) and r.get("path_valid") is not False for r in rs]
        t_all = [r["time_s"] if k else r["time_limit"] for r, k in zip(rs, ok, strict=True)]
        t_ok = [r["time_s"] for r, k in zip(rs, ok, strict=True) if k]
        rows.append({
            "task": task, "condition": cond, "setting": setting, "n": len(rs), "success": sum(ok),
            "mean_all": statistics.fmean(t_all), "median_all": statistics.median(t_all),
            "mean_success": statistics.fmean(t_ok) if t_ok else None,
            "invalid_paths": sum(bool(r["solved"]) and r.get("path_valid") is False for r in rs),
        })
    return rows


def format_table(rows: Sequence[dict[str, Any]]) -> str:
    """Plain-text table of `summarise`'s rows."""
    head = ("task", "cond.", "setting", "success", "mean (all)", "median (all)", "mean (succ.)", "invalid")
    body = [(r["task"], r["condition"].replace("condition", "c"), r["setting"], f"{r['success']}/{r['n']}",
             f"{r['mean_all']:.2f} s", f"{r['median_all']:.2f} s",
             "–" if r["mean_success"] is None else f"{r['mean_success']:.2f} s", str(r["invalid_paths"]))
            for r in rows]
    widths = [max(len(h), *(len(b[i]) for b in body)) if body else len(h) for i, h in enumerate(head)]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    lines = [fmt.format(*head), fmt.format(*("-" * w for w in widths))]
    return "\n".join(lines + [fmt.format(*b) for b in body])


class _Heartbeat:
    """Prints the current state every ``every`` seconds from a background thread."""

    def __init__(self, every: float, total: int) -> None:
        self.every, self.total, self.done, self.current = every, total, 0, "starting"
        self.t0 = time.perf_counter()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def line(self) -> str:
        return (f"[{self.done}/{self.total} trials, {time.perf_counter() - self.t0:.0f} s] "
                f"{self.current}")

    def _loop(self) -> None:
        while not self._stop.wait(self.every):
            print(self.line(), flush=True)

    def __enter__(self) -> _Heartbeat:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()


def main(argv: Sequence[str] | None = None) -> int:
    """Command line entry point; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("run", type=Path, nargs="?", help="a run folder of `ertchd run`")
    ap.add_argument("--database", action="append", default=[], metavar="KEY=PATH",
                    help="a database (KEY task/channel, or task with --rrtc); repeatable")
    ap.add_argument("--rrtc", action="store_true", help="sweep ERTC-RRTC on its RRT-Connect databases")
    ap.add_argument("--tasks", default=",".join(TASK_NAMES), help="comma-separated (default: all three)")
    ap.add_argument("--conditions", default=",".join(CONDITIONS), help="comma-separated (default: both)")
    ap.add_argument("--problems", type=int, default=5, help="first N problems per task and condition")
    ap.add_argument("--repeats", type=int, default=1, help="runs per problem and setting")
    ap.add_argument("--time-scale", type=float, default=1.0,
                    help="factor on the paper's time limits 60 / 20 / 60 s")
    ap.add_argument("--radii", type=_radii, default=list(RADII), help="tubular radii, e.g. 5,10,20")
    ap.add_argument("--fracs", type=_fracs, default=list(FRACS),
                    help="micro-experience fractions MIN:MAX, e.g. 0.05:0.10,0.02:0.05")
    ap.add_argument("--grid", choices=("cross", "axes"), default="cross")
    ap.add_argument("--seed", type=int, default=0, help="root seed of problems and trials (the run's)")
    ap.add_argument("--workers", type=int, default=1, help="trials in parallel (processes)")
    ap.add_argument("--progress-every", type=float, default=25.0, help="seconds between progress lines")
    ap.add_argument("--csv", type=Path, default=None, help="also write one row per trial here")
    args = ap.parse_args(argv)
    if args.problems < 1 or args.repeats < 1 or args.workers < 1:
        ap.error("--problems, --repeats and --workers must be >= 1")
    if not args.time_scale > 0:
        ap.error("--time-scale must be > 0")
    tasks = [t for t in args.tasks.split(",") if t]
    conds = [c for c in args.conditions.split(",") if c]
    bad = [t for t in tasks if t not in TASK_NAMES] + [c for c in conds if c not in CONDITIONS]
    if bad:
        ap.error(f"unknown task/condition {bad}; tasks {list(TASK_NAMES)}, conditions {list(CONDITIONS)}")
    if args.run is None and not args.database:
        ap.error("give a run folder or --database KEY=PATH")
    dbs = databases(args.run, args.database, args.rrtc)
    planner = "ERTC-RRTC" if args.rrtc else "ERTC-HD"
    settings = grid(args.radii, args.fracs, args.grid)
    base = TrialContext(human_databases={} if args.rrtc else dbs, rrtc_databases=dbs if args.rrtc else {},
                        problem_seed=args.seed)
    global _EXECUTOR
    probe = _EXECUTOR = TrialExecutor(base)  # the serial runs reuse its problem cache

    jobs: list[tuple[TrialContext, TrialSpec]] = []
    meta: list[dict[str, Any]] = []
    for task in tasks:
        for cond in conds:
            key = task if args.rrtc else f"{task}/{CHANNEL_OF_CONDITION[cond]}"
            if key not in dbs:
                print(f"skipping {task} / {cond}: no database {key!r}", file=sys.stderr)
                continue
            limit = PAPER_TIME_LIMITS[task] * args.time_scale
            problems = []
            for i in range(args.problems):
                try:
                    problems.append(probe.problem(task, cond, i))
                except IndexError:
                    break
            for s in settings:
                ctx = dataclasses.replace(base, ertc_radius=s.radius, ertc_min_frac=s.min_frac,
                                          ertc_max_frac=s.max_frac)
                for i, p in enumerate(problems):
                    for rep in range(args.repeats):
                        spec = TrialSpec(task, cond, planner, p.id, i, rep,
                                         trial_seed(args.seed, task, cond, i, rep), limit)
                        jobs.append((ctx, spec))
                        meta.append({"task": task, "condition": cond, "setting": s.label,
                                     "radius": s.radius, "min_frac": s.min_frac, "max_frac": s.max_frac,
                                     "problem_id": p.id, "repeat": rep, "time_limit": limit})
    if not jobs:
        print("nothing to run: no database for the chosen tasks and conditions", file=sys.stderr)
        return 1
    worst = sum(m["time_limit"] for m in meta) / args.workers
    print(f"{planner}: {len(settings)} settings, {len(jobs)} trials on {args.workers} worker(s), "
          f"worst case {worst:.0f} s", flush=True)

    results: list[dict[str, Any]] = []
    with _Heartbeat(args.progress_every, len(jobs)) as hb:
        if args.workers == 1:
            outs: Iterable[dict[str, Any]] = (run_trial(*j) for j in jobs)
            pool = None
        else:
            pool = ProcessPoolExecutor(args.workers)
            outs = pool.map(_job, jobs)
        try:
            hb.current = f"{meta[0]['task']} / {meta[0]['condition']} {meta[0]['setting']}"
            for k, out in enumerate(outs):
                results.append(meta[k] | out)
                hb.done = k + 1
                if k + 1 < len(meta):
                    m = meta[k + 1]
                    hb.current = f"{m['task']} / {m['condition']} {m['setting']} {m['problem_id']}"
        finally:
            if pool is not None:
                pool.shutdown(cancel_futures=True)
    print(f"done: {len(results)} trials in {time.perf_counter() - hb.t0:.0f} s\n")
    print(format_table(summarise(results)))
    if args.csv is not None:
        import polars as pl

        cols = [*meta[0], "status", "solved", "path_valid", "time_s", "state_checks", "experience_index",
                "experience_direct"]
        pl.from_dicts([{c: r.get(c) for c in cols} for r in results]).write_csv(args.csv)
        print(f"\ntrials written to {args.csv}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
