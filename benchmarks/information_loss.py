"""Where is the human's information lost?  One table per task and channel (issue 22, item 3).

Each stage of ERTC-HD's chain, read as a robot path in the task's nominal scenes:

1. ``raw``        — each demonstration's own feature (tracked elbow → wrist, resampled to 101
                    points, no filter), mapped to the robot (task frame → closed-form IK in the
                    problems' family → minimum-jerk branches), checked in its target's scene;
2. ``filtered``   — the same after the paper's 1 Hz zero-phase low-pass;
3. ``averaged``   — the mean feature (one for all targets), checked in every target's scene;
4. ``DMP repro``  — the DMPs' reproduction of the mean (its own start and goal), ditto;
5. ``database``   — the 100 experiences (DMP rollouts for drawn starts and goals), each in the
                    nominal scene of the target nearest to its start (joint space);
6. ``mapped``     — the experience ERTC selects for each fresh condition-1 problem
                    (``problems/validation`` stream), mapped onto it (translation + ramp).

Per stage: the share of waypoints that are collision-free (state check), the valid waypoints
from the task's tight end, the joint-space length against the straight line between the
path's own ends, and (1–4) the feature's RMS distance to the robot's outline of the target
(TCP position, cm).  RGB's row 1 against mocap's row 1 of the same demo ids is the tracker's
error; rows 2–4 show what filtering and averaging keep; 5–6 what generalization and mapping
add.

    python benchmarks/information_loss.py --work /tmp/fit --channels mocap,rgb --problems 10
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ertchd.demo import load_demonstrations, record_demonstrations
from ertchd.experience import build_human_database, fit_feature_dmp
from ertchd.experience._branch import select_branches
from ertchd.experience._generate import _candidates
from ertchd.feature import average_feature
from ertchd.planners import map_experience, select_experience
from ertchd.robot import ik_batch
from ertchd.tasks import PROBLEM_FAMILY, TASK_NAMES, VALIDATION_STREAM, build_scene, get_task, problem_set
from ertchd.tasks._frame import task_frame
from ertchd.world import World

TIGHT_END = {"shelf_pick": "start", "box_place": "goal", "hook_hang": "goal"}


def joint_path(task: str, feature: np.ndarray) -> np.ndarray | None:
    """A feature (101, 5) as the robot's minimum-jerk joint path, or None without IK."""
    poses = task_frame(task).tcp_poses(feature)
    cands = _candidates(poses, None, ik_batch, PROBLEM_FAMILY)
    return None if isinstance(cands, tuple) else select_branches(cands).path


def _scores(world: World, path: np.ndarray, tight: str) -> tuple[float, int]:
    ok = world.are_valid(np.ascontiguousarray(path))
    seq = ok if tight == "start" else ok[::-1]
    return float(ok.mean()), int(np.argmin(seq) if not seq.all() else len(seq))


def _length_ratio(path: np.ndarray) -> float:
    length = np.linalg.norm(np.diff(path, axis=0), axis=1).sum()
    return float(length / max(np.linalg.norm(path[-1] - path[0]), 1e-9))


def _outline_rms(task: str, feature: np.ndarray, target: int) -> float:
    """RMS distance (m) of the feature's TCP positions to the robot's outline polyline."""
    frame = task_frame(task)
    tcp = frame.tcp_poses(feature)[:, :3, 3]
    outline = frame.tcp_poses(frame.outline(target))[:, :3, 3]
    dense = np.concatenate([np.linspace(a, b, 20, endpoint=False) for a, b in zip(outline[:-1], outline[1:],
                                                                                   strict=True)])
    d = np.linalg.norm(tcp[:, None, :] - dense[None, :, :], axis=2).min(axis=1)
    return float(np.sqrt(np.mean(d**2)))


def rows_for(task: str, channel: str, work: Path, problems: int, seed: int) -> list[tuple]:
    folder = work / f"{task}-{channel}"
    if not (folder / "manifest.json").exists():
        record_demonstrations(task, channel, folder, trials_per_target=1, seed=seed)
    demos = load_demonstrations(folder)
    af = average_feature([(d.t, d.elbow, d.wrist) for d in demos])
    tight = TIGHT_END[task]
    n_targets = get_task(task).n_targets
    scenes = [build_scene(task, t) for t in range(n_targets)]
    out = []

    def stage(name: str, items: list[tuple[np.ndarray | None, int, np.ndarray | None]]) -> None:
        free, ends, ratios, rms, no_ik = [], [], [], [], 0
        for path, target, feature in items:
            if feature is not None:
                rms.append(_outline_rms(task, feature, target))
            if path is None:
                no_ik += 1
                continue
            with World(scenes[target]) as w:
                f, e = _scores(w, path, tight)
            free.append(f)
            ends.append(e)
            ratios.append(_length_ratio(path))
        out.append((name, len(items), no_ik, np.mean(free) if free else np.nan,
                    np.median(ends) if ends else np.nan, np.median(ratios) if ratios else np.nan,
                    100 * np.mean(rms) if rms else np.nan))

    stage("raw", [(joint_path(task, f), d.target, f) for f, d in zip(af.raw, demos, strict=True)])
    stage("filtered", [(joint_path(task, f), d.target, f) for f, d in zip(af.per_demo, demos, strict=True)])
    mean_path = joint_path(task, af.mean)
    stage("averaged", [(mean_path, t, af.mean) for t in range(n_targets)])
    repro = fit_feature_dmp(af.mean).rollout()
    repro_path = joint_path(task, repro)
    stage("DMP repro", [(repro_path, t, repro) for t in range(n_targets)])
    db, _ = build_human_database(task, channel, af.mean, n=100, seed=seed)
    starts = [problem_set(task, "condition2").problems[t].start for t in range(n_targets)]
    nearest = [int(np.argmin([np.linalg.norm(p[0] - s) for s in starts])) for p in db.paths]
    stage("database", [(p, t, None) for p, t in zip(db.paths, nearest, strict=True)])
    mapped = []
    probs = problem_set(task, "condition1", seed=seed, n=problems, stream=VALIDATION_STREAM).problems
    for p in probs:
        i, rev, _ = select_experience(db.starts, db.goals, p.start, p.goal)
        e = db.paths[i][::-1] if rev else db.paths[i]
        mapped.append((map_experience(e, p.start, p.goal), p))
    free, ends, ratios = [], [], []
    for path, p in mapped:
        with World(p.scene) as w:
            f, e = _scores(w, path, tight)
        free.append(f)
        ends.append(e)
        ratios.append(_length_ratio(path))
    out.append(("mapped", len(mapped), 0, np.mean(free), np.median(ends), np.median(ratios), np.nan))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--work", type=Path, required=True, help="demonstrations are recorded (or reused) here")
    ap.add_argument("--channels", default="mocap,rgb")
    ap.add_argument("--tasks", default=",".join(TASK_NAMES))
    ap.add_argument("--problems", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    print("stage | n | no IK | collision-free waypoints | valid from the tight end (median) | "
          "length / straight (median) | feature to the robot's outline, RMS cm")
    for task in a.tasks.split(","):
        for channel in a.channels.split(","):
            print(f"\n## {task} / {channel} (tight end: the {TIGHT_END[task]})")
            for name, n, no_ik, free, end, ratio, rms in rows_for(task, channel, a.work, a.problems, a.seed):
                print(f"{name:10s} | {n:3d} | {no_ik:2d} | {100 * free:5.1f} % | {end:5.1f} | {ratio:5.2f} | "
                      + ("–" if np.isnan(rms) else f"{rms:.1f}"))


if __name__ == "__main__":
    main()
