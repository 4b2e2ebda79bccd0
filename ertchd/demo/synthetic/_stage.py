"""The demonstrations stage: the default demonstrations of a task and channel, on disk.

:func:`record_demonstrations` simulates every (target, trial) of a task with the task's
outline (:func:`ertchd.demo.task_outline`), measures it on one channel and writes one folder
per demo plus a manifest::

    <out_dir>/
      manifest.json                 task, channel, seed, settings, demos with sha256 of files
      <task>-t<target>-r<trial>/    e.g. shelf_pick-t3-r07/
        demo.json                   the demo's entry (settings fingerprint, counts, hashes)
        tracks.parquet              channel "mocap" (100 Hz) or "rgb" (tracked from rgb.mp4)
        truth.parquet               ground truth (100 Hz, no gaps)
        camera.json                 calibration of the task's RGB camera (+ marker_radius)
        rgb.mp4                     rgb channel only: the video the tracks come from

Every demo folder can also be read with :func:`ertchd.demo.load_demo`; the whole folder is read
back by :func:`ertchd.demo.load_demonstrations` (the folder format: :mod:`ertchd.demo._demo_folder`).

Channels:

* ``"mocap"`` — :func:`mocap_tracks` at 100 Hz (0.47 mm mean absolute noise).
* ``"rgb"`` — the person rendered at 60 fps by the task's side camera
  (:func:`ertchd.demo.synthetic._tasks.task_camera`) with motion blur and noise, encoded as
  ``rgb.mp4``, decoded again and tracked by the colour-marker tracker (:func:`track_video`): the
  tracks come from the real video file. Markers not found are gaps (NaN, confidence 0), counted in the
  manifest, never filled in. The body (torso, head, legs) follows the demonstrator's moving
  shoulder.

Every demo also records the smallest clearance of the held object carried by the
ground-truth hand (``task_frame(task).tcp_poses(hand_pose_from_elbow_wrist(elbow, wrist))``)
in the task's nominal scene, at every 100 Hz sample: a faithful demonstration has ≥ 0.

Randomness: everything flows from ``seed``. Demo (target, trial) uses
``SeedSequence(seed, spawn_key=(task index, target, trial))``, spawned into the motion, the
mocap noise and the image noise, so a demo does not depend on which other demos are
recorded, and the mocap and rgb recordings of one demo id show the same motion (the paper
filmed and motion-captured the same demonstrations).

Resumable and atomic: each demo is produced in a temporary folder and renamed into place;
a demo whose folder exists, whose ``demo.json`` has the same settings fingerprint and whose
files match their sha256 is skipped. The manifest is rewritten atomically after every demo.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from ertchd._io import atomic_write_json
from ertchd.demo._camera import Camera
from ertchd.demo._demo_folder import (
    FORMAT,
    MANIFEST_NAME,
    DemoEntry,
    DemoManifest,
    existing_entry,
    folder_hashes,
    write_demo_folder,
)
from ertchd.demo._markers import DEFAULT_MARKER_RADIUS
from ertchd.demo._tracker import track_video
from ertchd.demo._tracks import DemoDataError, write_tracks, write_truth
from ertchd.demo._video import write_video
from ertchd.feature import hand_pose_from_elbow_wrist
from ertchd.tasks import TASK_NAMES, build_scene, get_task
from ertchd.tasks._frame import task_frame
from ertchd.world import held_object_clearance

from ._demonstrator import Trial, simulate_trials
from ._mocap import mocap_tracks, truth_table
from ._render import RenderSettings, render_demo_frames
from ._tasks import held_object_path_clearance, task_camera, task_outline

__all__ = [
    "STAGE_CHANNELS",
    "demo_id_for",
    "ground_truth_clearance",
    "record_demonstrations",
]

STAGE_CHANNELS = ("mocap", "rgb")
"""Channels :func:`record_demonstrations` can record."""
VIDEO_NAME = "rgb.mp4"
STAGE_VERSION = 2
"""Bumped when the demonstrations a seed produces change (part of the settings fingerprint)."""
MOCAP_RATE_HZ = 100.0
TRUTH_RATE_HZ = 100.0

ProgressFn = Callable[[int, int, str, str], None]
"""``progress(done, total, demo_id, status)`` with status ``"written"`` or ``"skipped"``."""


# --------------------------------------------------------------------------------------------
# The stage
# --------------------------------------------------------------------------------------------
def demo_id_for(task: str, target: int, trial: int) -> str:
    """Demo id of a default demonstration, e.g. ``shelf_pick-t3-r07``."""
    return f"{task}-t{int(target)}-r{int(trial):02d}"


def ground_truth_clearance(task: str, target: int, trial: Trial) -> np.ndarray:
    """Held-object clearance (m) of a trial's ground-truth hand in the nominal scene.

    The ground-truth elbow and wrist become hand features
    (:func:`ertchd.feature.hand_pose_from_elbow_wrist`), then TCP poses by the task's
    feature → TCP mapping, at which :func:`ertchd.world.held_object_clearance` places the
    held object alone.

    Returns
    -------
    numpy.ndarray, shape (T,)
        Signed clearance at each of the trial's samples (negative: penetration; capped at 0.1).
    """
    poses = task_frame(task).tcp_poses(hand_pose_from_elbow_wrist(trial.elbow, trial.wrist))
    return held_object_clearance(build_scene(task, target), poses)


def _check_args(task: str, channel: str, trials_per_target: int, seed: int,
                targets: Sequence[int] | None) -> tuple[int, ...]:
    n = get_task(task).n_targets  # SceneSpecError (a ValueError) for an unknown task
    if channel not in STAGE_CHANNELS:
        raise ValueError(f"unknown channel {channel!r}; choose one of {', '.join(STAGE_CHANNELS)}")
    if isinstance(trials_per_target, bool) or not isinstance(trials_per_target, int | np.integer) \
            or trials_per_target < 1:
        raise ValueError(f"trials_per_target must be an integer >= 1, got {trials_per_target!r}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    tg = tuple(range(n)) if targets is None else tuple(int(t) for t in targets)
    if not tg:
        raise ValueError("targets must not be empty")
    bad = [t for t in tg if not 0 <= t < n]
    if bad:
        raise ValueError(f"task {task!r} has targets 0..{n - 1}, got {bad}")
    if len(set(tg)) != len(tg):
        raise ValueError(f"duplicate targets in {list(tg)}")
    return tg


def _settings(task: str, channel: str, seed: int, duration_range: tuple[float, float],
              camera: Camera | None, render: RenderSettings | None) -> dict[str, Any]:
    s: dict[str, Any] = {
        "format": FORMAT,
        "stage_version": STAGE_VERSION,
        "task": task,
        "channel": channel,
        "seed": int(seed),
        "truth_rate_hz": TRUTH_RATE_HZ,
        "duration_range": [float(duration_range[0]), float(duration_range[1])],
    }
    s["camera"] = camera.to_dict()
    if channel == "mocap":
        s["mocap_rate_hz"] = MOCAP_RATE_HZ
    else:
        s["render_settings"] = asdict(render)
    return json.loads(json.dumps(s))  # normalise (tuples -> lists) for comparisons


def _demo_seeds(seed: int, task: str, target: int, trial: int) -> list[np.random.SeedSequence]:
    ss = np.random.SeedSequence(int(seed), spawn_key=(TASK_NAMES.index(task), int(target), int(trial)))
    return ss.spawn(3)  # motion, mocap noise, image noise


def _produce(folder: Path, task: str, channel: str, target: int, trial_no: int, seed: int,
             duration_range: tuple[float, float], camera: Camera | None,
             render: RenderSettings | None) -> tuple[float, int, dict[str, int], float]:
    """Write one demo's files into ``folder``; duration, samples, gaps, min clearance."""
    demo_id = demo_id_for(task, target, trial_no)
    motion_ss, mocap_ss, image_ss = _demo_seeds(seed, task, target, trial_no)
    trial = simulate_trials(task_outline(task, target), 1, motion_ss, TRUTH_RATE_HZ,
                            duration_range=duration_range)[0]
    radius = DEFAULT_MARKER_RADIUS if render is None else render.marker_radius
    atomic_write_json(folder / "camera.json", camera.to_dict() | {"marker_radius": radius}, indent=2)
    if channel == "mocap":
        tracks = mocap_tracks(trial, demo_id, task, target, np.random.default_rng(mocap_ss),
                              rate_hz=MOCAP_RATE_HZ)
        gaps = {j: 0 for j in sorted(tracks["joint"].unique().to_list())}
    else:
        frames = render_demo_frames(trial, camera, render, np.random.default_rng(image_ss))
        write_video(frames, folder / VIDEO_NAME, camera.fps)
        res = track_video(folder / VIDEO_NAME, camera, marker_radius=render.marker_radius,
                          demo_id=demo_id, task=task, target=target)
        tracks, gaps = res.tracks, dict(res.gaps)
    write_tracks(tracks, folder / "tracks.parquet")
    write_truth(truth_table(trial, demo_id, task, target), folder / "truth.parquet")
    n_samples = int(tracks["t"].n_unique())
    # The person's own held-object path: since a demonstrator has a grasp and wrist of their
    # own, the fixed feature → TCP mapping of their arm is not where their object went.
    clearance = float(held_object_path_clearance(task, target, trial).min())
    return trial.duration, n_samples, gaps, clearance


