"""The demonstrating person: grasp, wrist posture and the habits the task mapping does not know.

A real demonstrator is not the robot's solution in disguise. An outline with
``Outline.held_object`` (the task outlines of :func:`ertchd.demo.task_outline`) gives the poses
of the *held object*, written as the features that the task's fixed feature → TCP mapping
(:mod:`ertchd.tasks._frame`: grasp point ``GRASP_FROM_WRIST`` along the forearm,
tool pitch = forearm pitch + a task offset) turns into them. The person (:class:`Person`)
carries the object through those poses with their own hand, which the mapping does not know:

* a **grasp offset** (:class:`Grasp`): the grasp point lies ``along`` further along the hand
  than the mapping's distance and ``left`` / ``up`` beside it (hand frame of
  :func:`ertchd.demo.synthetic._arm.hand_frame`);
* a **wrist posture**: the hand is bent against the forearm by ``wrist_pitch`` /
  ``wrist_yaw``, so the elbow→wrist direction a tracker sees is not the tool's direction
  (the ground-truth hand tip follows the bent hand);
* per trial, a small regrasp (``regrasp_jitter`` m, ``posture_jitter`` rad, uniform), a
  **route choice** through each passage (``Via.route``: one offset per run of consecutive
  route vias, uniform in a ball of that radius — the task outline sets it to a safe fraction
  of the held object's clearance) and **timing**: on top of the duration and segment-time
  draws, every segment's phase is warped (``phase_skew`` ± ``phase_jitter``: at the
  segment's half time its phase is that much ahead or behind, the peak speed early or late;
  :func:`ertchd.demo.synthetic._timing.min_jerk`).

The person reaches each (scattered, route-shifted) object pose exactly with their own grasp
(:meth:`Grasp.arm_from_object`); their actual held-object path is
``Trial.object_feature`` (what the fixed mapping would need to be told to reproduce it),
while the tracked arm, mapped through the fixed mapping, is off by a few cm and degrees.
:func:`ertchd.demo.simulate_trials` draws the person from the seed (:func:`person_for_seed`,
one person per root seed) for held-object outlines, and uses the nominal person ``Person()``
(no offsets, no warp: the forearm *is* the outline) for plain wrist outlines such as
:func:`ertchd.demo.sample_outline`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._arm import hand_frame

__all__ = [
    "GRASP_ALONG_RANGE",
    "GRASP_LATERAL_MAX",
    "MAX_GRASP_OFFSET",
    "MAX_WRIST_BEND",
    "PHASE_JITTER",
    "PHASE_SKEW_MAX",
    "PHASE_WARP_MAX",
    "POSTURE_JITTER",
    "REGRASP_JITTER",
    "WRIST_BEND_RANGE",
    "Grasp",
    "Person",
    "person_for_seed",
]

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
MAX_GRASP_OFFSET = 0.06
"""Largest grasp offset (m) per axis a :class:`Grasp` accepts (a hand is ~ 10 cm long)."""
MAX_WRIST_BEND = np.deg2rad(20.0)
"""Largest wrist bend (rad) per angle a :class:`Grasp` accepts: beyond this it is not a bias
but a different way of holding the object, which the task mapping must be told."""
_PERSON_STREAM = 0x5045_5253  # spawn key of the person's stream ("PERS"), apart from trial keys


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
        The person's habitual phase warp of every segment (see
        :func:`ertchd.demo.synthetic._timing.min_jerk`).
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
