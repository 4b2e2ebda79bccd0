"""The world as the planners see it: a task's problem posed on ``ertchd.planners``' protocols,
and one solve in a scene (:class:`PlanningScene`, :func:`solve_in_scene`).

Every solve of the library and the benchmarks is the same steps: the scene's planning
:class:`World` and the independent :class:`PathAuditor`, a :class:`~ertchd.planners.Problem`
checked by the first and re-checked by the second, the timed solve, the World's check counts,
and (after the timed solve, so a trial's time stays the time to the first solution) the
simplification of a path that passed, re-checked by the same auditor.  They are written once
here so a trial, a query and a plan recording cannot drift apart.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import TracebackType
from typing import Any, Protocol

import numpy as np

from ertchd._seeds import stream_generator
from ertchd.planners import CheckCounts, JointSpace, PathSimplifier, PlanResult, Problem, SimplifyResult
from ertchd.robot import JOINT_LIMITS
from ertchd.world._auditor import PathAuditor
from ertchd.world._spec import SceneSpec
from ertchd.world._world import World

SIMPLIFY_STREAM = "paths/simplify"
"""The seed stream of the simplifier's random choices (of the solve's seed)."""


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


@dataclass(frozen=True)
class SceneSolve:
    """What one :meth:`PlanningScene.solve` did.

    Attributes
    ----------
    result : PlanResult
        The planner's (its path re-checked by the auditor: ``path_valid``).
    counts : CheckCounts
        The planning World's checks during the timed solve (a snapshot: the simplification's
        checks are not in it).
    simplified : SimplifyResult or None
        The simplified path, re-checked by the auditor; None without a simplifier or without a
        path that passed the re-check.
    """

    result: PlanResult
    counts: CheckCounts
    simplified: SimplifyResult | None = None


class PlanningScene:
    """A scene's planning :class:`World` and its :class:`PathAuditor`, opened and closed together.

    ``with PlanningScene(scene) as ps: ps.solve(planner, problem, limit, seed)``.  The World
    stays open for checks of the caller's before and after the solve (a query's start and
    goal, an experience's valid prefix); the solve counts only its own checks.

    Parameters
    ----------
    scene : SceneSpec
    fast : bool
        The planning World's fast path (default); the auditor is PyBullet-only either way.
    """

    def __init__(self, scene: SceneSpec, *, fast: bool = True) -> None:
        self.world = World(scene, fast=fast)
        try:
            self.auditor = PathAuditor(scene)
        except BaseException:
            self.world.close()
            raise

    def __enter__(self) -> PlanningScene:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        """Close the auditor, then the World (the order of ``with World(...), PathAuditor(...)``)."""
        try:
            self.auditor.close()
        finally:
            self.world.close()

    def problem(self, problem: PosedProblem) -> Problem:
        """``problem`` posed in this scene (:func:`planner_problem`, re-checked by the auditor)."""
        return planner_problem(problem, self.world, self.auditor)

    def solve(self, planner: Any, problem: PosedProblem | Problem, time_limit: float, seed: int, *,
              max_iterations: int | None = None,
              simplifier: PathSimplifier | None = None) -> SceneSolve:
        """Solve ``problem`` once with ``planner``; simplify a path that passed the re-check.

        Parameters
        ----------
        planner : ertchd.planners.Planner
        problem : PosedProblem or Problem
            A task's problem (posed here: :meth:`problem`), or a Problem already posed on this
            scene's World and auditor.
        time_limit : float
            Seconds.
        seed : int
            The planner's seed; the simplifier's random choices come from its
            :data:`SIMPLIFY_STREAM` stream.
        max_iterations : int, optional
            The planner's iteration cap (None: the time limit alone).
        simplifier : PathSimplifier, optional
            Simplify a solved path that passed the re-check, after the timed solve and after
            the counts were taken; None: no simplification.

        Returns
        -------
        SceneSolve
        """
        query = problem if isinstance(problem, Problem) else self.problem(problem)
        self.world.counters.reset()  # count the planner's checks only
        result = planner.solve(query, time_limit, seed, max_iterations=max_iterations)
        counts = self.world.counters.copy()
        simplified = None
        if simplifier is not None and result.solved and result.path is not None and result.path_valid:
            simplified = simplifier.simplify(query, result.path, stream_generator(seed, SIMPLIFY_STREAM))
        return SceneSolve(result, counts, simplified)


def solve_in_scene(problem: Any, planner: Any, time_limit: float, seed: int, *, fast: bool = True,
                   max_iterations: int | None = None,
                   simplifier: PathSimplifier | None = None) -> SceneSolve:
    """Solve a task's problem once in its own scene (``problem.scene``), with a World and an
    auditor of its own: :meth:`PlanningScene.solve` (same parameters)."""
    with PlanningScene(problem.scene, fast=fast) as scene:
        return scene.solve(planner, problem, time_limit, seed, max_iterations=max_iterations,
                           simplifier=simplifier)
