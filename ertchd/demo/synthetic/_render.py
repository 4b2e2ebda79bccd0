"""Render a simulated demonstrator into RGB video frames (OpenCV/numpy).

The person is a set of 3D capsules (torso, neck, legs, both arms, hand) and spheres (head,
markers) rasterised with a per-pixel depth buffer from a calibrated pinhole camera, so a
marker that passes behind the body or the own arm is hidden. Markers are filled discs whose
image radius is the projection of a sphere of known radius, r = f·R / Z, shaded like a matte
sphere (darker towards the silhouette) and mounted on a matt black pad (1.8 R).

Image formation adds what makes tracking imperfect: motion blur (mean of sub-frame renders
over the exposure), optical defocus (Gaussian), read + shot noise, 8-bit quantisation and
optionally JPEG compression (video codecs add their own when writing, see :func:`write_video`).

:func:`render_frames` draws the body at the motion's one shoulder; :func:`render_demo_frames`
(the demonstrations' renderer) lets the torso, head and legs follow a moving shoulder.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass

import cv2
import numpy as np

from ertchd.demo._camera import Camera
from ertchd.demo._markers import DEFAULT_MARKER_RADIUS, MARKERS, MarkerSpec

from ._demonstrator import ArmMotion, Trial

__all__ = [
    "RenderSettings",
    "frame_times",
    "make_background",
    "marker_pixels",
    "render_demo_frames",
    "render_frame",
    "render_frames",
]

_SHIRT = (118, 104, 96)
_TROUSERS = (62, 56, 52)
_SKIN = (150, 172, 214)
_HAIR = (38, 44, 56)
_PAD = (28, 28, 30)  # matt black backing pad under each marker
_PAD_SCALE = 1.8  # pad radius / marker radius


@dataclass(frozen=True)
class RenderSettings:
    """Image-formation parameters.

    Attributes
    ----------
    marker_radius : float
        Radius of the spherical markers (m).
    exposure : float
        Shutter time (s), centred on the frame time.
    n_subframes : int
        Sub-frame renders averaged for motion blur (1 = no blur).
    defocus_sigma : float
        Gaussian optical blur (px); 0 disables.
    read_noise : float
        Gaussian read noise (8-bit DN, std).
    shot_noise : float
        Shot-noise gain: std = shot_noise · sqrt(intensity in DN).
    jpeg_quality : int or None
        JPEG-compress each frame in memory (quality 1..100); None = no compression here.
    background_seed : int
        Seed of the static room background.
    marker_rim : float
        Brightness of a marker at its silhouette relative to its centre (matte sphere lit
        from the camera side with ambient light): shade = rim + (1 - rim) · cos(incidence).
    """

    marker_radius: float = DEFAULT_MARKER_RADIUS
    exposure: float = 1.0 / 60.0
    n_subframes: int = 5
    defocus_sigma: float = 0.7
    read_noise: float = 2.5
    shot_noise: float = 0.35
    jpeg_quality: int | None = None
    background_seed: int = 7
    marker_rim: float = 0.65

    @classmethod
    def clean(cls, **kw) -> RenderSettings:
        """No blur, no noise, no compression (for geometric checks)."""
        base = dict(
            exposure=0.0, n_subframes=1, defocus_sigma=0.0, read_noise=0.0, shot_noise=0.0, jpeg_quality=None
        )
        base.update(kw)
        return cls(**base)


@dataclass(frozen=True)
class _Capsule:
    a: np.ndarray  # (3,) task frame
    b: np.ndarray
    ra: float  # m
    rb: float
    bgr: tuple[int, int, int]


@dataclass(frozen=True)
class _Sphere:
    c: np.ndarray
    r: float
    bgr: tuple[int, int, int]
    depth_offset: float = 0.0
    shade_floor: float = 0.55
    flat: bool = False  # a flat disc facing the camera (marker backing pad)


# --------------------------------------------------------------------------------------------
# Scene description
# --------------------------------------------------------------------------------------------
def _static_body(shoulder: np.ndarray) -> list[_Capsule | _Sphere]:
    """Torso, head, legs and the hanging left arm of a person facing +x."""
    s = np.asarray(shoulder, float)
    ls = s + (0.0, 0.38, 0.0)
    mid = 0.5 * (s + ls)
    hip_z = s[2] - 0.52
    foot_z = s[2] - 1.36
    parts: list[_Capsule | _Sphere] = []
    for dy in (-0.09, 0.0, 0.09):
        parts.append(
            _Capsule(mid + (0.0, dy, -0.06), np.array([mid[0], mid[1] + dy, hip_z]), 0.11, 0.105, _SHIRT)
        )
    parts.append(_Capsule(mid + (0.0, 0.0, 0.0), mid + (0.01, 0.0, 0.12), 0.055, 0.05, _SKIN))
    head = mid + (0.015, 0.0, 0.25)
    parts.append(_Sphere(head, 0.10, _SKIN))
    parts.append(_Sphere(head + (-0.03, 0.0, 0.03), 0.095, _HAIR))
    for dy in (-0.10, 0.10):
        hip = np.array([mid[0], mid[1] + dy, hip_z])
        knee = np.array([mid[0] + 0.02, mid[1] + dy * 1.05, 0.5 * (hip_z + foot_z)])
        foot = np.array([mid[0] + 0.01, mid[1] + dy * 1.1, foot_z])
        parts.append(_Capsule(hip, knee, 0.085, 0.065, _TROUSERS))
        parts.append(_Capsule(knee, foot, 0.065, 0.05, _TROUSERS))
    le = ls + (0.03, 0.05, -0.296)
    lw = le + (0.06, 0.0, -0.263)
    parts.append(_Capsule(ls, le, 0.05, 0.045, _SHIRT))
    parts.append(_Capsule(le, lw, 0.04, 0.03, _SKIN))
    parts.append(_Capsule(lw, lw + (0.01, 0.0, -0.09), 0.03, 0.025, _SKIN))
    return parts


def _arm_and_markers(
    joints: Mapping[str, np.ndarray],
    marker_radius: float,
    markers: tuple[MarkerSpec, ...],
    rim: float = 0.65,
) -> list[_Capsule | _Sphere]:
    """Right upper arm, forearm, hand and the markers at one instant (joints: (3,) each)."""
    parts: list[_Capsule | _Sphere] = [
        _Capsule(joints["shoulder"], joints["elbow"], 0.05, 0.045, _SHIRT),
        _Capsule(joints["elbow"], joints["wrist"], 0.04, 0.03, _SKIN),
        _Capsule(joints["wrist"], joints["hand"], 0.03, 0.022, _SKIN),
    ]
    for m in markers:
        c = joints[m.joint]
        pad = _Sphere(c, _PAD_SCALE * marker_radius, _PAD, m.skin_offset, 1.0, flat=True)
        ball = _Sphere(c, marker_radius, m.bgr, m.skin_offset + 1e-3, shade_floor=rim)
        parts += [pad, ball]
    return parts


# --------------------------------------------------------------------------------------------
# Rasterisation (pixel centres at integer coordinates)
# --------------------------------------------------------------------------------------------
def _box(cx0, cx1, cy0, cy1, shape, off) -> tuple[int, int, int, int] | None:
    oy, ox = off
    h, w = shape
    x0, x1 = max(int(np.floor(cx0)), ox), min(int(np.ceil(cx1)) + 1, ox + w)
    y0, y1 = max(int(np.floor(cy0)), oy), min(int(np.ceil(cy1)) + 1, oy + h)
    if x0 >= x1 or y0 >= y1:
        return None
    return x0, x1, y0, y1


def _composite(img, zbuf, off, box, cov, depth, rgb) -> None:
    oy, ox = off
    x0, x1, y0, y1 = box
    sub_i = img[y0 - oy : y1 - oy, x0 - ox : x1 - ox]
    sub_z = zbuf[y0 - oy : y1 - oy, x0 - ox : x1 - ox]
    m = (cov > 0.0) & (depth < sub_z)
    if not m.any():
        return
    c = cov[m][:, None]
    sub_i[m] = c * rgb[m] + (1.0 - c) * sub_i[m]
    hard = m & (cov >= 0.5)
    sub_z[hard] = depth[hard]


def _draw(prim, cam: Camera, img: np.ndarray, zbuf: np.ndarray, off=(0, 0)) -> None:
    fx = cam.K[0, 0]
    shape = img.shape[:2]
    if isinstance(prim, _Sphere):
        (uv,), (z,) = cam.project(prim.c[None])
        if z <= prim.r + 0.05:
            return
        r = fx * prim.r / z
        box = _box(uv[0] - r - 1, uv[0] + r + 1, uv[1] - r - 1, uv[1] + r + 1, shape, off)
        if box is None:
            return
        x0, x1, y0, y1 = box
        dx = np.arange(x0, x1, dtype=np.float32)[None, :] - np.float32(uv[0])
        dy = np.arange(y0, y1, dtype=np.float32)[:, None] - np.float32(uv[1])
        dist = np.sqrt(dx * dx + dy * dy)
        cov = np.clip(r - dist + 0.5, 0.0, 1.0)
        h = np.sqrt(np.clip(1.0 - (dist / r) ** 2, 0.0, 1.0))
        depth = z - prim.depth_offset - (0.0 if prim.flat else prim.r) * h
        shade = prim.shade_floor + (1.0 - prim.shade_floor) * h
        rgb = shade[..., None] * np.asarray(prim.bgr, np.float32)
        _composite(img, zbuf, off, box, cov, depth, rgb)
        return
    (ua, ub), (za, zb) = cam.project(np.stack([prim.a, prim.b]))
    if min(za, zb) <= max(prim.ra, prim.rb) + 0.05:
        return
    ra, rb = fx * prim.ra / za, fx * prim.rb / zb
    box = _box(
        min(ua[0] - ra, ub[0] - rb) - 1,
        max(ua[0] + ra, ub[0] + rb) + 1,
        min(ua[1] - ra, ub[1] - rb) - 1,
        max(ua[1] + ra, ub[1] + rb) + 1,
        shape,
        off,
    )
    if box is None:
        return
    x0, x1, y0, y1 = box
    px = np.arange(x0, x1, dtype=np.float32)[None, :] - np.float32(ua[0])
    py = np.arange(y0, y1, dtype=np.float32)[:, None] - np.float32(ua[1])
    d = (ub - ua).astype(np.float32)
    len2 = float(d @ d)
    if len2 < 1e-6:  # axis towards the camera: keep the nearer end cap
        t = np.zeros_like(px * py) + (1.0 if zb < za else 0.0)
    else:
        t = np.clip((px * d[0] + py * d[1]) / len2, 0.0, 1.0)
    qx, qy = px - t * d[0], py - t * d[1]
    dist = np.sqrt(qx * qx + qy * qy)
    r = ra + t * (rb - ra)
    cov = np.clip(r - dist + 0.5, 0.0, 1.0)
    h = np.sqrt(np.clip(1.0 - (dist / np.maximum(r, 1e-3)) ** 2, 0.0, 1.0))
    depth = za + t * (zb - za) - (prim.ra + t * (prim.rb - prim.ra)) * h
    shade = 0.55 + 0.45 * h
    rgb = shade[..., None] * np.asarray(prim.bgr, np.float32)
    _composite(img, zbuf, off, box, cov, depth, rgb)


def _depth_key(prim, cam: Camera) -> float:
    pts = prim.c[None] if isinstance(prim, _Sphere) else np.stack([prim.a, prim.b])
    return float(cam.to_camera(pts)[:, 2].mean())


def _draw_all(prims, cam, img, zbuf, off=(0, 0)) -> None:
    for p in sorted(prims, key=lambda q: -_depth_key(q, cam)):  # far to near
        _draw(p, cam, img, zbuf, off)


def _prims_box(prims, cam: Camera, pad: int = 3) -> tuple[int, int, int, int] | None:
    """Union pixel box (x0, x1, y0, y1) of primitives, clipped to the image."""
    pts, rads = [], []
    for p in prims:
        if isinstance(p, _Sphere):
            pts.append(p.c)
            rads.append(p.r)
        else:
            pts += [p.a, p.b]
            rads += [p.ra, p.rb]
    uv, z = cam.project(np.stack(pts))
    ok = z > 0.05
    if not ok.any():
        return None
    r = cam.K[0, 0] * np.asarray(rads)[ok] / z[ok]
    uv = uv[ok]
    x0 = int(max(np.floor((uv[:, 0] - r).min()) - pad, 0))
    x1 = int(min(np.ceil((uv[:, 0] + r).max()) + pad + 1, cam.width))
    y0 = int(max(np.floor((uv[:, 1] - r).min()) - pad, 0))
    y1 = int(min(np.ceil((uv[:, 1] + r).max()) + pad + 1, cam.height))
    if x0 >= x1 or y0 >= y1:
        return None
    return x0, x1, y0, y1


# --------------------------------------------------------------------------------------------
# Background, noise, finishing
# --------------------------------------------------------------------------------------------
def make_background(width: int, height: int, seed: int = 7) -> np.ndarray:
    """A static, desaturated room background (H, W, 3) float32 BGR in [0, 255]."""
    rng = np.random.default_rng(seed)
    rows = np.linspace(0.0, 1.0, height, dtype=np.float32)[:, None, None]
    wall = np.array([178, 190, 198], np.float32) * (1.05 - 0.15 * rows)
    img = np.broadcast_to(wall, (height, width, 3)).copy()
    floor0 = int(0.86 * height)
    img[floor0:] = np.array([92, 108, 122], np.float32)
    low = rng.normal(0.0, 1.0, (height // 24 + 2, width // 24 + 2)).astype(np.float32)
    tex = cv2.resize(low, (width, height), interpolation=cv2.INTER_CUBIC)
    img += 6.0 * tex[..., None]
    fine = rng.normal(0.0, 2.0, (height, width)).astype(np.float32)
    img += cv2.GaussianBlur(fine, (0, 0), 1.2)[..., None]
    for _ in range(4):
        w, h = rng.integers(width // 10, width // 4), rng.integers(height // 8, height // 3)
        x, y = rng.integers(0, width - w), rng.integers(0, floor0 - h)
        col = rng.uniform(70, 200) * np.array([1.0, 1.0 + rng.uniform(-0.08, 0.08), 1.05])
        img[y : y + h, x : x + w] = 0.5 * img[y : y + h, x : x + w] + 0.5 * col.astype(np.float32)
    return np.clip(img, 0.0, 255.0)


class _NoiseBank:
    """Standard-normal fields drawn once; each frame uses a random shifted, signed window."""

    def __init__(
        self, rng: np.random.Generator, shape: tuple[int, int, int], n: int = 4, pad: int = 32
    ) -> None:
        h, w, c = shape
        self._rng = rng
        self._pad = pad
        self._shape = shape
        self._bank = [rng.standard_normal((h + pad, w + pad, c), dtype=np.float32) for _ in range(n)]

    def draw(self) -> np.ndarray:
        h, w, _ = self._shape
        k = int(self._rng.integers(len(self._bank)))
        dy, dx = (int(v) for v in self._rng.integers(0, self._pad, 2))
        sign = 1.0 if self._rng.random() < 0.5 else -1.0
        return sign * self._bank[k][dy : dy + h, dx : dx + w]


def _finish(img: np.ndarray, settings: RenderSettings, noise: _NoiseBank | None) -> np.ndarray:
    if settings.defocus_sigma > 0:
        img = cv2.GaussianBlur(img, (0, 0), settings.defocus_sigma)
    if noise is not None and (settings.read_noise > 0 or settings.shot_noise > 0):
        sigma = img * np.float32(settings.shot_noise**2)  # variance of shot + read noise
        sigma += np.float32(settings.read_noise**2)
        cv2.sqrt(sigma, sigma)
        sigma *= noise.draw()
        img = img + sigma
    out = cv2.convertScaleAbs(np.clip(img, 0.0, 255.0))  # rounds and saturates to uint8
    if settings.jpeg_quality is not None:
        ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, settings.jpeg_quality])
        if not ok:
            raise RuntimeError("JPEG encoding failed")
        out = cv2.imdecode(buf, cv2.IMREAD_COLOR)
    return out


# --------------------------------------------------------------------------------------------
# Public rendering API
# --------------------------------------------------------------------------------------------
def frame_times(duration: float, fps: float) -> np.ndarray:
    """Frame time stamps (s), shape (N,): 0, 1/fps, ... up to ``duration``."""
    return np.arange(int(np.floor(duration * fps + 1e-9)) + 1) / fps


def marker_pixels(
    camera: Camera, joints: Mapping[str, np.ndarray], marker_radius: float = DEFAULT_MARKER_RADIUS
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Ideal image centre (..., 2) and radius (...,) of each marker (for checks)."""
    out = {}
    for m in MARKERS:
        uv, z = camera.project(joints[m.joint])
        out[m.joint] = (uv, camera.K[0, 0] * marker_radius / z)
    return out


