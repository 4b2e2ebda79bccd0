"""Rerun recordings of the pipeline's stages (rerun-sdk 0.41).

One recording per stage, one entity hierarchy per recording, saved to an ``.rrd`` file (no
viewer). Named timelines:

========== ========================== =========================================
timeline   kind                       used by
========== ========================== =========================================
``frame``  sequence (video frame)     :func:`log_video_frames`
``time``   duration (s)               :func:`log_video_frames`, :func:`log_tracks_3d`
``phase``  sequence 0..n-1 (N = 101)  :func:`log_feature`, :func:`log_dmp_rollouts`
``waypoint`` sequence                 :func:`~ertchd.record.log_robot_path`, :func:`log_joint_scalars`
========== ========================== =========================================

Data that does not change (scenes, trails, styles, bar charts) is logged once as static.
The 3D helpers (scene, robot, experiences, trees) are in :mod:`ertchd.record._rerun_world`.
Quaternions are xyzw everywhere (Rerun's and PyBullet's order).
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from types import TracebackType

import numpy as np
import polars as pl
import rerun as rr
import rerun.blueprint as rrb

from ertchd._io import temp_sibling
from ertchd.record._blueprints import ABOUT, QUALITY_SERIES, STAGES, blueprint_for

__all__ = [
    "QUALITY_SERIES",
    "log_about",
    "log_experience_quality",
    "FEATURE_COLUMNS",
    "StageRecording",
    "finite_runs",
    "log_dmp_rollouts",
    "log_feature",
    "log_joint_scalars",
    "log_statistics",
    "statistics_metrics",
    "log_tracks_3d",
    "log_video_frames",
    "open_recording",
    "stage_app_id",
]

FEATURE_COLUMNS: tuple[str, ...] = ("x", "y", "z", "pitch", "yaw")
"""Columns of a feature trajectory / DMP rollout (m, m, m, rad, rad)."""

# Raw and filtered lines are translucent: a plot holds one of each per demonstration, drawn
# over the mean (the viewer draws series in entity-name order), which must stay visible.
RAW_COLOR = (150, 150, 150, 110)
FILTERED_COLOR = (60, 120, 220, 150)
MEAN_COLOR = (220, 50, 50, 255)
ROLLOUT_COLOR = (40, 160, 90, 170)
TRACKED_COLOR = (255, 140, 0, 255)
TRUTH_COLOR = (40, 170, 80, 255)
JOINT_COLORS = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75))


# ----------------------------------------------------------------------------- recordings
def stage_app_id(stage: str) -> str:
    """The application id of a stage's recordings, ``ertchd_{stage}``.

    Rerun keys blueprints by application id, so each stage has its own.
    """
    if stage not in STAGES:
        raise ValueError(f"unknown stage {stage!r}; expected one of {STAGES}")
    return f"ertchd_{stage}"


class StageRecording(rr.RecordingStream):
    """A :class:`rerun.RecordingStream` saved atomically to one ``.rrd`` file.

    Data streams into a temporary file beside :attr:`path`; :meth:`close` (or leaving the
    ``with`` block without an exception) flushes it, writes the footer and moves it onto
    :attr:`path`. :meth:`abort` (or an exception in the ``with`` block) deletes it.
    """

    path: Path
    _tmp: Path | None

    def close(self) -> Path:
        """Flush, finalise and move the file into place; returns :attr:`path`."""
        if self._tmp is None:
            raise RuntimeError(f"recording {self.path} is already closed")
        try:
            self.flush()
            self.disconnect()
            os.replace(self._tmp, self.path)
        except BaseException:
            self.abort()
            raise
        self._tmp = None
        return self.path

    def abort(self) -> None:
        """Stop writing and delete the temporary file (idempotent)."""
        if self._tmp is not None:
            try:
                self.disconnect()
            finally:
                self._tmp.unlink(missing_ok=True)
                self._tmp = None

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        try:
            super().__exit__(exc_type, exc, tb)
        except BaseException:
            self.abort()
            raise
        if exc_type is None:
            self.close()
        else:
            self.abort()


def open_recording(app_id: str, recording_id: str, path: str | os.PathLike, *,
                   stage: str | None = None, blueprint: rrb.BlueprintLike | None = None,
                   name: str | None = None, about: str | None = None) -> StageRecording:
    """A recording streamed to ``path`` (``.rrd``) with the stage's default blueprint.

    Parameters
    ----------
    app_id : str
        Application id (see :func:`stage_app_id`); blueprints belong to it.
    recording_id : str
        Recording id, e.g. ``"shelf_pick-t0-run3"``.
    path : path-like
        Destination ``.rrd``; written atomically (see :class:`StageRecording`).
    stage : str, optional
        One of :data:`ertchd.record.STAGES`: uses :func:`blueprint_for` ``(stage)`` as the
        default blueprint unless ``blueprint`` is given.
    blueprint : rerun.blueprint.Blueprint, optional
        Default blueprint.
    name : str, optional
        The recording's name, which the viewer lists it by (``send_recording_name``), e.g.
        ``"demonstrations box_place-rgb"``.
    about : str, optional
        Markdown saying what the recording shows, logged as a static TextDocument at
        :data:`~ertchd.record._blueprints.ABOUT` (every stage's blueprint has a view of it).

    Returns
    -------
    StageRecording
        Use it as a context manager, or call :meth:`StageRecording.close`.

    Examples
    --------
    >>> with open_recording(stage_app_id("feature"), "t0", "feature.rrd", stage="feature") as rec:
    ...     log_feature(rec, raw, filtered, mean)                       # doctest: +SKIP
    """
    if blueprint is None and stage is not None:
        blueprint = blueprint_for(stage)
    path = Path(path)
    rec = StageRecording(app_id, recording_id=recording_id)
    rec.path = path
    rec._tmp = temp_sibling(path)
    try:
        rec.save(rec._tmp, default_blueprint=blueprint)
        if name:
            rec.send_recording_name(name)
        if about:
            log_about(rec, about)
    except BaseException:
        rec.abort()
        raise
    return rec


def log_about(rec: rr.RecordingStream, text: str) -> None:
    """Log ``text`` (markdown) as the recording's "what you are looking at" panel: a static
    TextDocument at :data:`~ertchd.record._blueprints.ABOUT`, which every stage's blueprint shows."""
    rec.log(ABOUT, rr.TextDocument(text, media_type="text/markdown"), static=True)


# ----------------------------------------------------------------------------- pure helpers
def finite_runs(points: np.ndarray, min_len: int = 2) -> list[np.ndarray]:
    """Split a polyline at non-finite rows.

    Parameters
    ----------
    points : ndarray, shape (n, d)
    min_len : int
        Shortest run kept.

    Returns
    -------
    list of ndarray, each of shape (m, d) with m >= min_len
        The maximal runs of consecutive rows whose values are all finite.
    """
    points = np.asarray(points, dtype=float)
    ok = np.all(np.isfinite(points), axis=-1)
    runs, start = [], None
    for i, good in enumerate(np.append(ok, False)):
        if good and start is None:
            start = i
        elif not good and start is not None:
            if i - start >= min_len:
                runs.append(points[start:i])
            start = None
    return runs


def _check(x: object, shape: tuple[int | None, ...], what: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, arr.shape, strict=True)):
        want = "(" + ", ".join("·" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{what} must have shape {want}, got {arr.shape}")
    return arr


def _names(joint_names: Sequence[str] | None, n: int) -> list[str]:
    names = list(joint_names) if joint_names is not None else [f"j{i}" for i in range(n)]
    if len(names) != n:
        raise ValueError(f"{len(names)} joint names for {n} joints")
    return names


def _log_skeleton(rec: rr.RecordingStream, entity: str, pts: np.ndarray, names: list[str],
                  color: tuple[int, ...], points: type, strips: type, radius: float,
                  show_labels: bool = True) -> None:
    """Points of the finite joints and the limb polyline (split at missing joints)."""
    ok = np.all(np.isfinite(pts), axis=1)
    idx = np.flatnonzero(ok)
    rec.log(f"{entity}/joints", points(pts[idx], colors=[color], radii=radius,
                                       labels=[names[i] for i in idx], keypoint_ids=idx,
                                       show_labels=show_labels))
    rec.log(f"{entity}/limb", strips(finite_runs(pts), colors=[color], radii=radius / 2))


# ----------------------------------------------------------------------------- demonstrations
def log_video_frames(rec: rr.RecordingStream, frames: Iterable[np.ndarray | None] | None,
                     skeleton_2d: np.ndarray | None, fps: float, *, entity: str = "video",
                     joint_names: Sequence[str] | None = None, t0: float = 0.0,
                     jpeg_quality: int | None = 85) -> int:
    """Log an RGB video with its 2D skeleton on the timelines ``frame`` and ``time``.

    Parameters
    ----------
    rec : rerun.RecordingStream
    frames : iterable of ndarray (H, W, 3) uint8 **RGB**, or None
        Video frames; a ``None`` item (unreadable frame) logs no image. ``None``: skeleton only.
    skeleton_2d : ndarray, shape (T, J, 2), or None
        Pixel coordinates (x right, y down) of J joints per frame; NaN marks a missing joint.
    fps : float
        Frame rate: frame i is at ``time = t0 + i / fps`` s.
    entity : str
        Root entity: ``{entity}/frame`` (image), ``{entity}/skeleton/joints`` (Points2D),
        ``{entity}/skeleton/limb`` (LineStrips2D).
    joint_names : sequence of str, optional
        Labels of the J joints (e.g. shoulder, elbow, wrist, hand).
    jpeg_quality : int or None
        Store frames as JPEG of this quality (compact ``EncodedImage``); None: raw images.

    Returns
    -------
    int
        Number of frames logged (images or skeletons).
    """
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    sk = None if skeleton_2d is None else _check(skeleton_2d, (None, None, 2), "skeleton_2d")
    names = _names(joint_names, sk.shape[1]) if sk is not None else []
    if frames is None and sk is None:
        raise ValueError("nothing to log: frames and skeleton_2d are both None")
    frame_iter = iter(frames) if frames is not None else None
    n_sk = len(sk) if sk is not None else None
    i = 0
    while True:
        frame = None
        if frame_iter is not None:
            try:
                frame = next(frame_iter)
            except StopIteration:
                break
        elif i >= n_sk:  # type: ignore[operator]
            break
        rec.set_time("frame", sequence=i)
        rec.set_time("time", duration=t0 + i / fps)
        if frame is not None:
            img = np.asarray(frame)
            if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] != 3:
                raise ValueError(f"frame {i}: expected RGB uint8 (H, W, 3), got {img.dtype} {img.shape}")
            image = rr.Image(img, color_model="RGB")
            rec.log(f"{entity}/frame", image.compress(jpeg_quality) if jpeg_quality else image)
        if sk is not None:
            if i >= len(sk):
                raise ValueError(f"more video frames than skeleton frames ({len(sk)})")
            _log_skeleton(rec, f"{entity}/skeleton", sk[i], names, TRACKED_COLOR, rr.Points2D,
                          rr.LineStrips2D, -5.0)  # negative radii: UI points, whatever the image size
        i += 1
    if sk is not None and i != len(sk):
        raise ValueError(f"{i} video frames but {len(sk)} skeleton frames")
    return i


