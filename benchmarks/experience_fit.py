"""How well the human-derived experiences fit the benchmark's problems (issue 10, parts 1–2).

For each task and channel: record demonstrations (or reuse them from ``--work``), average the
feature, build ERTC-HD's database, then for the problems the channel serves (condition 2 =
mocap on the nominal problems, condition 1 = RGB on the first ``--problems`` condition-1
problems) print:

* the fraction of the database's experiences in the problems' IK family (both ends);
* the selection cost of the experience ERTC picks (OMPL Lightning's start + goal distance, rad);
* the fraction of invalid waypoints of that experience after ERTC's initial mapping
  (translation + linear ramp) in the problem's scene (the planning checker), and how far from
  each end the mapped experience stays valid (median number of valid waypoints before the
  first invalid one, from the start and from the goal): ERTC's trees leave a tight start or
  goal only along the experience, so these decide whether a root can grow at all.

``--rrtc`` adds the run's ERTC-RRTC database (``RUN/rrtc-experiences/<task>/database.parquet``)
on the same problems, for comparison.

``--compare`` also builds each database the old way (start ±0.03 m, any IK family) from the
same feature, so both rows come from one run.  ``--run RUN`` takes the features of a run folder
(``RUN/feature/<task>-<channel>/feature.npz``) instead of recording demonstrations.

    python benchmarks/experience_fit.py --work /tmp/fit --channels mocap,rgb --problems 10 --compare
    python benchmarks/experience_fit.py --run runs/standard-s0 --compare
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from ertchd.demo import load_demonstrations, record_demonstrations
from ertchd.experience import ExperienceDatabase, build_human_database
from ertchd.feature import average_feature
from ertchd.planners import map_experience
from ertchd.robot import ik_family
from ertchd.tasks import PROBLEM_FAMILY, problem_set
from ertchd.world import World

OLD_START_SPREAD = (0.03, 0.03, 0.03, 0.05, 0.05)


def _feature(task: str, channel: str, work: Path, trials: int, seed: int,
             run: Path | None = None) -> np.ndarray:
    if run is not None:
        with np.load(run / "feature" / f"{task}-{channel}" / "feature.npz") as z:
            return z["mean"]
    folder = work / f"{task}-{channel}"
    if not (folder / "manifest.json").exists():
        record_demonstrations(task, channel, folder, trials_per_target=trials, seed=seed)
    demos = load_demonstrations(folder)
    return average_feature([(d.t, d.elbow, d.wrist) for d in demos]).mean


def _fit_rows(db, problems) -> dict[str, float]:
    fam = np.mean((ik_family(db.starts) == PROBLEM_FAMILY) & (ik_family(db.goals) == PROBLEM_FAMILY))
    costs, invalid, head, tail = [], [], [], []
    for p in problems:
        i, rev, cost = db.nearest(p.start, p.goal)
        mapped = map_experience(db.path(i, rev), p.start, p.goal)
        with World(p.scene) as world:
            ok = world.are_valid(mapped)
        invalid.append(1.0 - float(np.mean(ok)))
        bad = np.flatnonzero(~ok)
        head.append(int(bad[0]) if len(bad) else len(ok))
        tail.append(int(len(ok) - 1 - bad[-1]) if len(bad) else len(ok))
        costs.append(cost)
    return {"family": float(fam), "cost_median": float(np.median(costs)),
            "invalid_mean": float(np.mean(invalid)), "invalid_median": float(np.median(invalid)),
            "head": float(np.median(head)), "tail": float(np.median(tail))}


def _row(task: str, channel: str, label: str, cond: str, n: int, r: dict[str, float], draws: object,
         t0: float) -> None:
    print(f"{task:<11} {channel:<6} {label:<9} {cond:<12} {n:>3} {100 * r['family']:>8.0f}% "
          f"{r['cost_median']:>9.2f} {100 * r['invalid_mean']:>13.0f}% / {100 * r['invalid_median']:>3.0f}% "
          f"{r['head']:>6.0f} {r['tail']:>6.0f} {draws!s:>6}   [{time.perf_counter() - t0:.0f} s]",
          flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--work", type=Path, default=Path("/tmp/ertchd-experience-fit"))
    ap.add_argument("--run", type=Path, default=None, help="a run folder whose features to use")
    ap.add_argument("--tasks", default="shelf_pick,box_place,hook_hang")
    ap.add_argument("--channels", default="mocap,rgb")
    ap.add_argument("--trials-per-target", type=int, default=1)
    ap.add_argument("--problems", type=int, default=10, help="condition-1 problems per task")
    ap.add_argument("--problem-seed", type=int, default=0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--compare", action="store_true", help="also the old build (start ±0.03 m, any family)")
    ap.add_argument("--rrtc", action="store_true", help="also the run's ERTC-RRTC database (needs --run)")
    args = ap.parse_args()
    args.work.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    print(f"{'task':<11} {'ch':<6} {'build':<9} {'problems':<12} {'n':>3} {'in family':>9} "
          f"{'sel. cost':>9} {'invalid wp mean/median':>22} {'head':>6} {'tail':>6} {'draws':>6}")
    for task in args.tasks.split(","):
        for channel in args.channels.split(","):
            feature = _feature(task, channel, args.work, args.trials_per_target, args.seed, args.run)
            cond = "condition2" if channel == "mocap" else "condition1"
            ps = problem_set(task, cond, seed=args.problem_seed, n=args.problems)
            problems = ps.problems if cond == "condition2" else ps.problems[:args.problems]
            builds = [("new", {})]
            if args.compare:
                builds.append(("old", {"start_spread": OLD_START_SPREAD, "family": None}))
            for label, kwargs in builds:
                db, gen = build_human_database(task, channel, feature, n=100, seed=args.seed, **kwargs)
                _row(task, channel, label, cond, len(problems), _fit_rows(db, problems), gen.draws, t0)
            rrtc_db = None if args.run is None else args.run / "rrtc-experiences" / task / "database.parquet"
            if args.rrtc and rrtc_db is not None and not rrtc_db.exists():
                print(f"{task}: no ERTC-RRTC database (its build found none within rrtc_budget)")
            elif args.rrtc and rrtc_db is not None:
                db = ExperienceDatabase.load(rrtc_db)
                _row(task, channel, f"rrtc({len(db)})", cond, len(problems), _fit_rows(db, problems), "-", t0)


if __name__ == "__main__":
    main()
