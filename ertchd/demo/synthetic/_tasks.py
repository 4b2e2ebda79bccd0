"""Default demonstrations of the paper's three tasks: outlines, counts, camera (§IV-B.1).

The demonstrated task of a target is the robot's obstacle-avoiding outline
(:meth:`ertchd.tasks.TaskDef.outline`, TCP via poses in the nominal scene): the held object
must pass through those poses. :func:`task_outline` writes them as the features that the
task's fixed feature → TCP mapping (:func:`ertchd.tasks.task_frame`) turns into them
(``Outline.held_object``). The person who demonstrates (:class:`ertchd.demo.synthetic._person.Person`,
drawn from the seed) holds the object with their own grasp offset and wrist posture, which the
mapping does not know, so their tracked arm mapped back is a few cm and degrees off the
outline — as a real person's would be. The task frame of the demonstrations is the robot base
frame (the person faces the furniture as the robot does).

How a careful person carries the held object through the scene's narrow passages:

* **Passage vias** are those where the held object, carried along the outline in the nominal
  scene, comes closer than :data:`PASSAGE_CLEARANCE` (3 cm) to the scene — at the via itself
  or anywhere on the straight segments to its neighbours (sampled every few mm). Call that
  smallest clearance the via's *near clearance* c.
* **Route choice**: each trial the person takes one way through each passage — every run of
  consecutive passage vias, except the outline's first and last via (where the object is
  picked up and put down), is shifted by one offset uniform in a ball of radius
  :data:`ROUTE_FRACTION` · c (the run's smallest c) (``Via.route``).
* **Precision**: a passage via's trial-to-trial scatter scale is
  ``clip(c / PASSAGE_SCATTER_RATIO, MIN_PASSAGE_SCATTER, PASSAGE_SCATTER)`` — at most 0.1 of
  the default 2 cm / 3° scatter, and so that 5 standard deviations of the via's position
  scatter (0.02 m · scale) fit the other half of c (3 mm at the shelf's start → 0.015,
  σ = 0.3 mm). Route offset plus 5 σ of scatter stay within c: a translation of the held
  object by less than c cannot make it touch the scene, here or on the straight segments
  between the shifted vias (their points move by at most the larger end's shift). What this
  bound does not cover — the pose scatter's small rotations and the forearm direction's
  slight wander between two vias — the ground-truth check at 100 Hz does
  (:func:`held_object_path_clearance`).
* The hand rests at passage vias (``Via.stop``), so every segment between two of them is
  straight (rest-to-rest minimum jerk), as the robot's scripted path is.
* Every via gets its own shoulder (:func:`ertchd.demo.synthetic._arm.natural_shoulders`: the person leans or
  steps between shelf and desk), so the forearm meets the pitch/yaw that the person's wrist
  posture needs at the via exactly.

The person's actual held-object path (:func:`held_object_path`) is what must stay
collision-free; :func:`outline_gap` measures how far a demonstrated feature, read through the
fixed mapping, lies from the robot's outline.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ertchd.demo._camera import Camera, side_camera
from ertchd.tasks import build_scene, get_task, tcp_pose
from ertchd.tasks._frame import task_frame
from ertchd.world import held_object_clearance

from ._arm import ArmDimensions, natural_shoulders
from ._demonstrator import Trial
from ._outline import Outline

__all__ = [
    "PASSAGE_CLEARANCE",
    "ROUTE_FRACTION",
    "held_object_path",
    "held_object_path_clearance",
    "outline_gap",
    "passage_clearances",
    "task_camera",
    "task_outline",
]

PASSAGE_CLEARANCE = 0.03
"""A via whose held-object clearance (at it or on its segments) is below this is a passage via (m)."""
PASSAGE_SCATTER = 0.1
"""Largest scatter scale of a passage via."""
MIN_PASSAGE_SCATTER = 0.01
"""Smallest scatter scale of a passage via (σ = 0.2 mm)."""
ROUTE_FRACTION = 0.5
"""Share of a passage run's near clearance its route offset may use (the radius of its ball)."""
PASSAGE_SCATTER_RATIO = 0.2
"""Near clearance (m) per unit scatter scale of a passage via: 5 σ of the 2 cm default position
scatter fit the ``1 − ROUTE_FRACTION`` of the clearance the route choice leaves."""
_SEGMENT_STEP = 0.004  # m of wrist travel between clearance samples on a segment


