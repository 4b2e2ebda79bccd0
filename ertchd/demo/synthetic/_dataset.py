"""Synthetic demo folders: video + calibration + tracks + ground truth (see datasets/README.md).

Layout of one demo::

    <root>/<task>/<demo_id>/
        rgb.mp4          RGB frames (60 fps, mp4v)
        camera.json      Camera.to_dict() plus "marker_radius" (m)
        tracks.parquet   tracks table: channel "rgb" (tracked from rgb.mp4) and "mocap"
        truth.parquet    ground truth (100 Hz, no gaps)
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import polars as pl

from ertchd.demo._camera import Camera
from ertchd.demo._tracker import TrackResult, track_video
from ertchd.demo._tracks import GapReport, read_tracks, read_truth, write_tracks, write_truth
from ertchd.demo._video import write_video

from ._demonstrator import Trial
from ._mocap import mocap_tracks, truth_table
from ._render import RenderSettings, render_frames

__all__ = ["DemoRecord", "load_demo", "write_demo"]

VIDEO_NAME = "rgb.mp4"


@dataclass(frozen=True)
class DemoRecord:
    """A demo folder loaded back.

    Attributes
    ----------
    path : pathlib.Path
    camera : Camera or None
        None for tracks imported without a camera (no ``camera.json``).
    marker_radius : float
    tracks : polars.DataFrame
    gaps : GapReport
    truth : polars.DataFrame or None
    video : pathlib.Path
    """

    path: Path
    camera: Camera | None
    marker_radius: float
    tracks: pl.DataFrame
    gaps: GapReport
    truth: pl.DataFrame | None
    video: Path


def write_demo(
    root: str | os.PathLike,
    trial: Trial,
    camera: Camera,
    *,
    demo_id: str,
    task: str,
    target: int,
    settings: RenderSettings | None = None,
    seed: int = 0,
) -> tuple[Path, TrackResult]:
    """Render, record and track one simulated demo into ``root/task/demo_id/``.

    Parameters
    ----------
    root : path-like
    trial : Trial
    camera : Camera
    demo_id, task, target
        Identity of the demo.
    settings : RenderSettings, optional
    seed : int
        Seed of the image noise and the mocap noise.

    Returns
    -------
    folder : pathlib.Path
    result : TrackResult
        The RGB tracker output (also written to ``tracks.parquet``).
    """
    settings = RenderSettings() if settings is None else settings
    folder = Path(root) / task / demo_id
    folder.mkdir(parents=True, exist_ok=True)
    meta = camera.to_dict() | {"marker_radius": settings.marker_radius}
    (folder / "camera.json").write_text(json.dumps(meta, indent=2))
    ss = np.random.SeedSequence(seed)
    img_seed, mocap_seed = ss.spawn(2)
    write_video(
        render_frames(trial, camera, settings, np.random.default_rng(img_seed)),
        folder / VIDEO_NAME,
        camera.fps,
    )
    res = track_video(
        folder / VIDEO_NAME,
        camera,
        marker_radius=settings.marker_radius,
        demo_id=demo_id,
        task=task,
        target=target,
    )
    mocap = mocap_tracks(trial, demo_id, task, target, np.random.default_rng(mocap_seed))
    write_tracks(pl.concat([res.tracks, mocap]), folder / "tracks.parquet")
    write_truth(truth_table(trial, demo_id, task, target), folder / "truth.parquet")
    return folder, res


def load_demo(folder: str | os.PathLike) -> DemoRecord:
    """Load a demo folder written by :func:`write_demo` (truth and camera are optional)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"demo folder not found: {folder}")
    meta_path = folder / "camera.json"
    camera, radius = None, float("nan")  # imported tracks come without a camera
    if meta_path.is_file():
        camera = Camera.load(meta_path)
        radius = float(json.loads(meta_path.read_text()).get("marker_radius", np.nan))
    tracks, gaps = read_tracks(folder / "tracks.parquet")
    truth_path = folder / "truth.parquet"
    truth = read_truth(truth_path) if truth_path.is_file() else None
    return DemoRecord(folder, camera, radius, tracks, gaps, truth, folder / VIDEO_NAME)
