"""Where the human's feature points for the robot: the task-frame mapping of each task.

The demonstrator faces the furniture as the robot does, so the paper's body axes at the task
start (x ⟂ frontal plane = forward, y ⟂ sagittal plane = to the left, z ⟂ transverse plane =
up) are the robot base frame's axes: positions carry over without rotation.  The feature's
position is the **wrist**; the robot's TCP is the grasp point, :data:`GRASP_FROM_WRIST` further
along the forearm direction (the paper's heuristic: the hand tip lies on the elbow→wrist
line).  The hand's yaw is the tool's yaw.  The hand's pitch maps to the tool's pitch with a
per-task offset: a person placing an object into a box from above keeps the forearm inclined
(about 63° down) while the robot's gripper points straight down, so ``box_place`` adds
π/2 − 1.1 rad; on the shelf and the wall, forearm and tool are both level (offset 0).  Roll is
0 (the paper's second heuristic).  Each task states its offset (``TaskDef.pitch_offset``, in
its module); the mapping and the grasp distance are here.

    TCP position = wrist + GRASP_FROM_WRIST · d(pitch_h, yaw)
    tool pitch   = pitch_h + pitch_offset,   tool yaw = yaw,   roll = 0

with ``d(p, y) = (cos p cos y, cos p sin y, −sin p)``.  :meth:`TaskFrame.feature_from_via`
is the inverse; :func:`ertchd.demo.task_outline` uses it to write the robot's outline as
held-object features for the synthetic demonstrator.  The mapping is fixed: it knows nothing
of the person who demonstrates.  The synthetic person (``ertchd.demo.synthetic._person.Person``)
holds the object with their own grasp offset and wrist posture, so their tracked arm read
through this mapping is a few cm and degrees off the robot's outline, as a real person's is.

Where the two constants come from
---------------------------------
Both were set by hand from human proportions when the task frames were written (commit
28ac8ba, "task frames"); neither was fitted to data, and no later commit changed them.

``GRASP_FROM_WRIST = 0.08`` m
    The wrist joint (the tracker's wrist keypoint) to the middle of the grasp, along the
    hand.  An adult hand is about 18–19 cm from the wrist crease to the middle fingertip with
    a palm of about 10–11 cm; a 5 cm object held in a power or precision grasp has its centre
    roughly 7–9 cm beyond the wrist joint, so 8 cm — the middle of the grasp of an adult hand.
    Real people differ by a few cm (hand size, how far into the fingers they hold the
    object); the synthetic person draws this difference (``Grasp.along`` 1–3 cm either way,
    plus up to 1.5 cm sideways).

``box_place`` pitch offset ``π/2 − 1.1`` rad (≈ 0.47 rad, 27°)
    The robot places the object with its gripper pointing straight down (tool pitch π/2).  A
    standing person reaching down into a box on a 25 cm table cannot point the forearm
    straight down: the elbow would have to be lifted above the wrist, high and out to the
    side.  They keep the forearm inclined — 1.1 rad ≈ 63° below horizontal, the elbow some
    24 cm above and 12 cm behind the wrist — and flex the hand at the wrist by the remaining
    27° (well inside the wrist's ≈ 70° flexion range) to hold the object upright.  The
    elbow→wrist tracker sees only the forearm, so the mapping adds the 27°.  On the shelf and
    the wall the object is carried level with a level forearm (offset 0).

What a real user sets
---------------------
Measure both for the person and task that are demonstrated, with the tracker that will
record the demonstrations (its wrist keypoint defines "the wrist"):

* **grasp distance** — with the object held as in the task, the distance from the tracked
  wrist to the centre of the object's grasp (the point the robot's TCP is), projected on the
  forearm direction: with a ruler, or with motion capture as the paper did (wrist, palm, index
  and thumb markers: the mean distance from the wrist marker to the middle of the thumb and
  index markers over the frames the object is held);
* **pitch offset** — hold the object still at a characteristic pose of the task (e.g. just
  above the slot, upright) for a second and read the tracker's elbow→wrist pitch; the offset
  is the robot's tool pitch at that pose minus the mean tracked pitch (π/2 − 1.1 for a
  forearm at 1.1 rad).  Check the yaw the same way: a person with a habitual radial or ulnar
  deviation would need a yaw offset, which this mapping (yaw offset 0) does not have.

Uncalibrated, the person's offsets stay in the demonstrated feature (a few cm, several
degrees); ERTC-HD uses the feature only as a rough clue and the planner repairs the rest.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ertchd.robot import direction_from_pitch_yaw, pose_from_position_pitch_yaw
from ertchd.tasks._def import TaskDef, Via, tcp_pose
from ertchd.tasks._registry import get_task

GRASP_FROM_WRIST = 0.08
"""Wrist → grasp point (the robot's TCP) along the forearm direction, m: the middle of the grasp
of an adult hand (see the module docstring for its origin and how to measure it)."""


@dataclass(frozen=True)
class TaskFrame:
    """The feature → TCP mapping of one task (see the module docstring).

    ``task_def``: a user's scene for the task (:meth:`ertchd.tasks.TaskDef.from_scene`);
    its targets' poses then give :meth:`outline` and :meth:`means`, the mapping stays the
    task's."""

    task: str
    pitch_offset: float
    task_def: TaskDef | None = field(default=None, compare=False, repr=False)

    def _tdef(self) -> TaskDef:
        return self.task_def if self.task_def is not None else get_task(self.task)

    def tcp_poses(self, feature: np.ndarray) -> np.ndarray:
        """TCP poses (N, 4, 4) for feature rows (N, 5): wrist x, y, z, hand pitch, yaw."""
        f = np.asarray(feature, dtype=float)
        if f.ndim != 2 or f.shape[1] != 5:
            raise ValueError(f"feature must have shape (N, 5), got {f.shape}")
        tcp = f[:, :3] + GRASP_FROM_WRIST * direction_from_pitch_yaw(f[:, 3], f[:, 4])
        return pose_from_position_pitch_yaw(tcp, f[:, 3] + self.pitch_offset, f[:, 4])

    def feature_from_via(self, via: Via) -> np.ndarray:
        """The human feature (5,) that maps to the robot's via pose."""
        pitch_h = via.pitch - self.pitch_offset
        wrist = np.asarray(via.position) - GRASP_FROM_WRIST * direction_from_pitch_yaw(np.asarray(pitch_h),
                                                                         np.asarray(via.yaw))
        return np.array([*wrist, pitch_h, via.yaw])

    def outline(self, target: int) -> np.ndarray:
        """The task's outline for ``target`` as human features, shape (k, 5)."""
        return np.array([self.feature_from_via(v) for v in self._tdef().outline(target)])

    def means(self) -> tuple[np.ndarray, np.ndarray]:
        """Task-relevant mean start and goal features (5,) each (paper §III-D.4).

        The mean of the outlines' first and last vias over all targets: the centre of the
        lined-up objects and the desk goal (shelf), the start beside the table and the centre
        of the slots (box), the start before the wall and the middle of the hooks (hooks).
        For a user's scene: the mean of its targets' start and goal poses.
        """
        outlines = [self.outline(t) for t in range(self._tdef().n_targets)]
        return (np.mean([o[0] for o in outlines], axis=0),
                np.mean([o[-1] for o in outlines], axis=0))

    def check_round_trip(self, via: Via) -> float:
        """Largest error (m or rad) of via → feature → TCP pose against the via's pose."""
        T = self.tcp_poses(self.feature_from_via(via)[None])[0]
        return float(np.abs(T - tcp_pose(via)).max())


def task_frame(task: str | TaskDef) -> TaskFrame:
    """The :class:`TaskFrame` of ``task`` (a clear error for an unknown name); a user's
    scene (:class:`~ertchd.tasks.TaskDef` with ``scene``) keeps its task's mapping."""
    tdef = get_task(task)
    return TaskFrame(tdef.name, float(tdef.pitch_offset),
                     task_def=tdef if tdef.scene is not None else None)

