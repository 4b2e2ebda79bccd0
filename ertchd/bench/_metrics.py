"""Path metrics of a returned path and the executor's row fields from a ``PlanResult``."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ertchd.planners import path_length  # the one definition (PlanResult uses it too)

__all__ = ["measures_from_result", "path_length", "path_smoothness", "simplified_measures"]


def path_smoothness(path: Any) -> float | None:
    """OMPL's ``PathGeometric::smoothness`` of ``path`` (k, n); None without a path.

    For consecutive segments ``a = |s[i-1] - s[i-2]|``, ``b = |s[i] - s[i-1]|`` and the chord
    ``c = |s[i] - s[i-2]|``, the turning angle is ``pi - acos((a^2 + b^2 - c^2) / (2ab))``;
    the smoothness is ``sum((2 angle / (a + b))^2)`` over the interior waypoints (0 for a
    straight line or fewer than 3 waypoints; lower is smoother). As in OMPL, a term is skipped
    when the cosine is not strictly inside (-1, 1) (collinear, reversing or zero-length
    segments).
    """
    if path is None:
        return None
    p = np.asarray(path, dtype=float)
    if p.ndim != 2 or p.shape[0] == 0:
        return None
    if p.shape[0] < 3:
        return 0.0
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    a, b = seg[:-1], seg[1:]
    c = np.linalg.norm(p[2:] - p[:-2], axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        cos = (a * a + b * b - c * c) / (2.0 * a * b)
        ok = (cos > -1.0) & (cos < 1.0)
        k = 2.0 * (math.pi - np.arccos(np.where(ok, cos, 0.0))) / (a + b)
    return float(np.sum(np.where(ok, k * k, 0.0)))


def measures_from_result(
    result: Any, state_checks: int | None = None, motion_checks: int | None = None
) -> dict[str, Any]:
    """The executor-side fields of a row from a ``ertchd.planners.PlanResult``.

    Parameters
    ----------
    result : PlanResult
        Anything with ``status`` (enum whose value is e.g. ``"exact"``), ``solved``, ``path``,
        ``planning_time``, ``checks.states`` / ``checks.motions``, ``tree_sizes``,
        ``path_valid``, ``message`` and ``info``.
    state_checks, motion_checks : int, optional
        Counts taken from the world (e.g. ``world.counters.states`` after the trial); default
        to the planner's own counts.

    Returns
    -------
    dict
        status, solved, time_s, state_checks, motion_checks, path_length, smoothness,
        n_waypoints, tree_start, tree_goal, path_valid, experience_index (ERTC's
        ``info["experience_index"]``), experience_direct (``info["mapped_returned"]``), message.
    """
    status = getattr(result.status, "value", result.status)
    path = result.path
    n = 0 if path is None else int(np.asarray(path).shape[0])
    info = getattr(result, "info", None) or {}
    trees = tuple(getattr(result, "tree_sizes", (0, 0))) + (0, 0)
    exp_idx = info.get("experience_index")
    checks = result.checks
    return {
        "status": str(status).upper(),
        "solved": bool(result.solved),
        "time_s": float(result.planning_time),
        "state_checks": int(checks.states if state_checks is None else state_checks),
        "motion_checks": int(checks.motions if motion_checks is None else motion_checks),
        "path_length": path_length(path) if n else None,
        "smoothness": path_smoothness(path) if n else None,
        "n_waypoints": n,
        "tree_start": int(trees[0]),
        "tree_goal": int(trees[1]),
        "path_valid": None if (n == 0 or result.path_valid is None) else bool(result.path_valid),
        "experience_index": None if exp_idx is None else int(exp_idx),
        "experience_direct": None if exp_idx is None else bool(info.get("mapped_returned", False)),
        "message": str(getattr(result, "message", "")),
    }


def simplified_measures(simplified: Any) -> dict[str, Any]:
    """The row fields of a simplification (``ertchd.planners.SimplifyResult``): the length of
    the path after it (the simplified path when it passed the re-check, else the raw one), the
    re-check's verdict on the candidate (None when nothing shorter was found) and its seconds
    (simplification and re-check)."""
    audit = simplified.audit
    return {"simplified_length": float(simplified.length),
            "simplified_valid": None if audit is None else bool(audit.valid),
            "simplify_time_s": float(simplified.time_s + simplified.audit_time_s)}
