"""Planning core: joint space, problems/results, RRT-Connect, ERTC, GMR-RRT and OMPL peers, and
the path simplifier (`PathSimplifier`, OMPL's shortcutting and smoothing of a solved path).

Planners only see two checker protocols (`StateValidityChecker.is_valid`,
`MotionValidator.check_motion`, in `._protocols`), and an optional third
(`ChainValidator.valid_prefix`: a chain of motions in one call, used by ERTC when the motion
validator has it); they never touch the simulator or the robot. Every planner subclasses
`Planner` (`._base`): one ``solve(problem, time_limit, seed) -> PlanResult`` with the time
limit (and, for our own planners, an optional ``max_iterations`` cap: the same search on any
machine), input checks, timing and re-check, and a core ``_solve`` per planner.

Example
-------
>>> import numpy as np
>>> from ertchd.planners import JointSpace, Problem, RRTConnect
>>> class Free:
...     def is_valid(self, q): return True
...     def check_motion(self, q0, q1): return True
>>> space = JointSpace(np.zeros(2), np.ones(2))
>>> problem = Problem(space, [0.1, 0.1], [0.9, 0.9], Free(), Free())
>>> RRTConnect().solve(problem, time_limit=1.0, seed=0).solved
True
"""

from ._base import Outcome, Planner
from ._ertc import ERTC, LINE_WAYPOINTS, line_experience, map_experience, select_experience
from ._gmr import GaussianMixtureRegression
from ._gmrrrt import GMRRRT
from ._ompl import OMPL_STATUS_MAP, OMPLPlanner
from ._problem import (
    ExperienceSet,
    PlanResult,
    PlanStatus,
    Problem,
    check_time_limit,
    joint_travel,
    path_length,
)
from ._protocols import (
    ChainValidator,
    CheckCounts,
    CountingChecker,
    MotionValidator,
    StateValidityChecker,
)
from ._rrtconnect import RRTConnect, default_range
from ._simplify import PathSimplifier, SimplifyResult, SimplifySettings
from ._space import JointSpace
from ._validate import PathValidation, validate_path

__all__ = [
    "CheckCounts",
    "ChainValidator",
    "CountingChecker",
    "ERTC",
    "ExperienceSet",
    "GMRRRT",
    "GaussianMixtureRegression",
    "JointSpace",
    "LINE_WAYPOINTS",
    "MotionValidator",
    "OMPLPlanner",
    "OMPL_STATUS_MAP",
    "Outcome",
    "PathSimplifier",
    "PathValidation",
    "PlanResult",
    "PlanStatus",
    "Planner",
    "Problem",
    "RRTConnect",
    "SimplifyResult",
    "SimplifySettings",
    "StateValidityChecker",
    "check_time_limit",
    "default_range",
    "joint_travel",
    "line_experience",
    "map_experience",
    "path_length",
    "select_experience",
    "validate_path",
]
