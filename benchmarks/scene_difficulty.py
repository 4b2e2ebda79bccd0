"""How hard are the nominal scenes for planning from scratch?

OMPL's RRT-Connect (the `ompl` wheel, through the World's validity and motion checkers, the
paper's time limits 60 / 20 / 60 s) on every condition-2 problem, ``--runs`` seeds each.
Prints, per task, the success rate, the median planning time (a failed run counts as the
time limit, as in OMPL's benchmark tools), the median number of state checks made inside the
World (motion checks included), and whether returned paths passed the dense re-check.

    python benchmarks/scene_difficulty.py --runs 10 --workers 2 --out benchmarks/results

Runs can be split across sessions or machines: ``--first-seed 3 --runs 7`` writes its own
file (``scene_difficulty_seeds3-9.json``), and ``--merge A.json B.json ...`` combines files and
prints the summary of all their trials.

Targets (issue 2): median ≥ 5 s on shelf_pick and hook_hang, ≥ 0.5 s on box_place.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import platform
import time
from pathlib import Path

import numpy as np


def _trial(args: tuple[str, int, int]) -> dict:
    task, index, seed = args
    from ertchd.planners import OMPLPlanner
    from ertchd.tasks import get_task, problem_set
    from ertchd.world import solve_in_scene

    p = problem_set(task, "condition2").problems[index]
    solve = solve_in_scene(p, OMPLPlanner("RRTConnect"), get_task(task).time_limit, seed)
    res = solve.result
    return {"task": task, "problem": p.id, "seed": seed, "status": res.status.name,
            "solved": res.solved, "time": res.planning_time,
            "world_state_checks": solve.counts.states,
            "motion_checks": solve.counts.motions, "path_valid": res.path_valid,
            "tree_sizes": list(res.tree_sizes)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--tasks", nargs="*", default=["shelf_pick", "box_place", "hook_hang"])
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    ap.add_argument("--merge", type=Path, nargs="*", default=None,
                    help="combine these result files instead of running")
    args = ap.parse_args()
    from ertchd.tasks import get_task

    if args.merge:
        rows = [r for f in args.merge for r in json.loads(f.read_text())["trials"]]
        keys = {(r["problem"], r["seed"]) for r in rows}
        if len(keys) != len(rows):
            raise SystemExit("the files overlap: the same problem and seed appear twice")
        args.tasks = [t for t in args.tasks if any(r["task"] == t for r in rows)]
        name = "scene_difficulty.json"
    else:
        seeds = range(args.first_seed, args.first_seed + args.runs)
        jobs = [(t, i, s) for t in args.tasks for i in range(get_task(t).n_targets) for s in seeds]
        t0 = time.perf_counter()
        rows = []
        with mp.get_context("spawn").Pool(args.workers) as pool:
            for row in pool.imap_unordered(_trial, jobs):
                rows.append(row)
                print(f"{row['problem']} seed {row['seed']}: {row['status']} {row['time']:.1f} s, "
                      f"{row['world_state_checks']} checks, re-check {row['path_valid']}", flush=True)
        print(f"\n{len(rows)} runs in {time.perf_counter() - t0:.0f} s wall, {args.workers} workers")
        name = ("scene_difficulty.json" if args.first_seed == 0 else
                f"scene_difficulty_seeds{seeds[0]}-{seeds[-1]}.json")
    print(f"{'task':10s} {'runs':>5s} {'success':>8s} {'median s':>9s} {'median checks':>14s} "
          f"{'invalid paths':>14s}")
    summary = {}
    for t in args.tasks:
        r = [x for x in rows if x["task"] == t]
        limit = get_task(t).time_limit
        times = [x["time"] if x["solved"] else limit for x in r]
        bad = sum(1 for x in r if x["solved"] and not x["path_valid"])
        summary[t] = {"runs": len(r), "success_rate": float(np.mean([x["solved"] for x in r])),
                      "median_time_s": float(np.median(times)),
                      "median_state_checks": float(np.median([x["world_state_checks"] for x in r])),
                      "invalid_paths": bad, "time_limit_s": limit}
        s = summary[t]
        print(f"{t:10s} {s['runs']:5d} {s['success_rate']:8.0%} {s['median_time_s']:9.2f} "
              f"{s['median_state_checks']:14.0f} {bad:14d}")
    args.out.mkdir(parents=True, exist_ok=True)
    out = args.out / name
    tmp = out.with_suffix(".tmp")
    tmp.write_text(json.dumps({"machine": platform.processor() or platform.machine(),
                               "cpus": os.cpu_count(),
                               "runs_per_problem": len({r["seed"] for r in rows}),
                               "summary": summary, "trials": rows}, indent=1))
    tmp.replace(out)
    print(f"written {out}")


if __name__ == "__main__":
    main()
