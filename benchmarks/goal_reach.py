"""How much room a problem leaves around its start and its goal: a scene property, no planner's.

A single-tree RRT that must reach an exact goal configuration (OMPL ``RRT``, our GMR-RRT) is
solved only when it adds an edge into the goal from a node that *sees* it: a collision-free
configuration whose straight joint-space motion to the goal is valid.  A bidirectional planner
(RRT-Connect, ERTC) grows a tree out of the goal instead.  So the size of the goal's visible set,
against the start's, says how much a single tree is handicapped on a task, in terms no planner
is tuned to (issue 26: why GMR-RRT fails the hooks where the paper reports 99 %).

For every nominal problem (condition 2: 6 / 8 / 7) and each end (start, goal), ``--samples``
configurations are drawn uniformly in the joint-space ball of radius ``r`` around it (within
the joint limits), for each ``r`` in ``--radii``; printed per task, end and radius (mean over the
problems):

* ``free``: the fraction that is collision-free (``World.are_valid``);
* ``sees``: the fraction that is collision-free *and* whose straight motion to that end is
  valid (``World.check_motion``, the planners' own motion check).

    python benchmarks/goal_reach.py [--samples 2000] [--radii 0.05,0.1,0.2,0.4] [--json OUT]

Deterministic (seed 0); about 10 s on one core.  CPU-bound but not timed: any load is fine.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from ertchd.robot import JOINT_LIMITS
from ertchd.tasks import TASK_NAMES, problem_set
from ertchd.world import World


def ball(rng: np.random.Generator, centre: np.ndarray, radius: float, count: int) -> np.ndarray:
    """``count`` points uniform in the ``n``-ball of ``radius`` around ``centre``, kept inside the
    joint limits (rejection, so still uniform in ball ∩ limits)."""
    n = centre.shape[0]
    lo, hi = JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1]
    out: list[np.ndarray] = []
    have = 0
    while have < count:
        d = rng.standard_normal((2 * count, n))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        q = centre + d * (radius * rng.random((2 * count, 1)) ** (1.0 / n))
        q = q[np.all((q >= lo) & (q <= hi), axis=1)]
        out.append(q)
        have += q.shape[0]
    return np.concatenate(out)[:count]


def reach(world: World, end: np.ndarray, radius: float, count: int, rng: np.random.Generator
          ) -> tuple[float, float]:
    """``(free, sees)`` fractions of ``count`` draws within ``radius`` of ``end``."""
    q = ball(rng, end, radius, count)
    free = world.are_valid(np.ascontiguousarray(q))
    sees = np.array([bool(f) and world.check_motion(qi, end) for qi, f in zip(q, free, strict=True)])
    return float(free.mean()), float(sees.mean())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--samples", type=int, default=2000)
    ap.add_argument("--radii", default="0.05,0.1,0.2,0.4")
    ap.add_argument("--tasks", default=",".join(TASK_NAMES))
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    radii = [float(r) for r in args.radii.split(",")]
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    out: dict[str, dict[str, dict[str, dict[str, float]]]] = {}
    for task in args.tasks.split(","):
        probs = problem_set(task, "condition2").problems
        acc: dict[tuple[str, float], list[tuple[float, float]]] = {}
        for p in probs:
            with World(p.scene) as w:
                for end_name, end in (("start", p.start), ("goal", p.goal)):
                    for r in radii:
                        acc.setdefault((end_name, r), []).append(reach(w, end, r, args.samples, rng))
        out[task] = {}
        print(f"\n## {task}: {len(probs)} nominal problems, {args.samples} draws per end and radius")
        print("| end | radius (rad) | collision-free | collision-free and sees the end |")
        print("|---|---|---|---|")
        for (end_name, r), vals in acc.items():
            free, sees = np.mean(vals, axis=0)
            lo_sees, hi_sees = min(v[1] for v in vals), max(v[1] for v in vals)
            out[task].setdefault(end_name, {})[str(r)] = {
                "free": float(free), "sees": float(sees), "sees_min": lo_sees, "sees_max": hi_sees}
            print(f"| {end_name} | {r:g} | {free:.3f} | {sees:.3f} (problems {lo_sees:.3f}–{hi_sees:.3f}) |")
    print(f"\ntook {time.perf_counter() - t0:.0f} s")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
