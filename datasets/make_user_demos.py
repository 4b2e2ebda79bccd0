"""Write a folder of demonstrations laid out as a user's own (``ertchd run --demos DIR``).

A thin wrapper of :func:`ertchd.demo.write_user_demos`, also the command
``ertchd example-demos``; the built-in synthetic person performs each task:

* ``--videos K``: the first K demonstrations as RGB videos (``take00.mp4``, …) with the
  camera's calibration ``camera.json`` — tracked by the built-in marker tracker at run time;
* the rest as plain task-frame CSV files (``take03.csv``: ``t, joint, x, y, z, confidence``),
  as another tracker would export them (the motion-capture channel of the same motions);
* ``demos.json`` with each take's target (which object, slot or hook it shows).

Usage::

    python datasets/make_user_demos.py runs/my-demos --task box_place --demos 5 --videos 2
    ertchd example-demos --out runs/my-demos --task box_place --demos 5 --videos 2   # the same
    ertchd run --demos runs/my-demos --task box_place --until experiences

Everything flows from ``--seed``.  The layout is documented in ``datasets/README.md``
("Your own demonstrations").
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ertchd.demo import write_user_demos
from ertchd.tasks import TASK_NAMES

__all__ = ["main", "write_user_demos"]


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
