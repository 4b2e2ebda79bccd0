"""MCAP recordings: Foxglove well-known schemas (protobuf) plus ``ertchd.*`` JSON messages.

Encodings
---------
* Poses, transforms, scenes, joint states and images use the Foxglove schemas encoded as
  **protobuf** (``foxglove.PoseInFrame``, ``foxglove.PosesInFrame``, ``foxglove.FrameTransforms``,
  ``foxglove.SceneUpdate``, ``foxglove.JointStates``, ``foxglove.CompressedImage``), serialised
  with ``foxglove-sdk``'s message classes and written with the ``mcap`` writer.  Foxglove reads
  them natively, and ``rerun mcap convert`` (0.41) turns FrameTransforms into ``Transform3D``,
  Pose(s)InFrame into ``InstancePoses3D`` + ``CoordinateFrame`` and CompressedImage into
  ``EncodedImage``; SceneUpdate and JointStates are kept as reflected protobuf structs.  Rerun
  decodes Foxglove schemas only in protobuf: the same schemas in JSON arrive as raw bytes.
* Everything else (feature trajectories, DMP rollouts, experience summaries, trial rows,
  statistics) is JSON with a JSON Schema (schema encoding ``jsonschema``, message encoding
  ``json``), see :data:`ertchd.record._json.JSON_SCHEMAS`.

Conventions: timestamps are integer **nanoseconds** (``log_time`` = ``publish_time`` = the
Foxglove ``timestamp`` field); quaternions are **xyzw** (Foxglove, PyBullet and Rerun order);
frames default to ``base_link``, the robot base frame the scenes are given in.

A :class:`McapRecorder` writes to a temporary file beside ``path`` and moves it into place
when it closes without error; on error the temporary file is removed.
"""

from __future__ import annotations

import json
import operator
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import IO, Any, NamedTuple

import cv2
import foxglove.messages as fm
import numpy as np
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from ertchd._io import temp_sibling
from ertchd.record._json import dumps, json_schema
from ertchd.robot import fk

__all__ = ["JOINT_NAMES", "McapRecorder", "TopicSummary", "read_mcap_json", "read_mcap_metadata",
           "read_mcap_summary"]

JOINT_NAMES: tuple[str, ...] = tuple(f"joint{i}" for i in range(1, 7))
"""Joint names of the Elfin 5 (as in the URDF), used in joint-state messages."""

BASE_FRAME = "base_link"
_LIBRARY = "ertchd.record"


class TopicSummary(NamedTuple):
    """What one MCAP topic holds."""

    schema: str
    """Schema name, e.g. ``foxglove.PoseInFrame`` or ``ertchd.FeatureTrajectory``."""
    encoding: str
    """Message encoding: ``protobuf`` or ``json``."""
    count: int
    """Number of messages."""


# ----------------------------------------------------------------------------- pure helpers
def _ns(t: Any, what: str = "t") -> int:
    try:
        value = operator.index(t)
    except TypeError as exc:
        raise TypeError(f"{what} must be an integer number of nanoseconds, got {t!r}") from exc
    if value < 0:
        raise ValueError(f"{what} must be >= 0 ns, got {value}")
    return value


def _array(x: Any, shape: tuple[int | None, ...], what: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    ok = arr.ndim == len(shape) and all(s is None or s == n for s, n in zip(shape, arr.shape, strict=True))
    if not ok:
        want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{what} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} contains NaN or infinite values")
    return arr


def _unit_quaternions(q: Any, what: str) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    norms = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(norms < 1e-9):
        raise ValueError(f"{what} has a zero quaternion")
    return q / norms


def foxglove_timestamp(t_ns: int) -> fm.Timestamp:
    """A Foxglove ``Timestamp`` (sec, nsec) from integer nanoseconds."""
    sec, nsec = divmod(_ns(t_ns), 1_000_000_000)
    return fm.Timestamp(sec, nsec)


def _vector3(position: Any, what: str = "position") -> fm.Vector3:
    p = _array(position, (3,), what)
    return fm.Vector3(x=p[0], y=p[1], z=p[2])


def _quaternion(quaternion_xyzw: Any, what: str = "quaternion_xyzw") -> fm.Quaternion:
    q = _unit_quaternions(_array(quaternion_xyzw, (4,), what), what)
    return fm.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])


def foxglove_pose(position: Any, quaternion_xyzw: Any) -> fm.Pose:
    """A Foxglove ``Pose`` from a position (3,) in m and a quaternion (4,) in **xyzw** order."""
    return fm.Pose(position=_vector3(position), orientation=_quaternion(quaternion_xyzw))


