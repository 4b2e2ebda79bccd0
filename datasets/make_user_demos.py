"""Write a folder of demonstrations laid out as a user's own (``ertchd run --demos DIR``).

The built-in synthetic person performs each task; the script keeps what a user would bring
from their own camera and trackers, not ertchd's internal demo folders:

* ``--videos K``: the first K demonstrations as RGB videos (``take00.mp4``, …) with the
  camera's calibration ``camera.json`` — tracked by the built-in marker tracker at run time;
* the rest as plain task-frame CSV files (``take03.csv``: ``t, joint, x, y, z, confidence``),
  as another tracker would export them (the motion-capture channel of the same motions);
* ``demos.json`` with each take's target (which object, slot or hook it shows).

Usage::

    python datasets/make_user_demos.py runs/my-demos --task box_place --demos 5 --videos 2
    ertchd run --demos runs/my-demos --task box_place --until experiences

Everything flows from ``--seed``.  The layout is documented in ``datasets/README.md``
("Your own demonstrations").
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

from ertchd.demo import read_tracks, record_demonstrations
from ertchd.tasks import TASK_NAMES, get_task


def write_user_demos(out: Path, task: str, n_demos: int, n_videos: int, seed: int = 0,
                     duration: tuple[float, float] | None = None) -> list[Path]:
    """Write ``n_demos`` demonstrations of ``task`` into ``out/task/`` (see the module docstring).

    Returns the files written (videos, CSVs, camera.json).
    """
    tdef = get_task(task)
    folder = out / task
    folder.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    # Demo i is trial i // n_targets of target i % n_targets; videos are rendered (slow) only
    # for the first n_videos, the CSVs come from the motion-capture channel of the same motions.
    jobs = [(i % tdef.n_targets, i // tdef.n_targets) for i in range(n_demos)]
    trials = jobs[-1][1] + 1
    kw: dict = {"seed": seed, "trials_per_target": trials}
    if duration is not None:
        kw["duration_range"] = duration
    targets: dict[str, int] = {}
    with tempfile.TemporaryDirectory() as tmp:
        mocap = record_demonstrations(task, "mocap", Path(tmp) / "mocap", **kw)
        video_targets = sorted({t for t, _ in jobs[:n_videos]})
        rgb = (record_demonstrations(task, "rgb", Path(tmp) / "rgb", targets=video_targets,
                                     **kw | {"trials_per_target": max((r for _, r in jobs[:n_videos]),
                                                                       default=0) + 1})
               if n_videos else None)
        for i, (target, trial) in enumerate(jobs):
            name = f"take{i:02d}"
            targets[name] = target
            if i < n_videos:
                src = Path(tmp) / "rgb" / next(e.folder for e in rgb.demos
                                               if (e.target, e.trial) == (target, trial))
                shutil.copyfile(src / "rgb.mp4", folder / f"{name}.mp4")
                written.append(folder / f"{name}.mp4")
                if not (folder / "camera.json").exists():
                    shutil.copyfile(src / "camera.json", folder / "camera.json")
                    written.append(folder / "camera.json")
            else:
                src = Path(tmp) / "mocap" / next(e.folder for e in mocap.demos
                                                 if (e.target, e.trial) == (target, trial))
                tracks, _ = read_tracks(src / "tracks.parquet")
                tracks.select("t", "joint", "x", "y", "z", "confidence").write_csv(folder / f"{name}.csv")
                written.append(folder / f"{name}.csv")
    (folder / "demos.json").write_text(json.dumps({"targets": targets}, indent=1) + "\n")
    written.append(folder / "demos.json")
    return written


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path, help="folder to write (one sub-folder per task)")
    ap.add_argument("--task", action="append", choices=TASK_NAMES,
                    help="task(s) to demonstrate (default: all three)")
    ap.add_argument("--demos", type=int, default=5, help="demonstrations per task (default 5)")
    ap.add_argument("--videos", type=int, default=2, help="how many of them as videos (default 2)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if args.demos < 1 or not 0 <= args.videos <= args.demos:
        ap.error("--demos must be positive and --videos between 0 and --demos")
    for task in args.task or TASK_NAMES:
        files = write_user_demos(args.out, task, args.demos, args.videos, args.seed)
        print(f"{task}: {len(files)} files in {args.out / task}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
