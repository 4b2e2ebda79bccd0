"""The ERTC-HD pipeline as Prefect 3 flows: frames → tracks → feature → DMPs → experience
databases (human, RRT-Connect, GMR) → planning trials → statistics and report.

Every stage is one Prefect task that calls the library, writes its outputs below the stage
store (``ERTCHD_STORE``, content-addressed by the stage's inputs and the ``ertchd`` code digest)
and returns a :class:`~flows._store.FileRef`.  Tasks cache across runs on their inputs and
source (:class:`~flows._cache.StageCachePolicy`, the same key served or not) with persisted
results; the code digest is one of every task's inputs, so an edit in ``ertchd/`` invalidates
the stages that depend on it, while a recomputed stage whose data is unchanged (only its Rerun
recordings differ) leaves the stages after it cached.  Runs sharing the store write each entry
one at a time (:func:`~flows._store.claim_dir`): a second run waits and reuses the entry.  A
cached result whose file was deleted or changed is detected by its hash and recomputed.

Independent stages run side by side (:func:`_run_chains`): each chain (demonstrations →
feature → experiences of one task and channel, ERTC-RRTC's database of one task) is a thread
of the flow that runs its stages one after another on the run's pool of ``workers`` processes
(:func:`flows._running._stage_pool`, Prefect's ``ProcessPoolTaskRunner``), checking each output before the
next stage starts; report and plans follow the trials the same way.  The trials stage is a
subflow whose chunks fan out on Dask (prefect-dask): a temporary local cluster by default, or
an existing one given its address; it takes its specs by reference (a Parquet file in the
store, :func:`write_specs`) and hands each chunk its slice.  Trials are resumable: finished
chunks are stored as Parquet parts and skipped by the next run.

What the Prefect UI shows: task runs named after their cell, each stage's start and end lines
at INFO in the run's logs, keyed progress artifacts, the report (Fig. 8 inline), the summary
table and the run folder as artifacts, and the flow's result persisted as JSON.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import functools
import hashlib
import json
import os
import re
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from prefect import flow, get_run_logger, task, unmapped
from prefect.artifacts import (
    create_progress_artifact,
    update_progress_artifact,
)
from prefect.cache_policies import NO_CACHE
from prefect.futures import as_completed
from prefect.task_runners import ThreadPoolTaskRunner

import flows  # noqa: F401  (offline Prefect settings before prefect is imported)
from ertchd._progress import finish_progress, progress_listener, report_progress
from flows._artifacts import _artifacts, _run_artifact
from flows._cache import StageCachePolicy, source_digest
from flows._rundir import (
    RunLock,
    check_dask_address,
    check_run_dir,
    check_store,
    check_workers,
    open_run_dir,
    publish_run,
)
from flows._running import (
    _check_cluster,
    _in_parallel,
    _stage_pool,
    _task_runner,
    _workers_share_this_api,
    run_stage,
)
from flows._store import (
    EntryLock,
    FileRef,
    chunk_folder,
    claim_dir,
    done_trial_keys,
    library_digest,
    local_root,
    localize_context,
    locked_stage,
    publish_dir,
    read_trials,
    shared_location,
    stage_key,
    store_address,
)

CHANNELS = ("mocap", "rgb")


def store_root() -> Path:
    """The folder the stages write into (:func:`~flows._store.local_root`): the store itself for
    a path or ``file://`` URL in ``ERTCHD_STORE``, this machine's cache of an object store."""
    return local_root(store_address()).resolve()


_SOURCES: dict[str, str] = {}
"""Stage -> digest of its task's source, taken when the task is defined (cache and store key)."""


def _logged(fn: Callable[..., FileRef]) -> Callable[..., FileRef]:
    """Wrap a stage: a "started" and a "done in" line (with the output folder) in its task run's
    log, which Prefect sends to the API at INFO (the Logs tab of the flow run)."""

    @functools.wraps(fn)
    def stage(*args: Any, **kwargs: Any) -> FileRef:
        from prefect.runtime import task_run

        log = get_run_logger()
        log.info("%s started", task_run.name)
        t0 = time.perf_counter()
        ref = fn(*args, **kwargs)
        log.info("%s done in %.1f s; output %s", task_run.name, time.perf_counter() - t0, ref.path)
        return ref

    return stage