def _color(rgba: Sequence[float]) -> fm.Color:
    r, g, b, a = (float(c) for c in rgba)
    return fm.Color(r=r, g=g, b=b, a=a)


def _shape_primitive(shape: Any) -> tuple[str, Any]:
    """(field, primitive) of a :class:`ertchd.world.Shape`: boxes → CubePrimitive (full
    extents), cylinders → CylinderPrimitive (bounding box 2r × 2r × length, axis = local z)."""
    pose = foxglove_pose(shape.position, shape.quaternion_xyzw)
    if shape.kind == "box":
        sx, sy, sz = shape.size
        return "cubes", fm.CubePrimitive(pose=pose, size=fm.Vector3(x=sx, y=sy, z=sz),
                                         color=_color(shape.rgba))
    if shape.kind == "cylinder":
        r, length = shape.size[0], shape.size[1]
        return "cylinders", fm.CylinderPrimitive(
            pose=pose, size=fm.Vector3(x=2 * r, y=2 * r, z=length), bottom_scale=1.0,
            top_scale=1.0, color=_color(shape.rgba))
    raise ValueError(f"shape {shape.name!r}: unknown kind {shape.kind!r}")


def _entity(entity_id: str, shapes: Iterable[Any], t: int, frame_id: str, frame_locked: bool,
            meta: Mapping[str, str]) -> fm.SceneEntity:
    fields: dict[str, list[Any]] = {"cubes": [], "cylinders": []}
    for s in shapes:
        field, prim = _shape_primitive(s)
        fields[field].append(prim)
    return fm.SceneEntity(
        timestamp=foxglove_timestamp(t), frame_id=frame_id, id=entity_id, frame_locked=frame_locked,
        metadata=[fm.KeyValuePair(key=k, value=v) for k, v in meta.items()], **fields)


def scene_update(scene: Any, t: int = 0, frame_id: str = BASE_FRAME,
                 held_frame_id: str = "tcp") -> fm.SceneUpdate:
    """A Foxglove ``SceneUpdate`` of a :class:`ertchd.world.SceneSpec`.

    One entity per static shape (id = shape name, in ``frame_id``) and, if the scene has a
    held object, one frame-locked entity ``held/{name}`` in ``held_frame_id`` (the TCP).
    """
    entities = [
        _entity(s.name, [s], t, frame_id, False,
                {"kind": s.kind, "movable": str(s.movable).lower(), "tags": ",".join(s.tags),
                 "scene": scene.name, "task": scene.task, "variant": scene.variant})
        for s in scene.shapes
    ]
    if scene.held_object is not None:
        entities.append(_entity(f"held/{scene.held_object.name}", scene.held_object.shapes, t,
                                held_frame_id, True, {"kind": "held_object"}))
    return fm.SceneUpdate(entities=entities)


def jpeg_bytes(bgr: np.ndarray, quality: int = 90) -> bytes:
    """JPEG encoding of a BGR (H, W, 3) or grey (H, W) uint8 image."""
    img = np.asarray(bgr)
    if img.dtype != np.uint8 or not (img.ndim == 2 or (img.ndim == 3 and img.shape[2] == 3)):
        raise ValueError(f"image must be uint8 of shape (H, W, 3) or (H, W), got {img.dtype} {img.shape}")
    ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:  # pragma: no cover - OpenCV fails only on empty images
        raise ValueError("JPEG encoding failed")
    return buf.tobytes()


