"""The demonstrator's right arm: dimensions, hand direction and the two-link arm geometry.

Arm model: upper arm 0.30 m, forearm 0.27 m, hand 0.09 m, no twist, and a wrist that is
straight for the nominal person (hand tip on the elbow→wrist line extended: the paper's
heuristic holds exactly) and bent by the person's wrist posture otherwise
(:class:`ertchd.demo.synthetic._person.Grasp`). The realised pitch/yaw (ground truth) are those of the
elbow→wrist direction (:func:`pitch_yaw`).

Direction convention: d = (cos p cos y, cos p sin y, −sin p); pitch p > 0 points the hand
down, yaw y is the azimuth from +x towards +y (task frame: x forward from the body, y to its
left, z up).

Two ways to place the elbow, one per shoulder model of an outline
(:class:`ertchd.demo.synthetic._outline.Outline`):

* **Fixed shoulder**: the arm has 4 DoF (wrist position + swivel of the elbow about the
  shoulder–wrist axis, :func:`elbow_position`), so a via's pitch/yaw is a *target*: the swivel
  is chosen to bring the forearm as close to it as the arm allows (:func:`best_swivel`), with a
  mild preference for the elbow hanging down and slightly out.
* **Per-via shoulders**: at each via the elbow is placed exactly at
  ``wrist − forearm · d(pitch, yaw)`` and the shoulder at ``elbow + upper_arm · u``, with ``u``
  the unit direction from that elbow to the outline's shoulder hint (:func:`exact_arm`; natural
  hints from :func:`natural_shoulders`), so the via's pitch/yaw is met exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ertchd.robot import direction_from_pitch_yaw, pitch_yaw_from_direction

__all__ = [
    "ArmDimensions",
    "best_swivel",
    "clamp_reach",
    "clamp_shoulder",
    "elbow_position",
    "exact_arm",
    "hand_frame",
    "natural_shoulders",
    "natural_upper_arm",
    "pitch_yaw",
    "unit",
]

_DOWN_OUT = np.array([0.0, -0.35, -1.0])  # "elbow hangs down and slightly out" (right arm)


@dataclass(frozen=True)
class ArmDimensions:
    """Segment lengths (m) of the right arm; defaults are adult human proportions.

    Attributes
    ----------
    upper_arm, forearm, hand : float
        Shoulder→elbow, elbow→wrist and wrist→hand-tip lengths.
    max_flexion : float
        Largest elbow flexion (rad); bounds how close the wrist can come to the shoulder.
    """

    upper_arm: float = 0.30
    forearm: float = 0.27
    hand: float = 0.09
    max_flexion: float = np.deg2rad(145.0)

    @property
    def max_reach(self) -> float:
        """Largest shoulder–wrist distance used (1 cm short of a locked elbow)."""
        return self.upper_arm + self.forearm - 0.01

    @property
    def min_reach(self) -> float:
        """Smallest shoulder–wrist distance (at ``max_flexion``)."""
        a, b = self.upper_arm, self.forearm
        return float(np.sqrt(a * a + b * b - 2 * a * b * np.cos(np.pi - self.max_flexion)))


def pitch_yaw(elbow: np.ndarray, wrist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hand pitch and yaw from elbow and wrist positions (the paper's heuristic).

    Parameters
    ----------
    elbow, wrist : numpy.ndarray, shape (..., 3)
        Positions (NaN propagates).

    Returns
    -------
    pitch, yaw : numpy.ndarray, shape (...,)
    """
    return pitch_yaw_from_direction(np.asarray(wrist, float) - np.asarray(elbow, float))


