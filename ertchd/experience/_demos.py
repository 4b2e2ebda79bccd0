"""GMR-RRT-demos' model: a Gaussian mixture fitted to the demonstrations themselves (issue 26).

The paper's GMR-RRT is fitted to "the same 100 path experiences as those of ERTC-HD"
(§IV-B.3; :func:`ertchd.experience.fit_gmr`): DMP rollouts of the channel's *averaged* feature
toward start/goal draws ±0.30 m around the task's means.  GMR-RRT-demos, a separate planner
row beyond the paper, learns instead from what a conventional LfD planner would see, the
demonstrations of its condition **each mapped to the robot on its own**:

1. per demonstration, its filtered feature resampled to 101 points of its own normalized time
   (``FeatureResult.per_demo``, the phase of waypoint ``i`` is ``i / 100``) — no averaging;
2. the task frame's feature → TCP mapping (:meth:`ertchd.tasks.TaskFrame.tcp_poses`) — no DMP,
   no generalization to drawn starts and goals;
3. closed-form IK at every waypoint restricted to the problems' IK family
   (:data:`ertchd.tasks.PROBLEM_FAMILY`) and the exact minimum-jerk branch choice
   (:func:`ertchd.experience.select_branches`, with the near-pole variants of
   :mod:`ertchd.experience._wrist`), the same as an ERTC-HD experience; then the
   **wrist** of the whole path is set as the problems set theirs: the family fixes shoulder
   and elbow only, and the path with the other wrist, ``(q4 ± π, −q5, q6 ± π)`` at every
   waypoint, reaches the same poses with exactly the same jerk, so the minimum-jerk choice is
   a tie between the two.  The one whose first and last waypoints lie nearer to
   :data:`ertchd.tasks._problems.HOME` (joint-space distance, summed) wins, the rule that picks
   the problems' start and goal (a twin that leaves the joint limits anywhere is not one).
   Without it, all 5 kept shelf and 2 of the 7 hook motion-capture paths (seed 0) came out
   a wrist flip (2.2–4.0 rad) away from every problem's start and goal, and the model's
   samples with them; with it, 2 shelf paths stay flipped (their J4 spans more than the
   ±π limits leave for a constant shift of π);
4. a demonstration is **dropped** (and counted, with its reason) when a waypoint has no IK
   solution at all (``"no_ik"``), none in the family (``"family"``), or its branch choice has
   a maximum jerk above 1.0 (``"jerk"``): the paper's rejection rule for experiences (e.g.
   one of the six shelf motion-capture demonstrations of seed 0, whose minimum-jerk path has a
   wrist flip of π, jerk 3.14);
5. the mixture (phase, q) fitted to the kept joint paths (:func:`fit_demo_gmr`).

Condition 2 learns from the motion-capture demonstrations, condition 1 from the RGB ones,
the same channels as every other human-derived planner input.

Choices of the mixture, beside the original GMR-RRT's (``fit_gmr``: K = 8 as ref. [20]'s GMR-RRT*,
``reg_covar`` 1e-6 rad², fitted to ERTC-HD's 100 experiences = 10 100 samples, which spread
over the ±0.30 m start/goal draws and keep any component well conditioned):

``DEMO_GMR_COMPONENTS = 3``
    The built-in profiles record 1–2 demonstrations per target (6–16 paths; the paper's 10 per
    target give 60–80): 600–1600 samples, but strongly correlated (each path is one smooth
    curve), so the evidence is a handful of independent curves.  A component has
    1 + 7 + 28 = 36 free parameters, and with K = 8 EM spends components on single
    demonstrations' stretches.  Chosen by leave-one-demonstration-out log-likelihood (mean per
    held-out waypoint) on the motion-capture demonstrations, one per target, seed 0, over
    K ∈ {2, 3, 5, 8} × reg ∈ {1e-6, 1e-4, 1e-3, 1e-2} (``benchmarks/gmr_sources.py`` prints
    the table): the best cell is K = 3 / 2 / 2 for shelf / box / hooks, K = 3 is within
    0.7 nats of each task's best, and K = 8 is below K = 3 in all 12 (task, regularization)
    cells.  The held-out demonstration is of a target the model did not see, as a
    condition-1 problem is.
``DEMO_GMR_REG_COVAR = 1e-3`` rad² (a 0.03 rad standard-deviation floor per joint)
    GMR-RRT's 1e-6 leaves a component fitted to a few curves nearly singular (rank one along
    the curve): across the curve its samples stay within milliradians of one demonstration,
    and a held-out demonstration of another target is extremely unlikely (mean log-likelihood
    per waypoint −439 on the shelf, −608 on the hooks at K = 8).  The same cross-validation,
    summed over the three tasks at K = 3, prefers 1e-3 (+14.3 nats) to 1e-2 (+8.9), 1e-4
    (+6.8) and 1e-6 (−55.5); box_place alone prefers 1e-4 (+8.7 against +8.1).  0.03 rad is
    about 2.5 cm at the arm's 0.8 m reach: the model still says "along these
    demonstrations", with a tube of the size of the demonstrator's own offsets.

Sampling, tree growth and the 1 : 1 ratio are GMR-RRT's (:class:`ertchd.planners.GMRRRT`).

Measured (``benchmarks/gmr_sources.py``, commit b70c643, one demonstration per target, seed 0,
one run per problem; GMR-RRT vs GMR-RRT-demos).  Condition 2 (6 / 8 / 7 nominal problems):
within 20 000 iterations 3/6 vs 1/6, 0/8 vs 2/8, 1/7 vs 0/7; at the paper's 60 / 20 / 60 s
(a shared machine, load average 2–5; the hooks' last problems not rerun within the CPU
budget) 6/6 vs 5/6, 2/8 vs 5/8, 1/6 vs 0/5.  The demonstrations' model puts more of its
samples in free space (0.95 / 0.92 / 0.80 against 0.72 / 0.61 / 0.56; at phases >= 0.8
0.98 / 0.58 / 0.47 against 0.83 / 0.26 / 0.41) but stays far from the paper's 98–99 %: the
mapped demonstrations themselves are collision-free at only 0.68 (box) and 0.03 (hooks) of
their waypoints at phases >= 0.8 in the nominal scenes: in its own scene the held object
touches the scene over a demonstration's last 3–8 (box) and 22–34 (hooks) waypoints (three
demonstrations each checked; the person's grasp and wrist offsets of a few cm are carried
into the robot's path by the fixed mapping), and the trees that fail stop 0.15–0.25 rad
(box) and 0.08–0.14 rad (hooks) from the goal.  Condition 1: every RGB shelf
demonstration then ended out of the robot's reach (no IK at waypoints 83–90: the RGB depth
error, fixed since by the tracker's forearm length), so there was no shelf model; box 0/5 vs
0/5 and hooks 1/5 vs 1/5 within the cap.

The standard reproduction (commit 0e0ea62, two demonstrations per target, the paper's limits,
a quiet machine; ``benchmarks/results/standard-s0-0e0ea62/``), GMR-RRT vs GMR-RRT-demos,
condition 2 → condition 1: shelf 6/6 vs 6/6 → 5/5 vs 5/5 (9 of 12 RGB shelf demonstrations
mapped, 3 dropped for jerk), box 7/8 vs 5/8 → 1/10 vs 2/10, hooks 1/7 vs 1/7 → 1/5 vs 1/5 (each
time the one problem the straight line solves).  Why the shelf is easy and the box and hooks
are not for a single tree (``benchmarks/goal_reach.py``): of the configurations within 0.2 rad
of the goal, those collision-free *and* seeing the goal in a straight motion are 99.8 % on the
shelf (its tight end is the start, which the tree grows out of), 0.2 % on the box and 2.0 % on
the hooks.  What separates the box from the hooks is the model's guidance into that corridor:
the mapped demonstrations' late waypoints are collision-free at 0.68 on the box against 0.03 on
the hooks (above).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ertchd.experience._generate import _candidates
from ertchd.experience._wrist import select_branches_near_pole
from ertchd.feature import N_POINTS
from ertchd.planners import GaussianMixtureRegression
from ertchd.robot import JOINT_LIMITS, ik_batch
from ertchd.tasks import PROBLEM_FAMILY, TaskDef, get_task
from ertchd.tasks._frame import task_frame
from ertchd.tasks._problems import HOME

__all__ = [
    "DEMO_GMR_COMPONENTS",
    "DEMO_GMR_REG_COVAR",
    "DemoPaths",
    "DemoPathsError",
    "demo_joint_paths",
    "fit_demo_gmr",
]

DEMO_GMR_COMPONENTS = 3
"""Mixture components of GMR-RRT-demos' model (module docstring: why not GMR-RRT's 8)."""
DEMO_GMR_REG_COVAR = 1e-3
"""Covariance regularization of GMR-RRT-demos' model, rad² (module docstring)."""
DEMO_MAX_JERK = 1.0
"""A demonstration's joint path is dropped above this maximum jerk (the experiences' rule)."""


