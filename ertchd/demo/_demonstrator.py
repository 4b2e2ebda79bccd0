"""Synthetic human demonstrator: a right arm moving through an outline of hand poses.

Task frame (paper §IV-B.1, at the task start): x ⟂ frontal plane (forward from the body),
y ⟂ sagittal plane (to the body's left), z ⟂ transverse plane (up); right-handed, metres.

Arm model: upper arm 0.30 m, forearm 0.27 m, hand 0.09 m, no twist, and a wrist that is
straight for the nominal person (hand tip on the elbow→wrist line extended: the paper's
heuristic holds exactly) and bent by the person's wrist posture otherwise (see *The person*
below). Two shoulder models:

* **Fixed shoulder** (``Outline.shoulders`` is None): the arm has 4 DoF (wrist position +
  swivel of the elbow about the shoulder–wrist axis), so a via's pitch/yaw is a *target*: the
  elbow swivel is chosen to bring the forearm as close to it as the arm allows, with a mild
  preference for the elbow hanging down and slightly out.
* **Per-via shoulders** (``Outline.shoulders`` (K, 3)): the person leans or steps between
  vias. At each via the elbow is placed exactly at ``wrist − forearm · d(pitch, yaw)`` and the
  shoulder at ``elbow + upper_arm · u``, with ``u`` the unit direction from that elbow to the
  outline's shoulder (see :func:`natural_shoulders`), so the via's pitch/yaw is met exactly.
  Between vias the shoulder follows the same minimum-jerk timing as the wrist.

The realised pitch/yaw (ground truth) are those of the elbow→wrist direction.

Per-via options: ``Via.scatter`` scales the trial-to-trial scatter of that via (e.g. 0.1 in a
narrow passage, where a person is careful), ``Via.stop`` makes the hand come to rest there, so
that the segment between two resting vias is a straight line (rest-to-rest minimum jerk).

Direction convention: d = (cos p cos y, cos p sin y, −sin p); pitch p > 0 points the hand
down, yaw y is the azimuth from +x towards +y.

The person (:class:`Person`)
----------------------------
A real demonstrator is not the robot's solution in disguise. An outline with
``Outline.held_object`` (the task outlines of :func:`ertchd.demo.task_outline`) gives the poses
of the *held object*, written as the features that the task's fixed feature → TCP mapping
(:mod:`ertchd.tasks._frame`: grasp point ``GRASP_FROM_WRIST`` along the forearm,
tool pitch = forearm pitch + a task offset) turns into them. The person carries the object
through those poses with their own hand, which the mapping does not know:

* a **grasp offset** (:class:`Grasp`): the grasp point lies ``along`` further along the hand
  than the mapping's distance and ``left`` / ``up`` beside it (hand frame of
  :func:`hand_frame`);
* a **wrist posture**: the hand is bent against the forearm by ``wrist_pitch`` /
  ``wrist_yaw``, so the elbow→wrist direction a tracker sees is not the tool's direction
  (the ground-truth hand tip follows the bent hand);
* per trial, a small regrasp (``regrasp_jitter`` m, ``posture_jitter`` rad, uniform), a
  **route choice** through each passage (``Via.route``: one offset per run of consecutive
  route vias, uniform in a ball of that radius — the task outline sets it to a safe fraction
  of the held object's clearance) and **timing**: on top of the duration and segment-time
  draws, every segment's phase is warped (``phase_skew`` ± ``phase_jitter``: at the
  segment's half time its phase is that much ahead or behind, the peak speed early or late).

The person reaches each (scattered, route-shifted) object pose exactly with their own grasp
(:meth:`Grasp.arm_from_object`); their actual held-object path is
:meth:`Trial.object_feature` (what the fixed mapping would need to be told to reproduce it),
while the tracked arm, mapped through the fixed mapping, is off by a few cm and degrees.
:func:`simulate_trials` draws the person from the seed (:func:`person_for_seed`, one person
per root seed) for held-object outlines, and uses the nominal person ``Person()`` (no offsets,
no warp: the forearm *is* the outline) for plain wrist outlines such as
:func:`sample_outline`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ertchd.robot import direction_from_pitch_yaw, pitch_yaw_from_direction

__all__ = [
    "GRASP_ALONG_RANGE",
    "GRASP_LATERAL_MAX",
    "MAX_GRASP_OFFSET",
    "MAX_WRIST_BEND",
    "PHASE_JITTER",
    "PHASE_SKEW_MAX",
    "PHASE_WARP_LIMIT",
    "PHASE_WARP_MAX",
    "POSTURE_JITTER",
    "REGRASP_JITTER",
    "WRIST_BEND_RANGE",
    "ArmDimensions",
    "ArmMotion",
    "Grasp",
    "Outline",
    "Person",
    "Trial",
    "Via",
    "best_swivel",
    "direction_from_pitch_yaw",
    "elbow_position",
    "hand_frame",
    "min_jerk",
    "natural_shoulders",
    "natural_upper_arm",
    "person_for_seed",
    "pitch_yaw",
    "pitch_yaw_from_direction",
    "sample_outline",
    "simulate_trials",
]

_DOWN_OUT = np.array([0.0, -0.35, -1.0])  # "elbow hangs down and slightly out" (right arm)

# The person's bounds (see the module docstring and :meth:`Person.draw`).
GRASP_ALONG_RANGE = (0.01, 0.03)
"""Range (m) of ``|Grasp.along|`` drawn per person, either sign: an adult's grasp centre lies
some 5–11 cm from the wrist joint, depending on the hand and on how the object is held, where
the task mapping assumes 8 cm. The lower end keeps every drawn person measurably off."""
GRASP_LATERAL_MAX = 0.015
"""Largest ``|Grasp.left|`` and ``|Grasp.up|`` drawn per person (m, uniform): the object held
towards the thumb or the fingertips, off the forearm's axis."""
WRIST_BEND_RANGE = (np.deg2rad(2.0), np.deg2rad(8.0))
"""Range (rad) of ``|Grasp.wrist_pitch|`` and ``|Grasp.wrist_yaw|`` drawn per person, either
sign: a habitual flexion/extension and radial/ulnar deviation of a few degrees, small against
the wrist's range of motion (≈ 70° flexion, 20–30° deviation)."""
REGRASP_JITTER = 0.003
"""Per-trial regrasp of a drawn person (m, uniform ± per grasp offset)."""
POSTURE_JITTER = np.deg2rad(1.0)
"""Per-trial wrist-posture change of a drawn person (rad, uniform ± per angle)."""
PHASE_SKEW_MAX = 0.06
"""Largest ``|Person.phase_skew|`` drawn (uniform): a person's habitual early or late peak speed."""
PHASE_JITTER = 0.06
"""Per-trial, per-segment phase warp of a drawn person around its skew (uniform ±)."""
PHASE_WARP_MAX = 0.15
"""Largest ``|phase_skew| + phase_jitter`` a :class:`Person` accepts."""
PHASE_WARP_LIMIT = 0.29
"""Largest ``|phase_warp|`` :func:`min_jerk` accepts: below 1 / max |d/ds 64 s³(1−s)³| ≈ 0.291
the warped time still runs forward."""
MAX_GRASP_OFFSET = 0.06
"""Largest grasp offset (m) per axis a :class:`Grasp` accepts (a hand is ~ 10 cm long)."""
MAX_WRIST_BEND = np.deg2rad(20.0)
"""Largest wrist bend (rad) per angle a :class:`Grasp` accepts: beyond this it is not a bias
but a different way of holding the object, which the task mapping must be told."""
_PERSON_STREAM = 0x5045_5253  # spawn key of the person's stream ("PERS"), apart from trial keys