class _Scene:
    """Static layer (background + body without the right arm) for one shoulder position."""

    def __init__(self, camera: Camera, shoulder: np.ndarray, settings: RenderSettings):
        self.camera = camera
        self.settings = settings
        self.img = make_background(camera.width, camera.height, settings.background_seed)
        self.zbuf = np.full((camera.height, camera.width), np.inf, np.float32)
        _draw_all(_static_body(shoulder), camera, self.img, self.zbuf)

    def render(self, sub_joints: list[Mapping[str, np.ndarray]]) -> np.ndarray:
        """Mean of the sub-frame renders of the moving parts (float32 image)."""
        st = self.settings
        prims = [_arm_and_markers(j, st.marker_radius, MARKERS, st.marker_rim) for j in sub_joints]
        box = _prims_box([p for ps in prims for p in ps], self.camera)
        out = self.img.copy()
        if box is None:
            return out
        x0, x1, y0, y1 = box
        acc = np.zeros((y1 - y0, x1 - x0, 3), np.float32)
        for ps in prims:
            roi = self.img[y0:y1, x0:x1].copy()
            zroi = self.zbuf[y0:y1, x0:x1].copy()
            _draw_all(ps, self.camera, roi, zroi, off=(y0, x0))
            acc += roi
        out[y0:y1, x0:x1] = acc / len(prims)
        return out