def _home_wrist(path: NDArray[np.float64]) -> NDArray[np.float64]:
    """``path`` (N, 6) or its other-wrist twin, whichever has its ends nearer to HOME.

    The twin ``(q4 + s4, -q5, q6 + s6)`` with ``s4, s6 ∈ {+π, −π}`` (constant along the path,
    so the jerk is unchanged) reaches the same TCP poses; twins leaving the joint limits
    anywhere are not candidates.
    """
    lo, hi = JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1]

    def ends(q: NDArray[np.float64]) -> float:
        return float(np.linalg.norm(q[0] - HOME) + np.linalg.norm(q[-1] - HOME))

    best, best_cost = path, ends(path)
    for s4 in (np.pi, -np.pi):
        for s6 in (np.pi, -np.pi):
            twin = path.copy()
            twin[:, 3] += s4
            twin[:, 4] *= -1.0
            twin[:, 5] += s6
            if np.all((twin >= lo) & (twin <= hi)) and ends(twin) < best_cost:
                best, best_cost = twin, ends(twin)
    return best


class DemoPathsError(ValueError):
    """No demonstration could be mapped to the robot (every one was dropped)."""


@dataclass(frozen=True)
class DemoPaths:
    """The demonstrations mapped to the robot one by one (:func:`demo_joint_paths`).

    Attributes
    ----------
    task, channel : str
    paths : ndarray, shape (m, 101, 6)
        Joint paths of the kept demonstrations (minimum-jerk branches in ``family``).
    names : tuple of str, length m
        The kept demonstrations, in input order.
    max_jerks : ndarray, shape (m,)
        Maximum jerk of each kept path (rad per step**3).
    dropped : dict of str to str
        Dropped demonstration → reason (``"no_ik at waypoint 37"``, ``"family at waypoint 0"``,
        ``"jerk 1.42"``).
    family : int or None
        IK family of the paths.
    """

    task: str
    channel: str
    paths: NDArray[np.float64]
    names: tuple[str, ...]
    max_jerks: NDArray[np.float64]
    dropped: dict[str, str] = field(default_factory=dict)
    family: int | None = PROBLEM_FAMILY

    def summary(self) -> dict[str, Any]:
        """The counts for ``generation.json``: demonstrations given, used and dropped (why)."""
        reasons = [r.split()[0] for r in self.dropped.values()]
        given = len(self.names) + len(self.dropped)
        why = "".join(f"; {k}: {v}" for k, v in self.dropped.items())
        return {"text": f"{len(self.names)} of {given} demonstrations mapped to robot paths, "
                        f"{len(self.dropped)} dropped{why}",
                "task": self.task, "channel": self.channel,
                "demonstrations": len(self.names) + len(self.dropped), "used": len(self.names),
                "dropped": len(self.dropped),
                "dropped_by_reason": {k: reasons.count(k) for k in ("no_ik", "family", "jerk")},
                "dropped_demos": dict(self.dropped), "ik_family": self.family,
                "max_jerk": float(self.max_jerks.max()) if len(self.max_jerks) else None}


