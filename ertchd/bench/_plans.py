"""The plans stage: one ERTC-HD plan per task, recorded in its scene (:func:`plans_stage`)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ertchd.bench._execute import TrialContext, TrialExecutor
from ertchd.planners import PathSimplifier, joint_travel, path_length
from ertchd.record import PLAN_FRAME_STEP, write_plan_recording
from ertchd.world import PlanningScene

__all__ = ["plans_stage"]


def plans_stage(tasks: Sequence[str], context: TrialContext, out: str | Path, *,
                seed: int) -> dict[str, dict[str, Any]]:
    """One ERTC-HD plan per task on its first nominal (condition 2) problem, simplified and
    re-checked, recorded in its scene beside the raw path.

    Each task's plan has the task's time limit (``TaskDef.time_limit``, as its condition-2
    trials).  A path that passed the re-check is simplified when ``context.simplify``
    (:class:`~ertchd.planners.PathSimplifier`); the recording shows the simplified path when
    it passed the auditor, with the raw one beside it, else the raw path.

    Parameters
    ----------
    tasks : sequence of str
    context : TrialContext
        Where the databases are (local files), the ERTC settings, ``simplify`` and the users'
        scenes, as for the trials.  The planning World uses the fast path whatever
        ``context.fast_checker`` says (the recordings have always been planned so).
    out : path
        Receives ``plan-<task>.rrd`` / ``.mcap`` (recording id ``plan_<task>``) and
        ``plans.json``: per task ``status``, ``time_s``, ``path_valid`` and, with a path,
        ``raw_path`` (waypoints, length, joint travel) and ``simplification`` (its summary, or
        None).
    seed : int
        The planner's seed (the simplifier's from its ``paths/simplify`` stream).

    Returns
    -------
    dict
        The content of ``plans.json``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ex = TrialExecutor(context)
    summary: dict[str, dict[str, Any]] = {}
    for t in tasks:
        problem = ex.problem(t, "condition2", 0)
        planner = ex.planner("ERTC-HD", t, "condition2")
        with PlanningScene(problem.scene) as scene:
            solve = scene.solve(planner, problem, context.task_def(t).time_limit, seed,
                                simplifier=PathSimplifier() if context.simplify else None)
        res, simplified = solve.result, solve.simplified
        summary[t] = {"status": res.status.name, "time_s": res.planning_time, "path_valid": res.path_valid}
        if res.path is not None:
            summary[t]["raw_path"] = {"waypoints": len(res.path), "length_rad": path_length(res.path),
                                      "joint_travel_rad": float(joint_travel(res.path).sum())}
            summary[t]["simplification"] = None if simplified is None else simplified.summary()
            used = res.path if simplified is None else simplified.path
            write_plan_recording(problem.scene, used, out, f"plan-{t}", f"plan_{t}",
                                 experience=res.info.get("mapped_experience"),
                                 trees=res.info.get("trees", ()),
                                 raw_path=res.path if simplified is not None and simplified.simplified
                                 else None, max_step=PLAN_FRAME_STEP)
    (out / "plans.json").write_text(json.dumps(summary, indent=1))
    return summary
