"""Commands of the demonstrations: record the default ones, track a video, import skeleton
files, and build the experience databases from demonstrations."""

from __future__ import annotations

# The library rooms a command uses are imported inside its function, on purpose (see
# ertchd/cli/__init__.py): `ertchd --help` and a refused argument answer in under a second.
import os
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from ertchd.cli._common import (
    DemoChannel,
    TrackBackend,
    _check_exists,
    _check_out_file,
    _check_task,
    _open_out,
    _run_dir,
)
from ertchd.cli._errors import CliError

EXPERIENCE_OUTPUTS = ("feature.npz", "dmp.npz", "database.parquet", "gmr.npz", "generation.json",
                      "recordings/")
"""What `ertchd experiences` writes into its --out (a folder output ends in "/")."""


class ImportFormat(StrEnum):
    """Skeleton files :command:`ertchd import` reads."""

    mediapipe_csv = "mediapipe-csv"
    mediapipe_json = "mediapipe-json"
    openpose = "openpose"
    csv = "csv"



def _summary_of_gaps(tracks) -> str:
    import polars as pl

    gaps = (tracks.group_by("joint").agg(pl.col("x").is_nan().sum().alias("gaps"), pl.len().alias("n"))
            .sort("joint"))
    return ", ".join(f"{j} {g}/{n}" for j, g, n in gaps.iter_rows())



def demos(
    task: Annotated[str, typer.Option(help="Task: shelf_pick, box_place or hook_hang.")],
    channel: Annotated[DemoChannel, typer.Option(help="mocap (100 Hz) or rgb (60 fps video + marker "
                                                      "tracker).")],
    out: Annotated[Path | None, typer.Option(help="Output folder; rerunning into it skips finished demos "
                                                  "(default: runs/demos-<task>-<channel>-<time>).")] = None,
    trials_per_target: Annotated[int, typer.Option(min=1, help="Demonstrations per target (paper: 10).")]
    = 10,
    seed: Annotated[int, typer.Option(min=0, help="The one seed every random choice flows from.")] = 0,
    target: Annotated[list[int] | None, typer.Option(help="Target(s) to record; default all.")] = None,
    quiet: Annotated[bool, typer.Option(help="No per-demo progress lines.")] = False,
    force: Annotated[bool, typer.Option("--force", help="Write into an --out that holds other files "
                                                        "(the demo folders written are replaced).")]
    = False,
) -> None:
    """Generate the default demonstrations of a task on one channel (one folder per demo)."""
    from ertchd._outdir import OutFolderError
    from ertchd.demo import DemoDataError, record_demonstrations, tracking_error_table
    from ertchd.demo.synthetic._stage import demo_id_for
    from ertchd.tasks import get_task

    _check_task(task)
    out = _run_dir(out, f"demos-{task}-{channel.value}")
    folder = _open_out(out, "demos", force, adopt=_demos_written_before(out))
    targets = target if target else range(get_task(task).n_targets)
    outputs = ["manifest.json", *(f"{demo_id_for(task, t, r)}/" for t in targets
                                  for r in range(trials_per_target))]

    def progress(done: int, total: int, demo_id: str, status: str) -> None:
        folder.claim_tree(demo_id)  # a killed command still owns the demos it finished
        if not quiet:
            typer.echo(f"[{done}/{total}] {demo_id} {status}")

    try:
        folder.check_free(outputs)
        folder.claim(["manifest.json"])
        man = record_demonstrations(task, channel.value, out, trials_per_target=trials_per_target,
                                    seed=seed, targets=target, progress=progress)
        err = tracking_error_table(out).row(-1, named=True) if man.demos else None
    except OutFolderError as exc:
        raise CliError(str(exc)) from None
    except (ValueError, DemoDataError) as exc:
        raise typer.BadParameter(str(exc)) from exc
    except OSError as exc:
        raise CliError(f"cannot write into --out {out} ({exc.strerror or exc})") from exc
    typer.echo(f"{len(man.demos)} {task} demonstrations ({channel.value}) in {out}: {man.n_written} written, "
               f"{man.n_skipped} already there")
    typer.echo(f"smallest held-object clearance of the ground-truth hands in the nominal scene: "
               f"{man.min_clearance * 1000:.2f} mm; marker gaps: {man.total_gaps}")
    if err is not None:
        typer.echo(f"wrist error vs truth: x {err['x'] * 100:.2f} cm, y {err['y'] * 100:.2f} cm, "
                   f"z {err['z'] * 100:.2f} cm, pitch {err['pitch']:.3f} rad, yaw {err['yaw']:.3f} rad")



