"""Importers for skeleton tracks produced by other tools.

All importers return a validated tracks table (:data:`~ertchd.demo._tracks.TRACK_SCHEMA`,
channel ``"import"`` by default) in the task frame (x forward from the body, y to its left,
z up, metres). Missing detections become NaN gaps with confidence 0 (counted by
:func:`~ertchd.demo._tracks.validate_tracks`), never filled in; frame numbers missing
between the first and the last frame are gaps too.

Source frames and the default mapping to the task frame
-------------------------------------------------------
MediaPipe Pose world landmarks are metres with the origin at the hip centre and image-aligned
axes: x to the image right, y down, z away from the camera. For a demonstrator facing the
camera (image right = the person's left) the default mapping is::

    task_x = -z_mp      (towards the camera = forward from the body)
    task_y =  x_mp      (image right = the person's left)
    task_z = -y_mp      (up)

a proper rotation (det +1) with the task origin at the hip centre. OpenPose 3D keypoints are
in the reconstruction (camera) frame, also x right, y down, z forward, in millimetres; the
same rotation is applied after converting to metres, with the origin at the camera. Pass
``task_from_source`` (4×4, metres) to use any other placement, e.g. the inverse extrinsics of
a side camera.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import polars as pl

from ._track_arrays import tracks_from_arrays
from ._tracks import DemoDataError, check_frame_rate, validate_tracks

__all__ = [
    "MEDIAPIPE_LANDMARKS",
    "OPENPOSE_BODY25",
    "TASK_FROM_IMAGE_AXES",
    "read_mediapipe_csv",
    "read_mediapipe_json",
    "read_openpose_json",
    "read_plain_csv",
]

#: MediaPipe Pose landmark index -> joint (right side).
MEDIAPIPE_LANDMARKS: dict[int, str] = {12: "shoulder", 14: "elbow", 16: "wrist"}
#: OpenPose BODY_25 keypoint index -> joint (right side).
OPENPOSE_BODY25: dict[int, str] = {2: "shoulder", 3: "elbow", 4: "wrist"}
#: Image-aligned axes (x right, y down, z away from the camera) -> task frame, person facing
#: the camera.
TASK_FROM_IMAGE_AXES = np.array(
    [[0.0, 0.0, -1.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)
_REQUIRED = ("elbow", "wrist")


def _transform(points: np.ndarray, task_from_source: np.ndarray | None) -> np.ndarray:
    m = TASK_FROM_IMAGE_AXES if task_from_source is None else np.asarray(task_from_source, float)
    if m.shape != (4, 4):
        raise ValueError("task_from_source must be a 4x4 matrix")
    return points @ m[:3, :3].T + m[:3, 3]


def utf8_problem(path: str | os.PathLike) -> str | None:
    """Why a text file is not UTF-8 (a UTF-8 BOM, as Excel's "CSV UTF-8" writes, is fine), or
    None: one line naming the file, the first bad byte, its offset and line, and the fix."""
    data = Path(path).read_bytes()
    try:
        data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        offset = exc.start + (3 if data.startswith(b"\xef\xbb\xbf") else 0)
        line = data.count(b"\n", 0, offset) + 1
        where = f"byte 0x{data[offset]:02x} at offset {offset} (line {line}) is not UTF-8"
        if b"\x00" in data[:4096]:  # NUL bytes: not text at all (a Parquet table, a spreadsheet)
            return f"{path}: not a text file ({where}); give the tracker's text output (CSV, JSON)"
        return f"{path}: {where} text; save the file as UTF-8 (Excel: \"CSV UTF-8\") or fix that byte"
    return None


def _require_text(path: Path) -> None:
    problem = utf8_problem(path)
    if problem is not None:
        raise DemoDataError(problem)


def _require_file(path: Path, what: str) -> None:
    if not path.exists():
        raise FileNotFoundError(f"{what} not found: {path}")
    if path.is_file() and path.stat().st_size == 0:
        raise DemoDataError(f"{path}: file is empty")


def _times(frames: np.ndarray, t: np.ndarray | None, fps: float | None, source: str) -> np.ndarray:
    if t is not None:
        return t
    if fps is None:
        raise DemoDataError(f"{source}: no time stamps ('t'); pass fps > 0")
    return frames.astype(np.float64) / check_frame_rate(fps, source, "fps")


def _check_increasing(values: np.ndarray, what: str, source: str) -> None:
    bad = np.flatnonzero(np.diff(values) <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise DemoDataError(
            f"{source}: {what} not strictly increasing at entry {i} ({values[i - 1]!r} then {values[i]!r})"
        )


def _frames_to_tracks(
    frame_ids: np.ndarray,
    t: np.ndarray,
    per_joint: Mapping[str, tuple[np.ndarray, np.ndarray, np.ndarray]],
    *,
    demo_id: str,
    task: str,
    target: int,
    channel: str,
    task_from_source: np.ndarray | None,
    scale: float,
    source: str,
) -> pl.DataFrame:
    """Assemble a tracks table from per-frame samples.

    ``frame_ids`` (F,) are the sorted frame numbers seen, ``t`` (F,) their time stamps;
    ``per_joint`` maps joint -> (frame ids (n,), xyz (n, 3) in source units, confidence (n,)).
    Frame numbers missing between the first and the last are gap rows for every joint, with
    time stamps interpolated from the frame numbers.
    """
    missing = [j for j in _REQUIRED if j not in per_joint or per_joint[j][0].size == 0]
    if missing:
        raise DemoDataError(f"{source}: missing joint(s) {missing}")
    frame_ids = np.asarray(frame_ids)
    full = np.arange(frame_ids[0], frame_ids[-1] + 1)
    t = np.interp(full, frame_ids, np.asarray(t, float))
    frame_ids = full
    joints, confs = {}, {}
    for name, (ids, xyz, c) in per_joint.items():
        pos = np.full((frame_ids.size, 3), np.nan)
        conf = np.zeros(frame_ids.size, np.float32)
        idx = np.searchsorted(frame_ids, ids)
        pos[idx] = _transform(np.asarray(xyz, float) * scale, task_from_source)
        conf[idx] = np.clip(np.nan_to_num(np.asarray(c, float), nan=0.0), 0.0, 1.0)
        joints[name] = pos
        confs[name] = conf
    df = tracks_from_arrays(demo_id, task, target, channel, t, joints, confs)
    tracks, _ = validate_tracks(df, source=source)
    return tracks


# --------------------------------------------------------------------------------------------
# MediaPipe
# --------------------------------------------------------------------------------------------
def read_mediapipe_csv(
    path: str | os.PathLike,
    *,
    demo_id: str | None = None,
    task: str = "",
    target: int = 0,
    fps: float | None = None,
    channel: str = "import",
    task_from_source: np.ndarray | None = None,
    min_visibility: float = 0.0,
) -> pl.DataFrame:
    """Import MediaPipe Pose world landmarks from a long-format CSV.

    Expected columns (one row per frame and landmark; other landmarks are ignored):

    ==========  =======  ==================================================================
    frame       int      frame index, strictly increasing per landmark
    t           float    time stamp (s); optional if ``fps`` is given (t = frame / fps)
    landmark    int      MediaPipe Pose index: 12 right shoulder, 14 right elbow (required),
                         16 right wrist (required)
    x, y, z     float    world coordinates (m, hip-centred, y down); empty/NaN = not detected
    visibility  float    optional, 0..1, becomes ``confidence``
    ==========  =======  ==================================================================

    A frame present for some landmarks but missing for another is a gap of the latter.

    Parameters
    ----------
    path : path-like
    demo_id : str, optional
        Default: the file stem.
    task, target, channel
        Identity columns.
    fps : float, optional
        Needed when there is no ``t`` column.
    task_from_source : numpy.ndarray, shape (4, 4), optional
        MediaPipe world -> task frame; default :data:`TASK_FROM_IMAGE_AXES`.
    min_visibility : float
        Samples with lower visibility become gaps.

    Returns
    -------
    polars.DataFrame
        Validated tracks table.
    """
    path = Path(path)
    _require_file(path, "MediaPipe CSV")
    _require_text(path)
    src = str(path)
    try:
        raw = pl.read_csv(path, infer_schema_length=10000, null_values=["", "NaN", "nan"])
    except Exception as exc:
        raise DemoDataError(f"{src}: corrupt CSV ({exc})") from exc
    need = ["frame", "landmark", "x", "y", "z"]
    miss = [c for c in need if c not in raw.columns]
    if miss:
        raise DemoDataError(
            f"{src}: missing column(s) {miss}; expected frame, t (or fps), landmark, x, y, z, visibility"
        )
    casts = {"frame": pl.Int64, "landmark": pl.Int64, "x": pl.Float64, "y": pl.Float64, "z": pl.Float64}
    if "t" in raw.columns:
        casts["t"] = pl.Float64
    if "visibility" in raw.columns:
        casts["visibility"] = pl.Float64
    try:
        raw = raw.with_columns([pl.col(c).cast(d, strict=True) for c, d in casts.items()])
    except Exception as exc:
        raise DemoDataError(f"{src}: non-numeric values in a numeric column ({exc})") from exc
    if raw.select(pl.col("frame").is_null().any() | pl.col("landmark").is_null().any()).item():
        raise DemoDataError(f"{src}: empty frame or landmark cell")
    if "visibility" not in raw.columns:
        raw = raw.with_columns(visibility=pl.lit(1.0))
    return _mediapipe_rows(
        raw, src, demo_id or path.stem, task, target, fps, channel, task_from_source, min_visibility
    )


def _mediapipe_rows(
    raw: pl.DataFrame,
    src: str,
    demo_id: str,
    task: str,
    target: int,
    fps: float | None,
    channel: str,
    task_from_source,
    min_visibility: float,
) -> pl.DataFrame:
    has_t = "t" in raw.columns
    frames_all = np.unique(raw["frame"].to_numpy())
    t = None
    if has_t:
        ft = raw.group_by("frame").agg(pl.col("t").first(), pl.col("t").n_unique().alias("n"))
        if ft.filter(pl.col("n") > 1).height:
            raise DemoDataError(f"{src}: one frame has several time stamps")
        ft = ft.sort("frame")
        t = ft["t"].to_numpy()
        if np.any(~np.isfinite(t)):
            raise DemoDataError(f"{src}: missing or non-finite time stamps")
        _check_increasing(t, "time stamps (ordered by frame)", src)
    per_joint = {}
    for lm, name in MEDIAPIPE_LANDMARKS.items():
        rows = raw.filter(pl.col("landmark") == lm)
        if rows.height == 0:
            continue
        ids = rows["frame"].to_numpy()
        _check_increasing(ids, f"frame numbers of landmark {lm} ({name})", src)
        if has_t:
            _check_increasing(rows["t"].to_numpy(), f"time stamps of landmark {lm}", src)
        xyz = rows.select("x", "y", "z").to_numpy().astype(float)
        vis = rows["visibility"].fill_null(0.0).to_numpy().astype(float)
        xyz[vis < min_visibility] = np.nan
        per_joint[name] = (ids, xyz, vis)
    for j, lm in (("elbow", 14), ("wrist", 16)):
        if j not in per_joint:
            raise DemoDataError(f"{src}: missing joint {j} (MediaPipe landmark {lm})")
    t = _times(frames_all, t, fps, src)
    return _frames_to_tracks(
        frames_all,
        t,
        per_joint,
        demo_id=demo_id,
        task=task,
        target=target,
        channel=channel,
        task_from_source=task_from_source,
        scale=1.0,
        source=src,
    )


def _load_json(path: Path) -> object:
    _require_text(path)
    try:
        return json.loads(path.read_text(encoding="utf-8-sig"))
    except json.JSONDecodeError as exc:
        raise DemoDataError(f"{path}: corrupt JSON ({exc})") from exc
    except UnicodeDecodeError as exc:
        raise DemoDataError(f"{path}: not a text/JSON file ({exc})") from exc
    except RecursionError:
        raise DemoDataError(f"{path}: JSON nested too deeply to read; give the tracker's own "
                            "output (a few levels deep)") from None


def read_mediapipe_json(
    path: str | os.PathLike,
    *,
    demo_id: str | None = None,
    task: str = "",
    target: int = 0,
    fps: float | None = None,
    channel: str = "import",
    task_from_source: np.ndarray | None = None,
    min_visibility: float = 0.0,
) -> pl.DataFrame:
    """Import MediaPipe Pose world landmarks from JSON.

    Expected layout (``t`` optional when ``fps`` is given here or at the top level)::

        {"fps": 60.0,
         "frames": [{"frame": 0, "t": 0.0,
                     "world_landmarks": [{"x": .., "y": .., "z": .., "visibility": ..},
                                         ... 33 entries, or [x, y, z, visibility] lists]},
                    {"frame": 1, "t": 0.0167, "world_landmarks": null},   # no person: gap
                    ...]}

    ``world_landmarks`` is the serialised ``results.pose_world_landmarks.landmark`` list of
    ``mediapipe.solutions.pose`` (index 12 right shoulder, 14 right elbow, 16 right wrist).
    Parameters and coordinate mapping as :func:`read_mediapipe_csv`.
    """
    path = Path(path)
    _require_file(path, "MediaPipe JSON")
    src = str(path)
    doc = _load_json(path)
    if not isinstance(doc, dict) or not isinstance(doc.get("frames"), list):
        raise DemoDataError(f"{src}: expected an object with a 'frames' list")
    fps = fps if fps is not None else doc.get("fps")
    rows: dict[str, list] = {k: [] for k in ("frame", "t", "landmark", "x", "y", "z", "visibility")}
    frames_seen = []
    for k, fr in enumerate(doc["frames"]):
        if not isinstance(fr, dict) or "frame" not in fr:
            raise DemoDataError(f"{src}: frames[{k}] must be an object with a 'frame' index")
        frames_seen.append((int(fr["frame"]), fr.get("t")))
        lms = fr.get("world_landmarks", fr.get("landmarks"))
        if not lms:
            continue
        for lm in MEDIAPIPE_LANDMARKS:
            if lm >= len(lms):
                raise DemoDataError(f"{src}: frames[{k}] has {len(lms)} landmarks, need 33")
            v = lms[lm]
            try:
                if isinstance(v, dict):
                    x, y, z = (float(v[a]) if v.get(a) is not None else np.nan for a in "xyz")
                    vis = float(v.get("visibility", 1.0))
                else:
                    x, y, z = (float(a) if a is not None else np.nan for a in v[:3])
                    vis = float(v[3]) if len(v) > 3 else 1.0
            except (KeyError, TypeError, ValueError, IndexError) as exc:
                raise DemoDataError(f"{src}: frames[{k}] landmark {lm} malformed ({exc})") from exc
            for key, val in zip(rows, (int(fr["frame"]), fr.get("t"), lm, x, y, z, vis), strict=True):
                rows[key].append(val)
    if not frames_seen:
        raise DemoDataError(f"{src}: no frames")
    ids = np.array([f for f, _ in frames_seen])
    _check_increasing(ids, "frame numbers", src)
    has_t = all(tt is not None for _, tt in frames_seen)
    t_all = None
    if has_t:
        t_all = np.array([float(tt) for _, tt in frames_seen])
        _check_increasing(t_all, "time stamps", src)
    per_joint = {}
    for lm, name in MEDIAPIPE_LANDMARKS.items():
        sel = [i for i, v in enumerate(rows["landmark"]) if v == lm]
        if not sel:
            continue
        xyz = np.array([[rows[a][i] for a in "xyz"] for i in sel], float)
        vis = np.array([rows["visibility"][i] for i in sel], float)
        xyz[vis < min_visibility] = np.nan
        per_joint[name] = (np.array([rows["frame"][i] for i in sel]), xyz, vis)
    for j, lm in (("elbow", 14), ("wrist", 16)):
        if j not in per_joint:
            raise DemoDataError(f"{src}: missing joint {j} (MediaPipe landmark {lm}) in every frame")
    t = _times(ids, t_all, fps, src)
    return _frames_to_tracks(
        ids,
        t,
        per_joint,
        demo_id=demo_id or path.stem,
        task=task,
        target=target,
        channel=channel,
        task_from_source=task_from_source,
        scale=1.0,
        source=src,
    )


# --------------------------------------------------------------------------------------------
# OpenPose
# --------------------------------------------------------------------------------------------
_OP_NUM = re.compile(r"(\d+)(?:_keypoints)?\.json$")


def read_openpose_json(
    path: str | os.PathLike,
    *,
    fps: float,
    demo_id: str | None = None,
    task: str = "",
    target: int = 0,
    channel: str = "import",
    task_from_source: np.ndarray | None = None,
    min_confidence: float = 0.0,
) -> pl.DataFrame:
    """Import OpenPose BODY_25 3D keypoints from per-frame JSON files.

    Each file (``<name>_<frame>_keypoints.json``, frame number from the name, else the sorted
    order) holds ``{"people": [{"pose_keypoints_3d": [x, y, z, c] * 25, ...}, ...]}`` as
    written by OpenPose with ``--3d``; the first person is used. Indices: 2 RShoulder,
    3 RElbow (required), 4 RWrist (required). Units mm -> m. A keypoint with c == 0 (OpenPose
    writes zeros when not detected), ``c < min_confidence``, or a frame without people is a gap.

    Parameters
    ----------
    path : path-like
        Folder of JSON files (or a single JSON file).
    fps : float
        Frame rate; frame ``k`` is at ``k / fps``.
    demo_id : str, optional
        Default: the folder name.
    task_from_source : numpy.ndarray, shape (4, 4), optional
        OpenPose frame (metres) -> task frame; default :data:`TASK_FROM_IMAGE_AXES`.

    Returns
    -------
    polars.DataFrame
        Validated tracks table.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"OpenPose output not found: {path}")
    src = str(path)
    files = sorted(path.glob("*.json")) if path.is_dir() else [path]
    if not files:
        raise DemoDataError(f"{src}: no JSON files")
    nums = [_OP_NUM.search(f.name) for f in files]
    if all(nums):
        order = sorted(zip((int(m.group(1)) for m in nums), files, strict=True))
        ids = np.array([k for k, _ in order])
        files = [f for _, f in order]
        if np.unique(ids).size != ids.size:
            raise DemoDataError(f"{src}: duplicate frame numbers in file names")
    else:
        ids = np.arange(len(files))
    if fps is None:
        raise DemoDataError(f"{src}: fps > 0 is required for OpenPose JSON")
    fps = check_frame_rate(fps, src, "fps")
    pos = {name: np.full((len(files), 3), np.nan) for name in OPENPOSE_BODY25.values()}
    conf = {name: np.zeros(len(files)) for name in OPENPOSE_BODY25.values()}
    for k, f in enumerate(files):
        doc = _load_json(f)
        people = doc.get("people") if isinstance(doc, dict) else None
        if not isinstance(people, list):
            raise DemoDataError(f"{f}: expected an object with a 'people' list")
        if not people:
            continue
        kp = people[0].get("pose_keypoints_3d") if isinstance(people[0], dict) else None
        if kp is None:
            raise DemoDataError(f"{f}: no 'pose_keypoints_3d' (was OpenPose run with --3d?)")
        if len(kp) == 0:
            continue
        try:
            arr = np.asarray(kp, dtype=float).reshape(-1, 4)
        except (TypeError, ValueError) as exc:
            raise DemoDataError(f"{f}: pose_keypoints_3d must be 25 x [x, y, z, c] ({exc})") from exc
        if arr.shape[0] != 25:
            raise DemoDataError(f"{f}: pose_keypoints_3d has {arr.shape[0]} keypoints, BODY_25 needs 25")
        for idx, name in OPENPOSE_BODY25.items():
            x, y, z, c = arr[idx]
            if c > 0 and c >= min_confidence and np.all(np.isfinite((x, y, z))):
                pos[name][k] = (x, y, z)
                conf[name][k] = c
    per_joint = {n: (ids, pos[n], conf[n]) for n in pos}
    return _frames_to_tracks(
        ids,
        ids / float(fps),
        per_joint,
        demo_id=demo_id or (path.name if path.is_dir() else path.stem),
        task=task,
        target=target,
        channel=channel,
        task_from_source=task_from_source,
        scale=1e-3,
        source=src,
    )