# --------------------------------------------------------------------------------------------
# Geometry helpers
# --------------------------------------------------------------------------------------------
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


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _swivel_frame(shoulder: np.ndarray, wrist: np.ndarray) -> tuple[np.ndarray, ...]:
    """Axis n (shoulder→wrist) and the orthonormal swivel basis (u, v), each (N, 3)."""
    n = _unit(wrist - shoulder)
    ref = np.broadcast_to(_unit(_DOWN_OUT), n.shape)
    u = ref - np.sum(ref * n, axis=-1, keepdims=True) * n
    small = np.linalg.norm(u, axis=-1) < 1e-6  # wrist straight below/above: use "out"
    if np.any(small):
        alt = np.broadcast_to(np.array([0.0, -1.0, 0.0]), n.shape)
        alt = alt - np.sum(alt * n, axis=-1, keepdims=True) * n
        u = np.where(small[:, None], alt, u)
    u = _unit(u)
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
    d = _unit(w - e)
    ang = np.arccos(np.clip(d @ _unit(np.asarray(direction, float)), -1.0, 1.0))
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
    d = _unit(np.atleast_2d(d))
    left = np.clip(d[:, 1] / np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12), 0.0, 1.0)
    ref = np.asarray(reference, float)
    r = np.column_stack([ref[0] - across_back * left, np.full_like(left, ref[1]), np.full_like(left, ref[2])])
    c = np.clip(np.sum(_unit(r) * d, axis=1), *cos_range)
    up = np.column_stack([-across_back * left, np.full_like(left, out), np.ones_like(left)])
    w = up - np.sum(up * d, axis=1, keepdims=True) * d
    flat = np.linalg.norm(w, axis=1) < 1e-6  # forearm along `up`: bend backwards
    if np.any(flat):
        back = np.broadcast_to([-1.0, 0.0, 0.0], (int(flat.sum()), 3))
        w[flat] = back - np.sum(back * d[flat], axis=1, keepdims=True) * d[flat]
    u = c[:, None] * d + np.sqrt(1.0 - c[:, None] ** 2) * _unit(w)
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