def hand_frame(
    pitch: np.ndarray | float, yaw: np.ndarray | float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Right-handed orthonormal frame of a hand direction, defined for every pitch and yaw.

    ``d`` is the hand direction (:func:`direction_from_pitch_yaw`), ``left = ∂d/∂yaw / cos p``
    (horizontal, to the hand's left) and ``up = d × left = −∂d/∂pitch`` (towards the back of a
    level hand). For pitch = yaw = 0 the frame is the task frame's (x, y, z).

    Parameters
    ----------
    pitch, yaw : numpy.ndarray, shape (...,), or float

    Returns
    -------
    d, left, up : numpy.ndarray, shape (..., 3)
    """
    p = np.asarray(pitch, dtype=float)
    y = np.asarray(yaw, dtype=float)
    d = direction_from_pitch_yaw(p, y)
    left = np.stack([-np.sin(y), np.cos(y), np.zeros_like(y)], axis=-1)
    up = np.stack([np.sin(p) * np.cos(y), np.sin(p) * np.sin(y), np.cos(p)], axis=-1)
    return d, left, up


def unit(v: np.ndarray) -> np.ndarray:
    """Vectors ``v``, shape (..., 3), scaled to unit length along the last axis."""
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _swivel_frame(shoulder: np.ndarray, wrist: np.ndarray) -> tuple[np.ndarray, ...]:
    """Axis n (shoulder→wrist) and the orthonormal swivel basis (u, v), each (N, 3)."""
    n = unit(wrist - shoulder)
    ref = np.broadcast_to(unit(_DOWN_OUT), n.shape)
    u = ref - np.sum(ref * n, axis=-1, keepdims=True) * n
    small = np.linalg.norm(u, axis=-1) < 1e-6  # wrist straight below/above: use "out"
    if np.any(small):
        alt = np.broadcast_to(np.array([0.0, -1.0, 0.0]), n.shape)
        alt = alt - np.sum(alt * n, axis=-1, keepdims=True) * n
        u = np.where(small[:, None], alt, u)
    u = unit(u)
    return n, u, np.cross(n, u)


def clamp_reach(shoulder: np.ndarray, wrist: np.ndarray, dims: ArmDimensions) -> np.ndarray:
    """Move wrist positions, shape (N, 3), radially into the arm's reachable shell."""
    d = wrist - shoulder
    r = np.linalg.norm(d, axis=-1, keepdims=True)
    rc = np.clip(r, dims.min_reach, dims.max_reach)
    return shoulder + d * (rc / np.maximum(r, 1e-12))


def elbow_position(
    shoulder: np.ndarray,
    wrist: np.ndarray,
    swivel: np.ndarray,
    dims: ArmDimensions = ArmDimensions(),
) -> np.ndarray:
    """Elbow position(s) from the two-link arm IK.

    Parameters
    ----------
    shoulder : numpy.ndarray, shape (3,) or (N, 3)
    wrist : numpy.ndarray, shape (N, 3)
        Must be within reach (see :func:`clamp_reach`).
    swivel : numpy.ndarray, shape (N,)
        Rotation of the elbow about the shoulder→wrist axis (rad); 0 = elbow hanging down and
        slightly out.
    dims : ArmDimensions

    Returns
    -------
    numpy.ndarray, shape (N, 3)
    """
    wrist = np.atleast_2d(np.asarray(wrist, float))
    shoulder = np.broadcast_to(np.asarray(shoulder, float), wrist.shape)
    swivel = np.asarray(swivel, float).reshape(-1, 1)
    lu, lf = dims.upper_arm, dims.forearm
    dist = np.linalg.norm(wrist - shoulder, axis=-1, keepdims=True)
    a = (lu * lu - lf * lf + dist * dist) / (2.0 * dist)
    r = np.sqrt(np.clip(lu * lu - a * a, 0.0, None))
    n, u, v = _swivel_frame(shoulder, wrist)
    return shoulder + a * n + r * (np.cos(swivel) * u + np.sin(swivel) * v)


def best_swivel(
    shoulder: np.ndarray,
    wrist: np.ndarray,
    direction: np.ndarray,
    dims: ArmDimensions = ArmDimensions(),
    prior_weight: float = 0.05,
) -> float:
    """Swivel angle bringing the forearm closest to a requested direction.

    Minimises ``angle(d(φ), direction)² + prior_weight · φ²`` over φ (grid of 0.25°).

    Parameters
    ----------
    shoulder, wrist, direction : numpy.ndarray, shape (3,)
    dims : ArmDimensions
    prior_weight : float
        Weight of the "elbow down and slightly out" preference.

    Returns
    -------
    float
        Swivel angle (rad) in [-π, π).
    """
    phi = np.linspace(-np.pi, np.pi, 1440, endpoint=False)
    w = np.broadcast_to(np.asarray(wrist, float), (phi.size, 3))
    e = elbow_position(np.asarray(shoulder, float), w, phi, dims)
    d = unit(w - e)
    ang = np.arccos(np.clip(d @ unit(np.asarray(direction, float)), -1.0, 1.0))
    return float(phi[np.argmin(ang**2 + prior_weight * phi**2)])


def natural_upper_arm(
    direction: np.ndarray,
    *,
    reference: np.ndarray = (-0.25, 0.0, 1.0),
    out: float = 0.2,
    across_back: float = 0.5,
    cos_range: tuple[float, float] = (-0.80, 0.70),
) -> np.ndarray:
    """A natural elbow→shoulder direction u for given forearm direction(s), body facing +x.

    The upper arm goes from the elbow upward and slightly back, with the elbow slightly out to
    the right of the shoulder (so the arm stays clear of the torso), bending in the vertical
    plane of the forearm:

    * the elbow's inner angle comes from the reference: ``u · d = clip(r̂ · d, *cos_range)``
      with ``r = reference`` (for a level forearm pointing forward u · d ≈ −0.24, 104°;
      a forearm pointing steeply down straightens the arm to the limit −0.80, 143°);
    * the rest of u is perpendicular to d, towards ``up = (−back, out, 1)`` (projected
      perpendicular to d), where ``back = across_back · max(sin yaw, 0)``: a hand pointing to
      the left (yaw > 0) reaches across in front of the chest, so the shoulder lies further
      back (the same term is added to the reference's backward component).

    Parameters
    ----------
    direction : numpy.ndarray, shape (K, 3) or (3,)
        Elbow→wrist directions d (normalised here).
    reference : numpy.ndarray, shape (3,)
        Upper-arm direction setting the inner angle for a hand pointing along +x.
    out : float
        Leftward component of ``up`` (elbow out to the right of the shoulder).
    across_back : float
        Extra backward component for a hand pointing to the left.
    cos_range : tuple[float, float]
        Allowed range of ``u · d``.

    Returns
    -------
    numpy.ndarray, shape like ``direction``
        Unit elbow→shoulder directions u.
    """
    d = np.asarray(direction, float)
    one = d.ndim == 1
    d = unit(np.atleast_2d(d))
    left = np.clip(d[:, 1] / np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12), 0.0, 1.0)
    ref = np.asarray(reference, float)
    r = np.column_stack([ref[0] - across_back * left, np.full_like(left, ref[1]), np.full_like(left, ref[2])])
    c = np.clip(np.sum(unit(r) * d, axis=1), *cos_range)
    up = np.column_stack([-across_back * left, np.full_like(left, out), np.ones_like(left)])
    w = up - np.sum(up * d, axis=1, keepdims=True) * d
    flat = np.linalg.norm(w, axis=1) < 1e-6  # forearm along `up`: bend backwards
    if np.any(flat):
        back = np.broadcast_to([-1.0, 0.0, 0.0], (int(flat.sum()), 3))
        w[flat] = back - np.sum(back * d[flat], axis=1, keepdims=True) * d[flat]
    u = c[:, None] * d + np.sqrt(1.0 - c[:, None] ** 2) * unit(w)
    return u[0] if one else u


