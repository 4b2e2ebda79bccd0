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

Every demo folder can also be read with :func:`ertchd.demo.load_demo`.

Channels:

* ``"mocap"`` — :func:`mocap_tracks` at 100 Hz (0.47 mm mean absolute noise).
* ``"rgb"`` — the person rendered at 60 fps by the task's side camera
  (:func:`ertchd.demo._tasks.task_camera`) with motion blur and noise, encoded as ``rgb.mp4``, decoded
  again and tracked by the colour-marker tracker (:func:`track_video`): the tracks come from
  the real video file. Markers not found are gaps (NaN, confidence 0), counted in the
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
import shutil
import uuid
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import polars as pl

from ertchd._io import atomic_write_json, file_digest, replace_folder
from ertchd.feature import hand_pose_from_elbow_wrist
from ertchd.tasks import TASK_NAMES, build_scene, get_task
from ertchd.tasks._frame import task_frame
from ertchd.world import held_object_clearance

from ._camera import Camera
from ._demonstrator import ArmMotion, Trial, simulate_trials
from ._markers import DEFAULT_MARKER_RADIUS
from ._mocap import mocap_tracks, truth_table
from ._render import (
    RenderSettings,
    _draw_all,
    _render_frames_with,
    _Scene,
    _static_body,
    make_background,
    render_frames,
)
from ._tasks import held_object_path_clearance, task_camera, task_outline
from ._tracker import track_video, tracking_error
from ._tracks import (
    DemoArrays,
    DemoDataError,
    demo_arrays,
    read_tracks,
    read_truth,
    write_tracks,
    write_truth,
)
from ._video import write_video

__all__ = [
    "STAGE_CHANNELS",
    "DemoEntry",
    "DemoManifest",
    "Demonstrations",
    "demo_id_for",
    "ground_truth_clearance",
    "load_demonstrations",
    "record_demonstrations",
    "render_demo_frames",
    "tracking_error_table",
]

STAGE_CHANNELS = ("mocap", "rgb")
"""Channels :func:`record_demonstrations` can record."""
MANIFEST_NAME = "manifest.json"
DEMO_META_NAME = "demo.json"
VIDEO_NAME = "rgb.mp4"
FORMAT = "ertchd-demos/1"
STAGE_VERSION = 2
"""Bumped when the demonstrations a seed produces change (part of the settings fingerprint)."""
MOCAP_RATE_HZ = 100.0
TRUTH_RATE_HZ = 100.0

ProgressFn = Callable[[int, int, str, str], None]
"""``progress(done, total, demo_id, status)`` with status ``"written"`` or ``"skipped"``."""


# --------------------------------------------------------------------------------------------
# Manifest
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DemoEntry:
    """One demo of a manifest.

    Attributes
    ----------
    demo_id : str
    target, trial : int
    folder : str
        Folder name relative to the output folder.
    duration : float
        Demo duration (s).
    n_samples : int
        Tracks time stamps (mocap samples or video frames).
    gaps : dict[str, int]
        Gap count per tracked joint (rgb: markers not found; mocap: 0).
    min_clearance : float
        Smallest held-object clearance (m) of the ground-truth hand in the nominal scene.
    files : dict[str, str]
        File name -> sha256 (hex) of every file of the demo except ``demo.json``.
    """

    demo_id: str
    target: int
    trial: int
    folder: str
    duration: float
    n_samples: int
    gaps: dict[str, int]
    min_clearance: float
    files: dict[str, str]

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> DemoEntry:
        """Inverse of :func:`dataclasses.asdict`."""
        return cls(
            str(d["demo_id"]), int(d["target"]), int(d["trial"]), str(d["folder"]), float(d["duration"]),
            int(d["n_samples"]), {str(k): int(v) for k, v in d["gaps"].items()}, float(d["min_clearance"]),
            {str(k): str(v) for k, v in d["files"].items()},
        )


