"""RRT-Connect (Kuffner & LaValle, ICRA 2000), written to mirror OMPL's ``geometric::RRTConnect``.

Algorithm (``step`` is ``range_``, default 0.2 × the space's extent as in OMPL):

1. Two trees, rooted at the start and at the goal; the start tree grows first, then they
   alternate.
2. **Sample** ``q_rand`` uniform in the joint limits.
3. **Grow** the active tree toward ``q_rand`` (`RRTConnect._grow`, OMPL's ``growTree``): the
   nearest node ``q_near`` (Euclidean, exact); ``q_new = q_rand`` when it lies within
   ``step``, else ``q_near + step (q_rand - q_near) / |q_rand - q_near|``; the step is kept
   when it passes the checks — the start tree calls ``check_motion(q_near, q_new)``, the goal
   tree ``is_valid(q_new)`` then ``check_motion(q_new, q_near)`` (segments are checked in the
   direction of the final path, as OMPL does). Trapped: next iteration.
4. **Connect**: the other tree grows toward ``q_new`` step after step until it reaches it
   (solution) or is trapped.
5. **Path**: start root → meeting node, then the goal tree's branch from the meeting node to
   the goal root.

Deliberate differences from OMPL's ``RRTConnect``:

* the clock is checked before every growth step of the connect loop too, so a run stops at
  most one step after the time limit with expensive checkers;
* a target that already is a node of the growing tree (distance 0) counts as reached, with no
  check and no duplicate node (OMPL adds a zero-length motion);
* the meeting configuration appears once in the path (OMPL's path lists it from both trees);
* no approximate solution on timeout; one exact goal configuration (no goal sampler);
* exact nearest neighbours (`NodeBuffer`: a brute-force scan, a k-d tree past 512 nodes,
  the first node on ties); OMPL's default GNAT is exact too, but may break exact distance
  ties differently;
* ``max_iterations`` counts iterations of the outer loop (one sample each); OMPL's
  ``IterationTerminationCondition`` counts evaluations of the termination condition.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import NDArray

from ._base import Outcome, Planner, stop_message
from ._problem import PlanStatus, Problem
from ._protocols import CountingChecker
from ._tree import NodeBuffer

__all__ = ["RRTConnect", "default_range"]

_TRAPPED, _ADVANCED, _REACHED = 0, 1, 2


def default_range(extent: float) -> float:
    """OMPL's default extension step: ``0.2 ×`` the space's maximum extent (box diagonal)."""
    return 0.2 * extent


def check_range(range_: float | None) -> float | None:
    """Validate an optional extension step (finite, > 0)."""
    if range_ is None:
        return None
    r = float(range_)
    if not math.isfinite(r) or r <= 0.0:
        raise ValueError(f"range_ must be a finite positive step length, got {range_!r}")
    return r


class RRTConnect(Planner):
    """Bidirectional RRT-Connect with an extension step ``range_`` (see the module docstring).

    Parameters
    ----------
    range_ : float, optional
        Maximum extension step in joint space; default ``0.2 * space.extent`` (OMPL's
        default ``0.2 ×`` maximum extent).
    name : str, optional
        Planner name in results.

    Notes
    -----
    ``PlanResult.info`` holds ``range`` and ``trees`` (``[(nodes (k, n), parents (k,))]`` of the
    start and goal trees).
    """

    def __init__(self, range_: float | None = None, name: str = "RRTConnect") -> None:
        self.range_ = check_range(range_)
        self.name = name

    def __repr__(self) -> str:
        return f"RRTConnect(range_={self.range_!r})"

    @staticmethod
    def _grow(tree: NodeBuffer, from_start: bool, target: NDArray[np.float64], step: float,
              checker: CountingChecker) -> tuple[int, int]:
        """One step of ``tree`` toward ``target`` (step 3): ``(status, index of the new node)``."""
        i = tree.nearest(target)
        near = tree.states[i]
        diff = target - near
        d = math.sqrt(float(np.dot(diff, diff)))
        if d > step:
            new = near + (step / d) * diff
            reached = False
        elif d == 0.0:
            return _REACHED, i  # the target is already a node of this tree
        else:
            new = target
            reached = True
        if from_start:
            ok = checker.check_motion(near, new)
        else:
            ok = checker.is_valid(new) and checker.check_motion(new, near)
        if not ok:
            return _TRAPPED, -1
        return (_REACHED if reached else _ADVANCED), tree.add(new, i)

    counts_iterations = True

    def _solve(self, problem: Problem, checker: CountingChecker, rng: np.random.Generator,
               deadline: float, max_iterations: float = math.inf) -> Outcome:
        space = problem.space
        n = space.dim
        step = self.range_ if self.range_ is not None else default_range(space.extent)
        t_start = NodeBuffer(n)
        t_start.add(problem.start, -1)
        t_goal = NodeBuffer(n)
        t_goal.add(problem.goal, -1)
        lower, span = space.lower, space.span
        clock = time.perf_counter
        grow = self._grow

        def outcome(status: PlanStatus, path: NDArray[np.float64] | None, message: str) -> Outcome:
            return Outcome(status, path=path, tree_sizes=(t_start.size, t_goal.size),
                           iterations=iterations, message=message,
                           info={"range": step, "trees": [t_start.snapshot(), t_goal.snapshot()]})

        timeout = "time limit reached without connecting the trees"
        start_turn = True
        iterations = 0
        while clock() < deadline and iterations < max_iterations:
            iterations += 1
            from_start = start_turn
            start_turn = not start_turn
            tree, other = (t_start, t_goal) if from_start else (t_goal, t_start)
            sample = lower + span * rng.random(n)
            status, added = grow(tree, from_start, sample, step, checker)
            if status == _TRAPPED:
                continue
            target = tree.states[added].copy()
            status = _ADVANCED
            other_idx = -1
            while status == _ADVANCED:
                if clock() >= deadline:
                    return outcome(PlanStatus.TIMEOUT, None, timeout)
                status, other_idx = grow(other, not from_start, target, step, checker)
            if status == _REACHED:
                si, gi = (added, other_idx) if from_start else (other_idx, added)
                # both meeting nodes hold the same configuration: keep it once
                s_branch = t_start.branch(si)
                g_branch = t_goal.branch(gi)[::-1][1:]
                path = np.vstack([t_start.states[s_branch], t_goal.states[g_branch]])
                return outcome(PlanStatus.EXACT, path, "solution found")
        return outcome(PlanStatus.TIMEOUT, None,
                       stop_message(iterations, max_iterations, "without connecting the trees"))