def demo_joint_paths(task: str | TaskDef, channel: str, per_demo: ArrayLike,
                     names: Sequence[str] | None = None, *, family: int | None = PROBLEM_FAMILY,
                     max_jerk: float = DEMO_MAX_JERK) -> DemoPaths:
    """Each demonstration's feature mapped to a robot joint path on its own (module docstring).

    Parameters
    ----------
    task : str or TaskDef
        Its task frame maps features to TCP poses.
    channel : str
        Label recorded in the result ("mocap", "rgb", "user").
    per_demo : array_like, shape (k, 101, 5)
        Per-demonstration features (``FeatureResult.per_demo``, ``feature.npz["per_demo"]``).
    names : sequence of str, optional
        Demonstration names (default ``"demo <i>"``).
    family : int or None
        IK family of the paths; default the problems' (None: any branch).
    max_jerk : float
        Drop a demonstration whose minimum-jerk path exceeds this maximum jerk.

    Returns
    -------
    DemoPaths

    Raises
    ------
    ValueError
        ``per_demo`` not a finite (k >= 1, 101, 5) array, or ``names`` of another length.
    DemoPathsError
        Every demonstration was dropped (the message gives each one's reason).
    """
    feats = np.asarray(per_demo, dtype=float)
    if feats.ndim != 3 or feats.shape[0] < 1 or feats.shape[1:] != (N_POINTS, 5):
        raise ValueError(f"per-demonstration features must have shape (k, {N_POINTS}, 5), got "
                         f"{feats.shape}; use feature.npz's per_demo (written by the feature stage)")
    if not np.all(np.isfinite(feats)):
        raise ValueError("per-demonstration features contain NaN or inf; rerun the feature stage")
    labels = [f"demo {i}" for i in range(len(feats))] if names is None else [str(n) for n in names]
    if len(labels) != len(feats):
        raise ValueError(f"got {len(labels)} names for {len(feats)} demonstrations")
    tdef = get_task(task)
    frame = task_frame(tdef)
    kept, kept_names, jerks, dropped = [], [], [], {}
    for name, feat in zip(labels, feats, strict=True):
        picked = select_branches_near_pole(frame.tcp_poses(feat),
                                           lambda p: _candidates(p, None, ik_batch, family))
        if isinstance(picked, tuple):
            reason, point = picked
            dropped[name] = f"{reason} at waypoint {point}"
            continue
        choice = picked.choice
        if choice.max_jerk > max_jerk:
            dropped[name] = f"jerk {choice.max_jerk:.3g}"
            continue
        kept.append(_home_wrist(choice.path))
        kept_names.append(name)
        jerks.append(choice.max_jerk)
    if not kept:
        why = "; ".join(f"{k}: {v}" for k, v in dropped.items())
        raise DemoPathsError(f"{tdef.name}/{channel}: none of the {len(feats)} demonstrations maps to "
                             f"a robot path in IK family {family} with max jerk <= {max_jerk:g} ({why}); "
                             "record demonstrations within the robot's reach")
    return DemoPaths(tdef.name, channel, np.asarray(kept), tuple(kept_names), np.asarray(jerks),
                     dropped, family)


def fit_demo_gmr(paths: DemoPaths | ArrayLike, n_components: int = DEMO_GMR_COMPONENTS,
                 reg_covar: float = DEMO_GMR_REG_COVAR, seed: int = 0) -> GaussianMixtureRegression:
    """GMR-RRT-demos' model: a mixture over (phase, q) of the demonstrations' joint paths.

    Parameters
    ----------
    paths : DemoPaths or array_like, shape (m, 101, 6)
        From :func:`demo_joint_paths`.
    n_components, reg_covar : int, float
        See :data:`DEMO_GMR_COMPONENTS` and :data:`DEMO_GMR_REG_COVAR` (module docstring).
    seed : int
        Seed of the k-means++ initialization.

    Returns
    -------
    GaussianMixtureRegression
        Fitted; phase ``i / 100`` for waypoint ``i`` (each demonstration's normalized time).
    """
    arr = paths.paths if isinstance(paths, DemoPaths) else np.asarray(paths, dtype=float)
    return GaussianMixtureRegression(n_components=n_components, reg_covar=reg_covar,
                                     seed=seed).fit(arr)
