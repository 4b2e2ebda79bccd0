"""Fingerprints of every planner's paths on fixed problems and seeds, to show a refactor
changes no behaviour.

Each planner (ERTC-HD, ERTC-RRTC, GMR-RRT, RRT-Connect, OMPL-RRTConnect, OMPL-BKPIECE1) runs on
the first ``--problems`` nominal problems of every task with seeds ``0..--seeds-1``, through
the fast checker (``World()``), with the auditor as the re-check.  Per run it records the
status, a SHA-256 of the path rounded to 1e-9, the planner's own check counts, the World's
counters, iterations and tree sizes.  Databases need no pipeline run: ERTC-HD uses the task's
scripted solutions of the *other* nominal targets (leave-one-out, as
``benchmarks/fast_checker.py``), ERTC-RRTC the same paths jittered by a fixed offset (so the
mapped experience fails and the trees grow), GMR-RRT a 4-component GMR of the scripted paths.

A run that times out depends on the machine's speed, not only on the seed; it is recorded
with its status but left out of the comparison (``--limit`` large enough avoids them), and
with ``--compare`` the runs that timed out in the previous file are not repeated.  With
``--max-iterations K`` our planners (not OMPL's) also stop after K iterations: a run stopped
there is the same search on any machine, so it is compared too.

    python benchmarks/planner_paths.py --out before.json
    python benchmarks/planner_paths.py --out after.json --compare before.json
    python benchmarks/planner_paths.py --out capped.json --max-iterations 3000
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from contextlib import closing

import numpy as np

from ertchd.tasks import TASK_NAMES, problem_set, scripted_path
from ertchd.world import PathAuditor, World

PLANNERS = ("ERTC-HD", "ERTC-RRTC", "GMR-RRT", "RRT-Connect", "OMPL-RRTConnect", "OMPL-BKPIECE1")


def path_hash(path: np.ndarray | None) -> str | None:
    """SHA-256 of the path rounded to 1e-9 (``+ 0.0`` folds -0.0 into 0.0)."""
    if path is None:
        return None
    p = np.round(np.asarray(path, dtype=np.float64), 9) + 0.0
    return hashlib.sha256(np.ascontiguousarray(p).tobytes()).hexdigest()[:16]


def _databases(task: str):
    """Per nominal target: (leave-one-out database, jittered database); and a GMR fit."""
    from ertchd.experience import ExperienceDatabase, fit_gmr, resample_path

    problems = problem_set(task, "condition2").problems
    paths = {}
    for q in problems:
        with World(q.scene) as w:
            paths[q.target] = resample_path(scripted_path(q, w))
    offset = np.array([0.15, -0.1, 0.12, -0.2, 0.1, -0.15])
    out = {}
    for t in paths:
        loo = np.array([p for k, p in paths.items() if k != t])
        human = ExperienceDatabase(loo, sources="human", tasks=task, channels="mocap", seeds=0)
        bump = np.sin(np.linspace(0, np.pi, loo.shape[1]))[None, :, None]  # 0 at both ends
        jittered = ExperienceDatabase(loo + offset * bump, sources="rrtc", tasks=task,
                                      channels="none", seeds=0)
        out[t] = (human, jittered)
    gmr = fit_gmr(ExperienceDatabase(np.array(list(paths.values())), sources="human", tasks=task,
                                     channels="mocap", seeds=0), n_components=4)
    return problems, out, gmr


def _planner(name: str, dbs, gmr):
    from ertchd.bench._profiles import ERTC_MAX_FRAC, ERTC_MIN_FRAC, ERTC_RADIUS
    from ertchd.planners import ERTC, GMRRRT, OMPLPlanner, RRTConnect

    settings = {"radius": ERTC_RADIUS, "min_frac": ERTC_MIN_FRAC, "max_frac": ERTC_MAX_FRAC}
    if name == "ERTC-HD":
        return ERTC(dbs[0], name=name, **settings)
    if name == "ERTC-RRTC":
        return ERTC(dbs[1], name=name, **settings)
    if name == "GMR-RRT":
        return GMRRRT(gmr, name=name)
    if name == "RRT-Connect":
        return RRTConnect(name=name)
    return OMPLPlanner(name[5:], name=name)


def run(n_problems: int, n_seeds: int, limit: float, planners: tuple[str, ...],
        skip: frozenset[str] = frozenset(), max_iterations: int | None = None) -> dict[str, dict]:
    from ertchd.world import planner_problem

    out: dict[str, dict] = {}
    t_start = time.perf_counter()
    for task in TASK_NAMES:
        problems, dbs, gmr = _databases(task)
        for p in problems[:n_problems]:
            for name in planners:
                for seed in range(n_seeds):
                    if f"{task}/{p.id}/{name}/{seed}" in skip:
                        continue
                    planner = _planner(name, dbs[p.target], gmr)
                    cap = max_iterations if planner.counts_iterations else None
                    with World(p.scene) as world, closing(PathAuditor(p.scene)) as auditor:
                        res = planner.solve(planner_problem(p, world, auditor), limit, seed,
                                            max_iterations=cap)
                        counters = world.counters.as_tuple()
                    key = f"{task}/{p.id}/{name}/{seed}"
                    out[key] = {
                        "status": res.status.name,
                        "path": path_hash(res.path),
                        "waypoints": 0 if res.path is None else int(len(res.path)),
                        "path_valid": res.path_valid,
                        "checks": [res.checks.states, res.checks.motions],
                        "world": list(counters),
                        "iterations": res.iterations,
                        "trees": list(res.tree_sizes),
                        "solved_by": res.info.get("solved_by"),
                        "time": round(res.planning_time, 3),
                        # stopped by the iteration cap: the same search on any machine
                        "capped": res.message.startswith("iteration limit"),
                        "max_iterations": cap,
                    }
                    print(f"[{time.perf_counter() - t_start:6.0f} s] {key:<48} {res.status.name:<8} "
                          f"{out[key]['path']} valid={res.path_valid} t={res.planning_time:.2f}",
                          flush=True)
    return out


def compare(new: dict[str, dict], old: dict[str, dict]) -> int:
    """Print the runs whose fingerprint changed; return how many did."""
    fields = ("status", "path", "waypoints", "path_valid", "checks", "world", "iterations", "trees")
    changed = skipped = 0
    for key, o in old.items():
        n = new.get(key)
        if n is None:
            continue
        if any(r["status"] == "TIMEOUT" and not r.get("capped") for r in (o, n)):
            skipped += 1
            continue
        diff = [f for f in fields if o[f] != n[f]]
        if o.get("max_iterations") != n.get("max_iterations"):
            diff.append("max_iterations")
        if diff:
            changed += 1
            print(f"CHANGED {key}: " + "; ".join(f"{f} {o.get(f)} -> {n.get(f)}" for f in diff))
    same = sum(1 for k in old if k in new) - changed - skipped
    print(f"{same} identical, {changed} changed, {skipped} left out (time limit reached on either "
          "side)")
    return changed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, help="JSON file of this run's fingerprints")
    ap.add_argument("--compare", help="a previous run's JSON: report every changed fingerprint")
    ap.add_argument("--problems", type=int, default=2)
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--limit", type=float, default=30.0, help="time limit per run (s)")
    ap.add_argument("--planners", default=",".join(PLANNERS))
    ap.add_argument("--max-iterations", type=int, default=None,
                    help="also stop our planners after this many iterations (compared even when hit)")
    ap.add_argument("--rerun-timeouts", action="store_true",
                    help="with --compare: also run what timed out in the previous run")
    args = ap.parse_args()
    planners = tuple(args.planners.split(","))
    unknown = set(planners) - set(PLANNERS)
    if unknown:
        sys.exit(f"unknown planner(s) {sorted(unknown)}; known: {', '.join(PLANNERS)}")
    previous = None
    if args.compare:
        with open(args.compare) as f:
            previous = json.load(f)
    # runs that timed out before cannot be compared: skip them (unless asked not to)
    skip = frozenset(k for k, v in (previous or {}).items()
                     if v["status"] == "TIMEOUT" and not v.get("capped") and not args.rerun_timeouts)
    result = run(args.problems, args.seeds, args.limit, planners, skip, args.max_iterations)
    with open(args.out, "w") as f:
        json.dump(result, f, indent=1, sort_keys=True)
    if previous is not None:
        sys.exit(1 if compare(result, previous) else 0)


if __name__ == "__main__":
    main()