@dataclass(frozen=True)
class DemoManifest:
    """The manifest of a demonstrations folder (``manifest.json``).

    Attributes
    ----------
    path : pathlib.Path
        The output folder.
    task, channel : str
    seed : int
        The one seed all randomness flows from.
    trials_per_target : int
    targets : tuple[int, ...]
    settings : dict
        Settings fingerprint (rates, durations, camera and render settings for rgb).
    demos : tuple[DemoEntry, ...]
        In (target, trial) order.
    complete : bool
        False while a run is in progress (or was interrupted).
    n_written, n_skipped : int
        Demos produced / found complete by the call that wrote the manifest.
    """

    path: Path
    task: str
    channel: str
    seed: int
    trials_per_target: int
    targets: tuple[int, ...]
    settings: dict[str, Any]
    demos: tuple[DemoEntry, ...] = ()
    complete: bool = True
    n_written: int = 0
    n_skipped: int = 0

    @property
    def min_clearance(self) -> float:
        """Smallest ground-truth clearance over all demos (m); inf without demos."""
        return min((d.min_clearance for d in self.demos), default=float("inf"))

    @property
    def total_gaps(self) -> int:
        """Gap rows over all demos and joints."""
        return sum(sum(d.gaps.values()) for d in self.demos)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable form (without ``path``)."""
        return {
            "format": FORMAT,
            "task": self.task,
            "channel": self.channel,
            "seed": self.seed,
            "trials_per_target": self.trials_per_target,
            "targets": list(self.targets),
            "settings": self.settings,
            "complete": self.complete,
            "n_written": self.n_written,
            "n_skipped": self.n_skipped,
            "n_demos": len(self.demos),
            "min_clearance": self.min_clearance if self.demos else None,
            "demos": [asdict(d) for d in self.demos],
        }

    @classmethod
    def load(cls, out_dir: str | os.PathLike) -> DemoManifest:
        """Read ``out_dir/manifest.json``.

        Raises
        ------
        FileNotFoundError
            No manifest.
        DemoDataError
            Corrupt or foreign manifest.
        """
        out_dir = Path(out_dir)
        path = out_dir / MANIFEST_NAME
        if not path.is_file():
            raise FileNotFoundError(f"no demonstrations manifest in {out_dir} ({MANIFEST_NAME} missing)")
        try:
            d = json.loads(path.read_text())
            if d.get("format") != FORMAT:
                raise DemoDataError(f"{path}: not an {FORMAT} manifest (format {d.get('format')!r})")
            return cls(
                out_dir, str(d["task"]), str(d["channel"]), int(d["seed"]), int(d["trials_per_target"]),
                tuple(int(t) for t in d["targets"]), dict(d["settings"]),
                tuple(DemoEntry.from_dict(e) for e in d["demos"]), bool(d["complete"]),
                int(d.get("n_written", 0)), int(d.get("n_skipped", 0)),
            )
        except DemoDataError:
            raise
        except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError, ValueError,
                AttributeError) as exc:
            raise DemoDataError(f"{path}: corrupt manifest ({type(exc).__name__}: {exc})") from exc


# --------------------------------------------------------------------------------------------
# Files: hashing and atomic writes
# --------------------------------------------------------------------------------------------
def _folder_hashes(folder: Path) -> dict[str, str]:
    return {p.name: file_digest(p) for p in sorted(folder.iterdir())
            if p.is_file() and p.name != DEMO_META_NAME}


def _existing_entry(folder: Path, settings: dict[str, Any]) -> DemoEntry | None:
    """The entry of a complete, unchanged demo folder made with ``settings``, else None."""
    meta = folder / DEMO_META_NAME
    if not meta.is_file():
        return None
    try:
        d = json.loads(meta.read_text())
        if d.get("settings") != json.loads(json.dumps(settings)):  # tuples are lists in JSON
            return None
        entry = DemoEntry.from_dict(d["entry"])
    except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError, ValueError, AttributeError):
        return None
    try:
        if _folder_hashes(folder) != entry.files:
            return None
    except OSError:
        return None
    return entry


def _write_demo_folder(out: Path, demo_id: str, settings: dict[str, Any],
                       produce: Callable[[Path], DemoEntry]) -> DemoEntry:
    """Produce one demo in a temporary folder (``produce(tmp)`` writes its files and returns its
    entry), add ``demo.json`` and rename it into ``out/demo_id``; nothing half-written stays."""
    tmp = out / f".{demo_id}.{uuid.uuid4().hex}.tmp"
    tmp.mkdir()
    try:
        entry = produce(tmp)
        atomic_write_json(tmp / DEMO_META_NAME, {"settings": settings, "entry": asdict(entry)}, indent=2)
        replace_folder(tmp, out / demo_id)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return entry


# --------------------------------------------------------------------------------------------
# Rendering with a body that follows the shoulder
# --------------------------------------------------------------------------------------------
class _FollowingBody(_Scene):
    """Background + body (without the right arm), redrawn when the shoulder has moved; the
    arm is drawn by :class:`ertchd.demo._render._Scene`'s sub-frame renderer."""

    def __init__(self, camera: Camera, settings: RenderSettings, tol: float = 0.002) -> None:
        self.camera = camera
        self.settings = settings
        self.tol = tol
        self.background = make_background(camera.width, camera.height, settings.background_seed)
        self._key: np.ndarray | None = None
        self.img = self.background
        self.zbuf = np.full((camera.height, camera.width), np.inf, np.float32)

    def _layer(self, shoulder: np.ndarray) -> None:
        if self._key is not None and np.linalg.norm(shoulder - self._key) <= self.tol:
            return
        self.img = self.background.copy()
        self.zbuf = np.full((self.camera.height, self.camera.width), np.inf, np.float32)
        _draw_all(_static_body(shoulder), self.camera, self.img, self.zbuf)
        self._key = shoulder.copy()

    def render(self, sub_joints: list[dict[str, np.ndarray]]) -> np.ndarray:
        """Mean of the sub-frame renders of the arm over the body at the mean shoulder."""
        self._layer(np.mean([j["shoulder"] for j in sub_joints], axis=0))
        return super().render(sub_joints)