def render_frame(
    camera: Camera,
    joints: Mapping[str, np.ndarray],
    settings: RenderSettings | None = None,
    seed: int | np.random.Generator = 0,
) -> np.ndarray:
    """Render one still frame (no motion blur) of the person with the arm at ``joints``.

    Parameters
    ----------
    camera : Camera
    joints : Mapping[str, numpy.ndarray]
        ``shoulder``, ``elbow``, ``wrist``, ``hand`` positions, each (3,).
    settings : RenderSettings, optional
        Default :meth:`RenderSettings.clean`. ``n_subframes``/``exposure`` are ignored.
    seed : int or numpy.random.Generator
        Noise seed.

    Returns
    -------
    numpy.ndarray, shape (H, W, 3), uint8 BGR
    """
    settings = RenderSettings.clean() if settings is None else settings
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    j = {k: np.asarray(v, float).reshape(3) for k, v in joints.items()}
    scene = _Scene(camera, j["shoulder"], settings)
    noise = _NoiseBank(rng, (camera.height, camera.width, 3), n=1)
    return _finish(scene.render([j]), settings, noise)


def render_frames(
    motion: ArmMotion | Trial,
    camera: Camera,
    settings: RenderSettings | None = None,
    seed: int | np.random.Generator = 0,
    *,
    times: np.ndarray | None = None,
) -> Iterator[np.ndarray]:
    """Render a trial's video frames lazily.

    Parameters
    ----------
    motion : ArmMotion or Trial
    camera : Camera
        Frame rate ``camera.fps``.
    settings : RenderSettings, optional
    seed : int or numpy.random.Generator
        Noise seed (frames are deterministic for a seed).
    times : numpy.ndarray, shape (N,), optional
        Frame times; default :func:`frame_times` (0 … duration at ``camera.fps``).

    Yields
    ------
    numpy.ndarray, shape (H, W, 3), uint8 BGR
        Frame ``i`` integrates the exposure centred on ``times[i]``.
    """
    motion = motion.motion if isinstance(motion, Trial) else motion
    settings = RenderSettings() if settings is None else settings
    yield from _render_frames_with(_Scene(camera, motion.shoulder, settings), motion, camera, settings,
                                   seed, times)