def _stage_task(name: str, **kwargs: Any) -> Callable:
    """A cached stage task: its cache key is :class:`~flows._cache.StageCachePolicy`'s, and it
    runs as :func:`~flows._store.locked_stage` (one writer per store entry), logging its start
    and end."""
    root = store_root() / "prefect"

    def decorate(fn: Callable[..., FileRef]) -> Any:
        _SOURCES[name] = source_digest(fn)
        policy = StageCachePolicy(source=_SOURCES[name]).configure(key_storage=root / "keys")
        # Path objects, not strings: Prefect reads a string as the slug of a saved storage block.
        return task(_logged(locked_stage(fn, log=lambda: get_run_logger().info)), name=name,
                    cache_policy=policy, result_storage=root / "results", persist_result=True, **kwargs)

    return decorate


def artifact_key(text: str) -> str:
    """A Prefect artifact key from any label: lowercase letters, digits and dashes only
    (``"demonstrations shelf_pick/rgb"`` -> ``"demonstrations-shelf-pick-rgb"``)."""
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")


@contextmanager
def _progress_artifact(key: str, what: str) -> Iterator[None]:
    """A Prefect progress artifact (artifact key ``progress-<key>``) that follows the library's
    reports under ``key``."""
    art = create_progress_artifact(0.0, key=artifact_key(f"progress {key}"),
                                   description=f"{key.split(' ', 1)[-1]} {what}")

    def follow(k: str, done: int, total: int) -> None:
        if k == key:
            update_progress_artifact(art, 100.0 * done / max(total, 1))

    with progress_listener(follow):
        yield


def _scene_key(scene: str | None) -> dict[str, str]:
    """A user's scene enters a stage's folder key by its content (nothing for the task's own,
    so the built-in stages keep their keys)."""
    import hashlib

    return {} if scene is None else {"scene": hashlib.sha256(scene.encode()).hexdigest()}


def _stage_dir(stage: str, **inputs: Any) -> Path:
    return store_root() / stage / stage_key(stage, source=_SOURCES[stage], **inputs)


# ----------------------------------------------------------------------------------- stages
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
    """ERTC-HD's database of ``n`` human-derived experiences and GMR-RRT's model."""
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


SPECS_FIELDS = ("task", "condition", "planner", "problem_id", "problem_index", "repeat", "seed", "time_limit")
"""The columns of a trial-spec file (the fields of :class:`ertchd.bench.TrialSpec`)."""


def write_specs(specs: list, root: Path) -> FileRef:
    """Store the trial specs as one Parquet file named by its content, ``<root>/<sha256>.parquet``.

    The trials subflow and its chunks take this reference instead of the list: the paper
    profile's ~32k specs would be megabytes of flow-run parameters, past what the Prefect API
    accepts.  Writing the same specs again finds the file in place.
    """
    import polars as pl

    root.mkdir(parents=True, exist_ok=True)
    frame = pl.DataFrame({f: [getattr(s, f) for s in specs] for f in SPECS_FIELDS},
                         schema={"task": pl.String, "condition": pl.String, "planner": pl.String,
                                 "problem_id": pl.String, "problem_index": pl.Int64, "repeat": pl.Int64,
                                 "seed": pl.Int64, "time_limit": pl.Float64})
    tmp = root / f".specs.{os.getpid()}-{time.monotonic_ns()}.tmp"
    frame.write_parquet(tmp, statistics=False)
    digest = hashlib.sha256(tmp.read_bytes()).hexdigest()
    final = root / f"{digest[:16]}.parquet"
    os.replace(tmp, final)
    return FileRef.of(final)


def read_specs(ref: FileRef, rows: list[int] | None = None) -> list:
    """The trial specs stored by :func:`write_specs` (only ``rows``, if given, in that order).

    Raises
    ------
    ValueError
        The file is missing or no longer has the content it was stored with.
    """
    import polars as pl

    from ertchd.bench import TrialSpec

    if not ref.ok():
        raise ValueError(f"trial specs {ref.path} are missing or changed since they were written; "
                         "rerun the pipeline to write them again")
    frame = pl.read_parquet(ref.path)
    if rows is not None:
        frame = frame[rows]
    return [TrialSpec(**row) for row in frame.iter_rows(named=True)]


def _chunk_run_name(parameters: dict[str, Any]) -> str:
    """``trial-chunk[box_place/condition1: 5 trials]`` (the cells of the chunk's trials)."""
    chunk = parameters.get("chunk") or []
    cells = sorted({f"{s.task}/{s.condition}" for s in chunk})
    return f"trial-chunk[{', '.join(cells)}: {len(chunk)} trials]"