def render_demo_frames(
    motion: ArmMotion | Trial,
    camera: Camera,
    settings: RenderSettings | None = None,
    seed: int | np.random.Generator = 0,
    *,
    times: np.ndarray | None = None,
) -> Iterator[np.ndarray]:
    """Render a demo's video frames; the body follows a moving shoulder.

    Same image formation as :func:`ertchd.demo.render_frames` (which it calls for a fixed
    shoulder); with per-via shoulders the torso, head and legs are drawn at the shoulder of
    each frame (translated, facing +x), redrawn whenever it has moved more than 2 mm.

    Parameters
    ----------
    motion : ArmMotion or Trial
    camera : Camera
    settings : RenderSettings, optional
    seed : int or numpy.random.Generator
    times : numpy.ndarray, shape (N,), optional
        Frame times; default 0 … duration at ``camera.fps``.

    Yields
    ------
    numpy.ndarray, shape (H, W, 3), uint8 BGR
    """
    motion = motion.motion if isinstance(motion, Trial) else motion
    if motion.knot_shoulder is None:
        yield from render_frames(motion, camera, settings, seed, times=times)
        return
    settings = RenderSettings() if settings is None else settings
    yield from _render_frames_with(_FollowingBody(camera, settings), motion, camera, settings, seed, times)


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
        The RGB camera; default :func:`ertchd.demo._tasks.task_camera` (640×480, 60 fps). Mocap demos
        store its calibration too (the paper filmed and motion-captured at once).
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
        entry = _existing_entry(folder, settings)
        if entry is not None and (entry.target, entry.trial) == (target, trial_no):
            skipped += 1
            status = "skipped"
        else:
            def produce(tmp: Path, target: int = target, trial_no: int = trial_no,
                        demo_id: str = demo_id) -> DemoEntry:
                duration, n, gaps, clearance = _produce(tmp, task, channel, target, trial_no, int(seed),
                                                        duration_range, camera, render_settings)
                return DemoEntry(demo_id, target, trial_no, demo_id, duration, n, gaps, clearance,
                                 _folder_hashes(tmp))

            entry = _write_demo_folder(out, demo_id, settings, produce)
            written += 1
            status = "written"
        entries.append(entry)
        atomic_write_json(out / MANIFEST_NAME, manifest(False).to_dict(), indent=2)
        if progress is not None:
            progress(i + 1, len(jobs), demo_id, status)
    result = manifest(True)
    atomic_write_json(out / MANIFEST_NAME, result.to_dict(), indent=2)
    return result


# --------------------------------------------------------------------------------------------
# Reading back
# --------------------------------------------------------------------------------------------
class Demonstrations(list):
    """Demonstrations loaded by :func:`load_demonstrations`: a list of per-demo arrays.

    The list holds one :class:`DemoArrays` per demo in manifest order — ``t`` (T,),
    ``elbow`` / ``wrist`` (T, 3) with NaN rows at gaps, plus the other joints and the
    confidences — so it can be passed to :func:`ertchd.feature.average_feature` as it is.

    Attributes
    ----------
    tracks : polars.DataFrame
        All demos' tracks in one table.
    manifest : DemoManifest
    """

    def __init__(self, arrays: Sequence[DemoArrays], tracks: pl.DataFrame, manifest: DemoManifest) -> None:
        super().__init__(arrays)
        self.tracks = tracks
        self.manifest = manifest

    @property
    def arrays(self) -> list[DemoArrays]:
        """The per-demo arrays as a plain list."""
        return list(self)


