"""A folder of demonstrations laid out as a user's own (``ertchd run --demos DIR``), made by the
built-in synthetic person: the worked example of ``ertchd example-demos`` (and of
``datasets/make_user_demos.py``, a thin wrapper).

It keeps what a user would bring from their own camera and trackers, not ertchd's internal
demo folders:

* the first K demonstrations as RGB videos (``take00.mp4``, …) with the camera's calibration
  ``camera.json`` — tracked by the built-in marker tracker at run time;
* the rest as plain task-frame CSV files (``take03.csv``: ``t, joint, x, y, z, confidence``),
  as another tracker would export them (the motion-capture channel of the same motions);
* ``demos.json`` with each take's target (which object, slot or hook it shows).

The layout is documented in ``datasets/README.md`` ("Your own demonstrations").
"""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

from ertchd.demo._tracks import read_tracks
from ertchd.tasks import get_task

from ._stage import record_demonstrations

__all__ = ["write_user_demos"]


def write_user_demos(out: Path, task: str, n_demos: int, n_videos: int, seed: int = 0,
                     duration: tuple[float, float] | None = None) -> list[Path]:
    """Write ``n_demos`` demonstrations of ``task`` into ``out/task/``, laid out as a user's own
    (see the module docstring): the first ``n_videos`` as videos with ``camera.json``, the rest
    as task-frame CSV files, and ``demos.json`` with each take's target.

    Parameters
    ----------
    out : path
        The demonstrations folder (``ertchd run --demos out``); ``out/task/`` is created.
    task : str
        A built-in task.
    n_demos, n_videos : int
        Demonstrations, and how many of them are videos (rendered: the slow part).
    seed : int
        Everything flows from it.
    duration : (float, float), optional
        Range of a demonstration's duration in s (default: the demonstrator's).

    Returns
    -------
    list of Path
        The files written (videos, CSVs, camera.json, demos.json).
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