@task(name="trial-chunk", retries=0, task_run_name=_chunk_run_name, cache_policy=NO_CACHE,
      persist_result=False)
def trial_chunk(chunk: list, context: Any, folder: str) -> int:
    """Run one chunk of trials and store it as one Parquet part (no Prefect cache: the result
    store is the resume mechanism).  A task's parameters stay in the process that runs it
    (the API records only where they came from), so a chunk's ``chunk_size`` specs are passed
    as they are."""
    from ertchd.bench import ChunkJob, TrialExecutor

    with chunk_folder(folder) as where:  # an object store: written here, uploaded as one object
        return ChunkJob(TrialExecutor(localize_context(context)), where, on_error="record")(chunk)


@flow(name="ertchd-trials")
def trials(specs: FileRef, context: Any, folder: str, chunk_size: int) -> int:
    """Every trial of the spec file ``specs`` (:func:`write_specs`) not yet stored in
    ``folder``, in chunks on the task runner.  The flow run's parameters (which the API
    stores) hold the reference, not the list; each chunk gets its own slice."""
    from ertchd.bench import chunks

    everything = read_specs(specs)
    done = done_trial_keys(folder)
    todo = [s for s in everything if s.key not in done]
    total = len(everything)
    progress = create_progress_artifact(100.0 * (total - len(todo)) / max(total, 1), key="progress-trials",
                                        description="planning trials done")
    parts = chunks(todo, chunk_size)
    get_run_logger().info("%d trials in %d chunks (%d stored by earlier runs)", len(todo), len(parts),
                          total - len(todo))
    futures = trial_chunk.map(parts, context=unmapped(context), folder=unmapped(folder))
    finished = total - len(todo)
    report_progress("trials", finished, total, "planning trials")
    for fut in as_completed(list(futures)):
        finished += fut.result()
        update_progress_artifact(progress, 100.0 * finished / max(total, 1))
        report_progress("trials", finished, total, "planning trials")
    return len(todo)


def _report_run_name(parameters: dict[str, Any]) -> str:
    """``report[quick: 60 trials]`` (the profile's name, given as a dict or a name)."""
    meta = parameters.get("meta") or {}
    profile = meta.get("profile")
    name = profile.get("name", "?") if isinstance(profile, dict) else profile
    return f"report[{name}: {meta.get('trials', '?')} trials]"


@_stage_task("report", task_run_name=_report_run_name)
def report(trials_ref: FileRef, meta: dict, code: str) -> FileRef:
    """Statistics, Fig. 8, the markdown report, Planner Arena database, statistics recording."""
    from ertchd.bench import ResultStore, summary, write_report
    from ertchd.record import write_statistics_recordings

    final = _stage_dir("report", trials=trials_ref.key, meta=meta)
    out = claim_dir(final)
    table = ResultStore(trials_ref.path).table()
    write_report(out, table, meta)
    write_statistics_recordings(summary(table), out / "recordings", f"statistics-{trials_ref.sha256[:8]}")
    return FileRef.of(publish_dir(out, final))


def _plans_run_name(parameters: dict[str, Any]) -> str:
    return f"plans[{', '.join(parameters.get('tasks') or [])}]"


@_stage_task("plans", task_run_name=_plans_run_name)
def plan_recordings(tasks: list[str], context: Any, seed: int, code: str) -> FileRef:
    """One ERTC-HD plan per task on its first nominal problem, recorded in its scene."""
    from ertchd.bench import TrialExecutor
    from ertchd.record import write_plan_recording
    from ertchd.world import PathAuditor, World, planner_problem

    final = _stage_dir("plans", tasks=tasks, context=dataclasses.asdict(context), seed=seed)
    out = claim_dir(final)
    ex = TrialExecutor(localize_context(context))
    summary = {}
    for t in tasks:
        problem = ex.problem(t, "condition2", 0)
        planner = ex.planner("ERTC-HD", t, "condition2")
        with World(problem.scene) as world, PathAuditor(problem.scene) as auditor:
            res = planner.solve(planner_problem(problem, world, auditor), 60.0, seed)
        summary[t] = {"status": res.status.name, "time_s": res.planning_time, "path_valid": res.path_valid}
        if res.path is not None:
            write_plan_recording(problem.scene, res.path, out, f"plan-{t}", f"plan_{t}",
                                 experience=res.info.get("mapped_experience"),
                                 trees=res.info.get("trees", ()))
    (out / "plans.json").write_text(json.dumps(summary, indent=1))
    return FileRef.of(publish_dir(out, final))