def _limit_inner_angle(u: np.ndarray, d: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Rotate unit vectors u (K, 3) in the (u, d) plane so that u · d lies in [lo, hi]."""
    cos = np.sum(u * d, axis=1)
    want = np.clip(cos, lo, hi)
    perp = u - cos[:, None] * d
    norm = np.linalg.norm(perp, axis=1)
    fix = (want != cos) & (norm > 1e-9)
    out = u.copy()
    if np.any(fix):
        w = perp[fix] / norm[fix, None]
        out[fix] = want[fix, None] * d[fix] + np.sqrt(1.0 - want[fix, None] ** 2) * w
    return out


def natural_shoulders(
    positions: np.ndarray,
    pitch: np.ndarray,
    yaw: np.ndarray,
    dims: ArmDimensions = ArmDimensions(),
    **kwargs,
) -> np.ndarray:
    """Per-via shoulder positions that let the forearm meet each via's pitch/yaw exactly.

    ``elbow = wrist − forearm · d(pitch, yaw)`` and ``shoulder = elbow + upper_arm · u`` with
    ``u`` from :func:`natural_upper_arm` (keyword arguments are passed on).

    Parameters
    ----------
    positions : numpy.ndarray, shape (K, 3)
        Via wrist positions.
    pitch, yaw : numpy.ndarray, shape (K,)
    dims : ArmDimensions

    Returns
    -------
    numpy.ndarray, shape (K, 3)
    """
    d = direction_from_pitch_yaw(np.asarray(pitch, float), np.asarray(yaw, float)).reshape(-1, 3)
    elbow = np.asarray(positions, float).reshape(-1, 3) - dims.forearm * d
    return elbow + dims.upper_arm * natural_upper_arm(d, **kwargs)


def exact_arm(
    wrist: np.ndarray, direction: np.ndarray, shoulder_hint: np.ndarray, dims: ArmDimensions
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Elbow, shoulder and swivel realising the forearm directions exactly at the wrists.

    The elbow lies ``forearm`` behind the wrist along the direction; the shoulder lies
    ``upper_arm`` from the elbow towards ``shoulder_hint`` (the elbow's inner angle kept inside
    the reachable range with a 1 % margin).

    Parameters
    ----------
    wrist, direction, shoulder_hint : numpy.ndarray, shape (K, 3)
        Wrist positions, elbow→wrist directions (normalised here) and shoulder hints.
    dims : ArmDimensions

    Returns
    -------
    elbow, shoulder : numpy.ndarray, shape (K, 3)
    swivel : numpy.ndarray, shape (K,)
        The elbow's swivel angle (rad) in the frame of :func:`elbow_position`.
    """
    d = unit(np.asarray(direction, float))
    elbow = wrist - dims.forearm * d
    u = unit(np.asarray(shoulder_hint, float) - elbow)
    a, b = dims.upper_arm, dims.forearm
    lo = (a * a + b * b - dims.max_reach**2) / (2 * a * b) + 0.01
    hi = np.cos(np.pi - dims.max_flexion) - 0.01
    u = _limit_inner_angle(u, d, lo, hi)
    shoulder = elbow + a * u
    n, su, sv = _swivel_frame(shoulder, wrist)
    dist = np.linalg.norm(wrist - shoulder, axis=1, keepdims=True)
    along = (a * a - b * b + dist * dist) / (2.0 * dist)
    r = elbow - shoulder - along * n
    swivel = np.arctan2(np.sum(r * sv, axis=1), np.sum(r * su, axis=1))
    return elbow, shoulder, swivel


def clamp_shoulder(shoulder: np.ndarray, wrist: np.ndarray, dims: ArmDimensions) -> np.ndarray:
    """Move shoulders (N, 3) radially about the wrists into the reachable shell (wrist kept)."""
    d = shoulder - wrist
    r = np.linalg.norm(d, axis=-1, keepdims=True)
    rc = np.clip(r, dims.min_reach, dims.max_reach)
    return wrist + d * (rc / np.maximum(r, 1e-12))