def _exact_arm(
    wrist: np.ndarray, direction: np.ndarray, shoulder_hint: np.ndarray, dims: ArmDimensions
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Elbow, shoulder (K, 3) and swivel (K,) realising the directions exactly at the wrists.

    The shoulder lies ``upper_arm`` from the elbow towards ``shoulder_hint`` (the elbow's inner
    angle kept inside the reachable range with a 1 % margin).
    """
    d = _unit(np.asarray(direction, float))
    elbow = wrist - dims.forearm * d
    u = _unit(np.asarray(shoulder_hint, float) - elbow)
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


def _clamp_shoulder(shoulder: np.ndarray, wrist: np.ndarray, dims: ArmDimensions) -> np.ndarray:
    """Move shoulders (N, 3) radially about the wrists into the reachable shell (wrist kept)."""
    d = shoulder - wrist
    r = np.linalg.norm(d, axis=-1, keepdims=True)
    rc = np.clip(r, dims.min_reach, dims.max_reach)
    return wrist + d * (rc / np.maximum(r, 1e-12))


def _stop_mask(stop_at_vias: bool | np.ndarray, k: int) -> np.ndarray:
    """Boolean rest mask (K,) from a bool or a per-knot mask."""
    if np.ndim(stop_at_vias) == 0:
        return np.full(k, bool(stop_at_vias))
    m = np.asarray(stop_at_vias, bool).reshape(-1)
    if m.size != k:
        raise ValueError(f"stop mask has {m.size} entries for {k} vias")
    return m


# --------------------------------------------------------------------------------------------
# Minimum-jerk interpolation
# --------------------------------------------------------------------------------------------
def min_jerk(
    knot_times: np.ndarray,
    knots: np.ndarray,
    t: np.ndarray,
    *,
    stop_at_vias: bool | np.ndarray = False,
    phase_warp: np.ndarray | None = None,
) -> np.ndarray:
    """Piecewise minimum-jerk (quintic) interpolation through knots.

    Each segment is the minimum-jerk quintic for its boundary position, velocity and zero
    acceleration. End velocities are 0; interior velocities are the mean of the adjacent
    segments' mean velocities, or 0 at knots where ``stop_at_vias`` holds (rest-to-rest: a
    segment between two resting knots is a straight line in knot space, traversed with the
    minimum-jerk profile, without overshoot).

    ``phase_warp`` re-times each segment without changing its path: the segment's normalised
    time s is replaced by ``s + a · 64 s³ (1 − s)³``, which keeps s, ds and d²s at both ends
    (so positions, velocities and zero accelerations at the knots are kept) and puts the
    phase at half time ``a`` ahead (a > 0: the peak speed comes early; a < 0: late).

    Parameters
    ----------
    knot_times : numpy.ndarray, shape (K,)
        Strictly increasing.
    knots : numpy.ndarray, shape (K, D)
    t : numpy.ndarray, shape (N,)
        Query times; clamped to [knot_times[0], knot_times[-1]].
    stop_at_vias : bool or numpy.ndarray, shape (K,) of bool
        Rest at every interior knot (True), at none (False) or at the masked ones.
    phase_warp : numpy.ndarray, shape (K - 1,), optional
        Per-segment warp ``a``, each within ±:data:`PHASE_WARP_LIMIT` (time keeps running
        forward); default none.

    Returns
    -------
    numpy.ndarray, shape (N, D)
    """
    tk = np.asarray(knot_times, float)
    p = np.asarray(knots, float).reshape(tk.size, -1)
    seg_t = np.diff(tk)
    vel = np.zeros_like(p)
    stop = _stop_mask(stop_at_vias, tk.size)
    if not stop.all() and tk.size > 2:
        mean_v = np.diff(p, axis=0) / seg_t[:, None]
        vel[1:-1] = 0.5 * (mean_v[:-1] + mean_v[1:])
        vel[stop] = 0.0
    t = np.clip(np.asarray(t, float).reshape(-1), tk[0], tk[-1])
    k = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, tk.size - 2)
    big_t = seg_t[k][:, None]
    s = ((t - tk[k])[:, None]) / big_t
    if phase_warp is not None:
        warp = np.asarray(phase_warp, float).reshape(-1)
        if warp.size != tk.size - 1 or not np.all(np.abs(warp) < PHASE_WARP_LIMIT):
            raise ValueError(f"phase_warp must be {tk.size - 1} values within ±{PHASE_WARP_LIMIT}, "
                             f"got {warp}")
        s = s + warp[k][:, None] * 64.0 * (s * (1.0 - s)) ** 3
    s3, s4, s5 = s**3, s**4, s**5
    h0 = 1 - 10 * s3 + 15 * s4 - 6 * s5
    h1 = s - 6 * s3 + 8 * s4 - 3 * s5
    h3 = 10 * s3 - 15 * s4 + 6 * s5
    h4 = -4 * s3 + 7 * s4 - 3 * s5
    return h0 * p[k] + h1 * big_t * vel[k] + h3 * p[k + 1] + h4 * big_t * vel[k + 1]


# --------------------------------------------------------------------------------------------
# Outline and trials
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Via:
    """A via hand pose.

    Attributes
    ----------
    position : numpy.ndarray, shape (3,)
        Wrist position in the task frame (m).
    pitch, yaw : float
        Target hand direction (rad), see the module docstring.
    scatter : float
        Scale (≥ 0) of the trial-to-trial scatter of this via's position and pose (1 = the
        ``simulate_trials`` defaults; e.g. 0.1 in a narrow passage).
    stop : bool
        The hand comes to rest at this via (rest-to-rest segments on both sides).
    route : float
        Radius (m, ≥ 0) of the person's route choice here: each trial shifts every run of
        consecutive vias with ``route > 0`` by one offset drawn uniformly in the ball of the
        run's smallest radius (one way through a passage, not a zig-zag). 0: no route choice.
    """

    position: np.ndarray
    pitch: float
    yaw: float
    scatter: float = 1.0
    stop: bool = False
    route: float = 0.0

    def __post_init__(self) -> None:
        pos = np.asarray(self.position, dtype=float).reshape(-1)
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            raise ValueError(f"via position must be 3 finite numbers, got {self.position!r}")
        if not (np.isfinite(self.pitch) and np.isfinite(self.yaw)):
            raise ValueError("via pitch and yaw must be finite")
        if not (np.isfinite(self.scatter) and self.scatter >= 0):
            raise ValueError(f"via scatter must be a finite number >= 0, got {self.scatter!r}")
        if not (np.isfinite(self.route) and self.route >= 0):
            raise ValueError(f"via route radius must be a finite number >= 0 m, got {self.route!r}")
        object.__setattr__(self, "route", float(self.route))
        object.__setattr__(self, "position", pos)
        object.__setattr__(self, "pitch", float(self.pitch))
        object.__setattr__(self, "yaw", float(self.yaw))
        object.__setattr__(self, "scatter", float(self.scatter))
        object.__setattr__(self, "stop", bool(self.stop))


@dataclass(frozen=True)
class Outline:
    """A task outline: via hand poses and the right-shoulder position(s).

    Attributes
    ----------
    vias : tuple[Via, ...]
        At least two via poses, visited in order.
    shoulder : numpy.ndarray, shape (3,)
        Right-shoulder position in the task frame (m); the body faces +x. With per-via
        ``shoulders`` it is only the body's reference position (where renderers draw the
        static torso).
    name : str
    shoulders : numpy.ndarray, shape (K, 3), optional
        Per-via shoulder positions (the person leans or steps between vias). Each gives the
        direction from the via's exact elbow (``wrist − forearm · d(pitch, yaw)``) to the
        shoulder; the trial's shoulder is placed one upper-arm length along it, so the via's
        pitch/yaw is met exactly. See :func:`natural_shoulders`.
    held_object : bool
        The vias are poses of the held object in the task mapping's feature form (the task
        outlines): :func:`simulate_trials`' default demonstrator is then a person drawn from
        the seed, whose own grasp and wrist posture the mapping does not know. False (plain
        wrist outlines): the default demonstrator is the nominal ``Person()``, whose forearm
        follows the vias.
    """

    vias: tuple[Via, ...]
    shoulder: np.ndarray
    name: str = ""
    shoulders: np.ndarray | None = None
    held_object: bool = False

    def __post_init__(self) -> None:
        vias = tuple(v if isinstance(v, Via) else Via(*v) for v in self.vias)
        if len(vias) < 2:
            raise ValueError("an outline needs at least two vias")
        sh = np.asarray(self.shoulder, dtype=float).reshape(-1)
        if sh.shape != (3,) or not np.all(np.isfinite(sh)):
            raise ValueError("shoulder must be 3 finite numbers")
        object.__setattr__(self, "vias", vias)
        object.__setattr__(self, "shoulder", sh)
        object.__setattr__(self, "held_object", bool(self.held_object))
        if self.shoulders is not None:
            shs = np.asarray(self.shoulders, dtype=float)
            if shs.shape != (len(vias), 3) or not np.all(np.isfinite(shs)):
                raise ValueError(f"shoulders must be a finite ({len(vias)}, 3) array, got shape {shs.shape}")
            shs = shs.copy()
            shs.setflags(write=False)
            object.__setattr__(self, "shoulders", shs)

    @classmethod
    def from_arrays(
        cls,
        positions: np.ndarray,
        pitch: Sequence[float],
        yaw: Sequence[float],
        shoulder: np.ndarray,
        name: str = "",
        *,
        shoulders: np.ndarray | None = None,
        scatter: Sequence[float] | None = None,
        stop: Sequence[bool] | None = None,
        route: Sequence[float] | None = None,
        held_object: bool = False,
    ) -> Outline:
        """Build from positions (K, 3), pitch (K,), yaw (K,), shoulder (3,) and optionally
        per-via shoulders (K, 3), scatter scales (K,), rest flags (K,) and route radii (K,)."""
        positions = np.asarray(positions, float)
        k = len(positions)
        sc = np.ones(k) if scatter is None else np.asarray(scatter, float)
        st = np.zeros(k, bool) if stop is None else np.asarray(stop, bool)
        rt = np.zeros(k) if route is None else np.asarray(route, float)
        vias = tuple(
            Via(p, a, b, float(c), bool(s), float(r))
            for p, a, b, c, s, r in zip(positions, pitch, yaw, sc, st, rt, strict=True)
        )
        return cls(vias, shoulder, name, shoulders, held_object)

    @property
    def positions(self) -> np.ndarray:
        """Via wrist positions, shape (K, 3)."""
        return np.stack([v.position for v in self.vias])

    @property
    def pitches(self) -> np.ndarray:
        """Via pitch targets, shape (K,)."""
        return np.array([v.pitch for v in self.vias])

    @property
    def yaws(self) -> np.ndarray:
        """Via yaw targets, shape (K,)."""
        return np.array([v.yaw for v in self.vias])

    @property
    def scatters(self) -> np.ndarray:
        """Per-via scatter scales, shape (K,)."""
        return np.array([v.scatter for v in self.vias])

    @property
    def stops(self) -> np.ndarray:
        """Per-via rest flags, shape (K,)."""
        return np.array([v.stop for v in self.vias], bool)

    @property
    def routes(self) -> np.ndarray:
        """Per-via route-choice radii (m), shape (K,)."""
        return np.array([v.route for v in self.vias])

    def route_runs(self) -> list[np.ndarray]:
        """Index arrays of the runs of consecutive vias with a route choice (``route > 0``).

        Each run shares one offset per trial (see :attr:`Via.route`).
        """
        on = self.routes > 0
        edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(int), [0]])))
        return [np.arange(a, b) for a, b in zip(edges[::2], edges[1::2], strict=True)]


# --------------------------------------------------------------------------------------------
# The person: grasp, wrist posture and timing habits the task mapping does not know
# --------------------------------------------------------------------------------------------
def _finite(name: str, value: float, unit: str) -> float:
    v = float(value)
    if not np.isfinite(v):
        raise ValueError(f"{name} must be a finite number ({unit}), got {value!r}")
    return v


@dataclass(frozen=True)
class Grasp:
    """How a hand holds the object, relative to the task mapping's nominal grasp.

    The task mapping puts the grasp point a fixed distance along the forearm direction and
    the tool at the forearm's pitch (plus a task offset) and yaw. A real hand holds it
    ``along`` further along the hand direction and ``left`` / ``up`` beside it (the
    :func:`hand_frame` of the hand direction), and the hand direction is the forearm's bent by
    ``wrist_pitch`` / ``wrist_yaw``. ``Grasp()`` is the mapping's own grasp.

    Attributes
    ----------
    along, left, up : float
        Grasp-point offset (m), each within ±:data:`MAX_GRASP_OFFSET`.
    wrist_pitch, wrist_yaw : float
        Hand pitch and yaw minus the forearm's (rad), each within ±:data:`MAX_WRIST_BEND`;
        ``wrist_pitch > 0``: the hand points further down than the forearm.
    """

    along: float = 0.0
    left: float = 0.0
    up: float = 0.0
    wrist_pitch: float = 0.0
    wrist_yaw: float = 0.0

    def __post_init__(self) -> None:
        for name in ("along", "left", "up"):
            v = _finite(f"grasp offset {name}", getattr(self, name), "m")
            if abs(v) > MAX_GRASP_OFFSET:
                raise ValueError(f"grasp offset {name} must be within ±{MAX_GRASP_OFFSET} m, got {v}")
            object.__setattr__(self, name, v)
        for name in ("wrist_pitch", "wrist_yaw"):
            v = _finite(name, getattr(self, name), "rad")
            if abs(v) > MAX_WRIST_BEND:
                raise ValueError(f"{name} must be within ±{MAX_WRIST_BEND:.4f} rad (20°), got {v}")
            object.__setattr__(self, name, v)

    @property
    def offset(self) -> np.ndarray:
        """``(along, left, up)`` (m), shape (3,)."""
        return np.array([self.along, self.left, self.up])

    @property
    def bend(self) -> np.ndarray:
        """``(wrist_pitch, wrist_yaw)`` (rad), shape (2,)."""
        return np.array([self.wrist_pitch, self.wrist_yaw])

    def _shift(self, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        d, left, up = hand_frame(pitch, yaw)
        return self.along * d + self.left * left + self.up * up

    @staticmethod
    def _feature(feature: np.ndarray) -> np.ndarray:
        f = np.asarray(feature, dtype=float)
        if f.ndim not in (1, 2) or f.shape[-1] != 5:
            raise ValueError(f"feature must have shape (5,) or (N, 5), got {f.shape}")
        return f

    def arm_from_object(self, feature: np.ndarray) -> np.ndarray:
        """The arm feature with which this hand holds the object where ``feature`` says.

        Parameters
        ----------
        feature : numpy.ndarray, shape (N, 5) or (5,)
            Held-object poses in the task mapping's feature form: wrist x, y, z (m), hand
            pitch, yaw (rad) of the nominal grasp.

        Returns
        -------
        numpy.ndarray, shape like ``feature``
            The person's wrist position and forearm (elbow→wrist) pitch and yaw.
        """
        f = self._feature(feature)
        out = f.copy()
        out[..., :3] = f[..., :3] - self._shift(f[..., 3], f[..., 4])
        out[..., 3] = f[..., 3] - self.wrist_pitch
        out[..., 4] = f[..., 4] - self.wrist_yaw
        return out

    def object_from_arm(self, feature: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`arm_from_object`: where this hand holds the object.

        Parameters
        ----------
        feature : numpy.ndarray, shape (N, 5) or (5,)
            Arm features: wrist x, y, z (m), forearm pitch, yaw (rad).

        Returns
        -------
        numpy.ndarray, shape like ``feature``
            The feature the task mapping turns into the held object's actual pose.
        """
        f = self._feature(feature)
        out = f.copy()
        out[..., 3] = f[..., 3] + self.wrist_pitch
        out[..., 4] = f[..., 4] + self.wrist_yaw
        out[..., :3] = f[..., :3] + self._shift(out[..., 3], out[..., 4])
        return out