# ----------------------------------------------------------------------------------- the flow
UNTIL = ("experiences", "report")
"""Where a run may stop: after the experience databases, or at the end (trials, report, plans)."""


@flow(name="ertchd-pipeline", log_prints=True, persist_result=True, result_serializer="json",
      result_storage=store_root() / "prefect" / "flow-results")
def pipeline(profile: str | dict[str, Any] = "quick", seed: int = 0, out: str | None = None,
             dask_address: str | None = None, workers: int = 2, demos: str | None = None,
             tracker: str = "marker", until: str = "report",
             scenes: list[str] | None = None) -> dict[str, Any]:
    """The whole pipeline, on the built-in demonstrations or on your own.

    Parameters
    ----------
    profile : str or dict
        ``quick`` (minutes on 2 cores), ``paper`` (the paper's protocol, meant for a Dask
        cluster), ``tiny`` (tests), a path to a profile JSON/TOML, or a profile as data
        (`Profile.to_dict`, e.g. from a run folder for ``--resume``).
    seed : int
        The one seed every random choice flows from.
    out : str, optional
        Run folder; default ``runs/<profile>-<time>`` below the current directory.  It must
        be new, empty, or this run's (same profile and seed, see `flows._rundir`); the run
        holds its lock while it writes.
    dask_address : str, optional
        Scheduler address of an existing Dask cluster for the trials; default a temporary local
        cluster of ``workers`` processes.
    demos : str, optional
        A folder of your own demonstrations, one sub-folder per task (layout:
        ``datasets/README.md``, checked by :func:`ertchd.demo.scan_user_demonstrations` before
        the first stage).  They replace the built-in demonstrations of both channels: every
        condition's ERTC-HD database and GMR-RRT model come from them.
    tracker : {"marker", "mediapipe"}
        Who tracks the videos among ``demos``.
    until : {"report", "experiences"}
        Stop after the experience databases, or run the trials, report and plans too.
    scenes : list of str, optional
        Scene files of your own (``datasets/README.md``, "Your own scene"), each replacing the
        nominal scene of the task it names; condition-1 scenes are drawn around it.  Checked
        (PyBullet, IK) before the first stage.

    Raises
    ------
    flows._rundir.RunFolderError
        Before the first stage: bad ``workers``, unreachable ``dask_address``, unwritable
        store or run folder, a folder of another run or with other files, a folder in use.
    ertchd.demo.UserDemoError
        Before the first stage: every problem of ``demos``, one line each.
    ertchd.world.SceneSpecError
        Before the first stage: a scene file that is malformed, of a task not in the profile,
        or that the robot cannot work in (one line naming the file and the reason).
    """
    from ertchd.bench import get_profile

    prof = get_profile(profile)
    check_workers(workers)
    if until not in UNTIL:
        raise ValueError(f"until={until!r}: choose one of {', '.join(UNTIL)}")
    user = _scan_demos(demos, prof.tasks, tracker)
    scene_texts = load_scenes(scenes, prof.tasks)
    check_store(store_address())
    if dask_address:
        check_dask_address(dask_address)
        _check_cluster(dask_address, log=None)  # before the first stage (a served run has no CLI check)
    run_dir = Path(out or Path("runs") / f"{prof.name}-{_dt.datetime.now():%Y%m%d-%H%M%S}").absolute()
    check_run_dir(run_dir, prof.to_dict(), seed)
    with RunLock(run_dir):
        run_dir = open_run_dir(run_dir, prof.to_dict(), seed)
        return _pipeline_body(prof, seed, run_dir, dask_address, workers, user, until, scene_texts)


def load_scenes(scenes: list[str] | None, tasks: Any) -> dict[str, str]:
    """Task name → checked scene JSON text of each of a user's scene files."""
    from ertchd.bench import user_scenes
    from ertchd.tasks import load_scene_file
    from ertchd.world import SceneSpecError

    tdefs = [load_scene_file(f) for f in scenes or ()]
    for f, tdef in zip(scenes or (), tdefs, strict=True):
        if tdef.name not in tasks:
            raise SceneSpecError(f"{f}: a scene of {tdef.name}, which this run does not include; add "
                                 f"the task (--task {tdef.name}) or leave the scene out")
    return user_scenes(tdefs)


