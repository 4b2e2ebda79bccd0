"""The pipeline's stages as Prefect tasks: demonstrations, feature, experience databases,
report and plan recordings (the trials are :mod:`flows._trials`).

Each stage calls the library (:mod:`ertchd.stages` and the rooms below it), writes its outputs
into a claimed work folder (:func:`~flows._store.claim_dir`), publishes it as its store entry
(:func:`~flows._store.publish_dir`) and returns a :class:`~flows._refs.FileRef`.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

from prefect import get_run_logger

import flows  # noqa: F401  (offline Prefect settings before prefect is imported)
from ertchd._progress import finish_progress, report_progress
from flows._refs import FileRef
from flows._stage_tasks import _progress_artifact, _scene_key, _stage_dir, _stage_task
from flows._store import claim_dir, publish_dir
from flows._trial_folder import localize_context


@_stage_task("demonstrations", task_run_name="demonstrations[{task_name}/{channel}]")
def demonstrations(task_name: str, channel: str, trials_per_target: int, seed: int, code: str) -> FileRef:
    """Synthetic demonstrations of one task and channel: RGB frames + tracker, or mocap."""
    from ertchd.stages import demonstrations_stage

    out = _stage_dir("demonstrations", task=task_name, channel=channel,
                     trials_per_target=trials_per_target, seed=seed)
    # A killed run's partial folder is adopted (finished demos are kept and skipped).
    work = claim_dir(out, resume=True)
    with _progress_artifact(f"demonstrations {task_name}/{channel}", "demonstrations recorded"):
        n = demonstrations_stage(task_name, channel, work, trials_per_target=trials_per_target, seed=seed)
    get_run_logger().info("%s/%s: %d demonstrations", task_name, channel, n)
    return FileRef.of(publish_dir(work, out))


@_stage_task("user-demonstrations", task_run_name="user-demonstrations[{task_name}]")
def user_demonstrations(task_name: str, source: str, tracker: str, fingerprint: str, code: str) -> FileRef:
    """A user's demonstrations of one task (videos tracked, other trackers' files imported).

    ``fingerprint`` (sha256 of every source file and the settings) is the cache key: editing,
    adding or removing a file recomputes the stage.
    """
    from ertchd.demo import scan_user_demonstrations
    from ertchd.stages import user_demonstrations_stage

    out = _stage_dir("user-demonstrations", task=task_name, fingerprint=fingerprint)
    work = claim_dir(out, resume=True)
    spec = scan_user_demonstrations(source, [task_name], tracker=tracker)[task_name]
    with _progress_artifact(f"demonstrations {task_name}/user", "demonstrations tracked or imported"):
        n = user_demonstrations_stage(spec, work)
    get_run_logger().info("%s: %d demonstrations of your own from %s", task_name, n, source)
    return FileRef.of(publish_dir(work, out))


@_stage_task("feature", task_run_name="feature[{task_name}/{channel}]")
def feature(task_name: str, channel: str, demos: FileRef, code: str, scene: str | None = None) -> FileRef:
    """Hand pitch/yaw, 1 Hz zero-phase low-pass, 101 points, average; DMPs and rollouts.
    ``scene``: a user's scene as JSON text (None: the task's own)."""
    from ertchd.stages import feature_stage, task_from_scene_text

    final = _stage_dir("feature", task=task_name, channel=channel, demos=demos.key, **_scene_key(scene))
    out = claim_dir(final)
    feature_stage(task_from_scene_text(scene, task_name), Path(demos.path) / "demos", out)
    return FileRef.of(publish_dir(out, final))


@_stage_task("experiences", task_run_name="experiences[{task_name}/{channel}]")
def experiences(task_name: str, channel: str, feature_ref: FileRef, n: int, seed: int, code: str,
                scene: str | None = None) -> FileRef:
    """ERTC-HD's database of ``n`` human-derived experiences, GMR-RRT's and GMR-RRT-demos' models."""
    from ertchd.stages import experiences_stage, task_from_scene_text

    final = _stage_dir("experiences", task=task_name, channel=channel, feature=feature_ref.key, n=n,
                       seed=seed, **_scene_key(scene))
    out = claim_dir(final)
    result = experiences_stage(task_from_scene_text(scene, task_name), channel,
                               Path(feature_ref.path) / "feature.npz", out, n=n, seed=seed)
    get_run_logger().info("%s/%s: %s", task_name, channel, result.summary())
    return FileRef.of(publish_dir(out, final))