@dataclass(frozen=True)
class Person:
    """A demonstrator: a mean grasp and the trial-to-trial habits around it.

    ``Person()`` is the nominal person (the task mapping's grasp, no jitter, no phase warp);
    :meth:`draw` gives a person within the documented bounds.

    Attributes
    ----------
    grasp : Grasp
        The person's usual grasp offset and wrist posture.
    regrasp_jitter : float
        Per-trial change of each grasp offset (m, ≥ 0, uniform ±).
    posture_jitter : float
        Per-trial change of each wrist angle (rad, ≥ 0, uniform ±).
    phase_skew : float
        The person's habitual phase warp of every segment (see :func:`min_jerk`).
    phase_jitter : float
        Per-trial, per-segment phase warp around ``phase_skew`` (≥ 0, uniform ±);
        ``|phase_skew| + phase_jitter`` ≤ :data:`PHASE_WARP_MAX`.
    name : str
    """

    grasp: Grasp = field(default_factory=Grasp)
    regrasp_jitter: float = 0.0
    posture_jitter: float = 0.0
    phase_skew: float = 0.0
    phase_jitter: float = 0.0
    name: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.grasp, Grasp):
            raise ValueError(f"grasp must be a Grasp, got {type(self.grasp).__name__}")
        for name, unit in (("regrasp_jitter", "m"), ("posture_jitter", "rad"), ("phase_jitter", "")):
            v = _finite(name, getattr(self, name), unit or "fraction")
            if v < 0:
                raise ValueError(f"{name} must be >= 0, got {v}")
            object.__setattr__(self, name, v)
        skew = _finite("phase_skew", self.phase_skew, "fraction")
        object.__setattr__(self, "phase_skew", skew)
        if abs(skew) + self.phase_jitter > PHASE_WARP_MAX:
            raise ValueError(f"|phase_skew| + phase_jitter must be <= {PHASE_WARP_MAX}, got "
                             f"{abs(skew)} + {self.phase_jitter}")
        if np.abs(self.grasp.offset).max() + self.regrasp_jitter > MAX_GRASP_OFFSET:
            raise ValueError(f"grasp offsets + regrasp_jitter must stay within ±{MAX_GRASP_OFFSET} m")
        if np.abs(self.grasp.bend).max() + self.posture_jitter > MAX_WRIST_BEND:
            raise ValueError(f"wrist bend + posture_jitter must stay within ±{MAX_WRIST_BEND:.4f} rad")

    @classmethod
    def draw(cls, seed: int | np.random.SeedSequence | np.random.Generator, name: str = "") -> Person:
        """A random person within the module's bounds.

        ``|along|`` in :data:`GRASP_ALONG_RANGE` and both wrist angles' magnitudes in
        :data:`WRIST_BEND_RANGE` (each with a random sign), ``left``, ``up`` uniform within
        ±:data:`GRASP_LATERAL_MAX`, ``phase_skew`` within ±:data:`PHASE_SKEW_MAX`; the jitters
        are :data:`REGRASP_JITTER`, :data:`POSTURE_JITTER` and :data:`PHASE_JITTER`.

        Parameters
        ----------
        seed : int, numpy.random.SeedSequence or numpy.random.Generator
        name : str

        Returns
        -------
        Person
        """
        rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        sign = rng.choice([-1.0, 1.0], size=3)
        along = sign[0] * rng.uniform(*GRASP_ALONG_RANGE)
        left, up = rng.uniform(-GRASP_LATERAL_MAX, GRASP_LATERAL_MAX, 2)
        wrist_pitch, wrist_yaw = sign[1:] * rng.uniform(*WRIST_BEND_RANGE, 2)
        skew = rng.uniform(-PHASE_SKEW_MAX, PHASE_SKEW_MAX)
        return cls(Grasp(along, left, up, wrist_pitch, wrist_yaw), REGRASP_JITTER, POSTURE_JITTER,
                   skew, PHASE_JITTER, name)

    def trial_grasp(self, rng: np.random.Generator) -> Grasp:
        """This trial's grasp: the person's, each value jittered uniformly (5 draws from ``rng``)."""
        u = rng.uniform(-1.0, 1.0, 5)
        g = self.grasp
        return Grasp(*(g.offset + self.regrasp_jitter * u[:3]), *(g.bend + self.posture_jitter * u[3:]))

    def phase_warps(self, rng: np.random.Generator, n_segments: int) -> np.ndarray:
        """This trial's per-segment phase warps, shape (n_segments,) (``n_segments`` draws)."""
        return self.phase_skew + self.phase_jitter * rng.uniform(-1.0, 1.0, n_segments)


