"""Synthetic human demonstrator: a right arm moving through an outline of hand poses.

Task frame (paper §IV-B.1, at the task start): x ⟂ frontal plane (forward from the body),
y ⟂ sagittal plane (to the body's left), z ⟂ transverse plane (up); right-handed, metres.

The demonstrator is built from one concept per module:

* :mod:`ertchd.demo.synthetic._arm` — the arm (upper arm 0.30 m, forearm 0.27 m, hand 0.09 m), the
  hand-direction convention and the two-link geometry: elbow swivel for a fixed shoulder,
  exact elbow and shoulder for per-via shoulders;
* :mod:`ertchd.demo.synthetic._timing` — minimum-jerk segments between vias, resting at ``stop`` vias,
  re-timed by a phase warp;
* :mod:`ertchd.demo.synthetic._outline` — the outline: vias (pose, scatter, rest, route choice) and a
  fixed or per-via shoulder;
* :mod:`ertchd.demo.synthetic._person` — the person who demonstrates: own grasp offset, wrist posture,
  regrasp, route and timing habits, drawn from the seed for held-object outlines;
* this module — one trial's continuous motion (:class:`ArmMotion`, :func:`make_motion`), its
  sampled ground truth (:class:`Trial`) and the repeated, scattered trials of an outline
  (:func:`simulate_trials`).

With a fixed shoulder a via's pitch/yaw is a target the elbow swivel gets the forearm as close
to as the arm allows; with per-via shoulders it is met exactly and, between vias, the shoulder
follows the same minimum-jerk timing as the wrist. The realised pitch/yaw (ground truth) are
those of the elbow→wrist direction.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ertchd.robot import direction_from_pitch_yaw

from ._arm import (
    ArmDimensions,
    best_swivel,
    clamp_reach,
    clamp_shoulder,
    elbow_position,
    exact_arm,
    pitch_yaw,
    unit,
)
from ._outline import Outline
from ._person import Grasp, Person, person_for_seed
from ._timing import min_jerk, stop_mask

__all__ = ["ArmMotion", "Trial", "make_motion", "simulate_trials"]

_DEFAULT_DIMS = ArmDimensions()  # the adult arm of ArmDimensions' defaults (frozen: one shared instance)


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
            shoulder = clamp_shoulder(q[:, 4:7], wrist, self.dims)
        elbow = elbow_position(shoulder, wrist, q[:, 3], self.dims)
        if self.hand_bend[0] == 0.0 and self.hand_bend[1] == 0.0:
            hand = wrist + self.dims.hand * unit(wrist - elbow)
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
    dims: ArmDimensions = _DEFAULT_DIMS,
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
        _, knot_shoulder, swivel = exact_arm(wrist, dirs, np.asarray(shoulders, float), dims)
        swivel = np.unwrap(swivel)
    w = np.maximum(np.linalg.norm(np.diff(wrist, axis=0), axis=1), 0.03)
    if segment_weights is not None:
        w = w * np.asarray(segment_weights, float)
    times = np.concatenate([[0.0], np.cumsum(w / w.sum() * duration)])
    stop = stop_at_vias if np.ndim(stop_at_vias) == 0 else stop_mask(stop_at_vias, len(wrist))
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
    dims: ArmDimensions = _DEFAULT_DIMS,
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

    Then the person (see :mod:`ertchd.demo.synthetic._person`): every run of route vias (``Via.route``) is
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