@_stage_task("rrtc-experiences", task_run_name="rrtc-experiences[{task_name}]")
def rrtc_experiences(task_name: str, n: int, seed: int, time_limit: float, budget: float | None,
                     code: str, scene: str | None = None) -> FileRef:
    """ERTC-RRTC's database: RRT-Connect solutions in the simplified, displaced scenes."""
    from ertchd.experience import build_rrtc_database
    from ertchd.stages import task_from_scene_text

    final = _stage_dir("rrtc-experiences", task=task_name, n=n, seed=seed, time_limit=time_limit,
                       budget=budget, **_scene_key(scene))
    out = claim_dir(final)
    report_progress(f"RRT-Connect experiences {task_name}", 0, n)
    db, rep = build_rrtc_database(task_from_scene_text(scene, task_name), n=n, seed=seed,
                                  time_limit=time_limit, budget=budget,
                                  progress=lambda done, total: report_progress(
                                      f"RRT-Connect experiences {task_name}", done, total))
    finish_progress(f"RRT-Connect experiences {task_name}")  # the budget may end it short of n
    if db is not None:
        db.save(out / "database.parquet")
    else:  # the budget ran out first: ERTC-RRTC's trials of this task fail, saying so
        get_run_logger().warning("%s: no RRT-Connect experience within rrtc_budget %g s (%d attempts); "
                                 "ERTC-RRTC has no database for it; raise rrtc_budget", task_name, budget,
                                 rep.attempts)
    (out / "build.json").write_text(json.dumps({"experiences": len(db) if db else 0, "attempts": rep.attempts,
                                                "failures": rep.failures, "seconds": rep.seconds,
                                                "out_of_budget": rep.out_of_budget}, indent=1))
    get_run_logger().info("%s: %d RRT-Connect experiences from %d attempts in %.0f s", task_name,
                          len(db) if db else 0, rep.attempts, rep.seconds)
    return FileRef.of(publish_dir(out, final))


def _report_run_name(parameters: dict[str, Any]) -> str:
    """``report[quick: 60 trials]`` (the profile's name, given as a dict or a name)."""
    meta = parameters.get("meta") or {}
    profile = meta.get("profile")
    name = profile.get("name", "?") if isinstance(profile, dict) else profile
    return f"report[{name}: {meta.get('n_trials', '?')} trials]"


# log_prints off: OMPL's benchmark-log reader prints a line per log, which the library
# silences with redirect_stdout; the flow's log_prints would send it to the Logs tab instead.
@_stage_task("report", task_run_name=_report_run_name, log_prints=False)
def report(trials_ref: FileRef, meta: dict, code: str) -> FileRef:
    """Statistics, Fig. 8, the markdown report, Planner Arena database, statistics recording."""
    from ertchd.bench import ResultStore, summary, write_report
    from ertchd.record import write_statistics_recordings

    final = _stage_dir("report", trials=trials_ref.key, meta=meta)
    out = claim_dir(final)
    table = ResultStore(trials_ref.path).table()
    write_report(out, table, meta)
    write_statistics_recordings(summary(table), out / "recordings", f"statistics-{trials_ref.sha256[:8]}",
                                figures=[out / "fig8.png", out / "times.png"])
    return FileRef.of(publish_dir(out, final))


def _plans_run_name(parameters: dict[str, Any]) -> str:
    return f"plans[{', '.join(parameters.get('tasks') or [])}]"


@_stage_task("plans", task_run_name=_plans_run_name)
def plan_recordings(tasks: list[str], context: Any, seed: int, code: str) -> FileRef:
    """One ERTC-HD plan per task on its first nominal problem, simplified and re-checked
    (:class:`~ertchd.planners.PathSimplifier`, the simplified path used only when it passed the
    auditor), recorded in its scene beside the raw path; ``plans.json`` has both lengths."""
    from ertchd._seeds import stream_generator
    from ertchd.bench import TrialExecutor
    from ertchd.planners import PathSimplifier, joint_travel, path_length
    from ertchd.record import PLAN_FRAME_STEP, write_plan_recording
    from ertchd.world import PathAuditor, World, planner_problem

    final = _stage_dir("plans", tasks=tasks, context=dataclasses.asdict(context), seed=seed)
    out = claim_dir(final)
    ex = TrialExecutor(localize_context(context))
    summary = {}
    for t in tasks:
        problem = ex.problem(t, "condition2", 0)
        planner = ex.planner("ERTC-HD", t, "condition2")
        simplified = None
        with World(problem.scene) as world, PathAuditor(problem.scene) as auditor:
            query = planner_problem(problem, world, auditor)
            res = planner.solve(query, 60.0, seed)
            if context.simplify and res.solved and res.path is not None and res.path_valid:
                simplified = PathSimplifier().simplify(query, res.path,
                                                       stream_generator(seed, "paths/simplify"))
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
    return FileRef.of(publish_dir(out, final))