def _demos_written_before(out: Path) -> list[str] | None:
    """The files of a demonstrations folder written before `ertchd demos` kept a marker: its
    ``manifest.json`` and the folders of the demos it lists; None if it holds no manifest."""
    from ertchd._io import list_folder
    from ertchd._outdir import OUT_MARKER
    from ertchd.demo import DemoDataError, DemoManifest

    if not out.is_dir() or (out / OUT_MARKER).exists():
        return None
    try:
        manifest = DemoManifest.load(out)
    except (FileNotFoundError, DemoDataError, ValueError):
        return None
    files = ["manifest.json"]
    for entry in manifest.demos:
        folder = out / entry.folder
        if entry.folder and "/" not in entry.folder and folder.is_dir() and not folder.is_symlink():
            files += [f"{entry.folder}/{f}" for f in list_folder(folder).files]
    return files


def track(
    video: Annotated[Path, typer.Argument(help="Video file (.mp4, .avi, ...) or a folder of numbered PNGs.")],
    out: Annotated[Path, typer.Option(help="Tracks table to write (.parquet).")],
    camera: Annotated[Path | None, typer.Option(help="Camera calibration (camera.json: width, height, fps, "
                                                     "K, camera_from_task); marker backend only.")] = None,
    backend: Annotated[TrackBackend, typer.Option(help="marker: the built-in colour-marker tracker; "
                                                       "mediapipe: MediaPipe Pose (optional extra).")]
    = TrackBackend.marker,
    fps: Annotated[float | None, typer.Option(min=0.001, help="Frame rate (default: the video's; "
                                                              "PNG folders: the camera's).")] = None,
    marker_radius: Annotated[float | None, typer.Option(min=0.001, help="Marker radius (m); default "
                                                        "camera.json's marker_radius or 0.03.")] = None,
    demo_id: Annotated[str | None, typer.Option(help="Demo id (default: the video's name).")] = None,
    task: Annotated[str, typer.Option(help="Task name stored in the table.")] = "",
    target: Annotated[int, typer.Option(help="Target index stored in the table.")] = 0,
    force: Annotated[bool, typer.Option("--force", help="Replace --out if it exists.")] = False,
) -> None:
    """Track the right shoulder/elbow/wrist in a video of your own -> tracks table."""
    import json

    from ertchd.demo import DEFAULT_MARKER_RADIUS, Camera, DemoDataError, track_video, write_tracks

    _check_exists(video, "video", "VIDEO")
    ident = {"demo_id": demo_id or video.stem, "task": task, "target": target}
    try:
        if backend is TrackBackend.mediapipe:
            from ertchd.demo import track_video_mediapipe

            try:
                tracks = track_video_mediapipe(video, fps=fps, **ident)
            except ImportError as exc:
                raise typer.BadParameter(str(exc), param_hint="--backend") from exc
            n_frames = tracks["t"].n_unique()
        else:
            if camera is None:
                raise typer.BadParameter("the marker tracker needs the camera calibration",
                                         param_hint="--camera")
            _check_exists(camera, "camera calibration", "--camera")
            try:
                cam = Camera.load(camera)
                meta = json.loads(camera.read_text())
            except (ValueError, UnicodeDecodeError) as exc:
                raise typer.BadParameter(str(exc), param_hint="--camera") from exc
            radius = marker_radius or float(meta.get("marker_radius", DEFAULT_MARKER_RADIUS))
            res = track_video(video, cam, fps=fps, marker_radius=radius, **ident)
            tracks, n_frames = res.tracks, res.n_frames
            if res.n_unreadable:
                typer.echo(f"{res.n_unreadable} unreadable frame(s) (gaps)")
            if res.n_missing:
                typer.echo(f"{res.n_missing} frame number(s) missing from the PNG sequence (gaps)")
            if any(res.rejected.values()):
                typer.echo("implausible detections refused (gaps): "
                           + ", ".join(f"{j} {n}" for j, n in res.rejected.items() if n))
        _check_out_file(out, force)
        write_tracks(tracks, out)
    except (FileNotFoundError, DemoDataError) as exc:
        raise typer.BadParameter(str(exc)) from exc
    except OSError as exc:
        raise CliError(f"cannot write --out {out} ({exc.strerror or exc})") from exc
    typer.echo(f"{n_frames} frames tracked -> {out}; gaps per joint: {_summary_of_gaps(tracks)}")



