"""The ``ertchd`` command line.

Every refused input ends the command with exit code 2 and one line on stderr,
``ertchd <command>: error: <what is wrong and what to do>``, without a traceback (see
:class:`OneLineErrors`); ``ertchd verify`` exits with 1 when a run folder differs from its
record.
"""

from __future__ import annotations

# Each command imports the library rooms it uses inside its own function, on purpose: `ertchd
# --help` and a refused argument answer in under a second, while importing the whole library
# (numba kernels, PyBullet, Rerun, OMPL) takes about 6 s.  The layers are still checked: the
# import-linter contract in pyproject.toml counts function-local imports too.
import datetime as _dt
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import click
import typer
from typer.core import TyperGroup

try:  # typer >= 0.16 carries its own copy of click: its exceptions are not click's
    from typer import _click as _typer_click
except ImportError:  # pragma: no cover - older typer uses click itself
    _typer_click = click
_CLICK_ERRORS = (click.ClickException, _typer_click.ClickException)
_NO_ARGS = tuple(getattr(m.exceptions, "NoArgsIsHelpError", ()) for m in (click, _typer_click)
                 if hasattr(m.exceptions, "NoArgsIsHelpError"))
_ABORT = (click.exceptions.Abort, typer.Abort)


class OneLineErrors(TyperGroup):
    """Usage and input errors as one line on stderr instead of a usage text and a box.

    Click prints "Usage: ...", "Try ... --help" and the error in a panel; a refused input
    deserves one line that names the value and the fix, like the library's messages.
    """

    def main(self, args: Any = None, prog_name: str | None = None, complete_var: str | None = None,
             standalone_mode: bool = True, **extra: Any) -> Any:
        try:
            rv = super().main(args=args, prog_name=prog_name, complete_var=complete_var,
                              standalone_mode=False, **extra)
        except _NO_ARGS as exc:
            exc.show()  # no arguments at all: the help text is the answer
            code = exc.exit_code
        except _CLICK_ERRORS as exc:
            ctx = getattr(exc, "ctx", None)
            where = ctx.command_path if ctx is not None else "ertchd"
            message = " ".join(exc.format_message().split())
            click.echo(f"{where}: error: {message}", err=True)
            code = exc.exit_code
        except _ABORT:
            click.echo("aborted", err=True)
            code = 1
        else:
            code = rv if isinstance(rv, int) else 0
        if not standalone_mode:
            return code
        sys.exit(code)


app = typer.Typer(help="ERTC-HD: robot motion in cluttered scenes from unreliable human "
                       "demonstrations.", no_args_is_help=True, add_completion=False, cls=OneLineErrors)


class CliError(click.ClickException):
    """A refused input: exit code 2, one line (prefixed with the command, e.g. ``ertchd run``)."""

    exit_code = 2

    def __init__(self, message: str) -> None:
        super().__init__(message)
        try:  # the running command's context, for the "ertchd run: error:" prefix
            from typer._click.globals import get_current_context
        except ImportError:  # pragma: no cover - older typer
            get_current_context = click.get_current_context
        self.ctx = get_current_context(silent=True)


class DemoChannel(StrEnum):
    """Channels of the default demonstrations."""

    mocap = "mocap"
    rgb = "rgb"


class TrackBackend(StrEnum):
    """Skeleton trackers for a user's own video."""

    marker = "marker"
    mediapipe = "mediapipe"


def _check_out_folder(out: Path, hint: str = "--out") -> None:
    """``out`` may be created as a folder (not a file, not below a file)."""
    if out.exists() and not out.is_dir():
        raise CliError(f"{hint} {out} is a file, not a folder; choose a folder")
    blocker = next((p for p in out.parents if p.exists()), None)
    if blocker is not None and not blocker.is_dir():
        raise CliError(f"{hint} {out}: {blocker} is a file, not a folder")


