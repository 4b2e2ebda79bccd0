"""Independent re-check of a returned path."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ._protocols import MotionValidator, StateValidityChecker
from ._space import JointSpace

__all__ = ["PathValidation", "validate_path"]


@dataclass
class PathValidation:
    """Report of `validate_path`; truthy when the path is valid.

    Attributes
    ----------
    valid : bool
    n_waypoints : int
    invalid_states : list of int
        Indices of waypoints rejected by the validity checker.
    invalid_segments : list of int
        Indices ``i`` of segments ``path[i] -> path[i + 1]`` rejected by the motion validator.
    out_of_bounds : list of int
        Indices of waypoints outside the joint limits (only when a space is given).
    message : str
    """

    valid: bool
    n_waypoints: int = 0
    invalid_states: list[int] = field(default_factory=list)
    invalid_segments: list[int] = field(default_factory=list)
    out_of_bounds: list[int] = field(default_factory=list)
    message: str = ""

    def __bool__(self) -> bool:
        return self.valid


def validate_path(
    path: ArrayLike,
    validity: StateValidityChecker,
    motion: MotionValidator,
    space: JointSpace | None = None,
    start: ArrayLike | None = None,
    goal: ArrayLike | None = None,
    atol: float = 1e-9,
) -> PathValidation:
    """Re-check every waypoint and every segment of a path with the given checkers.

    Unlike the planners, this does not stop at the first failure: every waypoint goes to
    ``validity.is_valid`` and every consecutive pair to ``motion.check_motion``, so the report
    lists all offending indices. Pass a finer-resolution checker pair than the one used for
    planning to catch segments that graze obstacles between the planner's checks.

    Parameters
    ----------
    path : array_like, shape (k, n)
        Waypoints, ``k >= 1``.
    validity : StateValidityChecker
    motion : MotionValidator
    space : JointSpace, optional
        When given, waypoints must lie within the joint limits.
    start, goal : array_like, shape (n,), optional
        When given, the path must begin/end there (within ``atol`` in every joint).
    atol : float, optional

    Returns
    -------
    PathValidation
    """
    p = np.asarray(path, dtype=float)
    if p.ndim != 2 or p.shape[0] < 1:
        return PathValidation(False, 0, message=f"path must have shape (k, n), got {p.shape}")
    if space is not None and p.shape[1] != space.dim:
        return PathValidation(
            False, p.shape[0], message=f"path has {p.shape[1]} joints, space has {space.dim}"
        )
    if not np.all(np.isfinite(p)):
        return PathValidation(False, p.shape[0], message="path contains NaN or inf")
    problems: list[str] = []
    if start is not None and not np.allclose(p[0], np.asarray(start, float), rtol=0, atol=atol):
        problems.append("path does not begin at the start")
    if goal is not None and not np.allclose(p[-1], np.asarray(goal, float), rtol=0, atol=atol):
        problems.append("path does not end at the goal")
    oob: list[int] = []
    if space is not None:
        inside = np.all((p >= space.lower - atol) & (p <= space.upper + atol), axis=1)
        oob = [int(i) for i in np.flatnonzero(~inside)]
        if oob:
            problems.append(f"{len(oob)} waypoint(s) outside the joint limits")
    bad_states = [i for i in range(p.shape[0]) if not bool(validity.is_valid(p[i]))]
    if bad_states:
        problems.append(f"{len(bad_states)} invalid waypoint(s)")
    bad_segments = [i for i in range(p.shape[0] - 1) if not bool(motion.check_motion(p[i], p[i + 1]))]
    if bad_segments:
        problems.append(f"{len(bad_segments)} invalid segment(s)")
    return PathValidation(
        valid=not problems,
        n_waypoints=int(p.shape[0]),
        invalid_states=bad_states,
        invalid_segments=bad_segments,
        out_of_bounds=oob,
        message="; ".join(problems) if problems else "ok",
    )