def _checked_folder(out: Path, entry: DemoEntry, verify: bool) -> Path:
    folder = out / entry.folder
    if not folder.is_dir():
        raise DemoDataError(f"{out}: demo folder {entry.folder!r} listed in the manifest is missing")
    if verify:
        for name, digest in entry.files.items():
            path = folder / name
            if not path.is_file():
                raise DemoDataError(f"{path}: listed in the manifest but missing")
            if file_digest(path) != digest:
                raise DemoDataError(f"{path}: content differs from the manifest (sha256 mismatch)")
    return folder


def load_demonstrations(out_dir: str | os.PathLike, *, verify: bool = True) -> Demonstrations:
    """Load the demonstrations of a folder written by :func:`record_demonstrations`.

    Parameters
    ----------
    out_dir : path-like
    verify : bool
        Check every file against its sha256 in the manifest.

    Returns
    -------
    Demonstrations
        A list of :class:`DemoArrays` (``t`` (T,), ``elbow`` (T, 3), ``wrist`` (T, 3), …)
        with the combined tracks table as ``.tracks``.

    Raises
    ------
    FileNotFoundError
        No manifest.
    DemoDataError
        Corrupt manifest, missing or altered files, invalid tracks.
    """
    out = Path(out_dir)
    man = DemoManifest.load(out)
    arrays, tables = [], []
    for entry in man.demos:
        folder = _checked_folder(out, entry, verify)
        tracks, _ = read_tracks(folder / "tracks.parquet")
        tables.append(tracks)
        # A user's folder (channel "user") mixes tracked videos ("rgb") and imports ("import").
        arrays.append(demo_arrays(tracks, entry.demo_id, None if man.channel == "user" else man.channel))
    combined = pl.concat(tables) if tables else pl.DataFrame()
    return Demonstrations(arrays, combined, man)


_ERROR_SCHEMA = {
    "demo_id": pl.String, "target": pl.Int64, "x": pl.Float64, "y": pl.Float64, "z": pl.Float64,
    "pitch": pl.Float64, "yaw": pl.Float64, "n": pl.Int64, "gaps": pl.Int64,
}


def tracking_error_table(
    out_dir: str | os.PathLike,
    *,
    joint: str = "wrist",
    lowpass_hz: float | None = None,
    verify: bool = True,
) -> pl.DataFrame:
    """Per-axis mean absolute tracking error of each demo and overall (:func:`tracking_error`).

    Parameters
    ----------
    out_dir : path-like
        A folder written by :func:`record_demonstrations`.
    joint : str
        Joint of the position errors (the paper: the wrist).
    lowpass_hz : float, optional
        Low-pass both series first (e.g. 1.0, the paper's feature filter).
    verify : bool
        Check files against the manifest's sha256.

    Returns
    -------
    polars.DataFrame
        Columns ``demo_id``, ``target``, ``x``, ``y``, ``z`` (m), ``pitch``, ``yaw`` (rad),
        ``n`` (valid samples), ``gaps`` (samples skipped); one row per demo, then a row
        ``demo_id = "overall"`` (target null) averaging over all valid samples.
    """
    out = Path(out_dir)
    man = DemoManifest.load(out)
    rows, tracks_all, truth_all = [], [], []
    for entry in man.demos:
        folder = _checked_folder(out, entry, verify)
        tracks, _ = read_tracks(folder / "tracks.parquet")
        truth = read_truth(folder / "truth.parquet")
        try:
            e = tracking_error(tracks, truth, joint=joint, lowpass_hz=lowpass_hz, channel=man.channel)
        except ValueError:  # no sample where elbow and wrist were both found
            e = {k: float("nan") for k in ("x", "y", "z", "pitch", "yaw")}
            e |= {"n": 0, "gaps": tracks["t"].n_unique()}
        rows.append({"demo_id": entry.demo_id, "target": entry.target} | e)
        tracks_all.append(tracks)
        truth_all.append(truth)
    if not rows:
        return pl.DataFrame(schema=_ERROR_SCHEMA)
    overall = tracking_error(pl.concat(tracks_all), pl.concat(truth_all), joint=joint,
                             lowpass_hz=lowpass_hz, channel=man.channel)
    rows.append({"demo_id": "overall", "target": None} | overall)
    return pl.DataFrame(rows, schema=_ERROR_SCHEMA)