def _check_out_file(out: Path, force: bool) -> None:
    """``out`` (a file to write) does not exist unless ``force``, and its folder is writable."""
    if out.is_dir():
        raise CliError(f"--out {out} is a folder; give the file to write, e.g. {out / 'tracks.parquet'}")
    if out.exists() and not force:
        raise CliError(f"--out {out} exists; add --force to replace it")
    folder = next((p for p in [out.parent, *out.parent.parents] if p.exists()), Path("."))
    if not folder.is_dir():
        raise CliError(f"--out {out}: {folder} is a file, not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise CliError(f"--out {out}: the folder {folder} is not writable; choose another --out")


def _run_dir(out: Path | None, name: str) -> Path:
    if out is not None:
        return out
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{name}-{stamp}"


@app.command()
def scenes(
    out: Annotated[Path | None, typer.Option(help="Output folder (default: runs/scenes-<time>).")] = None,
    seed: Annotated[int, typer.Option(help="Seed of condition 1's random scenes.")] = 0,
    n_condition1: Annotated[int, typer.Option(help="Condition-1 problems per task.")] = 100,
    task: Annotated[list[str] | None, typer.Option(help="Task(s); default: all three.")] = None,
    render: Annotated[bool, typer.Option(help="Write a PNG of each nominal scene.")] = True,
) -> None:
    """Build the problem sets of both conditions, check the nominal ones, render the scenes."""
    from ertchd.tasks import TASK_NAMES, build_problem_sets
    from ertchd.world import SceneSpecError

    if n_condition1 < 1:
        raise CliError(f"--n-condition1 must be a positive number of problems per task, got {n_condition1}")
    for t in task or ():
        _check_task(t)
    out = _run_dir(out, "scenes")
    _check_out_folder(out)
    try:
        build_problem_sets(out, seed=seed, n_condition1=n_condition1,
                           tasks=tuple(task) if task else TASK_NAMES, render=render,
                           log=typer.echo)
    except SceneSpecError as exc:
        raise typer.BadParameter(str(exc)) from exc
    except OSError as exc:
        raise CliError(f"cannot write into --out {out} ({exc.strerror or exc})") from exc
    typer.echo(f"problem sets in {out / 'problems'}, pictures in {out / 'scenes'}")


@app.command()
def run(
    profile: Annotated[str | None, typer.Option(help="quick | standard | paper | tiny, or a JSON/TOML file "
                                                     "(default: quick).")] = None,
    out: Annotated[Path | None, typer.Option(help="Run folder: new, empty, or this run's "
                                                  "(default: runs/<profile>-<time>).")] = None,
    seed: Annotated[int | None, typer.Option(help="The one seed every random choice flows from "
                                                  "(default 0).")] = None,
    demos: Annotated[Path | None, typer.Option(help="Your own demonstrations: a folder with one sub-folder "
                                                    "per task (datasets/README.md).")] = None,
    tracker: Annotated[TrackBackend, typer.Option(help="Who tracks the videos in --demos: marker (needs "
                                                       "camera.json) or mediapipe.")] = TrackBackend.marker,
    task: Annotated[list[str] | None, typer.Option(help="Run only these task(s) (default: the "
                                                        "profile's).")] = None,
    scene: Annotated[list[Path] | None, typer.Option(help="Your own scene (SceneSpec JSON, "
                                                          "datasets/README.md) replacing the nominal scene "
                                                          "of the task it names; once per task.")] = None,
    until: Annotated[str, typer.Option(help="Stop after 'experiences', or run to the 'report' "
                                            "(trials, statistics, plans).")] = "report",
    dask_address: Annotated[str | None, typer.Option(help="Existing Dask scheduler for the trials (README: "
                                                          "Running on a Dask cluster).")] = None,
    workers: Annotated[int, typer.Option(help="Local Dask workers when no address is given.")] = 2,
    store: Annotated[str | None, typer.Option(help="The stage store: a folder, or a URL every Dask worker "
                                                   "reaches (file:///mnt/shared/ertchd); default "
                                                   "ERTCHD_STORE or .ertchd/store.")] = None,
    resume: Annotated[bool, typer.Option("--resume", help="Continue the run in --out with the profile and "
                                                          "seed recorded there.")] = False,
    verbose: Annotated[bool, typer.Option("--verbose", help="Show Prefect's and Dask's own log "
                                                            "lines.")] = False,
) -> None:
    """The whole pipeline as a Prefect flow run, on the built-in data or your own (--demos).

    Demonstrations → feature → DMPs → experience databases → planning trials → statistics and
    report; every stage cached and recorded (MCAP + Rerun) in the run folder.  Everything that
    can be checked before the first stage is: the profile's names, --demos, --workers,
    --dask-address, that --out can be written and belongs to this run, and that no other run
    is writing it.  Progress: bars in a terminal, a line at least every 30 s otherwise.
    Ctrl-C stops the run; finished trials are kept and --resume continues it.
    """
    if verbose:  # the stage lines that go to the Prefect API, on the console too
        os.environ["PREFECT_LOGGING_HANDLERS_CONSOLE_LEVEL"] = "INFO"
        os.environ["DASK_LOGGING__DISTRIBUTED"] = "info"
    if store is not None:
        os.environ["ERTCHD_STORE"] = store
    import flows  # noqa: F401  (the store location, before the checks below)
    from ertchd._progress import progress_board
    from ertchd.bench import get_profile
    from ertchd.demo import UserDemoError
    from flows._checks import check_dask_address, check_store, check_workers, preflight_cluster
    from flows._rundir import RunFolderError, RunLock, check_run_dir, open_run_dir, resume_settings

    try:
        if resume:
            if out is None:
                raise CliError("--resume needs --out DIR, the run folder to continue")
            recorded, recorded_seed = resume_settings(out)
            if profile is not None and get_profile(profile).to_dict() != get_profile(recorded).to_dict():
                raise CliError(f"--resume: --profile {profile} differs from the profile recorded in {out} "
                               f"({recorded.get('name')!r}); drop --profile")
            if seed is not None and seed != recorded_seed:
                raise CliError(f"--resume: --seed {seed} differs from the seed recorded in {out} "
                               f"({recorded_seed}); drop --seed")
            profile_arg: str | dict[str, Any] = recorded
            seed = recorded_seed
        else:
            profile_arg = profile or "quick"
            seed = 0 if seed is None else seed
        try:
            prof = get_profile(profile_arg)
            if task and not resume:
                for t in task:
                    _check_task(t)
                prof = prof.only_tasks(task)
                profile_arg = prof.to_dict()
        except ValueError as exc:
            raise CliError(f"--profile: {exc}") from None
        if until not in ("experiences", "report"):
            raise CliError(f"--until {until!r}: choose experiences or report")
        if demos is not None:
            from ertchd.demo import scan_user_demonstrations

            scan_user_demonstrations(demos, prof.tasks, tracker=tracker.value)
        if scene:
            from flows.pipeline import load_scenes

            load_scenes([str(f) for f in scene], prof.tasks)
        check_workers(workers)
        check_store(os.environ["ERTCHD_STORE"])
        if dask_address:
            check_dask_address(dask_address)
            # Every worker: the same ertchd, the store, the Prefect API (one line if one lacks any).
            preflight_cluster(dask_address, os.environ["ERTCHD_STORE"])
        out = _run_dir(out, prof.name)
        check_run_dir(out, prof.to_dict(), seed)
        lock = RunLock(out).acquire()
    except UserDemoError as exc:
        raise CliError(f"--demos {demos}: {exc}") from None
    except ValueError as exc:  # RunFolderError, or a bad --profile next to --resume
        raise CliError(str(exc)) from None
    try:
        try:
            open_run_dir(out, prof.to_dict(), seed)
        except RunFolderError as exc:
            raise CliError(str(exc)) from None
        from prefect.exceptions import TerminationSignal

        from flows.pipeline import pipeline  # Prefect is imported only here: the library never needs it

        stopped = (f"stopped: finished stages and trials are kept; continue with `ertchd run --resume "
                   f"--out {out}" + (f" --demos {demos}" if demos else "")
                   + "".join(f" --scene {f}" for f in scene or ()) + "`")

        try:
            with _stop_on_signals(stopped), progress_board():
                result = pipeline(profile=profile_arg, seed=seed, out=str(out), dask_address=dask_address,
                                  workers=workers, demos=str(demos) if demos else None,
                                  tracker=tracker.value, until=until,
                                  scenes=[str(f) for f in scene] if scene else None)
        except RunFolderError as exc:
            raise CliError(str(exc)) from None
        except (KeyboardInterrupt, TerminationSignal):
            # Prefect has recorded the crash by now; what is left is its exit-time clean-up,
            # which logs and can take seconds: stop its server here and leave with one line.
            lock.release()
            _exit_stopped(stopped)
    finally:
        lock.release()
    run_dir = Path(result["run_dir"])
    typer.echo(f"\nrun folder:  {run_dir}")
    if result.get("report"):
        typer.echo(f"report:      {result['report']}")
        typer.echo(f"figure:      {run_dir / 'report' / 'fig8.png'}")
    typer.echo(f"recordings:  rerun {run_dir}/*/*/recordings/*.rrd   (or any single .rrd)")
    typer.echo(f"MCAP:        {run_dir}/**/*.mcap (Foxglove, `rerun mcap convert`)")
    typer.echo(f"check later: ertchd verify {run_dir}")


STOP_GRACE_S = 4.0
"""Seconds a stopped run may take to unwind before it exits without waiting any longer."""


def _kill_children() -> None:
    """Kill this process's children and everything they started (the local Dask cluster's
    workers, Prefect's temporary server)."""
    import psutil

    for child in psutil.Process().children(recursive=False):
        try:
            for p in [*child.children(recursive=True), child]:
                p.kill()
        except psutil.Error:
            pass


def _exit_stopped(message: str) -> None:
    """Kill the children, print ``message`` as the last line and exit with code 130.

    This process's stderr is pointed at /dev/null first: while the children die, a Dask
    nanny thread here may restart a worker, and multiprocessing then warns that its resource
    tracker "died unexpectedly" — on this stderr, and on that of any process started now."""
    sys.stderr.flush()
    terminal = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 2)
    _kill_children()
    os.write(terminal, (message + "\n").encode())
    os._exit(130)