def person_for_seed(seed: int | np.random.SeedSequence) -> Person:
    """The demonstrator of a seed: one person per root seed.

    Drawn from the seed's root entropy only (not its spawn key), so every trial, target and
    task simulated from one seed — e.g. all demonstrations the stage records with ``seed`` —
    shows the same person.

    Parameters
    ----------
    seed : int or numpy.random.SeedSequence

    Returns
    -------
    Person
    """
    entropy = seed.entropy if isinstance(seed, np.random.SeedSequence) else int(seed)
    ss = np.random.SeedSequence(entropy, spawn_key=(_PERSON_STREAM,))
    return Person.draw(ss, name=f"person of seed {entropy}")


@dataclass(frozen=True)
class ArmMotion:
    """Continuous arm motion of one trial (evaluate at any time with :meth:`sample`).

    Attributes
    ----------
    shoulder : numpy.ndarray, shape (3,)
        The shoulder (fixed-shoulder motions) or the body's reference position (with
        ``knot_shoulder``; renderers draw the static torso there).
    knot_times : numpy.ndarray, shape (K,)
        Via times (s), starting at 0.
    knot_wrist : numpy.ndarray, shape (K, 3)
        Via wrist positions (reachable).
    knot_swivel : numpy.ndarray, shape (K,)
        Via elbow swivel angles (unwrapped, rad).
    dims : ArmDimensions
    stop_at_vias : bool or numpy.ndarray, shape (K,) of bool
        Rest-to-rest segments instead of passing through the vias (all, or masked vias).
    knot_shoulder : numpy.ndarray, shape (K, 3), optional
        Per-via shoulder positions, interpolated with the wrist's minimum-jerk timing.
    phase_warp : numpy.ndarray, shape (K - 1,), optional
        Per-segment phase warp (see :func:`min_jerk`).
    hand_bend : tuple[float, float]
        Hand pitch and yaw minus the forearm's (rad): where the hand tip points.
    """

    shoulder: np.ndarray
    knot_times: np.ndarray
    knot_wrist: np.ndarray
    knot_swivel: np.ndarray
    dims: ArmDimensions = field(default_factory=ArmDimensions)
    stop_at_vias: bool | np.ndarray = False
    knot_shoulder: np.ndarray | None = None
    phase_warp: np.ndarray | None = None
    hand_bend: tuple[float, float] = (0.0, 0.0)

    @property
    def duration(self) -> float:
        """Motion duration (s)."""
        return float(self.knot_times[-1])

    def sample(self, t: np.ndarray) -> dict[str, np.ndarray]:
        """Joint positions at times ``t``, shape (N,); clamped to [0, duration].

        With per-via shoulders the wrist follows its minimum-jerk path exactly; where the
        interpolated shoulder would leave the arm's reach it is moved radially about the
        wrist (the wrist, which carries the task, is never moved). The hand tip lies
        ``dims.hand`` from the wrist along the forearm bent by ``hand_bend``.

        Returns
        -------
        dict[str, numpy.ndarray]
            ``shoulder``, ``elbow``, ``wrist``, ``hand`` (tip), each (N, 3).
        """
        t = np.atleast_1d(np.asarray(t, float))
        parts = [self.knot_wrist, self.knot_swivel[:, None]]
        if self.knot_shoulder is not None:
            parts.append(self.knot_shoulder)
        q = min_jerk(self.knot_times, np.column_stack(parts), t, stop_at_vias=self.stop_at_vias,
                     phase_warp=self.phase_warp)
        if self.knot_shoulder is None:
            shoulder = np.broadcast_to(self.shoulder, (t.size, 3))
            wrist = clamp_reach(self.shoulder, q[:, :3], self.dims)
        else:
            wrist = q[:, :3]
            shoulder = _clamp_shoulder(q[:, 4:7], wrist, self.dims)
        elbow = elbow_position(shoulder, wrist, q[:, 3], self.dims)
        if self.hand_bend[0] == 0.0 and self.hand_bend[1] == 0.0:
            hand = wrist + self.dims.hand * _unit(wrist - elbow)
        else:  # the hand bent at the wrist: the tip is off the elbow→wrist line
            p, y = pitch_yaw(elbow, wrist)
            bent = direction_from_pitch_yaw(p + self.hand_bend[0], y + self.hand_bend[1])
            hand = wrist + self.dims.hand * bent
        return {
            "shoulder": np.array(shoulder, dtype=float),
            "elbow": elbow,
            "wrist": wrist,
            "hand": hand,
        }


