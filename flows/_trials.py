"""The planning trials: specs by reference, the chunk task on Dask, the resumable subflow.

The trials stage is a subflow (:func:`trials`) whose chunks (:func:`trial_chunk`) fan out on
Dask (prefect-dask): a temporary local cluster by default, or an existing one given its
address; it takes its specs by reference (a Parquet file in the store, :func:`write_specs`)
and hands each chunk its slice.  Trials are resumable: finished chunks are stored as Parquet
parts and skipped by the next run.  :func:`trials_stage` runs the subflow for a pipeline run,
one run at a time per trial folder.
"""

from __future__ import annotations

import dataclasses
import os
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from prefect import flow, get_run_logger, task, unmapped
from prefect.artifacts import create_progress_artifact, update_progress_artifact
from prefect.cache_policies import NO_CACHE
from prefect.futures import as_completed
from prefect.task_runners import ThreadPoolTaskRunner

import flows  # noqa: F401  (offline Prefect settings before prefect is imported)
from ertchd._io import file_digest
from ertchd._progress import report_progress
from flows._cache import portable
from flows._entry_lock import EntryLock
from flows._object_store import shared_location
from flows._refs import FileRef, stage_key
from flows._running import _task_runner, _workers_share_this_api
from flows._stage_tasks import register_code, stage_code, store_root
from flows._trial_folder import chunk_folder, done_trial_keys, localize_context, read_trials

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
    try:
        frame.write_parquet(tmp, statistics=False)
        digest = file_digest(tmp)
        final = root / f"{digest[:16]}.parquet"
        os.replace(tmp, final)
    except BaseException:  # a full disk, a kill: no temp file left in the store
        tmp.unlink(missing_ok=True)
        raise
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


class _TellEachTrial:
    """A chunk's trial executor that tells the trials flow of each trial it ends: a Dask event
    on ``topic`` (:meth:`distributed.Worker.log_event`), which the flow counts
    (:func:`_count_trial_events`), so the progress moves per trial, not per chunk.  Off a Dask
    worker (a thread pool: nothing left to run) it tells no one."""

    def __init__(self, execute: Any, topic: str | None) -> None:
        self.execute, self.topic = execute, topic

    def __call__(self, spec: Any) -> Any:
        try:
            return self.execute(spec)
        finally:
            if self.topic:
                try:
                    from distributed import get_worker

                    get_worker().log_event(self.topic, 1)
                except Exception:  # noqa: BLE001 - not on a Dask worker: the chunk's end counts
                    pass


@task(name="trial-chunk", retries=0, task_run_name=_chunk_run_name, cache_policy=NO_CACHE,
      persist_result=False)
def trial_chunk(chunk: list, context: Any, folder: str, topic: str | None = None) -> int:
    """Run one chunk of trials and store it as one Parquet part (no Prefect cache: the result
    store is the resume mechanism).  A task's parameters stay in the process that runs it
    (the API records only where they came from), so a chunk's ``chunk_size`` specs are passed
    as they are.  ``topic``: the Dask event topic each ended trial is told on
    (:class:`_TellEachTrial`)."""
    from ertchd.bench import ChunkJob, TrialExecutor

    with chunk_folder(folder) as where:  # an object store: written here, uploaded as one object
        execute = _TellEachTrial(TrialExecutor(localize_context(context)), topic)
        return ChunkJob(execute, where, on_error="record")(chunk)


@contextmanager
def _count_trial_events(on_trial: Any) -> Iterator[str | None]:
    """A Dask event topic of this trials run whose every event calls ``on_trial()`` (on the
    client's thread), while the block runs; None (nothing counted) without a Dask client."""
    import uuid

    from prefect.context import FlowRunContext

    ctx = FlowRunContext.get()
    try:
        client = ctx.task_runner.client if ctx is not None else None
    except Exception:  # noqa: BLE001 - not a Dask task runner (a thread pool)
        client = None
    if client is None or not hasattr(client, "subscribe_topic"):
        yield None
        return
    topic = f"ertchd-trial-done-{uuid.uuid4().hex}"
    client.subscribe_topic(topic, lambda event: on_trial())
    try:
        yield topic
    finally:
        try:
            client.unsubscribe_topic(topic)
        except Exception:  # noqa: BLE001 - the cluster is going away: nothing to unsubscribe
            pass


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
    stored = total - len(todo)
    counts = {"chunks": stored, "trials": stored}  # trials done by the chunks' ends, by the trials' events
    lock = threading.Lock()

    def shown() -> None:
        done = max(counts["chunks"], min(counts["trials"], total))
        report_progress("trials", done, total, "planning trials")

    def one_trial() -> None:
        with lock:
            counts["trials"] += 1
            shown()

    report_progress("trials", stored, total, "planning trials")
    with _count_trial_events(one_trial) as topic:
        futures = trial_chunk.map(parts, context=unmapped(context), folder=unmapped(folder),
                                  topic=unmapped(topic))
        for fut in as_completed(list(futures)):
            with lock:
                counts["chunks"] += fut.result()
                shown()
            update_progress_artifact(progress, 100.0 * counts["chunks"] / max(total, 1))
    return len(todo)


# The trial folder's key has the code the trials run: the chunks' executor and runner, the
# specs' reading and chunking (flows._closure), not the report's or the stages' code.
register_code("trials", trial_chunk.fn, trials.fn, read_specs)


def _trials_run_name() -> Any:
    """The trials subflow run's name: ``<the pipeline run's name>: trials`` (its run folder's
    name, :func:`flows.pipeline._flow_run_name`), fixed now (a callable: no template)."""
    from prefect.runtime import flow_run

    name = f"{flow_run.name or 'ertchd'}: trials"
    return lambda: name


def trials_stage(prof: Any, seed: int, context: Any, specs: list, dask_address: str | None,
                 workers: int) -> tuple[FileRef, int]:
    """Run the trials of ``specs`` that the run's trial folder lacks (the :func:`trials` subflow).

    The trial folder is keyed by the profile, the trial context, the seed and the code the
    trials use (:func:`~flows._stage_tasks.stage_code`).  One run at a
    time writes it (an :class:`~flows._entry_lock.EntryLock`): a second one waits and then
    finds the trials done.  With nothing left to run, no Dask cluster is started.

    Parameters
    ----------
    prof : ertchd.bench.Profile
        The run's profile (its ``chunk_size`` and its part of the folder's key).
    seed : int
        The run's seed.
    context : ertchd.bench.TrialContext
        Where the workers find the databases and models, and the planners' settings.
    specs : list of ertchd.bench.TrialSpec
        Every trial of the run.
    dask_address : str or None
        An existing Dask scheduler; None for a temporary local cluster of ``workers``.
    workers : int
        Processes of the temporary local cluster.

    Returns
    -------
    trials_ref : FileRef
        The trial folder, as a local folder (an object store's parts downloaded).
    ran : int
        Trials run now (the others were stored by earlier runs).
    """
    log = get_run_logger()
    specs_ref = write_specs(specs, store_root() / "trial-specs")
    # The context names the databases by path: relative to the store in the key (a moved
    # store keeps its trials).
    local = store_root() / "trials" / stage_key("trials", stage_code("trials"), profile=prof.to_dict(),
                                                context=portable(dataclasses.asdict(context), store_root()),
                                                seed=seed)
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
        ran = trials.with_options(task_runner=task_runner, flow_run_name=_trials_run_name())(
            specs_ref, context, folder, prof.chunk_size)
        trials_ref = FileRef.of(read_trials(folder, local))
    log.info("trials done in %.1f s", time.perf_counter() - t0)
    return trials_ref, ran