def _freeze_workers() -> None:
    """SIGSTOP the local Dask workers (multiprocessing children) and what they started."""
    import psutil

    for child in psutil.Process().children(recursive=False):
        try:
            if "multiprocessing.spawn" in " ".join(child.cmdline()):
                for p in [child, *child.children(recursive=True)]:
                    p.suspend()
        except psutil.Error:
            pass


@contextmanager
def _stop_on_signals(message: str) -> Iterator[None]:
    """Ctrl-C (SIGINT) and ``kill`` (SIGTERM) stop a run within seconds.

    On the first signal Prefect's and Dask's log lines are silenced and the local workers are
    frozen (SIGSTOP: a nanny restarts a dead worker, and a live one logs errors when the
    scheduler goes away; a worker busy in a planner's C loop would take many seconds to
    notice a shutdown, and its unfinished chunk is lost either way, finished chunks are
    stored).  KeyboardInterrupt (SIGINT) or Prefect's own TerminationSignal (SIGTERM: Prefect
    installs its handler while a flow runs; ours runs first through its bridge) unwinds the
    flow, so Prefect records the run as crashed.  After at most :data:`STOP_GRACE_S` every
    child process — workers, Prefect's temporary server — is killed and the process exits
    (code 130) with ``message``; the run lock is a ``flock``, released with the process.
    """
    import logging
    import signal
    import threading

    stopping = threading.Event()

    def deadline() -> None:
        import time

        time.sleep(STOP_GRACE_S)
        _exit_stopped(message)

    def begin_stop() -> None:
        if stopping.is_set():
            return
        stopping.set()
        for name in ("prefect", "distributed", "asyncio", "concurrent"):
            logging.getLogger(name).setLevel(logging.CRITICAL + 1)
        _freeze_workers()
        threading.Thread(target=deadline, daemon=True).start()

    def interrupt(signum: int, frame: Any) -> None:
        begin_stop()
        raise KeyboardInterrupt

    try:  # Prefect's SIGTERM handler, installed while a flow runs, calls ours first
        import prefect.utilities.engine as prefect_engine

        prefect_handler = prefect_engine._prefect_sigterm_handler

        def bridged(signum: int, *args: object) -> None:
            begin_stop()
            prefect_handler(signum, *args)

        prefect_engine._prefect_sigterm_handler = bridged
    except (ImportError, AttributeError):  # another Prefect: its handler runs unbridged
        prefect_engine = None
    previous = {sig: signal.signal(sig, interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if prefect_engine is not None:
            prefect_engine._prefect_sigterm_handler = prefect_handler


@app.command()
def verify(
    run_dir: Annotated[Path, typer.Argument(help="A run folder written by `ertchd run`.")],
) -> None:
    """Check a run folder against its outputs.json (every file's SHA-256); exit 1 if any differs."""
    from flows._outputs import verify_run
    from flows._rundir import RunFolderError

    try:
        n, problems = verify_run(run_dir)
    except RunFolderError as exc:
        raise CliError(str(exc)) from None
    for line in problems:
        typer.echo(line, err=True)
    if problems:
        typer.echo(f"{run_dir}: {len(problems)} of {n} file(s) missing or changed; rerun the same "
                   "command (`ertchd run --out DIR --resume`) to restore them", err=True)
        raise typer.Exit(1)
    typer.echo(f"{run_dir}: all {n} files match outputs.json")


# ------------------------------------------------------------------------------ demonstrations
class ImportFormat(StrEnum):
    """Skeleton files :command:`ertchd import` reads."""

    mediapipe_csv = "mediapipe-csv"
    mediapipe_json = "mediapipe-json"
    openpose = "openpose"
    csv = "csv"


def _check_task(task: str) -> str:
    from ertchd.tasks import TASK_NAMES

    if task not in TASK_NAMES:
        raise typer.BadParameter(f"unknown task {task!r}; choose one of {', '.join(TASK_NAMES)}",
                                 param_hint="--task")
    return task


def _check_exists(path: Path, what: str, hint: str) -> None:
    if not path.exists():
        raise typer.BadParameter(f"{what} not found: {path}", param_hint=hint)


def _summary_of_gaps(tracks) -> str:
    import polars as pl

    gaps = (tracks.group_by("joint").agg(pl.col("x").is_nan().sum().alias("gaps"), pl.len().alias("n"))
            .sort("joint"))
    return ", ".join(f"{j} {g}/{n}" for j, g, n in gaps.iter_rows())


@app.command()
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
) -> None:
    """Generate the default demonstrations of a task on one channel (one folder per demo)."""
    from ertchd.demo import DemoDataError, record_demonstrations, tracking_error_table

    _check_task(task)
    out = _run_dir(out, f"demos-{task}-{channel.value}")
    _check_out_folder(out)

    def progress(done: int, total: int, demo_id: str, status: str) -> None:
        if not quiet:
            typer.echo(f"[{done}/{total}] {demo_id} {status}")

    try:
        man = record_demonstrations(task, channel.value, out, trials_per_target=trials_per_target,
                                    seed=seed, targets=target, progress=progress)
        err = tracking_error_table(out).row(-1, named=True) if man.demos else None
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


@app.command()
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


@app.command("import")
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


@app.command()
def experiences(
    task: Annotated[str, typer.Option(help="Task: shelf_pick, box_place or hook_hang.")],
    demos: Annotated[Path, typer.Option(help="A folder written by `ertchd demos`.")],
    out: Annotated[Path, typer.Option(help="Output folder for feature, DMPs and databases.")],
    n: Annotated[int, typer.Option(min=1, help="Experiences in the database (paper: 100).")] = 100,
    seed: Annotated[int, typer.Option(min=0, help="Seed of the start/goal draws.")] = 0,
    channel: Annotated[str | None, typer.Option(help="Label of the channel (default: from the demos).")]
    = None,
) -> None:
    """Feature → DMPs → ERTC-HD's experience database and GMR-RRT's model from demonstrations.

    Writes ``feature.npz`` (mean (101, 5), per-demo filtered and raw), ``dmp.npz`` (weights),
    ``database.parquet``, ``gmr.npz`` and ``generation.json`` (draws and rejections).
    """
    import shutil

    from ertchd.demo import DemoDataError, DemoManifest
    from ertchd.stages import experiences_stage, feature_stage

    _check_task(task)
    _check_exists(demos, "demonstrations folder", "--demos (record some with `ertchd demos`)")
    _check_out_folder(out)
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
        tmp.mkdir(parents=True, exist_ok=True)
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
    for f in tmp.iterdir():
        if (out / f.name).is_dir():
            shutil.rmtree(out / f.name)
        f.replace(out / f.name)
    shutil.rmtree(tmp)
    typer.echo(f"feature from {len(res.per_demo)} demonstrations ({sum(res.gaps_filled)} gap samples "
               f"filled); {gen.summary()}")
    typer.echo(f"written {out}/feature.npz, dmp.npz, database.parquet, gmr.npz, recordings/")


# ------------------------------------------------------------------------------ one planning query
@app.command()
def plan(
    scene: Annotated[str, typer.Option(help="Your scene file (SceneSpec JSON, see datasets/README.md), "
                                            "or a built-in task name for its nominal scene.")],
    start: Annotated[str, typer.Option(help='Start configuration, 6 joint angles in rad: '
                                            '"q1 q2 q3 q4 q5 q6".')],
    out: Annotated[Path, typer.Option(help="Output folder (new or empty): plan.json, path.parquet, "
                                           "plan.rrd, plan.mcap.")],
    goal: Annotated[str | None, typer.Option(help='Goal configuration, 6 joint angles in rad.')] = None,
    goal_pose: Annotated[str | None, typer.Option(help='Goal TCP pose "x y z pitch yaw" (m, rad; base '
                                                       "frame), solved by IK near the start.")] = None,
    database: Annotated[Path | None, typer.Option(help="Experience database (.parquet) of the scene's "
                                                       "task: ERTC-HD's human one, or ERTC-RRTC's.")] = None,
    gmr: Annotated[Path | None, typer.Option(help="GMR-RRT's model (gmr.npz from `ertchd experiences`).")]
    = None,
    planner: Annotated[str, typer.Option(help="ERTC-HD, ERTC-RRTC, GMR-RRT, RRT-Connect, "
                                              "OMPL-RRTConnect or OMPL-BKPIECE1.")] = "ERTC-HD",
    target: Annotated[int, typer.Option(help="Target whose scene variant to use (a built-in task: "
                                             "its nominal scene).")] = 0,
    time_limit: Annotated[float | None, typer.Option(help="Seconds (default: the task's, 60 / 20 / 60).")]
    = None,
    seed: Annotated[int, typer.Option(help="The planner's seed.")] = 0,
    force: Annotated[bool, typer.Option("--force", help="Replace a non-empty --out.")] = False,
) -> None:
    """Plan one query in your own cell; the path is re-checked independently.

    Exit code 0: a path that passed the independent dense re-check; 3: no path within the
    time limit (plan.json written); 4: a path that failed the re-check; 2: bad input.
    """
    from ertchd.bench import PlanQueryError, plan_query

    try:
        res = plan_query(scene, start, goal, out=out, goal_pose=goal_pose, target=target,
                         database=database, gmr=gmr, planner=planner, time_limit=time_limit,
                         seed=seed, force=force)
    except PlanQueryError as exc:
        raise CliError(str(exc)) from None
    except OSError as exc:
        raise CliError(f"cannot write --out {out} ({exc.strerror or exc})") from None
    for note in res.notes:
        typer.echo(f"note: {note}", err=True)
    rec = res.record
    written = ", ".join(sorted(res.files))
    if res.status == "solved":
        typer.echo(f"{rec['planner']}: path of {rec['path']['waypoints']} waypoints in "
                   f"{rec['planning_time_s']:.2f} s ({rec['checks']['total']} checker calls); "
                   "the independent re-check passed")
        typer.echo(f"written to {out}: {written}")
        return
    if res.status == "no_path":
        typer.echo(f"ertchd plan: no path within {rec['time_limit_s']:g} s ({rec['planner']}: "
                   f"{rec['message']}); status in {out / 'plan.json'}", err=True)
    else:
        bad = rec["auditor"]
        typer.echo(f"ertchd plan: the path failed the independent re-check (invalid waypoints "
                   f"{bad['invalid_states']}, segments {bad['invalid_segments']}); do not execute "
                   f"it; written to {out}: {written}", err=True)
    raise typer.Exit(res.exit_code)


if __name__ == "__main__":  # pragma: no cover
    app()
