"""The world as the planners see it: a task's problem posed on ``ertchd.planners``' protocols."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from ertchd.planners import JointSpace, Problem
from ertchd.robot import JOINT_LIMITS
from ertchd.world._auditor import PathAuditor
from ertchd.world._world import World


class PosedProblem(Protocol):
    """What :func:`planner_problem` reads of a problem (e.g. ``ertchd.tasks.PlanningProblem``)."""

    id: str
    start: np.ndarray
    goal: np.ndarray


def planner_problem(problem: PosedProblem, world: World,
                    auditor: PathAuditor | None = None) -> Problem:
    """A :class:`ertchd.planners.Problem` whose checkers are ``world`` (planning) and
    ``auditor`` (the independent dense re-check of returned paths, if given)."""
    return Problem(JointSpace(JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1]), problem.start,
                   problem.goal, world, world, name=problem.id,
                   recheck_validity=auditor, recheck_motion=auditor)