def import_tracks(
    file: Annotated[Path, typer.Argument(help="Skeleton file (OpenPose: a folder of *_keypoints.json).")],
    format: Annotated[ImportFormat, typer.Option("--format", help="Input format.")],
    out: Annotated[Path, typer.Option(help="Tracks table to write (.parquet).")],
    fps: Annotated[float | None, typer.Option(min=0.001, help="Frame rate (required for openpose and for "
                                                              "MediaPipe files without times).")] = None,
    demo_id: Annotated[str | None, typer.Option(help="Demo id (default: the file's name).")] = None,
    task: Annotated[str, typer.Option(help="Task name stored in the table.")] = "",
    target: Annotated[int, typer.Option(help="Target index stored in the table.")] = 0,
    force: Annotated[bool, typer.Option("--force", help="Replace --out if it exists.")] = False,
) -> None:
    """Import skeleton tracks from MediaPipe, OpenPose or a plain task-frame CSV."""
    from ertchd.demo import (
        DemoDataError,
        read_mediapipe_csv,
        read_mediapipe_json,
        read_openpose_json,
        read_plain_csv,
        write_tracks,
    )

    _check_exists(file, "input", "FILE")
    _check_out_file(out, force)
    ident = {"demo_id": demo_id, "task": task, "target": target}
    try:
        if format is ImportFormat.mediapipe_csv:
            tracks = read_mediapipe_csv(file, fps=fps, **ident)
        elif format is ImportFormat.mediapipe_json:
            tracks = read_mediapipe_json(file, fps=fps, **ident)
        elif format is ImportFormat.openpose:
            if fps is None:
                raise typer.BadParameter("OpenPose files carry no time: give the frame rate",
                                         param_hint="--fps")
            tracks = read_openpose_json(file, fps=fps, **ident)
        else:
            if fps is not None:
                typer.echo("note: --fps is ignored for plain CSV (it has a t column)")
            tracks = read_plain_csv(file, **ident)
        write_tracks(tracks, out)
    except (FileNotFoundError, DemoDataError) as exc:
        raise typer.BadParameter(str(exc)) from exc
    except OSError as exc:
        raise CliError(f"cannot write --out {out} ({exc.strerror or exc})") from exc
    typer.echo(f"{tracks['t'].n_unique()} time stamps imported -> {out}; gaps per joint: "
               f"{_summary_of_gaps(tracks)}")



def experiences(
    task: Annotated[str, typer.Option(help="Task: shelf_pick, box_place or hook_hang.")],
    demos: Annotated[Path, typer.Option(help="A folder written by `ertchd demos`.")],
    out: Annotated[Path, typer.Option(help="Output folder for feature, DMPs and databases.")],
    n: Annotated[int, typer.Option(min=1, help="Experiences in the database (paper: 100).")] = 100,
    seed: Annotated[int, typer.Option(min=0, help="Seed of the start/goal draws.")] = 0,
    channel: Annotated[str | None, typer.Option(help="Label of the channel (default: from the demos).")]
    = None,
    force: Annotated[bool, typer.Option("--force", help="Write into an --out that holds other files "
                                                        "(the files written are replaced).")] = False,
) -> None:
    """Feature → DMPs → ERTC-HD's experience database and GMR-RRT's model from demonstrations.

    Writes ``feature.npz`` (mean (101, 5), per-demo filtered and raw), ``dmp.npz`` (weights),
    ``database.parquet``, ``gmr.npz`` (GMR-RRT), ``gmr_demos.npz`` (GMR-RRT-demos: the
    demonstrations mapped to the robot one by one) and ``generation.json`` (draws and
    rejections, demonstrations used and dropped).
    """
    import shutil

    from ertchd._outdir import OutFolderError
    from ertchd.demo import DemoDataError, DemoManifest
    from ertchd.stages import experiences_stage, feature_stage

    _check_task(task)
    _check_exists(demos, "demonstrations folder", "--demos (record some with `ertchd demos`)")
    folder = _open_out(out, "experiences", force)
    try:
        manifest = DemoManifest.load(demos)
    except FileNotFoundError as exc:
        raise CliError(f"--demos {demos}: {exc}; give a folder written by `ertchd demos`") from None
    except DemoDataError as exc:
        raise CliError(f"--demos {demos}: {exc}") from None
    if not manifest.demos:
        raise CliError(f"--demos {demos} holds no demonstrations")
    if manifest.task != task:
        raise CliError(f"--demos {demos} holds {manifest.task} demonstrations, not {task}; "
                       f"use --task {manifest.task} or the demonstrations of {task}")
    tmp = out / f".partial-{os.getpid()}"  # everything is written here, then moved into place
    try:
        folder.check_free(EXPERIENCE_OUTPUTS)  # before 20 s of work, and again when placing
        folder.claim(())  # the folder is the command's from now on (a kill leaves it reusable)
        tmp.mkdir(parents=True, exist_ok=True)
    except OutFolderError as exc:
        raise CliError(str(exc)) from None
    except OSError as exc:
        raise CliError(f"cannot write into --out {out} ({exc.strerror or exc})") from exc
    try:
        res = feature_stage(task, demos, tmp)
        gen = experiences_stage(task, channel or manifest.channel, tmp / "feature.npz", tmp, n=n, seed=seed)
    except (ValueError, DemoDataError, RuntimeError) as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise CliError(f"--demos {demos}: {exc}") from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    try:
        folder.place_tree(tmp, replaced=("recordings",))  # only files the command wrote are replaced
    except OutFolderError as exc:
        raise CliError(str(exc)) from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    typer.echo(f"feature from {len(res.per_demo)} demonstrations ({sum(res.gaps_filled)} gap samples "
               f"filled); {gen.summary()}")
    models = "gmr.npz, gmr_demos.npz" if (out / "gmr_demos.npz").exists() else "gmr.npz"
    typer.echo(f"written {out}/feature.npz, dmp.npz, database.parquet, {models}, recordings/")

