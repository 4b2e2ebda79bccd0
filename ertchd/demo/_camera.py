"""Calibrated pinhole camera: intrinsics, extrinsics, projection and back-projection.

Camera frame (OpenCV): x right, y down, z forward (optical axis). ``camera_from_task`` maps
task-frame points (metres) to the camera frame; pixel (u, v) has its centre at integer
coordinates.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._tracks import check_frame_rate

__all__ = ["Camera", "intrinsics", "look_at", "side_camera"]


def intrinsics(width: int, height: int, hfov_deg: float) -> np.ndarray:
    """Pinhole intrinsics K, shape (3, 3), with square pixels and a centred principal point."""
    f = 0.5 * width / np.tan(0.5 * np.deg2rad(hfov_deg))
    return np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0, 0, 1.0]])


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray = (0.0, 0.0, 1.0)) -> np.ndarray:
    """``camera_from_task`` (4, 4) of a camera at ``eye`` looking at ``target`` (task frame)."""
    eye = np.asarray(eye, float)
    z = np.asarray(target, float) - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up, float))
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("viewing direction is parallel to 'up'")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    rot = np.stack([x, y, z])
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = -rot @ eye
    return out


@dataclass(frozen=True)
class Camera:
    """A calibrated camera.

    Attributes
    ----------
    K : numpy.ndarray, shape (3, 3)
        Intrinsics.
    camera_from_task : numpy.ndarray, shape (4, 4)
        Rigid transform task frame -> camera frame.
    width, height : int
        Image size (px).
    fps : float
        Frame rate of videos from this camera.
    """

    K: np.ndarray
    camera_from_task: np.ndarray
    width: int = 640
    height: int = 480
    fps: float = 60.0

    def __post_init__(self) -> None:
        k = np.asarray(self.K, float)
        m = np.asarray(self.camera_from_task, float)
        if k.shape != (3, 3) or m.shape != (4, 4):
            raise ValueError("K must be (3, 3) and camera_from_task (4, 4)")
        for name, v in (("width", self.width), ("height", self.height)):
            if isinstance(v, bool) or int(v) != v or not 1 <= v <= 100_000:
                raise ValueError(f"image {name} must be a positive number of pixels, got {v!r}")
        # A NaN or zero focal length would make every back-projected point NaN and the
        # tracker would blame the video ("all rows are NaN gaps"): refuse it here.
        for name, v in (("fx = K[0][0]", k[0, 0]), ("fy = K[1][1]", k[1, 1])):
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"focal length {name} must be finite and > 0 px, got {v!r}")
        for name, v, size in (("cx = K[0][2]", k[0, 2], self.width), ("cy = K[1][2]", k[1, 2], self.height)):
            if not (np.isfinite(v) and -size <= v <= 2 * size):
                raise ValueError(f"principal point {name} = {v!r} px lies far outside the "
                                 f"{self.width}x{self.height} image")
        if not np.isfinite(k[0, 1]) or k[1, 0] != 0.0 or not np.allclose(k[2], (0, 0, 1)):
            raise ValueError(f"K must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]], got {k.tolist()}")
        if not np.all(np.isfinite(m)):
            raise ValueError("camera_from_task contains NaN or infinite values")
        if not np.allclose(m[:3, :3] @ m[:3, :3].T, np.eye(3), atol=1e-6) or np.linalg.det(m[:3, :3]) < 0:
            raise ValueError("camera_from_task rotation is not orthonormal with det +1")
        if not np.allclose(m[3], (0, 0, 0, 1)):
            raise ValueError(f"camera_from_task last row must be (0, 0, 0, 1), got {m[3].tolist()}")

        check_frame_rate(self.fps, "camera", "fps")
        object.__setattr__(self, "K", k)
        object.__setattr__(self, "camera_from_task", m)

    @property
    def focal(self) -> float:
        """Geometric-mean focal length sqrt(fx fy) (px)."""
        return float(np.sqrt(self.K[0, 0] * self.K[1, 1]))

    @property
    def task_from_camera(self) -> np.ndarray:
        """Inverse extrinsics, shape (4, 4)."""
        r, t = self.camera_from_task[:3, :3], self.camera_from_task[:3, 3]
        out = np.eye(4)
        out[:3, :3] = r.T
        out[:3, 3] = -r.T @ t
        return out

    @property
    def position(self) -> np.ndarray:
        """Camera centre in the task frame, shape (3,)."""
        return self.task_from_camera[:3, 3].copy()

    @property
    def optical_axis(self) -> np.ndarray:
        """Viewing direction in the task frame, shape (3,)."""
        return self.camera_from_task[2, :3].copy()

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """Task-frame points (..., 3) -> camera-frame points (..., 3)."""
        p = np.asarray(points, float)
        return p @ self.camera_from_task[:3, :3].T + self.camera_from_task[:3, 3]

    def to_task(self, points: np.ndarray) -> np.ndarray:
        """Camera-frame points (..., 3) -> task-frame points (..., 3)."""
        m = self.task_from_camera
        return np.asarray(points, float) @ m[:3, :3].T + m[:3, 3]

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project task-frame points (..., 3) to pixels (..., 2) and depths Z (...,)."""
        pc = self.to_camera(points)
        z = pc[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.K[0, 0] * pc[..., 0] / z + self.K[0, 2]
            v = self.K[1, 1] * pc[..., 1] / z + self.K[1, 2]
        return np.stack([u, v], axis=-1), z

    def backproject(self, uv: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """Pixels (..., 2) at depths Z (...,) -> task-frame points (..., 3)."""
        uv = np.asarray(uv, float)
        z = np.asarray(depth, float)
        x = (uv[..., 0] - self.K[0, 2]) / self.K[0, 0] * z
        y = (uv[..., 1] - self.K[1, 2]) / self.K[1, 1] * z
        return self.to_task(np.stack([x, y, z], axis=-1))

    def to_dict(self) -> dict:
        """JSON-serialisable description."""
        return {
            "width": int(self.width),
            "height": int(self.height),
            "fps": float(self.fps),
            "K": self.K.tolist(),
            "camera_from_task": self.camera_from_task.tolist(),
        }

    @classmethod
    def from_dict(cls, d: dict) -> Camera:
        """Inverse of :meth:`to_dict`."""
        try:
            return cls(
                np.array(d["K"], float),
                np.array(d["camera_from_task"], float),
                int(d["width"]),
                int(d["height"]),
                float(d.get("fps", 60.0)),
            )
        except KeyError as exc:
            raise ValueError(f"invalid camera calibration: missing field {exc}") from exc
        except (TypeError, ValueError) as exc:
            raise ValueError(f"invalid camera calibration: {exc}") from exc

    def save(self, path: str | os.PathLike) -> Path:
        """Write :meth:`to_dict` as JSON."""
        path = Path(path)
        path.write_text(json.dumps(self.to_dict(), indent=2))
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> Camera:
        """Read a camera written by :meth:`save`.

        Raises
        ------
        ValueError
            Corrupt JSON or an invalid calibration (NaN/zero focal length, bad K or
            extrinsics, frame rate out of range); the message starts with the file's path.
        """
        try:
            d = json.loads(Path(path).read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path}: corrupt camera JSON ({exc})") from exc
        if not isinstance(d, dict):
            raise ValueError(f"{path}: invalid camera calibration: expected a JSON object")
        try:
            return cls.from_dict(d)
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from exc


def side_camera(
    target: np.ndarray = (0.35, -0.08, 1.22),
    distance: float = 2.5,
    azimuth_deg: float = 16.3,
    elevation_deg: float = 10.0,
    *,
    width: int = 640,
    height: int = 480,
    hfov_deg: float = 60.0,
    fps: float = 60.0,
) -> Camera:
    """A camera on the demonstrator's right, looking along +y at ``target``.

    The camera sits ``distance`` m from ``target``, turned ``azimuth_deg`` from the −y axis
    towards the front (+x) and raised ``elevation_deg``. Its optical axis — the axis on which
    monocular depth is least reliable — then projects mostly onto task y
    (cos az · cos el ≈ 0.95), partly onto x (sin az · cos el ≈ 0.28) and little onto z
    (sin el ≈ 0.17; the wrist sits above ``target``, so its rays dip less), close to the
    ratios of the paper's RGB errors (15.4 : 4.5 : 2.4 cm).
    """
    az, el = np.deg2rad(azimuth_deg), np.deg2rad(elevation_deg)
    target = np.asarray(target, float)
    offset = np.array([np.sin(az) * np.cos(el), -np.cos(az) * np.cos(el), np.sin(el)])
    eye = target + distance * offset
    return Camera(intrinsics(width, height, hfov_deg), look_at(eye, target), width, height, fps)
