"""The World's fast path against today's PyBullet-only check, side by side in one process.

Sections (each prints figures and ratios new / old, measured in the same run on one core):

``compile``
    numba's compile cost: cold (empty cache, in a subprocess) and this process's cache load.
``throughput``
    Per task scene (the first nominal problem): single ``is_valid`` calls and ``are_valid``
    batches on uniform random states and on states near obstacles (the scripted solution
    jittered by ~4 mrad per joint), and ``check_motion`` on random motions from free states.
    Targets: ≥ 10× today's World on configuration checks; ≥ 300k states/s for random batches.
``soundness``
    ``--states`` random + ``--states`` near-obstacle states and ``--motions`` motions per scene:
    states / motions the fast path calls valid that the PyBullet-only check calls invalid (must
    be 0), the other way round, and how many states fell back to PyBullet.
``planning``
    RRT-Connect and ERTC-HD on the first ``--problems`` nominal problems per task, seeds
    0..``--seeds``-1, with ``World(fast=False)`` and ``World()``: success (path passes the
    auditor), planning time, states and motions checked per second.  Then the same search
    with the fast path: capped at the PyBullet-only run's iterations (``max_iterations``),
    the planner makes the same calls and gets the same answers, so the CPU time ratio is
    the speed-up of planning on identical work (checked: the same trees and paths).  ERTC-HD's database here
    is the task's scripted solutions of the *other* nominal targets (leave-one-out), so the
    section needs no pipeline run.
``trials``
    The quick profile's trials through the trial executor, once with the fast checker and
    once without (same trial seeds): success and mean time per planner and task.  Databases
    from a quick run folder (``--run``) or, without one, stand-ins built from the scripted
    solutions (the checker comparison needs the same inputs for both, not the paper's).

    python benchmarks/fast_checker.py                       # compile, throughput, soundness, planning
    python benchmarks/fast_checker.py --sections soundness --states 100000 --motions 10000
    python benchmarks/fast_checker.py --sections trials --run runs/quick-<time>
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict

import numpy as np

from ertchd.robot import JOINT_LIMITS
from ertchd.tasks import TASK_NAMES, problem_set, scripted_path
from ertchd.world import PathAuditor, World, _fast

LO, HI = JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1]


# Throughput is timed in this process's CPU seconds (one core): other jobs on the machine
# then slow old and new alike instead of whichever happens to run while they peak.
_clock = time.process_time


def _rate(fn, items) -> float:
    t0 = _clock()
    for it in items:
        fn(it)
    return len(items) / (_clock() - t0)


def _batch_rate(fn, qs, repeat: int = 1) -> float:
    t0 = _clock()
    for _ in range(repeat):
        fn(qs)
    return repeat * len(qs) / (_clock() - t0)


def _near(problem, world, n: int, rng) -> np.ndarray:
    """States along the scripted solution jittered by 4 mrad (half) or 15 mrad per joint
    (TCP moves of a few mm to ~2 cm: close to the furniture the path threads through)."""
    path = scripted_path(problem, world)
    scale = np.where(np.arange(n) % 2 == 0, 0.004, 0.015)[:, None]
    return path[rng.integers(len(path), size=n)] + rng.normal(0.0, 1.0, (n, 6)) * scale


def section_compile() -> None:
    print("== compile (numba, @njit(cache=True))")
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=tmp)
        code = "from ertchd.world import _fast; print(_fast.warm_up())"
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                             check=True).stdout.split()[-1]
    print(f"  cold compile (empty cache): {float(out):.1f} s, paid once per machine and code version")
    print(f"  this process (cache load):  {_fast.warm_up():.2f} s")


def section_throughput(n_rand: int, seed: int) -> None:
    print("\n== throughput (states/s of this process's CPU time, one core; ratio new / old)")
    print(f"{'task':<11} {'check':<22} {'old':>9} {'new':>10} {'ratio':>6}  fallback")
    rng = np.random.default_rng(seed)
    for task in TASK_NAMES:
        p = problem_set(task, "condition2").problems[0]
        with World(p.scene, fast=False) as old, World(p.scene) as new:
            rand = rng.uniform(LO, HI, (n_rand, 6))
            near = _near(p, old, n_rand, rng)
            rows = []
            for label, qs in (("random", rand), ("near obstacles", near)):
                k = min(len(qs), 4000)  # the old check is slow: a subset gives its rate
                r_old = _rate(old.is_valid, qs[:k])
                new.counters.reset()
                r_new = _rate(new.is_valid, qs)
                rows.append((f"is_valid {label}", r_old, r_new, new.counters.fallback / len(qs)))
                r_old = _batch_rate(old.are_valid, qs[:k])
                new.counters.reset()
                r_new = _batch_rate(new.are_valid, qs)
                rows.append((f"are_valid {label}", r_old, r_new, new.counters.fallback / len(qs)))
            free = rand[:3000][old.are_valid(rand[:3000])]
            segs = [(a, np.clip(a + rng.normal(0.0, 0.1, 6), LO, HI)) for a in free[:500]]
            old.counters.reset()
            t0 = _clock()
            for a, b in segs:
                old.check_motion(a, b)
            t_old = _clock() - t0
            new.counters.reset()
            t0 = _clock()
            for a, b in segs:
                new.check_motion(a, b)
            t_new = _clock() - t0
            rows.append(("check_motion (motions)", len(segs) / t_old, len(segs) / t_new,
                         new.counters.fallback / max(new.counters.states, 1)))
            print(f"{'':<34}  (states per motion: old {old.counters.states / len(segs):.1f}, "
                  f"new {new.counters.states / len(segs):.1f})")
            for label, a, b, fb in rows:
                print(f"{task:<11} {label:<22} {a:9.0f} {b:10.0f} {b / a:6.1f}  {100 * fb:5.1f} %")


def section_soundness(n_states: int, n_motions: int, seed: int) -> None:
    print(f"\n== soundness ({n_states} random + {n_states} near-obstacle states, {n_motions} "
          "motions per scene; 'false valid' must be 0)")
    print(f"{'task':<11} {'what':<8} {'n':>7} {'valid%':>7} {'false valid':>11} "
          f"{'false invalid':>13} {'undecided→PyBullet':>19}")
    rng = np.random.default_rng(seed)
    for task in TASK_NAMES:
        p = problem_set(task, "condition2").problems[0]
        with World(p.scene, fast=False) as old, World(p.scene) as new:
            near = _near(p, old, n_states, rng)
            for label, qs in (("random", rng.uniform(LO, HI, (n_states, 6))), ("near", near)):
                truth = old.are_valid(qs)
                status = _fast.classify_batch(qs, new._F, np.zeros(6))[:, 0]
                new.counters.reset()
                got = new.are_valid(qs)
                fv = int(np.sum((status == _fast.VALID) & ~truth) + np.sum(got & ~truth))
                fi = int(np.sum((status == _fast.INVALID) & truth) + np.sum(~got & truth))
                und = new.counters.fallback
                print(f"{task:<11} {label:<8} {len(qs):7d} {100 * truth.mean():6.1f}% {fv:11d} {fi:13d} "
                      f"{und:8d} ({100 * und / len(qs):4.1f} %)")
            free = rng.uniform(LO, HI, (4 * n_motions, 6))
            free = free[old.are_valid(free)]
            segs = []
            for i in range(n_motions):
                if i % 2 == 0:
                    a = free[(i // 2) % len(free)]
                    scale = (0.02, 0.1, 0.4, 1.0)[(i // 2) % 4]
                else:
                    a = near[(i // 2) % len(near)]
                    scale = (0.01, 0.05, 0.2)[(i // 2) % 3]
                segs.append((a, np.clip(a + rng.normal(0.0, scale, 6), LO, HI)))
            new.counters.reset()
            got = np.array([new.check_motion(a, b) for a, b in segs])
            states_new = new.counters.states
            old.counters.reset()
            want = np.array([old.check_motion(a, b) for a, b in segs])
            print(f"{task:<11} {'motions':<8} {len(segs):7d} {100 * want.mean():6.1f}% "
                  f"{int(np.sum(got & ~want)):11d} {int(np.sum(~got & want)):13d} "
                  f"{new.counters.fallback:8d} ({100 * new.counters.fallback / states_new:4.1f} %)"
                  f"   states checked: old {old.counters.states}, new {states_new}")


def _leave_one_out_database(task: str, skip: int):
    from ertchd.experience import ExperienceDatabase, resample_path

    paths = []
    for q in problem_set(task, "condition2").problems:
        if q.target == skip:
            continue
        with World(q.scene) as w:
            paths.append(resample_path(scripted_path(q, w)))
    return ExperienceDatabase(np.array(paths), sources="human", tasks=task, channels="mocap", seeds=0)


def _plan_once(planner, p, fast: bool, limit: float, seed: int, cap: int | None = None) -> dict:
    """One planning run (re-check by the auditor afterwards, untimed) and what it did."""
    from ertchd.planners import validate_path
    from ertchd.world import planner_problem

    planner.validate = False  # the auditor's re-check below is not planning
    with World(p.scene, fast=fast) as world:
        posed = planner_problem(p, world)
        cpu0 = _clock()
        res = planner.solve(posed, limit, seed, max_iterations=cap)
        cpu = _clock() - cpu0
        c = world.counters
        solved = res.solved
        if solved:
            with PathAuditor(p.scene) as auditor:
                solved = validate_path(res.path, auditor, auditor, space=posed.space,
                                       start=p.start, goal=p.goal).valid
        return {"solved": bool(solved), "time": res.planning_time, "states": c.states,
                "motions": c.motions, "fallback": c.fallback, "covered": c.covered, "cpu": cpu,
                "iterations": res.iterations, "trees": res.info.get("trees"), "path": res.path}


def _same_search(old: dict, new: dict) -> bool:
    """Whether the capped fast-path run repeated the PyBullet-only run's search: each of its
    trees starts with the old tree's nodes and parents (a run stopped by the clock may end
    inside an iteration the capped run completes), and the same path when old solved."""
    if old["path"] is not None and (new["path"] is None
                                    or not np.array_equal(old["path"], new["path"])):
        return False
    old_trees, new_trees = old["trees"] or (), new["trees"] or ()
    if len(old_trees) != len(new_trees):  # e.g. ERTC: one stopped at its mapped experience
        return False
    for (n_old, p_old), (n_new, p_new) in zip(old_trees, new_trees, strict=True):
        k = len(n_old)
        if len(n_new) < k or not (np.array_equal(n_new[:k], n_old) and np.array_equal(p_new[:k], p_old)):
            return False
    return True


def section_planning(n_problems: int, n_seeds: int, limits: dict[str, float],
                     planners: tuple[str, ...] = ("RRT-Connect", "ERTC-HD")) -> None:
    from ertchd.planners import ERTC, RRTConnect

    print(f"\n== planning (first {n_problems} nominal problems per task, seeds 0..{n_seeds - 1}; "
          f"time limits {limits})")
    print("  old / new: PyBullet-only / fast path, each with the time limit; same: the fast path "
          "capped at the old run's iterations (max_iterations), so it repeats the old run's search;\n"
          "  states/s: states evaluated per second of planning time (wall clock, as the planners "
          "measure it); cpu: per CPU second of this process in planning (the auditor's re-check "
          "runs after, untimed; robust to the machine's load);\n  covered/s: states the PyBullet-only check "
          "evaluates for the same calls (an accepted motion's whole dense grid)")
    print(f"{'task':<11} {'planner':<12} {'checker':<5} {'solved':>7} {'t_mean[s]':>9} "
          f"{'states/s':>9} {'states/cpu-s':>12} {'covered/s':>10} {'motions/s':>9} "
          f"{'states':>8} {'fallback':>8} {'iter/cpu-s':>10}")
    for task in TASK_NAMES:
        problems = problem_set(task, "condition2").problems[:n_problems]
        dbs = {p.target: _leave_one_out_database(task, p.target) for p in problems}
        for pname in planners:
            def make(p, pname=pname, dbs=dbs):
                return RRTConnect() if pname == "RRT-Connect" else ERTC(dbs[p.target])

            runs: dict[str, list[dict]] = {"old": [], "new": [], "same": []}
            for p in problems:
                for seed in range(n_seeds):
                    old = _plan_once(make(p), p, False, limits[task], seed)
                    runs["old"].append(old)
                    runs["new"].append(_plan_once(make(p), p, True, limits[task], seed))
                    cap = old["iterations"] or None  # 0: the mapped experience, no iterations
                    runs["same"].append(_plan_once(make(p), p, True, 10 * limits[task], seed, cap))
            stats = {}
            for checker, rows in runs.items():
                tot = {k: sum(r[k] for r in rows) for k in ("solved", "time", "states", "motions",
                                                            "fallback", "covered", "cpu", "iterations")}
                t, cpu = tot["time"], tot["cpu"]
                stats[checker] = tot
                print(f"{task:<11} {pname:<12} {checker:<5} {tot['solved']:>3}/{len(rows):<3} "
                      f"{t / len(rows):9.2f} {tot['states'] / t:9.0f} {tot['states'] / cpu:12.0f} "
                      f"{tot['covered'] / t:10.0f} {tot['motions'] / t:9.0f} {tot['states']:8d} "
                      f"{tot['fallback']:8d} {tot['iterations'] / cpu:10.0f}")
            o, n = stats["old"], stats["new"]
            pairs = [(a, b) for a, b in zip(runs["old"], runs["same"], strict=True) if _same_search(a, b)]
            same = len(pairs)
            # the speed-up counts only the runs that did repeat the old search
            o_cpu, sm_cpu = sum(a["cpu"] for a, _ in pairs), sum(b["cpu"] for _, b in pairs)
            o_states, sm_states = sum(a["states"] for a, _ in pairs), sum(b["states"] for _, b in pairs)
            print(f"{'':<11} {'':<12} ratio new/old: time {n['time'] / o['time']:.3f}, states per CPU "
                  f"second {(n['states'] / n['cpu']) / (o['states'] / o['cpu']):.1f}, covered states/s "
                  f"{(n['covered'] / n['time']) / (o['covered'] / o['time']):.1f}, solved {n['solved']} vs "
                  f"{o['solved']}")
            ratio = f"{o_cpu / sm_cpu:.1f}×" if sm_cpu > 0 else "-"
            print(f"{'':<11} {'':<12} same search: {same}/{len(runs['old'])} runs repeat the old "
                  f"search; on those CPU {o_cpu:.2f} s old vs {sm_cpu:.3f} s fast = {ratio} "
                  f"faster planning; states evaluated old {o_states} vs fast {sm_states}")


def _scripted_databases(folder) -> tuple[dict[str, str], dict[str, str]]:
    """Stand-in databases without a pipeline run: per task, the scripted solutions of every
    nominal target (for ERTC-HD and GMR-RRT under both channels, and for ERTC-RRTC)."""
    from ertchd.experience import ExperienceDatabase, resample_path

    human, rrtc = {}, {}
    for task in TASK_NAMES:
        paths = []
        for q in problem_set(task, "condition2").problems:
            with World(q.scene) as w:
                paths.append(resample_path(scripted_path(q, w)))
        for source, table in (("human", human), ("rrtc", rrtc)):
            db = ExperienceDatabase(np.array(paths), sources=source, tasks=task,
                                    channels="mocap" if source == "human" else "none", seeds=0)
            path = db.save(folder / f"{task}-{source}.parquet")
            if source == "human":
                table.update({f"{task}/mocap": str(path), f"{task}/rgb": str(path)})
            else:
                table[task] = str(path)
    return human, rrtc


def section_trials(run: str | None, which: str, profile_name: str = "quick",
                   limit: int | None = None) -> None:
    import dataclasses
    from pathlib import Path

    from ertchd.bench import PROFILES, TrialContext, TrialExecutor, trial_specs
    from ertchd.bench._execute import problem_ids

    if run:
        run_dir = Path(run)
        human = {f"{p.parent.name.rsplit('-', 1)[0]}/{p.parent.name.rsplit('-', 1)[1]}": str(p)
                 for p in run_dir.glob("experiences/*-*/database.parquet")}
        rrtc = {p.parent.name: str(p) for p in run_dir.glob("rrtc-experiences/*/database.parquet")}
        source = str(run_dir)
    else:
        tmp = Path(tempfile.mkdtemp(prefix="ertchd-fast-trials-"))
        human, rrtc = _scripted_databases(tmp)
        source = "stand-in databases (the tasks' scripted solutions)"
    profile = PROFILES[profile_name]
    specs = trial_specs(profile, problem_ids(profile))[:limit]
    print(f"\n== {profile_name} profile trials ({len(specs)} per checker, same trial seeds) on {source}")
    results = defaultdict(list)
    checkers = {"both": (False, True), "old": (False,), "new": (True,)}[which]
    for fast in checkers:
        ctx = dataclasses.replace(TrialContext(human_databases=human, rrtc_databases=rrtc),
                                  fast_checker=fast)
        ex = TrialExecutor(ctx)
        for spec in specs:
            row = ex(spec)
            ok = bool(row["solved"]) and row["path_valid"] is not False  # the report's success
            results[(spec.planner, spec.task, fast)].append((ok, float(row["time_s"])))
    def summary(rs: list[tuple[bool, float]]) -> str:
        if not rs:
            return f"{'-':>8} {'-':>7}"
        return f"{sum(r[0] for r in rs):>4}/{len(rs):<3} {statistics.fmean(r[1] for r in rs):7.2f}"

    print(f"{'planner':<16} {'task':<11} {'old solved':>8} {'t_mean':>7} {'new solved':>8} {'t_mean':>7}")
    for planner in profile.planners:
        for task in profile.tasks:
            print(f"{planner:<16} {task:<11} {summary(results[(planner, task, False)])} "
                  f"{summary(results[(planner, task, True)])}")
    for fast in checkers:
        rs = [r for (_, _, ff), v in results.items() if ff == fast for r in v]
        print(f"all {'new' if fast else 'old'}: {sum(r[0] for r in rs)}/{len(rs)} solved, "
              f"{sum(r[1] for r in rs):.0f} s of planning")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sections", default="compile,throughput,soundness,planning")
    ap.add_argument("--states", type=int, default=100_000, help="soundness: states per kind and scene")
    ap.add_argument("--motions", type=int, default=10_000, help="soundness: motions per scene")
    ap.add_argument("--throughput-states", type=int, default=20_000)
    ap.add_argument("--problems", type=int, default=2)
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--limits", default="10,5,10", help="planning time limits shelf,box,hook (s)")
    ap.add_argument("--planners", default="RRT-Connect,ERTC-HD", help="planning: which planners")
    ap.add_argument("--run", help="trials: a quick run folder's databases (default: stand-ins "
                    "from the scripted solutions)")
    ap.add_argument("--profile", default="quick", help="trials: the profile whose trials run")
    ap.add_argument("--trials-checker", choices=("both", "old", "new"), default="both",
                    help="trials: run with both checkers, or one (to split the work over two cores)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    sections = args.sections.split(",")
    t0 = time.perf_counter()
    if "compile" in sections:
        section_compile()
    _fast.warm_up()
    if "throughput" in sections:
        section_throughput(args.throughput_states, args.seed)
    if "soundness" in sections:
        section_soundness(args.states, args.motions, args.seed + 1)
    if "planning" in sections:
        limits = dict(zip(TASK_NAMES, (float(x) for x in args.limits.split(",")), strict=True))
        section_planning(args.problems, args.seeds, limits, tuple(args.planners.split(",")))
    if "trials" in sections:
        section_trials(args.run, args.trials_checker, args.profile)
    print(f"\n[{time.perf_counter() - t0:.0f} s]")


if __name__ == "__main__":
    main()