@dataclass(frozen=True)
class Trial:
    """One simulated demonstration (ground truth).

    Attributes
    ----------
    index : int
        Trial number within its :func:`simulate_trials` call.
    motion : ArmMotion
        Continuous motion (used by renderers for sub-frame times).
    t : numpy.ndarray, shape (T,)
        Sample times (s), from 0 to the duration at the requested rate.
    shoulder, elbow, wrist, hand : numpy.ndarray, shape (T, 3)
        Ground-truth joint positions (hand = hand tip).
    person : Person
        The demonstrator.
    grasp : Grasp
        This trial's grasp (the person's, jittered).
    route_offsets : numpy.ndarray, shape (K, 3)
        This trial's route-choice offset of each via's held-object position (m; 0 off the
        route runs).
    """

    index: int
    motion: ArmMotion
    t: np.ndarray
    shoulder: np.ndarray
    elbow: np.ndarray
    wrist: np.ndarray
    hand: np.ndarray
    person: Person = field(default_factory=Person)
    grasp: Grasp = field(default_factory=Grasp)
    route_offsets: np.ndarray | None = None

    @property
    def duration(self) -> float:
        """Trial duration (s)."""
        return self.motion.duration

    @property
    def joints(self) -> dict[str, np.ndarray]:
        """Joint name -> positions (T, 3)."""
        return {"shoulder": self.shoulder, "elbow": self.elbow, "wrist": self.wrist, "hand": self.hand}

    @property
    def pitch(self) -> np.ndarray:
        """Hand pitch (T,) from elbow→wrist."""
        return pitch_yaw(self.elbow, self.wrist)[0]

    @property
    def yaw(self) -> np.ndarray:
        """Hand yaw (T,) from elbow→wrist."""
        return pitch_yaw(self.elbow, self.wrist)[1]

    @property
    def arm_feature(self) -> np.ndarray:
        """The ground-truth arm feature (T, 5): wrist x, y, z, forearm pitch, unwrapped yaw.

        What a perfect tracker gives (cf. :func:`ertchd.feature.hand_pose_from_elbow_wrist`).
        """
        p, y = pitch_yaw(self.elbow, self.wrist)
        return np.column_stack([self.wrist, p, np.unwrap(y)])

    @property
    def object_feature(self) -> np.ndarray:
        """The held object's actual path (T, 5) in the task mapping's feature form.

        ``grasp.object_from_arm(arm_feature)``: the feature the task mapping must be given to
        put the object where this person's hand really held it.
        """
        return self.grasp.object_from_arm(self.arm_feature)