def log_tracks_3d(rec: rr.RecordingStream, t: np.ndarray, tracked: np.ndarray,
                  truth: np.ndarray | None = None, *, entity: str = "tracks",
                  joint_names: Sequence[str] | None = None) -> None:
    """Log 3D joint tracks (and ground truth) on the timeline ``time``.

    Parameters
    ----------
    t : ndarray, shape (T,)
        Time stamps in s.
    tracked : ndarray, shape (T, J, 3)
        Tracked joint positions in m; NaN marks a gap.
    truth : ndarray, shape (T, J, 3), optional
        Ground truth of a synthetic demonstration.
    entity : str
        ``{entity}/tracked`` and ``{entity}/truth``, each with ``joints`` (Points3D),
        ``limb`` (LineStrips3D, per time) and ``trails`` (static LineStrips3D, one per joint
        and gap-free run). The first path component (e.g. ``tracks``) gets the task frame's
        view coordinates (z up). Labels (joint names) are stored but not drawn: with several
        demonstrations side by side they would cover the tracks.
    """
    t = _check(t, (None,), "t")
    series = {"tracked": (_check(tracked, (len(t), None, 3), "tracked"), TRACKED_COLOR)}
    if truth is not None:
        series["truth"] = (_check(truth, (len(t), series["tracked"][0].shape[1], 3), "truth"), TRUTH_COLOR)
    names = _names(joint_names, series["tracked"][0].shape[1])
    rec.log(entity.strip("/").split("/")[0], rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for kind, (arr, color) in series.items():
        strips, labels = [], []
        for j, name in enumerate(names):
            runs = finite_runs(arr[:, j])
            strips += runs
            labels += [name] * len(runs)
        rec.log(f"{entity}/{kind}/trails", rr.LineStrips3D(strips, colors=[color[:3] + (90,)], radii=0.0015,
                                                           labels=labels, show_labels=False), static=True)
    for i, ti in enumerate(t):
        rec.set_time("time", duration=float(ti))
        for kind, (arr, color) in series.items():
            _log_skeleton(rec, f"{entity}/{kind}", arr[i], names, color, rr.Points3D, rr.LineStrips3D, 0.012,
                          show_labels=False)


# ----------------------------------------------------------------------------- time series
_Group = tuple[str, np.ndarray, tuple[int, ...], float]
"""(series name, values (n, d), colour, line width)."""

def _series(rec: rr.RecordingStream, path: str, values: np.ndarray, timeline: str, color: tuple[int, ...],
            width: float, name: str) -> None:
    """Static style + one ``send_columns`` of the finite samples of a 1-D series."""
    idx = np.flatnonzero(np.isfinite(values))
    rec.log(path, rr.SeriesLines(colors=[color], widths=[width], names=[name]), static=True)
    if len(idx):
        rec.send_columns(path, indexes=[rr.TimeColumn(timeline, sequence=idx)],
                         columns=rr.Scalars.columns(scalars=values[idx]))


def _columns(columns: Sequence[str], d: int) -> list[str]:
    if len(columns) != d:
        raise ValueError(f"{len(columns)} column names for {d} dimensions")
    return list(columns)


def log_feature(rec: rr.RecordingStream, raw: np.ndarray | None, filtered: np.ndarray | None,
                mean: np.ndarray | None, *, columns: Sequence[str] = FEATURE_COLUMNS,
                entity: str = "feature") -> None:
    """Log feature trajectories as scalar series on the timeline ``phase`` (0..n-1).

    Parameters
    ----------
    raw : ndarray, shape (m, n, d), optional
        Per-demonstration trajectories before filtering (NaN gaps are skipped).
    filtered : ndarray, shape (m, n, d), optional
        After gap filling and the zero-phase low-pass.
    mean : ndarray, shape (n, d), optional
        The comprehensive feature trajectory (paper: n = 101, d = 5).
    columns : sequence of str
        Names of the d dimensions; entities are ``{entity}/{column}/raw_{i}``,
        ``…/filtered_{i}`` and ``…/mean``. The xyz part is also drawn in 3D under
        ``{entity}/path3d`` (static, task frame: z up).
    """
    groups: list[_Group] = []
    styles = (("raw", raw, RAW_COLOR, 1.0), ("filtered", filtered, FILTERED_COLOR, 1.5))
    for label, arr, color, width in styles:
        if arr is not None:
            a = _check(arr, (None, None, None), label)
            groups += [(f"{label}_{i}", a[i], color, width) for i in range(len(a))]
    if mean is not None:
        groups.append(("mean", _check(mean, (None, None), "mean"), MEAN_COLOR, 3.0))
    if not groups:
        raise ValueError("nothing to log: raw, filtered and mean are all None")
    _log_trajectory_groups(rec, groups, columns, entity, "path3d")


def _log_trajectory_groups(rec: rr.RecordingStream, groups: list[_Group], columns: Sequence[str], entity: str,
                           path3d: str) -> None:
    cols = _columns(columns, groups[0][1].shape[1])
    if cols[:3] == ["x", "y", "z"]:
        rec.log(f"{entity}/{path3d}", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for name, arr, color, width in groups:
        if arr.shape[1] != len(cols):
            raise ValueError(f"{name}: {arr.shape[1]} dimensions, expected {len(cols)}")
        for c, col in enumerate(cols):
            _series(rec, f"{entity}/{col}/{name}", arr[:, c], "phase", color, width, name)
        if cols[:3] == ["x", "y", "z"]:
            rec.log(f"{entity}/{path3d}/{name}", rr.LineStrips3D(finite_runs(arr[:, :3]), colors=[color],
                                                                 radii=0.001 * width), static=True)


def log_dmp_rollouts(rec: rr.RecordingStream, rollouts: np.ndarray, *, reference: np.ndarray | None = None,
                     columns: Sequence[str] = FEATURE_COLUMNS, entity: str = "dmp") -> None:
    """Log DMP rollouts as scalar series on the timeline ``phase``.

    Parameters
    ----------
    rollouts : ndarray, shape (k, n, d)
        k rollouts of n samples (paper: n = 101, d = 5), drawn green; entities
        ``{entity}/{column}/rollout_{j}``, xyz also in 3D under ``{entity}/paths`` (static).
    reference : ndarray, shape (n, d), optional
        The feature trajectory the DMPs were fitted to (``…/reference``).
    """
    r = _check(rollouts, (None, None, None), "rollouts")
    groups = [(f"rollout_{j}", r[j], ROLLOUT_COLOR, 1.5) for j in range(len(r))]
    if reference is not None:
        groups.append(("reference", _check(reference, (None, r.shape[2]), "reference"), MEAN_COLOR, 3.0))
    if not groups:
        raise ValueError("no rollouts")
    _log_trajectory_groups(rec, groups, columns, entity, "paths")




def log_experience_quality(rec: rr.RecordingStream, quality: dict[str, np.ndarray], *,
                           entity: str = "quality") -> None:
    """Per-experience joint-space measures (`ertchd.experience.experience_quality`), one static
    bar chart each (``{entity}/{key}``, one bar per experience, in database order): how far an
    experience travels against the straight line between its own ends, how much its wrist
    turns against itself, how near it passes the wrist singularity, how far its first steps
    move.  Static, so they show on any timeline."""
    for key, _, color in QUALITY_SERIES:
        values = np.nan_to_num(np.asarray(quality[key], dtype=float), posinf=0.0)
        rec.log(f"{entity}/{key}", rr.BarChart(values, color=color), static=True)


def log_joint_scalars(rec: rr.RecordingStream, path: np.ndarray, *, entity: str = "joints",
                      timeline: str = "waypoint", start: int = 0,
                      names: Sequence[str] = tuple(f"joint{i}" for i in range(1, 7))) -> None:
    """Log a joint path (k, 6) rad as one scalar series per joint (``{entity}/{name}``)."""
    q = _check(path, (None, len(names)), "path")
    seq = start + np.arange(len(q))
    for j, name in enumerate(names):
        color = JOINT_COLORS[j % len(JOINT_COLORS)]
        rec.log(f"{entity}/{name}", rr.SeriesLines(names=[name], widths=[2.0], colors=[color]), static=True)
        rec.send_columns(f"{entity}/{name}", indexes=[rr.TimeColumn(timeline, sequence=seq)],
                         columns=rr.Scalars.columns(scalars=q[:, j]))


# ----------------------------------------------------------------------------- statistics
DEFAULT_METRICS: tuple[str, ...] = ("success_rate", "mean_time_success", "mean_time_all", "mean_path_length",
                                    "mean_simplified_length", "mean_smoothness")
"""Columns of :func:`ertchd.bench.summary` charted by default (the paper's Fig. 8 and path quality)."""

PLANNER_COLORS: tuple[tuple[str, tuple[int, int, int, int]], ...] = (
    ("red", (214, 39, 40, 255)), ("blue", (31, 119, 180, 255)), ("green", (44, 160, 44, 255)),
    ("orange", (255, 127, 14, 255)), ("purple", (148, 103, 189, 255)), ("brown", (140, 86, 75, 255)),
    ("pink", (227, 119, 194, 255)), ("grey", (127, 127, 127, 255)))
"""(name, RGBA) of one colour per planner, in the table's order of first appearance; the names
go into the table's text, since the charts' legends (entity paths) would cover the bars."""


def statistics_metrics(table: pl.DataFrame, metrics: Sequence[str] | None = None) -> list[str]:
    """The metrics :func:`log_statistics` charts for ``table``.

    ``metrics`` if given (each must be a numeric column), else those of
    :data:`DEFAULT_METRICS` that the table has, else every numeric column.
    """
    numeric = [c for c, dt in table.schema.items() if dt.is_numeric()]
    if metrics is not None:
        bad = [m for m in metrics if m not in numeric]
        if bad:
            raise ValueError(f"not numeric columns of the table: {bad}")
        chosen = list(metrics)
    else:
        chosen = [m for m in DEFAULT_METRICS if m in numeric] or numeric
    if not chosen:
        raise ValueError("the statistics table has no numeric column")
    return chosen


def _markdown_table(table: pl.DataFrame, first: str, max_rows: int = 200) -> str:
    cols = list(table.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for row in table.head(max_rows).iter_rows():
        cells = [f"{v:.4g}" if isinstance(v, float) else "–" if v is None else str(v) for v in row]
        lines.append("| " + " | ".join(cells) + " |")
    if table.height > max_rows:
        lines.append(f"\n… {table.height - max_rows} more rows")
    return first + "\n\n" + "\n".join(lines)


def log_statistics(rec: rr.RecordingStream, table: pl.DataFrame, *, metrics: Sequence[str] | None = None,
                   entity: str = "statistics") -> list[str]:
    """Log a statistics table as static bar charts, one per metric.

    With a ``planner`` column the bars are grouped: one group per combination of the other
    label (non-numeric) columns (e.g. task × condition), one bar per planner in it, each planner
    in its own colour (:data:`PLANNER_COLORS`) under ``{entity}/{metric}/{planner}``. Group g
    is centred on x = g (bar of planner p of P at ``g + (p − (P − 1)/2) / (P + 1)``, width
    ``1 / (P + 1)``), so the x axis counts groups. Without it, bar i is row i
    (``{entity}/{metric}``).

    Parameters
    ----------
    table : polars.DataFrame
        One row per bar (e.g. per planner × task × condition); label columns are the non-numeric ones.
    metrics : sequence of str, optional
        Numeric columns to chart (default: :func:`statistics_metrics`). Nulls are charted as NaN.
    entity : str
        Also ``{entity}/table``: a markdown TextDocument of the charted values that names each group.

    Returns
    -------
    list of str
        The metrics charted (pass them to :func:`blueprint_for` ``("statistics", metrics=…)``).
    """
    if table.height == 0:
        raise ValueError("statistics table is empty")
    chosen = statistics_metrics(table, metrics)
    labels = [c for c, dt in table.schema.items() if not dt.is_numeric()]
    values = {m: table.get_column(m).cast(pl.Float64).fill_null(float("nan")).to_numpy() for m in chosen}
    if "planner" in labels:
        keys = [c for c in labels if c != "planner"]
        group_of = [" / ".join(str(v) for v in row) for row in table.select(keys).iter_rows()] if keys \
            else [""] * table.height
        groups = list(dict.fromkeys(group_of))
        planner_of = table.get_column("planner").cast(pl.Utf8).to_list()
        planners = list(dict.fromkeys(planner_of))
        P = len(planners)
        width = 1.0 / (P + 1)
        for m in chosen:
            for p, planner in enumerate(planners):
                bars = np.full(len(groups), np.nan)  # a group without this planner: no bar
                for r, (g, name) in enumerate(zip(group_of, planner_of, strict=True)):
                    if name == planner:
                        bars[groups.index(g)] = values[m][r]
                x = np.arange(len(groups)) + (p - (P - 1) / 2) * width
                rec.log(f"{entity}/{rr.escape_entity_path_part(m)}/{rr.escape_entity_path_part(planner)}",
                        rr.BarChart(bars, abscissa=x, widths=np.full(len(groups), width),
                                    color=PLANNER_COLORS[p % len(PLANNER_COLORS)][1]), static=True)
        colours = ", ".join(f"**{name}** {PLANNER_COLORS[p % len(PLANNER_COLORS)][0]}"
                            for p, name in enumerate(planners))
        legend = f"Bars: {colours}. Groups on the x axis: " + \
            "; ".join(f"**{i}** {g}" for i, g in enumerate(groups)) + "."
        shown = table.select(
            pl.Series("group", [groups.index(g) for g in group_of]), *labels,
            *[c for c in ("n", "n_success") if c in table.columns and c not in chosen], *chosen)
    else:
        for m in chosen:
            rec.log(f"{entity}/{rr.escape_entity_path_part(m)}", rr.BarChart(values[m]), static=True)
        legend = "Bar i is row i."
        shown = table.select(pl.Series("bar", range(table.height)), *labels, *chosen)
    rec.log(f"{entity}/table", rr.TextDocument(_markdown_table(shown, legend), media_type="text/markdown"),
            static=True)
    return chosen
