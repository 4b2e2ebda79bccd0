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
cached result whose file was deleted or changed is detected by its hash and recomputed.  The
trials stage is a subflow whose chunks fan out on Dask (prefect-dask): a temporary local
cluster by default, or an existing one given its address.  Trials are resumable: finished
chunks are stored as Parquet parts and skipped by the next run.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import hashlib
import json
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from prefect import flow, get_run_logger, task, unmapped
from prefect.artifacts import (
    create_markdown_artifact,
    create_progress_artifact,
    create_table_artifact,
    update_progress_artifact,
)
from prefect.cache_policies import NO_CACHE
from prefect.futures import as_completed

import flows  # noqa: F401  (offline Prefect settings before prefect is imported)
from ertchd._progress import finish_progress, progress_listener, report_progress
from flows._cache import StageCachePolicy, source_digest
from flows._rundir import (
    RunLock,
    check_cluster,
    check_dask_address,
    check_run_dir,
    check_store,
    check_workers,
    open_run_dir,
    publish_run,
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


def _stage_task(name: str, **kwargs: Any) -> Callable:
    """A cached stage task: its cache key is :class:`~flows._cache.StageCachePolicy`'s, and it
    runs as :func:`~flows._store.locked_stage` (one writer per store entry)."""
    root = store_root() / "prefect"

    def decorate(fn: Callable[..., FileRef]) -> Any:
        _SOURCES[name] = source_digest(fn)
        policy = StageCachePolicy(source=_SOURCES[name]).configure(key_storage=root / "keys")
        # Path objects, not strings: Prefect reads a string as the slug of a saved storage block.
        return task(locked_stage(fn, log=lambda: get_run_logger().info), name=name, cache_policy=policy,
                    result_storage=root / "results", persist_result=True, **kwargs)

    return decorate


@contextmanager
def _progress_artifact(key: str, what: str) -> Iterator[None]:
    """A Prefect progress artifact that follows the library's reports under ``key``."""
    art = create_progress_artifact(0.0, description=f"{key.split(' ', 1)[-1]} {what}")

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


def _chunk_run_name(parameters: dict[str, Any]) -> str:
    """``trial-chunk[box_place/condition1: 5 trials]`` (the cells of the chunk's trials)."""
    chunk = parameters.get("chunk") or []
    cells = sorted({f"{s.task}/{s.condition}" for s in chunk})
    return f"trial-chunk[{', '.join(cells)}: {len(chunk)} trials]"


@task(name="trial-chunk", retries=0, task_run_name=_chunk_run_name, cache_policy=NO_CACHE,
      persist_result=False)
def trial_chunk(chunk: list, context: Any, folder: str) -> int:
    """Run one chunk of trials and store it as one Parquet part (no Prefect cache: the result
    store is the resume mechanism)."""
    from ertchd.bench import ChunkJob, TrialExecutor

    with chunk_folder(folder) as where:  # an object store: written here, uploaded as one object
        return ChunkJob(TrialExecutor(localize_context(context)), where, on_error="record")(chunk)


@flow(name="ertchd-trials")
def trials(specs: list, context: Any, folder: str, chunk_size: int) -> int:
    """Every trial of ``specs`` not yet stored in ``folder``, in chunks on the task runner."""
    from ertchd.bench import chunks

    done = done_trial_keys(folder)
    todo = [s for s in specs if s.key not in done]
    progress = create_progress_artifact(100.0 * (len(specs) - len(todo)) / max(len(specs), 1),
                                        description="planning trials done")
    futures = trial_chunk.map(chunks(todo, chunk_size), context=unmapped(context), folder=unmapped(folder))
    finished = len(specs) - len(todo)
    report_progress("trials", finished, len(specs), "planning trials")
    for fut in as_completed(list(futures)):
        finished += fut.result()
        update_progress_artifact(progress, 100.0 * finished / max(len(specs), 1))
        report_progress("trials", finished, len(specs), "planning trials")
    return len(todo)


@_stage_task("report")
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


@_stage_task("plans")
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


# ----------------------------------------------------------------------------------- helpers
def run_stage(states: dict[str, str], label: str, stage: Callable, *args: Any, **kwargs: Any) -> FileRef:
    """Run a cached stage; if its cached output is missing or corrupt, recompute it.

    ``states[label]`` records how the stage ended: "Cached", "Completed", or "Recomputed"
    (a cache hit whose files failed their hash check).
    """
    state = stage(*args, return_state=True, **kwargs)
    ref = state.result()
    states[label] = state.name
    if not ref.ok():
        get_run_logger().warning("cached output of %s is missing or corrupt; recomputing", label)
        ref = stage.with_options(refresh_cache=True)(*args, **kwargs)
        states[label] = "Recomputed"
    return ref


@contextmanager
def _workers_share_this_api(dask_address: str | None) -> Iterator[None]:
    """Workers report to this run's Prefect API instead of each starting a temporary server
    of its own (:func:`flows._dask.api_for_workers`); an existing cluster's workers are
    checked first (:func:`flows._rundir.check_cluster`: same code, the store, the API)."""
    from flows._dask import api_for_workers, run_api_url

    if dask_address:
        _check_cluster(dask_address)
    with api_for_workers(run_api_url()[0]):
        yield


def _check_cluster(dask_address: str, log: Callable[[str], None] | None = print) -> None:
    """Every worker of the cluster at ``dask_address`` runs this ertchd, sees the store and
    reaches this run's Prefect API (:func:`flows._rundir.check_cluster`)."""
    import distributed

    from flows._dask import run_api_url

    api_url, temporary = run_api_url()
    with distributed.Client(dask_address, timeout="10s") as client:
        check_cluster(client, store_address(), api_url, temporary, log=log)


def _task_runner(dask_address: str | None, workers: int) -> Any:
    from prefect_dask import DaskTaskRunner

    from flows._dask import ClusterTaskRunner

    if dask_address:  # a scheduler that need not have ertchd installed
        return ClusterTaskRunner(address=dask_address)
    # Processes, one thread each: PyBullet clients are not safe to share across threads.
    # Scratch space below ERTCHD_HOME, one sub-folder per worker, not a temp folder shared by all.
    scratch = Path(os.environ.get("ERTCHD_HOME", ".ertchd")).resolve() / "dask-scratch"
    return DaskTaskRunner(cluster_kwargs={"n_workers": workers, "threads_per_worker": 1, "processes": True,
                                          "dashboard_address": ":0", "local_directory": str(scratch)})


# ----------------------------------------------------------------------------------- the flow
UNTIL = ("experiences", "report")
"""Where a run may stop: after the experience databases, or at the end (trials, report, plans)."""


@flow(name="ertchd-pipeline", log_prints=True)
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


def _human_stages(prof: Any, seed: int, code: str, channels: list[str], user: dict[str, Any] | None,
                  refs: dict[str, FileRef], states: dict[str, str],
                  scenes: dict[str, str]) -> tuple[dict[str, str], dict[str, str]]:
    """Demonstrations → feature → experiences per task and channel; database and model paths
    per ``task/channel``.  A user's demonstrations are one channel ("user") standing in for both."""
    human, gmr = {}, {}
    for t in prof.tasks:
        per_channel: dict[str, FileRef] = {}
        for ch in (["user"] if user else channels):
            if user:
                d = run_stage(states, f"demonstrations/{t}-user", user_demonstrations, t, user[t]["source"],
                              user[t]["tracker"], user[t]["fingerprint"], code)
            else:
                d = run_stage(states, f"demonstrations/{t}-{ch}", demonstrations, t, ch,
                              prof.trials_per_target, seed, code)
            f = run_stage(states, f"feature/{t}-{ch}", feature, t, ch, d, code, scenes.get(t))
            e = run_stage(states, f"experiences/{t}-{ch}", experiences, t, ch, f, prof.experiences, seed,
                          code, scenes.get(t))
            refs[f"demonstrations/{t}-{ch}"], refs[f"feature/{t}-{ch}"] = d, f
            refs[f"experiences/{t}-{ch}"] = e
            per_channel[ch] = e
        for ch in channels:
            e = per_channel["user" if user else ch]
            # Where the trials' workers find them (the object store's copy for one).
            human[f"{t}/{ch}"] = shared_location(Path(e.path) / "database.parquet")
            gmr[f"{t}/{ch}"] = shared_location(Path(e.path) / "gmr.npz")
    return human, gmr


def _pipeline_body(prof: Any, seed: int, run_dir: Path, dask_address: str | None,
                   workers: int, user: dict[str, Any] | None = None, until: str = "report",
                   scenes: dict[str, str] | None = None) -> dict[str, Any]:
    from ertchd.bench import CHANNEL_OF_CONDITION, TrialContext, problem_ids, trial_specs

    code = library_digest()
    channels = sorted({CHANNEL_OF_CONDITION[c] for c in prof.conditions})
    refs: dict[str, FileRef] = {}
    states: dict[str, str] = {}
    scenes = scenes or {}
    human, gmr = _human_stages(prof, seed, code, channels, user, refs, states, scenes)
    if until == "experiences":
        publish_run(run_dir, refs, states)
        print(f"stopped after the experiences (--until experiences); outputs in {run_dir}")
        return {"run_dir": str(run_dir), "report": None, "stages": states}
    rrtc = {}
    if "ERTC-RRTC" in prof.planners:
        for t in prof.tasks:
            r = run_stage(states, f"rrtc-experiences/{t}", rrtc_experiences, t, prof.rrtc_experiences,
                          seed, prof.rrtc_time_limit, prof.rrtc_budget, code, scenes.get(t))
            refs[f"rrtc-experiences/{t}"] = r
            if (Path(r.path) / "database.parquet").exists():  # none if the budget ran out first
                rrtc[t] = shared_location(Path(r.path) / "database.parquet")
    context = TrialContext(human_databases=human, rrtc_databases=rrtc, gmr_models=gmr, problem_seed=seed,
                           ertc_radius=prof.ertc_radius, ertc_min_frac=prof.ertc_min_frac,
                           ertc_max_frac=prof.ertc_max_frac, scenes=scenes)
    specs = trial_specs(prof, problem_ids(prof, seed, scenes), seed=seed)
    local = store_root() / "trials" / stage_key("trials", profile=prof.to_dict(),
                                                context=dataclasses.asdict(context), seed=seed)
    folder = shared_location(local)  # where the workers write: the folder, or an object store URL
    # One run at a time writes a trial folder; a second one waits and then finds the trials done.
    with EntryLock(local, log=get_run_logger().info), _workers_share_this_api(dask_address):
        ran = trials.with_options(task_runner=_task_runner(dask_address, workers))(
            specs, context, folder, prof.chunk_size)
        trials_ref = FileRef.of(read_trials(folder, local))
    meta = {"profile": prof.to_dict(), "seed": seed, "code": code, "trials": len(specs)}
    if user:
        meta["demonstrations"] = {t: u["fingerprint"] for t, u in user.items()}
    if scenes:
        meta["scenes"] = {t: hashlib.sha256(text.encode()).hexdigest() for t, text in scenes.items()}
    states["trials"] = f"{ran} run"
    rep = run_stage(states, "report", report, trials_ref, meta, code)
    plans = run_stage(states, "plans", plan_recordings, list(prof.tasks), context, seed, code)
    refs["trials"], refs["report"], refs["plans"] = trials_ref, rep, plans
    publish_run(run_dir, refs, states)
    _artifacts(run_dir)
    print(f"{len(specs)} trials ({ran} run now, {len(specs) - ran} from earlier runs); outputs in {run_dir}")
    return {"run_dir": str(run_dir), "report": str(run_dir / "report" / "report.md"), "stages": states}


def _artifacts(run_dir: Path) -> None:
    import polars as pl

    summ = run_dir / "report" / "summary.csv"
    if summ.exists():
        table = pl.read_csv(summ)
        cols = [c for c in ("task", "condition", "planner", "n", "success_rate", "mean_time_all",
                            "sd_time_all", "median_time") if c in table.columns]
        create_table_artifact(table.select(cols).to_dicts(), key="ertchd-summary",
                              description="success rate and time per task × condition × planner")
    md = run_dir / "report" / "report.md"
    if md.exists():
        create_markdown_artifact(md.read_text(), key="ertchd-report", description="benchmark report")