def record_demonstrations(
    task: str,
    channel: str,
    out_dir: str | os.PathLike,
    *,
    trials_per_target: int | None = None,
    seed: int = 0,
    targets: Sequence[int] | None = None,
    render_settings: RenderSettings | None = None,
    progress: ProgressFn | None = None,
    camera: Camera | None = None,
    duration_range: tuple[float, float] | None = None,
) -> DemoManifest:
    """Record the default demonstrations of a task on one channel (see the module docstring).

    Parameters
    ----------
    task : str
        One of :data:`ertchd.tasks.TASK_NAMES`.
    channel : str
        ``"mocap"`` or ``"rgb"``.
    out_dir : path-like
        Output folder (created); one folder per demo and ``manifest.json``.
    trials_per_target : int
        Demos per target; default the task's ``TaskDef.demo_trials`` (the paper's 10).
    seed : int
        The one seed of all randomness (motion, mocap noise, image noise).
    targets : Sequence[int], optional
        Targets to record; default all of the task's.
    render_settings : RenderSettings, optional
        Image formation (rgb); default :class:`RenderSettings`.
    progress : callable, optional
        ``progress(done, total, demo_id, status)`` after each demo (status ``"written"`` or
        ``"skipped"``).
    camera : Camera, optional
        The RGB camera; default :func:`ertchd.demo.synthetic._tasks.task_camera` (640×480,
        60 fps). Mocap demos store its calibration too (the paper filmed and motion-captured at once).
    duration_range : tuple[float, float], optional
        Demo durations (s); default the task's ``TaskDef.demo_durations``.

    Returns
    -------
    DemoManifest
        Also written to ``out_dir/manifest.json``.

    Raises
    ------
    ValueError
        Unknown task (:class:`ertchd.world.SceneSpecError`), channel or target, bad counts,
        or ``out_dir`` already holding demonstrations of another task or channel.
    """
    tdef = get_task(task)
    if trials_per_target is None:
        trials_per_target = tdef.demo_trials
    tg = _check_args(task, channel, trials_per_target, seed, targets)
    if duration_range is None:
        duration_range = tdef.demo_durations
    camera = task_camera(task) if camera is None else camera
    if channel == "rgb":
        render_settings = RenderSettings() if render_settings is None else render_settings
    else:
        render_settings = None
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"output path {out} exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    try:
        old = DemoManifest.load(out)
    except (FileNotFoundError, DemoDataError):
        old = None
    if old is not None and (old.task, old.channel) != (task, channel):
        raise ValueError(
            f"{out} already holds {old.task}/{old.channel} demonstrations; choose another folder for "
            f"{task}/{channel}"
        )
    settings = _settings(task, channel, int(seed), duration_range, camera, render_settings)
    jobs = [(t, r) for t in tg for r in range(int(trials_per_target))]
    entries: list[DemoEntry] = []
    written = skipped = 0

    def manifest(complete: bool) -> DemoManifest:
        return DemoManifest(out, task, channel, int(seed), int(trials_per_target), tg, settings,
                            tuple(entries), complete, written, skipped)

    for i, (target, trial_no) in enumerate(jobs):
        demo_id = demo_id_for(task, target, trial_no)
        folder = out / demo_id
        entry = existing_entry(folder, settings)
        if entry is not None and (entry.target, entry.trial) == (target, trial_no):
            skipped += 1
            status = "skipped"
        else:
            def produce(tmp: Path, target: int = target, trial_no: int = trial_no,
                        demo_id: str = demo_id) -> DemoEntry:
                duration, n, gaps, clearance = _produce(tmp, task, channel, target, trial_no, int(seed),
                                                        duration_range, camera, render_settings)
                return DemoEntry(demo_id, target, trial_no, demo_id, duration, n, gaps, clearance,
                                 folder_hashes(tmp))

            entry = write_demo_folder(out, demo_id, settings, produce)
            written += 1
            status = "written"
        entries.append(entry)
        atomic_write_json(out / MANIFEST_NAME, manifest(False).to_dict(), indent=2)
        if progress is not None:
            progress(i + 1, len(jobs), demo_id, status)
    result = manifest(True)
    atomic_write_json(out / MANIFEST_NAME, result.to_dict(), indent=2)
    return result