def _check_reach(outline: Outline, dims: ArmDimensions, slack: float = 0.05) -> None:
    if outline.shoulders is not None:  # the shoulders are placed to suit each via
        return
    dist = np.linalg.norm(outline.positions - outline.shoulder, axis=1)
    for i, d in enumerate(dist):
        if d > dims.max_reach + slack or d < dims.min_reach - slack:
            raise ValueError(
                f"via {i} is {d:.3f} m from the shoulder; reachable range is "
                f"[{dims.min_reach:.3f}, {dims.max_reach:.3f}] m"
            )


def make_motion(
    shoulder: np.ndarray,
    positions: np.ndarray,
    pitch: np.ndarray,
    yaw: np.ndarray,
    duration: float,
    *,
    dims: ArmDimensions = ArmDimensions(),
    segment_weights: np.ndarray | None = None,
    stop_at_vias: bool | np.ndarray = False,
    shoulders: np.ndarray | None = None,
    phase_warp: np.ndarray | None = None,
    hand_bend: tuple[float, float] = (0.0, 0.0),
) -> ArmMotion:
    """Deterministic motion through given via poses in a given total duration.

    Parameters
    ----------
    shoulder : numpy.ndarray, shape (3,)
        The fixed shoulder, or the body's reference position when ``shoulders`` is given.
    positions : numpy.ndarray, shape (K, 3)
        Via wrist positions (clamped into reach for a fixed shoulder; used as they are with
        per-via shoulders).
    pitch, yaw : numpy.ndarray, shape (K,)
        Via direction targets (met exactly with per-via shoulders).
    duration : float
        Total duration (s), split over segments in proportion to their length (floor 3 cm)
        times ``segment_weights``.
    dims : ArmDimensions
    segment_weights : numpy.ndarray, shape (K - 1,), optional
    stop_at_vias : bool or numpy.ndarray, shape (K,) of bool
        Rest at all / the masked vias (see :func:`min_jerk`).
    shoulders : numpy.ndarray, shape (K, 3), optional
        Per-via shoulder hints: the shoulder of via k is placed one upper-arm length from the
        via's exact elbow towards ``shoulders[k]``.
    phase_warp : numpy.ndarray, shape (K - 1,), optional
        Per-segment phase warp (see :func:`min_jerk`).
    hand_bend : tuple[float, float]
        Hand pitch and yaw minus the forearm's (rad), for the hand tip.

    Returns
    -------
    ArmMotion
    """
    shoulder = np.asarray(shoulder, float)
    positions = np.asarray(positions, float)
    dirs = direction_from_pitch_yaw(pitch, yaw).reshape(-1, 3)
    knot_shoulder = None
    if shoulders is None:
        wrist = clamp_reach(shoulder, positions, dims)
        swivel = np.unwrap([best_swivel(shoulder, w, d, dims) for w, d in zip(wrist, dirs, strict=True)])
    else:
        wrist = positions.copy()
        _, knot_shoulder, swivel = _exact_arm(wrist, dirs, np.asarray(shoulders, float), dims)
        swivel = np.unwrap(swivel)
    w = np.maximum(np.linalg.norm(np.diff(wrist, axis=0), axis=1), 0.03)
    if segment_weights is not None:
        w = w * np.asarray(segment_weights, float)
    times = np.concatenate([[0.0], np.cumsum(w / w.sum() * duration)])
    stop = stop_at_vias if np.ndim(stop_at_vias) == 0 else _stop_mask(stop_at_vias, len(wrist))
    warp = None if phase_warp is None else np.asarray(phase_warp, float).reshape(-1).copy()
    bend = (float(hand_bend[0]), float(hand_bend[1]))
    return ArmMotion(shoulder, times, wrist, swivel, dims, stop, knot_shoulder, warp, bend)


