"""What a planner is asked (`Problem`, `ExperienceSet`) and what it answers (`PlanResult`).

The checkers a problem carries are anything with the methods of `._protocols`; the planner
base (`._base.Planner`) turns a problem into a result.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._protocols import CheckCounts, MotionValidator, StateValidityChecker
from ._space import JointSpace

__all__ = ["ExperienceSet", "PlanResult", "PlanStatus", "Problem", "check_time_limit", "joint_travel",
           "path_length"]


def path_length(path: Any) -> float | None:
    """Euclidean joint-space length of ``path`` (k, n) in rad; None without a path."""
    if path is None:
        return None
    p = np.asarray(path, dtype=float)
    if p.ndim != 2 or p.shape[0] == 0:
        return None
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def joint_travel(path: Any) -> NDArray[np.float64] | None:
    """Joint travel of ``path`` (k, n): ``sum_k |q[k+1, j] - q[k, j]|`` per joint, shape (n,),
    in rad (what each motor turns in all); None without a path."""
    if path is None:
        return None
    p = np.asarray(path, dtype=float)
    if p.ndim != 2 or p.shape[0] == 0:
        return None
    return np.abs(np.diff(p, axis=0)).sum(axis=0)


@dataclass
class Problem:
    """A single-query planning problem in joint space.

    Parameters
    ----------
    space : JointSpace
        Joint limits and metric.
    start, goal : array_like, shape (n,)
        Start and goal configurations.
    validity : StateValidityChecker
        State checker used for planning.
    motion : MotionValidator
        Segment checker used for planning.
    name : str, optional
        Label carried into the result.
    recheck_validity, recheck_motion : optional
        Independent (e.g. finer-resolution) checkers for the final `validate_path` re-check of
        returned paths; default to ``validity`` / ``motion``.

    Notes
    -----
    Inputs are not validated here: every planner's ``solve`` returns
    ``PlanStatus.INVALID_INPUT`` with a message for wrong shapes, NaNs, limit violations or
    invalid start/goal states.
    """

    space: JointSpace
    start: NDArray[np.float64]
    goal: NDArray[np.float64]
    validity: StateValidityChecker
    motion: MotionValidator
    name: str = ""
    recheck_validity: StateValidityChecker | None = None
    recheck_motion: MotionValidator | None = None

    def __post_init__(self) -> None:
        self.start = np.array(self.start, dtype=float)
        self.goal = np.array(self.goal, dtype=float)


@dataclass
class ExperienceSet:
    """A database of path experiences for `ERTC` and `GaussianMixtureRegression`.

    Parameters
    ----------
    paths : array_like, shape (m, N, n)
        ``m`` experiences of ``N`` waypoints each in an ``n``-D joint space.
    name : str, optional
    starts, goals : array_like, shape (m, n), optional
        Start/goal used for selecting an experience; default to the first/last waypoints.

    Notes
    -----
    No validation happens here; `ERTC.solve` returns ``INVALID_INPUT`` for an empty or
    mismatched database.
    """

    paths: NDArray[np.float64]
    name: str = ""
    starts: NDArray[np.float64] | None = None
    goals: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        self.paths = np.asarray(self.paths, dtype=float)
        if self.starts is not None:
            self.starts = np.asarray(self.starts, dtype=float)
        if self.goals is not None:
            self.goals = np.asarray(self.goals, dtype=float)

    def __len__(self) -> int:
        return int(self.paths.shape[0]) if self.paths.ndim >= 1 else 0


class PlanStatus(enum.Enum):
    """Outcome of a planning query.

    EXACT
        A path from start to goal was found.
    TIMEOUT
        The time limit passed without a solution (OMPL's approximate solutions map here too).
    INVALID_INPUT
        Start/goal outside the limits, NaN, in collision, wrong shape, or (ERTC) an empty or
        mismatched experience database.
    FAILURE
        The planner stopped early without a solution for another reason (only reported for
        OMPL's ABORT / CRASH / INFEASIBLE / UNKNOWN statuses).
    """

    EXACT = "exact"
    TIMEOUT = "timeout"
    INVALID_INPUT = "invalid_input"
    FAILURE = "failure"


@dataclass
class PlanResult:
    """Result of `Planner.solve`.

    Attributes
    ----------
    planner : str
        Planner name.
    status : PlanStatus
    path : ndarray, shape (k, n), or None
        Waypoints from start to goal (consecutive pairs are checked segments).
    planning_time : float
        Wall-clock seconds spent in ``solve`` (input checks included, the final re-check not).
    checks : CheckCounts
        Checker calls made while planning (input checks included).
    tree_sizes : tuple of int
        Number of nodes in the (start, goal) trees; ``goal`` is 0 for single-tree planners.
    iterations : int
        Main-loop iterations.
    message : str
    path_valid : bool or None
        Outcome of the independent `validate_path` re-check; None when there is no path.
    seed : int
    problem : str
        ``Problem.name``.
    info : dict
        Planner-specific details (e.g. the experience ERTC used, OMPL's raw status).
    """

    planner: str
    status: PlanStatus
    path: NDArray[np.float64] | None
    planning_time: float
    checks: CheckCounts
    tree_sizes: tuple[int, int] = (0, 0)
    iterations: int = 0
    message: str = ""
    path_valid: bool | None = None
    seed: int = 0
    problem: str = ""
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def solved(self) -> bool:
        """True for ``PlanStatus.EXACT``."""
        return self.status is PlanStatus.EXACT

    @property
    def path_length(self) -> float:
        """Euclidean joint-space length of the path (``nan`` without a path)."""
        length = path_length(self.path)
        return math.nan if length is None else length


def check_time_limit(time_limit: float) -> float:
    """Return ``time_limit`` as a float, or raise `ValueError` unless it is finite and > 0."""
    try:
        t = float(time_limit)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"time_limit must be a positive number of seconds, got {time_limit!r}") from exc
    if not math.isfinite(t) or t <= 0.0:
        raise ValueError(f"time_limit must be a finite positive number of seconds, got {time_limit!r}")
    return t