# ----------------------------------------------------------------------------- the recorder
class McapRecorder:
    """Write one ``.mcap`` file: Foxglove protobuf schemas plus ``ertchd.*`` JSON messages.

    Parameters
    ----------
    path : path-like
        Destination. Written under a temporary name in the same folder and moved into place
        by :meth:`close` (or on leaving the ``with`` block without an exception).
    compression : {"zstd", "lz4", "none"}
        Chunk compression.
    chunk_size : int
        Target chunk size in bytes.

    Examples
    --------
    >>> with McapRecorder("demo.mcap") as rec:                       # doctest: +SKIP
    ...     rec.log_pose("/demo/d0/wrist", 0, [0.4, 0.0, 0.3], [0, 0, 0, 1])
    ...     rec.log_json("/feature/mean", "ertchd.FeatureTrajectory",
    ...                  {"columns": ["x", "y", "z", "pitch", "yaw"], "values": feature})

    Notes
    -----
    One topic has one schema: logging a second schema on a topic raises ``ValueError``.
    Times are integer nanoseconds; quaternions are xyzw.
    """

    def __init__(self, path: str | os.PathLike, *, compression: str = "zstd",
                 chunk_size: int = 1 << 20) -> None:
        kinds = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
        if compression not in kinds:
            raise ValueError(f"compression must be one of {sorted(kinds)}, got {compression!r}")
        self.path = Path(path)
        self._compression = kinds[compression]
        self._chunk_size = int(chunk_size)
        self._tmp: Path | None = None
        self._file: IO[bytes] | None = None
        self._writer: Writer | None = None
        self._schemas: dict[tuple[str, str], int] = {}
        self._channels: dict[str, tuple[int, str, str]] = {}
        self._counts: dict[str, int] = {}

    # ------------------------------------------------------------------ lifecycle
    def open(self) -> McapRecorder:
        """Start writing (called by ``__enter__``)."""
        if self._writer is not None:
            raise RuntimeError(f"{self.path} is already open")
        self._tmp = temp_sibling(self.path)
        try:
            self._file = open(self._tmp, "wb")  # noqa: SIM115 - closed in close()/abort()
            self._writer = Writer(self._file, chunk_size=self._chunk_size, compression=self._compression)
            self._writer.start(profile="", library=_LIBRARY)
        except BaseException:
            self.abort()
            raise
        return self

    def close(self) -> Path:
        """Finish the file and move it onto :attr:`path`; returns the path."""
        writer = self._require()
        try:
            writer.finish()
            assert self._file is not None
            self._file.close()
            os.replace(self._tmp, self.path)  # type: ignore[arg-type]
        except BaseException:
            self.abort()
            raise
        self._writer = self._file = self._tmp = None
        return self.path

    def abort(self) -> None:
        """Discard everything written so far (idempotent); :attr:`path` is left untouched."""
        if self._file is not None:
            self._file.close()
        if self._tmp is not None:
            self._tmp.unlink(missing_ok=True)
        self._writer = self._file = self._tmp = None

    def __enter__(self) -> McapRecorder:
        return self.open()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far per topic."""
        return dict(self._counts)

    # ------------------------------------------------------------------ low level
    def _require(self) -> Writer:
        if self._writer is None:
            raise RuntimeError(f"McapRecorder({self.path}) is not open: use it in a with block")
        return self._writer

    def _channel(self, topic: str, schema_name: str, schema_encoding: str, schema_data: bytes,
                 message_encoding: str) -> int:
        writer = self._require()
        if not topic.startswith("/"):
            raise ValueError(f"topic must start with '/', got {topic!r}")
        known = self._channels.get(topic)
        if known is not None:
            cid, name, enc = known
            if (name, enc) != (schema_name, message_encoding):
                raise ValueError(f"topic {topic!r} already carries {name} ({enc}), "
                                 f"cannot log {schema_name} ({message_encoding})")
            return cid
        key = (schema_name, schema_encoding)
        sid = self._schemas.get(key)
        if sid is None:
            sid = writer.register_schema(schema_name, schema_encoding, schema_data)
            self._schemas[key] = sid
        cid = writer.register_channel(topic, message_encoding, sid)
        self._channels[topic] = (cid, schema_name, message_encoding)
        self._counts[topic] = 0
        return cid

    def _write(self, cid: int, topic: str, t: int, data: bytes) -> None:
        self._require().add_message(cid, t, data, t, sequence=self._counts[topic])
        self._counts[topic] += 1

    def log_foxglove(self, topic: str, t: int, message: Any) -> None:
        """Log any ``foxglove.messages`` object (protobuf) at ``t`` ns."""
        t = _ns(t)
        schema = type(message).get_schema()
        cid = self._channel(topic, schema.name, schema.encoding, bytes(schema.data), schema.encoding)
        self._write(cid, topic, t, bytes(message.encode()))

    # ------------------------------------------------------------------ Foxglove schemas
    def log_scene(self, scene_spec: Any, t: int = 0, *, topic: str = "/scene",
                  frame_id: str = BASE_FRAME) -> None:
        """Log a :class:`ertchd.world.SceneSpec` as one ``foxglove.SceneUpdate``.

        Boxes become ``CubePrimitive`` (size = full extents), cylinders ``CylinderPrimitive``
        (2r × 2r × length); poses are the shapes' positions and xyzw quaternions in
        ``frame_id``. The held object is a frame-locked entity in the ``tcp`` frame.
        """
        self.log_foxglove(topic, t, scene_update(scene_spec, _ns(t), frame_id))

    def log_pose(self, topic: str, t: int, position: Any, quaternion_xyzw: Any,
                 frame_id: str = BASE_FRAME) -> None:
        """Log one ``foxglove.PoseInFrame``: position (3,) m, quaternion (4,) **xyzw**."""
        t = _ns(t)
        self.log_foxglove(topic, t, fm.PoseInFrame(timestamp=foxglove_timestamp(t), frame_id=frame_id,
                                                   pose=foxglove_pose(position, quaternion_xyzw)))

    def log_poses(self, topic: str, t: int, positions: Any, quaternions_xyzw: Any,
                  frame_id: str = BASE_FRAME) -> None:
        """Log one ``foxglove.PosesInFrame``: positions (n, 3) m, quaternions (n, 4) **xyzw**."""
        t = _ns(t)
        p = _array(positions, (None, 3), "positions")
        q = _array(quaternions_xyzw, (len(p), 4), "quaternions_xyzw")
        poses = [foxglove_pose(a, b) for a, b in zip(p, q, strict=True)]
        self.log_foxglove(topic, t, fm.PosesInFrame(timestamp=foxglove_timestamp(t), frame_id=frame_id,
                                                    poses=poses))

    def log_transforms(self, topic: str, t: int,
                       transforms: Iterable[tuple[str, str, Any, Any]]) -> None:
        """Log one ``foxglove.FrameTransforms``.

        Parameters
        ----------
        transforms : iterable of (parent_frame, child_frame, translation (3,), quaternion_xyzw (4,))
            The pose of each child frame in its parent frame.
        """
        t = _ns(t)
        ts = foxglove_timestamp(t)
        out = []
        for parent, child, translation, quaternion in transforms:
            out.append(fm.FrameTransform(timestamp=ts, parent_frame_id=parent, child_frame_id=child,
                                         translation=_vector3(translation, "translation"),
                                         rotation=_quaternion(quaternion)))
        if not out:
            raise ValueError("log_transforms needs at least one transform")
        self.log_foxglove(topic, t, fm.FrameTransforms(transforms=out))

    def log_transform(self, topic: str, t: int, parent_frame: str, child_frame: str, translation: Any,
                      quaternion_xyzw: Any) -> None:
        """Log one frame transform (a ``foxglove.FrameTransforms`` with a single entry)."""
        self.log_transforms(topic, t, [(parent_frame, child_frame, translation, quaternion_xyzw)])

    def log_joint_path(self, topic: str, path: Any, t0: int = 0, dt: int = 100_000_000,
                       names: Sequence[str] = JOINT_NAMES, *, encoding: str = "protobuf") -> None:
        """Log a joint path (k, 6) in rad.

        Parameters
        ----------
        path : array_like, shape (k, 6)
            Joint angles; waypoint i is at ``t0 + i·dt`` ns.
        names : sequence of str
            Joint names, default ``joint1`` … ``joint6`` (the URDF's).
        encoding : {"protobuf", "json"}
            "protobuf": k ``foxglove.JointStates`` messages, one per waypoint (what Foxglove
            plots and Rerun reflects). "json": one ``ertchd.JointPath`` message at ``t0`` with
            the whole path, readable with the plain ``mcap`` reader (no protobuf needed).
        """
        t0, dt = _ns(t0, "t0"), _ns(dt, "dt")
        q = _array(path, (None, len(names)), "path")
        if len(q) == 0:
            raise ValueError("path is empty")
        if dt == 0 and len(q) > 1:
            raise ValueError("dt must be > 0 for a path of several waypoints")
        if encoding == "json":
            self.log_json(topic, "ertchd.JointPath", {"names": list(names), "positions": q, "t0_ns": t0,
                                                      "dt_ns": dt}, t0)
            return
        if encoding != "protobuf":
            raise ValueError(f'encoding must be "protobuf" or "json", got {encoding!r}')
        for i, row in enumerate(q):
            t = t0 + i * dt
            self.log_foxglove(topic, t, fm.JointStates(
                timestamp=foxglove_timestamp(t),
                joints=[fm.JointState(name=n, position=float(v)) for n, v in zip(names, row, strict=True)]))

    def log_tcp_frames(self, path: Any, t0: int = 0, dt: int = 100_000_000, *, topic: str = "/tf",
                       parent_frame: str = BASE_FRAME, child_frame: str = "tcp") -> None:
        """Log the TCP pose along a joint path (k, 6) as k ``foxglove.FrameTransforms``.

        The poses come from :func:`ertchd.robot.fk`; with them, Foxglove draws the scene's
        held object (a frame-locked entity in ``tcp``) moving with the robot.
        """
        from scipy.spatial.transform import Rotation


        t0, dt = _ns(t0, "t0"), _ns(dt, "dt")
        T = np.asarray(fk(_array(path, (None, 6), "path"))).reshape(-1, 4, 4)
        xyzw = Rotation.from_matrix(T[:, :3, :3]).as_quat()
        for i in range(len(T)):
            self.log_transform(topic, t0 + i * dt, parent_frame, child_frame, T[i, :3, 3], xyzw[i])

    def log_image(self, topic: str, t: int, bgr: np.ndarray, *, frame_id: str = "camera",
                  quality: int = 90) -> None:
        """Log a BGR (H, W, 3) uint8 frame as a JPEG ``foxglove.CompressedImage``."""
        t = _ns(t)
        self.log_foxglove(topic, t, fm.CompressedImage(timestamp=foxglove_timestamp(t), frame_id=frame_id,
                                                       data=jpeg_bytes(bgr, quality), format="jpeg"))

    # ------------------------------------------------------------------ JSON
    def log_json(self, topic: str, schema_name: str, obj: Any, t: int = 0, *,
                 schema: Mapping[str, Any] | None = None) -> None:
        """Log a JSON message of type ``schema_name`` at ``t`` ns.

        ``obj`` may hold numpy arrays, numpy scalars, polars DataFrames, dataclasses and bytes
        (base64); NaN becomes ``null``. The JSON Schema is ``schema``, the built-in one of
        :data:`ertchd.record._json.JSON_SCHEMAS`, or a permissive object schema.
        """
        t = _ns(t)
        payload = dumps(obj)
        if not payload.startswith(b"{"):
            raise ValueError(f"JSON messages must be objects, got {type(obj).__name__}")
        sdata = json.dumps(json_schema(schema_name, schema)).encode("utf-8")
        cid = self._channel(topic, schema_name, "jsonschema", sdata, "json")
        self._write(cid, topic, t, payload)

    # ------------------------------------------------------------------ metadata and attachments
    def add_metadata(self, name: str, data: Mapping[str, Any]) -> None:
        """Add a metadata record; non-string values are stored as JSON text."""
        record = {str(k): v if isinstance(v, str) else dumps(v).decode("utf-8") for k, v in data.items()}
        self._require().add_metadata(name, record)

    def add_attachment(self, name: str, data: bytes | str, media_type: str = "application/octet-stream",
                       t: int = 0) -> None:
        """Attach a file (e.g. the robot URDF, ``media_type="application/xml"``)."""
        t = _ns(t)
        raw = data.encode("utf-8") if isinstance(data, str) else bytes(data)
        self._require().add_attachment(create_time=t, log_time=t, name=name, media_type=media_type,
                                       data=raw)


# ----------------------------------------------------------------------------- reading back
def read_mcap_summary(path: str | os.PathLike) -> dict[str, TopicSummary]:
    """Topics of an MCAP file with their schema name, message encoding and message count.

    Every message is read with ``mcap.reader.make_reader(f).iter_messages()``; JSON messages
    are decoded (a malformed one raises ``ValueError`` naming its topic). Channels without
    messages are listed with count 0.
    """
    out: dict[str, TopicSummary] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is not None:
            for ch in summary.channels.values():
                schema = summary.schemas.get(ch.schema_id)
                out[ch.topic] = TopicSummary(schema.name if schema else "", ch.message_encoding, 0)
        for schema, channel, message in reader.iter_messages():
            if channel.message_encoding == "json":
                try:
                    json.loads(message.data)
                except ValueError as exc:
                    raise ValueError(f"{path}: topic {channel.topic!r} has a malformed JSON message "
                                     f"at {message.log_time} ns: {exc}") from exc
            prev = out.get(channel.topic)
            count = prev.count + 1 if prev else 1
            out[channel.topic] = TopicSummary(schema.name if schema else "", channel.message_encoding, count)
    return out


def read_mcap_json(path: str | os.PathLike, topic: str) -> list[tuple[int, Any]]:
    """The decoded JSON messages of ``topic`` as (log_time ns, object), in time order."""
    with open(path, "rb") as f:
        out = []
        for _, channel, message in make_reader(f).iter_messages(topics=[topic]):
            if channel.message_encoding != "json":
                raise ValueError(f"topic {topic!r} is {channel.message_encoding}, not json")
            out.append((message.log_time, json.loads(message.data)))
    return out


def read_mcap_metadata(path: str | os.PathLike) -> dict[str, dict[str, str]]:
    """The metadata records of an MCAP file, by name."""
    with open(path, "rb") as f:
        return {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}