def _features(task: str, target: int) -> np.ndarray:
    get_task(task).build(target)  # clear errors for unknown tasks / targets
    return task_frame(task).outline(target)


@lru_cache(maxsize=64)
def _clearances(task: str, target: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    feat = _features(task, target)
    tf = task_frame(task)
    scene = build_scene(task, target)
    rows, seg_of = [feat], [np.full(len(feat), -1)]
    for k, (a, b) in enumerate(zip(feat[:-1], feat[1:], strict=True)):
        n = max(int(np.ceil(np.linalg.norm(b[:3] - a[:3]) / _SEGMENT_STEP)), 8)
        s = np.linspace(0.0, 1.0, n + 1)[1:-1, None]
        rows.append(a + (b - a) * s)
        seg_of.append(np.full(len(s), k))
    poses = tf.tcp_poses(np.concatenate(rows))
    c = held_object_clearance(scene, poses)
    seg_of = np.concatenate(seg_of)
    via_c = c[: len(feat)]
    seg_c = [float(min(c[seg_of == k].min(), via_c[k], via_c[k + 1])) for k in range(len(feat) - 1)]
    return tuple(float(v) for v in via_c), tuple(seg_c)


def passage_clearances(task: str, target: int) -> tuple[np.ndarray, np.ndarray]:
    """Held-object clearance of the nominal outline of ``task`` / ``target``.

    Returns
    -------
    via : numpy.ndarray, shape (K,)
        Clearance (m, capped at 0.1) with the object carried at each via pose.
    segment : numpy.ndarray, shape (K - 1,)
        Smallest clearance on the straight (feature-space) segment between vias k and k + 1.
    """
    via, seg = _clearances(task, int(target))
    return np.array(via), np.array(seg)


@lru_cache(maxsize=64)
def _outline(task: str, target: int) -> Outline:
    feat = _features(task, target)
    via_c, seg_c = passage_clearances(task, target)
    near = via_c.copy()
    near[:-1] = np.minimum(near[:-1], seg_c)
    near[1:] = np.minimum(near[1:], seg_c)
    passage = near < PASSAGE_CLEARANCE
    scatter = np.where(
        passage, np.clip(near / PASSAGE_SCATTER_RATIO, MIN_PASSAGE_SCATTER, PASSAGE_SCATTER), 1.0
    )
    # The first and last vias are where the object is picked up and put down, not a way
    # through: no route choice there (their scatter stays).
    route = np.where(passage, ROUTE_FRACTION * near, 0.0)
    route[[0, -1]] = 0.0
    dims = ArmDimensions()
    shoulders = natural_shoulders(feat[:, :3], feat[:, 3], feat[:, 4], dims)
    outline = Outline.from_arrays(
        feat[:, :3],
        feat[:, 3],
        feat[:, 4],
        shoulders[0].copy(),
        f"{task}/{target}",
        shoulders=shoulders,
        scatter=scatter,
        stop=passage,
        route=route,
        held_object=True,
    )
    for arr in [outline.shoulder, *(v.position for v in outline.vias)]:
        arr.setflags(write=False)  # the outline is cached and shared
    return outline


def task_outline(task: str, target: int) -> Outline:
    """The demonstrated outline of ``task`` for ``target`` (see the module docstring).

    Parameters
    ----------
    task : str
        One of :data:`ertchd.tasks.TASK_NAMES`.
    target : int
        Object / slot / hook index.

    Returns
    -------
    Outline
        Held-object vias (``held_object=True``) from ``task_frame(task).outline(target)``
        with per-via shoulders, scatter scales, rest flags and route radii; ``shoulder`` (the
        body's reference position) is the start via's.

    Raises
    ------
    ertchd.world.SceneSpecError
        Unknown task or target.
    """
    if isinstance(target, np.integer):
        target = int(target)
    get_task(task).build(target)
    return _outline(task, target)


def held_object_path(task: str, trial: Trial) -> np.ndarray:
    """TCP poses of the held object where the trial's person really held it.

    ``task_frame(task).tcp_poses(trial.object_feature)``: the person's ground-truth arm, read
    with the person's own grasp (:meth:`ertchd.demo.synthetic._person.Grasp.object_from_arm`).
    :func:`ertchd.demo.synthetic._stage.ground_truth_clearance` instead reads the arm through the
    fixed mapping: the robot replaying the person's exact arm, off by the person's grasp offset and wrist
    posture.

    Parameters
    ----------
    task : str
    trial : Trial

    Returns
    -------
    numpy.ndarray, shape (T, 4, 4)
    """
    return task_frame(task).tcp_poses(trial.object_feature)


def held_object_path_clearance(task: str, target: int, trial: Trial) -> np.ndarray:
    """Clearance (m) of the held object on the person's actual path in the nominal scene.

    Parameters
    ----------
    task : str
    target : int
    trial : Trial

    Returns
    -------
    numpy.ndarray, shape (T,)
        Signed clearance at each sample (negative: penetration; capped at 0.1).
    """
    return held_object_clearance(build_scene(task, target), held_object_path(task, trial))


def _geodesic(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angle (rad) between rotation matrices a, b, each (N, 3, 3)."""
    tr = np.einsum("nij,nij->n", a, b)
    return np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0))


def outline_gap(task: str, target: int, feature: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """How far a feature path, read through the fixed task mapping, passes from the outline.

    The feature rows become TCP poses (:meth:`ertchd.tasks.TaskFrame.tcp_poses`); for
    every via of the robot's outline (:meth:`ertchd.tasks.TaskDef.outline`) the closest point
    of the TCP polyline is found (feature interpolated linearly along the closest segment).

    Parameters
    ----------
    task : str
    target : int
    feature : numpy.ndarray, shape (N, 5)
        E.g. the averaged demonstration feature (N ≥ 2, no NaN).

    Returns
    -------
    position : numpy.ndarray, shape (K,)
        Distance (m) from each via's TCP position to the polyline.
    angle : numpy.ndarray, shape (K,)
        Rotation angle (rad) between the via's tool orientation and the path's at that point.
    """
    f = np.asarray(feature, dtype=float)
    if f.ndim != 2 or f.shape[1] != 5 or len(f) < 2 or not np.all(np.isfinite(f)):
        raise ValueError(f"feature must be a finite (N >= 2, 5) array, got shape {f.shape}")
    tf = task_frame(task)
    pos = tf.tcp_poses(f)[:, :3, 3]
    a, ab = pos[:-1], np.diff(pos, axis=0)
    vias = get_task(task).outline(int(target))
    dist, rows = [], []
    for v in vias:
        p = np.asarray(v.position, float)
        s = np.clip(np.sum((p - a) * ab, axis=1) / np.maximum(np.sum(ab * ab, axis=1), 1e-18), 0.0, 1.0)
        d = np.linalg.norm(a + s[:, None] * ab - p, axis=1)
        i = int(np.argmin(d))
        dist.append(d[i])
        rows.append(f[i] + s[i] * (f[i + 1] - f[i]))
    path_rot = tf.tcp_poses(np.array(rows))[:, :3, :3]
    via_rot = np.array([tcp_pose(v)[:3, :3] for v in vias])
    return np.array(dist), _geodesic(path_rot, via_rot)


@lru_cache(maxsize=8)
def _camera_target(task: str) -> tuple[float, ...]:
    pts = []
    for target in range(get_task(task).n_targets):
        pts.append(task_outline(task, target).positions)
    return tuple(float(v) for v in np.concatenate(pts).mean(axis=0))


def task_camera(task: str, **kwargs) -> Camera:
    """The default RGB camera of a task: :func:`side_camera` aimed at the task's arm.

    The camera looks at the mean wrist via position over all targets (so every target is
    filmed from the same place) from 2.5 m to the person's right, as :func:`side_camera`
    looks at the sample outline's wrists.

    Parameters
    ----------
    task : str
    **kwargs
        Passed to :func:`side_camera` (``width``, ``height``, ``fps``, ``distance``, …).

    Returns
    -------
    Camera
    """
    get_task(task)  # a clear error for an unknown task
    kwargs.setdefault("target", np.array(_camera_target(task)))
    return side_camera(**kwargs)