def _uniform_in_ball(rng: np.random.Generator, radius: float) -> np.ndarray:
    """A point (3,) drawn uniformly in the ball of ``radius`` about 0 (4 draws)."""
    v = rng.normal(size=3)
    r = radius * rng.uniform() ** (1.0 / 3.0)
    return v / max(float(np.linalg.norm(v)), 1e-12) * r


def simulate_trials(
    outline: Outline,
    n_trials: int,
    seed: int | np.random.SeedSequence,
    rate_hz: float = 100.0,
    *,
    dims: ArmDimensions = ArmDimensions(),
    duration_range: tuple[float, float] = (2.0, 5.0),
    via_scatter: float = 0.02,
    pose_scatter: float = np.deg2rad(3.0),
    shoulder_scatter: float = 0.01,
    stop_at_vias: bool = False,
    person: Person | None = None,
) -> list[Trial]:
    """Simulate repeated human demonstrations of an outline.

    Each trial scatters the shoulder (``shoulder_scatter`` m std per axis), the via positions
    (``via_scatter`` m std per axis) and the via pitch/yaw targets (``pose_scatter`` rad std),
    each via's scatter multiplied by its ``Via.scatter``, draws a total duration uniformly in
    ``duration_range`` and segment-time jitter (±15 %), and moves through the vias with
    minimum-jerk segments (resting at vias with ``Via.stop``, or at all if ``stop_at_vias``).

    Then the person (see the module docstring): every run of route vias (``Via.route``) is
    shifted by one offset uniform in the ball of the run's smallest radius, the trial's grasp
    (:meth:`Person.trial_grasp`) turns the via poses into the arm poses that hold the object
    there (:meth:`Grasp.arm_from_object`), and every segment's phase is warped
    (:meth:`Person.phase_warps`).

    With per-via ``Outline.shoulders`` the trial's shoulder offset moves every via's shoulder
    hint; the shoulders are then placed to meet the (scattered) via pitch/yaw exactly, so the
    shoulder scatter changes the arm's posture, not the hand's pose.

    Parameters
    ----------
    outline : Outline
    n_trials : int
    seed : int or numpy.random.SeedSequence
        Trial ``i`` depends only on (seed, i), not on ``n_trials``.
    rate_hz : float
        Sampling rate of the returned arrays.
    person : Person, optional
        The demonstrator; default :func:`person_for_seed` for a held-object outline
        (``Outline.held_object``), else the nominal ``Person()``.

    Returns
    -------
    list[Trial]
    """
    if n_trials < 0:
        raise ValueError("n_trials must be >= 0")
    if rate_hz <= 0:
        raise ValueError("rate_hz must be > 0")
    lo, hi = duration_range
    if not 0 < lo <= hi:
        raise ValueError("duration_range must satisfy 0 < low <= high")
    if person is not None and not isinstance(person, Person):
        raise ValueError(f"person must be a Person, got {type(person).__name__}")
    _check_reach(outline, dims)
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    if person is None:
        person = person_for_seed(ss) if outline.held_object else Person()
    scale = outline.scatters
    stop = outline.stops | bool(stop_at_vias)
    runs = outline.route_runs()
    routes = outline.routes
    trials = []
    for i, child in enumerate(ss.spawn(n_trials)):
        rng = np.random.default_rng(child)
        k = len(outline.vias)
        shoulder = outline.shoulder + rng.normal(0.0, shoulder_scatter, 3)
        pos = outline.positions + rng.normal(0.0, via_scatter, (k, 3)) * scale[:, None]
        pitch = outline.pitches + rng.normal(0.0, pose_scatter, k) * scale
        yaw = outline.yaws + rng.normal(0.0, pose_scatter, k) * scale
        duration = float(rng.uniform(lo, hi))
        weights = rng.uniform(0.85, 1.15, k - 1)
        # The person's draws come after the scatter's, so an outline without route vias
        # demonstrated by the nominal person gives the same trials as before the person model.
        route = np.zeros((k, 3))
        for run in runs:
            route[run] = _uniform_in_ball(rng, float(routes[run].min()))
        grasp = person.trial_grasp(rng)
        warp = person.phase_warps(rng, k - 1)
        arm = grasp.arm_from_object(np.column_stack([pos + route, pitch, yaw]))
        hints = None if outline.shoulders is None else outline.shoulders + (shoulder - outline.shoulder)
        motion = make_motion(
            shoulder, arm[:, :3], arm[:, 3], arm[:, 4], duration, dims=dims, segment_weights=weights,
            stop_at_vias=stop if stop.any() else False, shoulders=hints, phase_warp=warp,
            hand_bend=(grasp.wrist_pitch, grasp.wrist_yaw),
        )
        t = np.arange(int(np.floor(duration * rate_hz + 1e-9)) + 1) / rate_hz
        j = motion.sample(t)
        trials.append(Trial(i, motion, t, j["shoulder"], j["elbow"], j["wrist"], j["hand"], person, grasp,
                            route))
    return trials


def sample_outline() -> Outline:
    """A shelf-pick-like outline (task 1 of the paper) for examples, tests and benchmarks.

    Reach forward to an object on a shelf at chest height, tilt it toward the body, lift it
    diagonally up and back, then move it down to the desk on the left-front.
    """
    return Outline(
        vias=(
            Via((0.50, -0.12, 1.20), 0.07, 0.15),
            Via((0.42, -0.12, 1.28), -0.35, 0.35),
            Via((0.30, -0.04, 1.42), -0.95, 0.60),
            Via((0.36, 0.10, 1.08), 0.55, 0.65),
        ),
        shoulder=(0.0, -0.19, 1.40),
        name="shelf-pick",
    )
