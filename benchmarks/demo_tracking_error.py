"""RGB tracking error of the default demonstrations of each task, against the paper's.

For each task, records ``--trials`` RGB demonstrations per target with
:func:`ertchd.demo.record_demonstrations` (render at 60 fps with motion blur and noise →
``rgb.mp4`` → colour-marker tracker on the decoded video) and prints the per-axis mean
absolute error of the right wrist (x, y, z) and of the elbow→wrist direction (pitch, yaw)
against ground truth, next to the paper's RGB-vs-mocap figures (§IV-B.1: 4.5 / 15.4 / 2.4 cm,
0.051 / 0.038 rad). "raw" compares every tracked frame, "1 Hz" first applies the paper's 1 Hz
zero-phase low-pass (§III-D.2) to both series. Also prints the throughput of the whole
per-demo pipeline (simulate + render + encode + decode + track + write, frames/s), the marker
gap rate and the manifest's smallest held-object clearance in the nominal scene (the fixed
mapping's reading of the ground-truth arm).

Then, from mocap demonstrations of the same demo ids (the same motions), how far the
demonstrated person is from the robot's solution: (b) the averaged mocap feature of each
target (:func:`ertchd.feature.average_feature`), read through the fixed task mapping, against
the robot's outline vias (:func:`ertchd.demo.synthetic._tasks.outline_gap`: RMS TCP-position distance
and tool-orientation angle over all vias and over the passage vias, where the trial scatter
is below a mm), and the same at the passage vias of every ground-truth trial alone; (c)
the share of ground-truth demos whose held object, on the person's actual path
(:func:`ertchd.demo.synthetic._tasks.held_object_path_clearance`), stays clear of the nominal scene,
next to the share for the fixed mapping's reading of the same arm (the manifest's
``min_clearance``: the robot replaying the person's exact arm).

Usage: ``python benchmarks/demo_tracking_error.py [--trials 2] [--seed 0] [--task T ...]
[--out DIR] [--skip-rgb]`` (``--out`` keeps the demonstrations; a rerun into it skips
finished demos).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import polars as pl

from ertchd.demo import (
    load_demonstrations,
    read_truth,
    record_demonstrations,
    simulate_trials,
    split_demos,
    task_outline,
    tracking_error_table,
)
from ertchd.demo.synthetic._stage import TRUTH_RATE_HZ, _demo_seeds  # the stage's own seeding, to re-simulate
from ertchd.demo.synthetic._tasks import held_object_path_clearance, outline_gap
from ertchd.feature import average_feature
from ertchd.tasks import TASK_NAMES, get_task

PAPER = {"x": 0.045, "y": 0.154, "z": 0.024, "pitch": 0.051, "yaw": 0.038}
AXES = [("x", "cm", 100.0), ("y", "cm", 100.0), ("z", "cm", 100.0),
        ("pitch", "rad", 1.0), ("yaw", "rad", 1.0)]


def _row(label: str, err: dict) -> str:
    return f"{label:16}" + "".join(f"{err[k] * s:12.3f}" for k, _, s in AXES)


def _stage_trial(task: str, target: int, trial: int, seed: int, truth: pl.DataFrame):
    """The ground-truth trial the stage recorded as demo (target, trial), simulated again.

    The stage's own seeding (``_demo_seeds``) gives the same motion; checked against the
    stored truth, so the person's grasp used for the held-object path is the demo's.
    """
    tr = simulate_trials(task_outline(task, target), 1, _demo_seeds(seed, task, target, trial)[0],
                         TRUTH_RATE_HZ, duration_range=get_task(task).demo_durations)[0]
    stored = next(iter(split_demos(truth).values()))
    if not np.allclose(stored.wrist, tr.wrist, atol=1e-9):
        raise RuntimeError(f"{task} t{target} r{trial}: re-simulated trial differs from truth.parquet")
    return tr


def _rms(parts: list[np.ndarray]) -> float:
    return float(np.sqrt(np.mean(np.concatenate(parts) ** 2)))


def person_vs_robot(task: str, folder: Path, seed: int) -> dict[str, float]:
    """(b) outline gaps of the averaged mocap feature and of single trials; (c) clearances.

    Gaps are RMS over all vias and over the passage vias alone (``Via.stop``: there the
    trial-to-trial scatter is below a mm, so what is left is the person's own grasp).
    """
    demos = load_demonstrations(folder)
    man = demos.manifest
    gap: dict[str, list[np.ndarray]] = {k: [] for k in ("avg_pos", "avg_ang", "avg_pos_p", "avg_ang_p",
                                                         "trial_pos_p", "trial_ang_p")}
    person_min, fixed_min = [], []
    for target in man.targets:
        passage = task_outline(task, target).stops
        mine = [a for a, e in zip(demos, man.demos, strict=True) if e.target == target]
        if len(mine) >= 2:
            pos, ang = outline_gap(task, target, average_feature(mine).mean)
            gap["avg_pos"].append(pos)
            gap["avg_ang"].append(ang)
            gap["avg_pos_p"].append(pos[passage])
            gap["avg_ang_p"].append(ang[passage])
    for e in man.demos:
        tr = _stage_trial(task, e.target, e.trial, seed, read_truth(folder / e.folder / "truth.parquet"))
        passage = task_outline(task, e.target).stops
        pos, ang = outline_gap(task, e.target, tr.arm_feature)
        gap["trial_pos_p"].append(pos[passage])
        gap["trial_ang_p"].append(ang[passage])
        person_min.append(float(held_object_path_clearance(task, e.target, tr).min()))
        fixed_min.append(e.min_clearance)
    out = {k: _rms(v) for k, v in gap.items() if v}
    out |= {"person_free": float(np.mean(np.array(person_min) >= 0.0)), "person_min": min(person_min),
            "fixed_free": float(np.mean(np.array(fixed_min) >= 0.0)), "fixed_min": min(fixed_min),
            "n": len(man.demos)}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=2, help="RGB (and mocap) demos per target")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--task", action="append", choices=TASK_NAMES, help="task(s); default all")
    ap.add_argument("--out", type=Path, default=None, help="keep the demos here (default: temporary)")
    ap.add_argument("--skip-rgb", action="store_true", help="only the mocap figures (b) and (c)")
    args = ap.parse_args()
    tasks = args.task or list(TASK_NAMES)

    results, gaps = [], []
    with tempfile.TemporaryDirectory() as tmp:
        root = args.out if args.out is not None else Path(tmp)
        for task in tasks:
            record_demonstrations(task, "mocap", root / f"{task}-mocap", trials_per_target=args.trials,
                                  seed=args.seed)
            gaps.append((task, person_vs_robot(task, root / f"{task}-mocap", args.seed)))
            if args.skip_rgb:
                continue
            written: set[str] = set()

            def progress(done: int, total: int, demo_id: str, status: str, _w: set = written) -> None:
                if status == "written":
                    _w.add(demo_id)

            t0 = time.perf_counter()
            man = record_demonstrations(task, "rgb", root / task, trials_per_target=args.trials,
                                        seed=args.seed, progress=progress)
            wall = time.perf_counter() - t0
            raw = tracking_error_table(root / task)
            low = tracking_error_table(root / task, lowpass_hz=1.0)
            new_frames = sum(d.n_samples for d in man.demos if d.demo_id in written)
            results.append((task, man, wall, new_frames, raw, low))

    print(f"(b) person vs robot: gap between the fixed task mapping of the demonstrated feature and the "
          f"robot's outline vias ({args.trials} mocap demos per target, seed {args.seed})")
    print(f"{'':12} {'averaged feature, all vias':>26} {'averaged, passage vias':>24} "
          f"{'each trial, passage vias':>26}")
    for task, g in gaps:
        avg = (f"{g['avg_pos'] * 100:13.2f} cm {np.rad2deg(g['avg_ang']):7.2f}° "
               f"{g['avg_pos_p'] * 100:11.2f} cm {np.rad2deg(g['avg_ang_p']):7.2f}°" if "avg_pos" in g
               else f"{'(needs 2 demos per target)':>51}")
        print(f"{task:12} {avg} {g['trial_pos_p'] * 100:13.2f} cm {np.rad2deg(g['trial_ang_p']):7.2f}°")
    print("(RMS over vias of the TCP position distance and the tool-orientation angle; averaged: the "
          "mocap feature of each target's demos; each trial: its ground-truth arm)")
    print()
    print("(c) held object collision-free in the nominal scene (ground truth, 100 Hz)")
    print(f"{'task':12} {'demos':>6} {'person path':>12} {'min':>9} {'fixed mapping':>14} {'min':>9}")
    for task, g in gaps:
        print(f"{task:12} {g['n']:6d} {g['person_free']:12.0%} {g['person_min'] * 1000:7.2f}mm "
              f"{g['fixed_free']:14.0%} {g['fixed_min'] * 1000:7.2f}mm")
    print("(person path: the object where the person's own grasp held it; fixed mapping: the robot "
          "replaying the person's exact arm, the manifest's min_clearance)")
    if args.skip_rgb:
        return
    print()
    print(f"(a) RGB tracking error of the default demonstrations ({args.trials} per target, "
          f"seed {args.seed}); wrist position, elbow->wrist direction")
    print(f"{'':16}" + "".join(f"{k + ' (' + u + ')':>12}" for k, u, _ in AXES))
    print(_row("paper", PAPER))
    overall_raw, overall_low, n_all = {k: 0.0 for k in PAPER}, {k: 0.0 for k in PAPER}, 0
    for task, _, _, _, raw, low in results:
        r = raw.filter(pl.col("demo_id") == "overall").row(0, named=True)
        lo = low.filter(pl.col("demo_id") == "overall").row(0, named=True)
        print(_row(f"{task} raw", r))
        print(_row(f"{task} 1 Hz", lo))
        for k in PAPER:
            overall_raw[k] += r[k] * r["n"]
            overall_low[k] += lo[k] * lo["n"]
        n_all += r["n"]
    if len(results) > 1:
        print(_row("all tasks raw", {k: v / n_all for k, v in overall_raw.items()}))
        print(_row("all tasks 1 Hz", {k: v / n_all for k, v in overall_low.items()}))
    print()
    print(f"{'task':12} {'demos':>6} {'frames':>7} {'frames/s':>9} {'gap rate':>9} {'min clearance':>14}")
    for task, man, wall, new_frames, _, _ in results:
        frames = sum(d.n_samples for d in man.demos)
        fps = f"{new_frames / wall:9.1f}" if new_frames else f"{'(reused)':>9}"
        print(f"{task:12} {len(man.demos):6d} {frames:7d} {fps} "
              f"{man.total_gaps / (3 * frames):9.2%} {man.min_clearance * 1000:11.2f} mm")
    print("(frames/s: simulate + render + encode + decode + track + write per demo; gap rate: markers "
          "not found / markers expected; clearance: the manifest's, fixed mapping of the ground-truth arm, "
          "nominal scene, 100 Hz — the person's own path is in (c))")


if __name__ == "__main__":
    main()