def _render_frames_with(scene: _Scene, motion: ArmMotion, camera: Camera, settings: RenderSettings,
                        seed: int | np.random.Generator, times: np.ndarray | None) -> Iterator[np.ndarray]:
    """The frame loop shared by every renderer: motion-blurred sub-frames drawn by ``scene``
    (a :class:`_Scene` or a subclass that redraws the body), then noise and compression."""
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    times = frame_times(motion.duration, camera.fps) if times is None else np.asarray(times, float)
    n_sub = max(int(settings.n_subframes), 1)
    offs = settings.exposure * ((np.arange(n_sub) + 0.5) / n_sub - 0.5)
    noise = _NoiseBank(rng, (camera.height, camera.width, 3))
    chunk = 32
    for i0 in range(0, times.size, chunk):
        ts = (times[i0 : i0 + chunk, None] + offs[None, :]).reshape(-1)
        joints = motion.sample(ts)
        for f in range(ts.size // n_sub):
            sl = slice(f * n_sub, (f + 1) * n_sub)
            subs = [{k: v[sl][s] for k, v in joints.items()} for s in range(n_sub)]
            yield _finish(scene.render(subs), settings, noise)


class _FollowingBody(_Scene):
    """Background + body (without the right arm), redrawn when the shoulder has moved; the
    arm is drawn by :class:`_Scene`'s sub-frame renderer."""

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