def _scan_demos(demos: str | None, tasks: Any, tracker: str) -> dict[str, Any] | None:
    """The checked user demonstrations per task (None: the built-in ones)."""
    if demos is None:
        return None
    from ertchd.demo import scan_user_demonstrations

    found = scan_user_demonstrations(demos, list(tasks), tracker=tracker)
    return {t: {"source": str(Path(demos).resolve()), "tracker": tracker, "fingerprint": d.fingerprint()}
            for t, d in found.items()}


def _stage_chains(prof: Any, seed: int, code: str, channels: list[str], user: dict[str, Any] | None,
                  scenes: dict[str, str], rrtc: bool) -> list[tuple[str, Callable[..., Any]]]:
    """The independent chains of stages, each a function of (runner, ids) that runs its stages
    one after another and returns ``(refs, states)``: demonstrations → feature → experiences per
    task and channel (a user's demonstrations are one channel, "user", standing in for both),
    and with ``rrtc`` ERTC-RRTC's database per task."""

    def human_chain(t: str, ch: str) -> Callable[..., Any]:
        def run(runner: Any, ids: dict[str, Any]) -> tuple[dict[str, FileRef], dict[str, str]]:
            states: dict[str, str] = {}
            dl, fl, el = f"demonstrations/{t}-{ch}", f"feature/{t}-{ch}", f"experiences/{t}-{ch}"
            if user:
                d = run_stage(states, dl, user_demonstrations, t, user[t]["source"], user[t]["tracker"],
                              user[t]["fingerprint"], code, runner=runner, ids=ids)
            else:
                d = run_stage(states, dl, demonstrations, t, ch, prof.trials_per_target, seed, code,
                              runner=runner, ids=ids)
            f = run_stage(states, fl, feature, t, ch, d, code, scenes.get(t), runner=runner, ids=ids,
                          upstream={"demos": ids.get(dl)})
            e = run_stage(states, el, experiences, t, ch, f, prof.experiences, seed, code, scenes.get(t),
                          runner=runner, ids=ids, upstream={"feature_ref": ids.get(fl)})
            return {dl: d, fl: f, el: e}, states

        return run

    def rrtc_chain(t: str) -> Callable[..., Any]:
        def run(runner: Any, ids: dict[str, Any]) -> tuple[dict[str, FileRef], dict[str, str]]:
            states: dict[str, str] = {}
            label = f"rrtc-experiences/{t}"
            r = run_stage(states, label, rrtc_experiences, t, prof.rrtc_experiences, seed,
                          prof.rrtc_time_limit, prof.rrtc_budget, code, scenes.get(t), runner=runner, ids=ids)
            return {label: r}, states

        return run

    chains = [(f"{t}/{ch}", human_chain(t, ch)) for t in prof.tasks
              for ch in (["user"] if user else channels)]
    if rrtc:
        chains += [(f"rrtc/{t}", rrtc_chain(t)) for t in prof.tasks]
    return chains


def _long_first(name: str) -> bool:
    """False (sorts first) for the chains that take longest: the RGB demonstrations (frames
    rendered and tracked)."""
    return not name.endswith("/rgb")


def _run_chains(chains: list[tuple[str, Callable[..., Any]]], runner: Any, refs: dict[str, FileRef],
                states: dict[str, str]) -> None:
    """Run the chains side by side on ``runner``, the long ones submitted first (the pool
    takes stages in the order they come); refs and states in the chains' order."""
    ids: dict[str, Any] = {}
    order = sorted(range(len(chains)), key=lambda i: _long_first(chains[i][0]))
    results = _in_parallel([functools.partial(chains[i][1], runner, ids) for i in order])
    for _, (r, st) in sorted(zip(order, results, strict=True)):
        refs.update(r)
        states.update(st)


def _pipeline_body(prof: Any, seed: int, run_dir: Path, dask_address: str | None,
                   workers: int, user: dict[str, Any] | None = None, until: str = "report",
                   scenes: dict[str, str] | None = None) -> dict[str, Any]:
    with _stage_pool(workers) as runner:
        return _stages_and_trials(prof, seed, run_dir, dask_address, workers, runner, user, until, scenes)


