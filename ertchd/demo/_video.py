"""Video files and PNG sequences: writing frames and reading them back robustly.

Containers: ``.mp4`` is written with the MPEG-4 Part 2 codec (fourcc ``mp4v``), ``.avi`` with
Motion-JPEG (``MJPG``); both work in headless OpenCV builds (H.264 ``avc1`` does not). A path
without a suffix is a folder of ``frame_000000.png`` … files (lossless).
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ertchd._io import temp_sibling

from ._tracks import DemoDataError, check_frame_rate

__all__ = ["VideoSource", "open_video", "write_video"]

_FOURCC = {".mp4": "mp4v", ".avi": "MJPG", ".mkv": "MJPG"}
_PNG_RE = re.compile(r"(\d+)\.png$", re.IGNORECASE)


def write_video(
    frames: Iterable[np.ndarray],
    path: str | os.PathLike,
    fps: float,
    *,
    fourcc: str | None = None,
    quality: int | None = None,
) -> int:
    """Write BGR uint8 frames to a video file or a PNG-sequence folder.

    Parameters
    ----------
    frames : Iterable[numpy.ndarray]
        Frames of shape (H, W, 3), uint8, all the same size.
    path : path-like
        ``*.mp4`` / ``*.avi`` / ``*.mkv`` (lossy codec, see the module docstring) or a folder
        path without suffix (PNG sequence). Video files are written under a temporary name and
        moved into place atomically.
    fps : float
        Frame rate stored in the container.
    fourcc : str, optional
        Override the codec.
    quality : int, optional
        Encoder quality 1..100 (honoured by MJPG).

    Returns
    -------
    int
        Number of frames written.
    """
    path = Path(path)
    if path.suffix == "":
        path.mkdir(parents=True, exist_ok=True)
        n = 0
        for n, f in enumerate(frames, start=1):
            if not cv2.imwrite(str(path / f"frame_{n - 1:06d}.png"), _check_frame(f)):
                raise RuntimeError(f"could not write PNG into {path}")
        return n
    code = fourcc or _FOURCC.get(path.suffix.lower())
    if code is None:
        raise ValueError(f"unsupported video suffix {path.suffix!r}; use .mp4, .avi or .mkv")
    tmp = str(temp_sibling(path, keep_suffix=True))  # OpenCV picks the container by the suffix
    writer = None
    n = 0
    try:
        for f in frames:
            f = _check_frame(f)
            if writer is None:
                size = (f.shape[1], f.shape[0])
                writer = cv2.VideoWriter(tmp, cv2.VideoWriter_fourcc(*code), float(fps), size)
                if not writer.isOpened():
                    raise RuntimeError(f"OpenCV cannot write {code!r} video to {path}")
                if quality is not None:
                    writer.set(cv2.VIDEOWRITER_PROP_QUALITY, float(quality))
            elif (f.shape[1], f.shape[0]) != size:
                raise ValueError(
                    f"frame {n} has size {f.shape[1]}x{f.shape[0]}, expected {size[0]}x{size[1]}"
                )
            writer.write(f)
            n += 1
        if writer is None:
            raise ValueError("no frames to write")
        writer.release()
        writer = None
        os.replace(tmp, path)
    finally:
        if writer is not None:
            writer.release()
        Path(tmp).unlink(missing_ok=True)
    return n


def _check_frame(f: np.ndarray) -> np.ndarray:
    f = np.asarray(f)
    if f.dtype != np.uint8 or f.ndim != 3 or f.shape[2] != 3:
        raise ValueError(f"frames must be (H, W, 3) uint8, got {f.shape} {f.dtype}")
    return f


@dataclass
class VideoSource:
    """An opened video or PNG sequence.

    Attributes
    ----------
    path : pathlib.Path
    fps : float
        Frame rate (from the container, or given).
    n_expected : int
        Number of frames the container/folder announces.
    size : tuple[int, int] or None
        (width, height) of the first decodable frame.
    """

    path: Path
    fps: float
    n_expected: int
    size: tuple[int, int] | None
    _png: list[Path | None] | None = None

    @property
    def n_missing(self) -> int:
        """Frame numbers missing from a PNG sequence (yielded as gaps); 0 for containers."""
        return 0 if self._png is None else sum(p is None for p in self._png)

    def frames(self) -> Iterator[np.ndarray | None]:
        """Yield every frame in order; ``None`` for a frame that could not be decoded.

        For containers OpenCV cannot tell *where* a damaged frame was dropped; frames
        announced by the container but not delivered are yielded as ``None`` at the end.
        """
        if self._png is not None:
            for p in self._png:
                if p is None:  # a missing frame number: its time passes, nothing was seen
                    yield None
                    continue
                img = cv2.imread(str(p), cv2.IMREAD_COLOR)
                yield None if img is None or (img.shape[1], img.shape[0]) != self.size else img
            return
        cap = cv2.VideoCapture(str(self.path))
        n = 0
        try:
            while True:
                ok, img = cap.read()
                if not ok:
                    break
                n += 1
                good = img is not None and (img.shape[1], img.shape[0]) == self.size
                yield img if good else None
        finally:
            cap.release()
        for _ in range(max(self.n_expected - n, 0)):
            yield None


def open_video(path: str | os.PathLike, fps: float | None = None) -> VideoSource:
    """Open a video file or PNG-sequence folder with clear errors.

    Parameters
    ----------
    path : path-like
    fps : float, optional
        Frame rate; required for PNG sequences, overrides the container's otherwise.

    Returns
    -------
    VideoSource

    Raises
    ------
    FileNotFoundError
        Missing path.
    DemoDataError
        Empty file/folder, unreadable or corrupt video, no decodable frame, unknown frame rate.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"video not found: {path}")
    if path.is_dir():
        pngs = sorted(
            (p for p in path.iterdir() if _PNG_RE.search(p.name)),
            key=lambda p: int(_PNG_RE.search(p.name).group(1)),
        )
        if not pngs:
            raise DemoDataError(f"{path}: folder contains no numbered PNG frames")
        if fps is None:
            raise DemoDataError(f"{path}: a PNG sequence needs a frame rate (fps)")
        fps = check_frame_rate(fps, str(path), "fps")
        size = None
        for p in pngs:
            img = cv2.imread(str(p), cv2.IMREAD_COLOR)
            if img is not None:
                size = (img.shape[1], img.shape[0])
                break
        if size is None:
            raise DemoDataError(f"{path}: none of the {len(pngs)} PNG frames is readable")
        # Frame numbers are the time base: frame k is at (k - first) / fps, and numbers
        # missing in between are gaps, not skipped (skipping would compress time).
        numbers = [int(_PNG_RE.search(p.name).group(1)) for p in pngs]
        dup = next((a for a, b in zip(pngs, pngs[1:], strict=False)
                    if int(_PNG_RE.search(a.name).group(1)) == int(_PNG_RE.search(b.name).group(1))), None)
        if dup is not None:
            raise DemoDataError(f"{path}: two PNG files have frame number "
                                f"{int(_PNG_RE.search(dup.name).group(1))} ({dup.name} and another)")
        span = numbers[-1] - numbers[0] + 1
        if span > 10 * len(pngs) + 100:
            raise DemoDataError(f"{path}: frame numbers {numbers[0]}..{numbers[-1]} with only {len(pngs)} "
                                f"PNG files: {span - len(pngs)} frames would be gaps; check the numbering")
        by_number: list[Path | None] = [None] * span
        for k, p in zip(numbers, pngs, strict=True):
            by_number[k - numbers[0]] = p
        return VideoSource(path, float(fps), len(by_number), size, by_number)
    if path.stat().st_size == 0:
        raise DemoDataError(f"{path}: video file is empty (0 bytes)")
    cap = cv2.VideoCapture(str(path))
    try:
        if not cap.isOpened():
            raise DemoDataError(f"{path}: cannot open video (corrupt file or unsupported codec)")
        ok, img = cap.read()
        if not ok or img is None:
            raise DemoDataError(f"{path}: video has no decodable frames")
        n_exp = cap.get(cv2.CAP_PROP_FRAME_COUNT)
        c_fps = cap.get(cv2.CAP_PROP_FPS)
    finally:
        cap.release()
    if fps is None:
        if not (np.isfinite(c_fps) and c_fps > 0):
            raise DemoDataError(f"{path}: container has no frame rate; pass fps=")
        fps = check_frame_rate(c_fps, str(path), "the container's frame rate")
    else:
        fps = check_frame_rate(fps, str(path), "fps")
    n_exp = int(n_exp) if np.isfinite(n_exp) and n_exp > 0 else 0
    return VideoSource(path, float(fps), n_exp, (img.shape[1], img.shape[0]))