# --------------------------------------------------------------------------------------------
# Plain CSV
# --------------------------------------------------------------------------------------------
def read_plain_csv(
    path: str | os.PathLike,
    *,
    demo_id: str | None = None,
    task: str = "",
    target: int = 0,
    channel: str = "import",
) -> pl.DataFrame:
    """Import a plain CSV already in the task frame.

    Columns: ``t`` (s), ``joint`` (shoulder | elbow | wrist | hand), ``x``, ``y``, ``z`` (m,
    task frame; empty or NaN = gap) and optionally ``confidence`` (0..1, default 1).
    Time stamps must be strictly increasing per joint.

    Returns
    -------
    polars.DataFrame
        Validated tracks table.
    """
    path = Path(path)
    _require_file(path, "CSV")
    _require_text(path)
    src = str(path)
    try:
        raw = pl.read_csv(path, infer_schema_length=10000, null_values=["", "NaN", "nan"])
    except Exception as exc:
        raise DemoDataError(f"{src}: corrupt CSV ({exc})") from exc
    miss = [c for c in ("t", "joint", "x", "y", "z") if c not in raw.columns]
    if miss:
        raise DemoDataError(f"{src}: missing column(s) {miss}; expected t, joint, x, y, z[, confidence]")
    if "confidence" not in raw.columns:
        raw = raw.with_columns(confidence=pl.lit(1.0))
    try:
        df = raw.select(
            pl.lit(demo_id or path.stem).alias("demo_id"),
            pl.lit(task).alias("task"),
            pl.lit(int(target), dtype=pl.Int64).alias("target"),
            pl.lit(channel).alias("channel"),
            pl.col("t").cast(pl.Float64, strict=True),
            pl.col("joint").cast(pl.String),
            *(pl.col(c).cast(pl.Float64, strict=True) for c in "xyz"),
            pl.col("confidence").cast(pl.Float64, strict=True).fill_null(0.0).cast(pl.Float32),
        )
    except Exception as exc:
        raise DemoDataError(f"{src}: non-numeric values in a numeric column ({exc})") from exc
    tracks, _ = validate_tracks(df, source=src)
    return tracks