def _stages_and_trials(prof: Any, seed: int, run_dir: Path, dask_address: str | None, workers: int,
                       runner: Any, user: dict[str, Any] | None, until: str,
                       scenes: dict[str, str] | None) -> dict[str, Any]:
    from ertchd.bench import CHANNEL_OF_CONDITION, TrialContext, problem_ids, trial_specs

    code = library_digest()
    channels = sorted({CHANNEL_OF_CONDITION[c] for c in prof.conditions})
    refs: dict[str, FileRef] = {}
    states: dict[str, str] = {}
    scenes = scenes or {}
    log = get_run_logger()
    t0 = time.perf_counter()
    chains = _stage_chains(prof, seed, code, channels, user, scenes,
                           rrtc=until != "experiences" and "ERTC-RRTC" in prof.planners)
    log.info("stages: %d chains on %d processes", len(chains), workers)
    # ERTC-RRTC's builds have a wall-time budget (rrtc_budget): beside the CPU-heavy RGB
    # demonstrations they got fewer experiences in it (hook_hang 2 instead of 4 of 10 on 2
    # cores), so they run after the human chains, beside each other only.
    human_chains = [c for c in chains if not c[0].startswith("rrtc/")]
    _run_chains(human_chains, runner, refs, states)
    _run_chains([c for c in chains if c[0].startswith("rrtc/")], runner, refs, states)
    log.info("stages done in %.1f s", time.perf_counter() - t0)
    human, gmr, rrtc = {}, {}, {}
    for t in prof.tasks:
        for ch in channels:
            e = refs[f"experiences/{t}-{'user' if user else ch}"]
            # Where the trials' workers find them (the object store's copy for one).
            human[f"{t}/{ch}"] = shared_location(Path(e.path) / "database.parquet")
            gmr[f"{t}/{ch}"] = shared_location(Path(e.path) / "gmr.npz")
        r = refs.get(f"rrtc-experiences/{t}")
        if r is not None and (Path(r.path) / "database.parquet").exists():  # none if the budget ran out
            rrtc[t] = shared_location(Path(r.path) / "database.parquet")
    if until == "experiences":
        publish_run(run_dir, refs, states)
        result = {"run_dir": str(run_dir), "report": None, "stages": states}
        _run_artifact(result)
        log.info("stopped after the experiences (--until experiences); outputs in %s", run_dir)
        return result
    context = TrialContext(human_databases=human, rrtc_databases=rrtc, gmr_models=gmr, problem_seed=seed,
                           ertc_radius=prof.ertc_radius, ertc_min_frac=prof.ertc_min_frac,
                           ertc_max_frac=prof.ertc_max_frac, scenes=scenes)
    specs = trial_specs(prof, problem_ids(prof, seed, scenes), seed=seed)
    specs_ref = write_specs(specs, store_root() / "trial-specs")
    local = store_root() / "trials" / stage_key("trials", profile=prof.to_dict(),
                                                context=dataclasses.asdict(context), seed=seed)
    folder = shared_location(local)  # where the workers write: the folder, or an object store URL
    t0 = time.perf_counter()
    # One run at a time writes a trial folder; a second one waits and then finds the trials done.
    with EntryLock(local, log=log.info), _workers_share_this_api(dask_address):
        stored = done_trial_keys(folder)
        todo = sum(s.key not in stored for s in specs)
        log.info("trials: %d of %d to run%s", todo, len(specs),
                 f" on {dask_address or f'{workers} local Dask workers'}" if todo else "")
        # Nothing to run: no Dask cluster to start (seconds) for it.
        task_runner = _task_runner(dask_address, workers) if todo else ThreadPoolTaskRunner(max_workers=1)
        ran = trials.with_options(task_runner=task_runner)(specs_ref, context, folder, prof.chunk_size)
        trials_ref = FileRef.of(read_trials(folder, local))
    log.info("trials done in %.1f s", time.perf_counter() - t0)
    meta = {"profile": prof.to_dict(), "seed": seed, "code": code, "trials": len(specs)}
    if user:
        meta["demonstrations"] = {t: u["fingerprint"] for t, u in user.items()}
    if scenes:
        meta["scenes"] = {t: hashlib.sha256(text.encode()).hexdigest() for t, text in scenes.items()}
    states["trials"] = f"{ran} run"
    rep, plans = _in_parallel([
        functools.partial(run_stage, states, "report", report, trials_ref, meta, code, runner=runner),
        functools.partial(run_stage, states, "plans", plan_recordings, list(prof.tasks), context, seed, code,
                          runner=runner)])
    refs["trials"], refs["report"], refs["plans"] = trials_ref, rep, plans
    publish_run(run_dir, refs, states)
    result = {"run_dir": str(run_dir), "report": str(run_dir / "report" / "report.md"), "stages": states}
    _artifacts(run_dir)
    _run_artifact(result)
    get_run_logger().info("%d trials (%d run now, %d from earlier runs); outputs in %s", len(specs), ran,
                          len(specs) - ran, run_dir)
    return result


