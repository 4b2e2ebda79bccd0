"""How a pipeline stage becomes a Prefect task: cached, one writer per store entry, logged.

A stage task (:func:`_stage_task`) is cached across runs by its store entry, looked up by the
key of its inputs and source (:func:`flows._cache.call_key`, :func:`flows._running.run_stage`),
never by Prefect's result records (Prefect's caching and result persistence are off: see
:mod:`flows._cache`); it runs as :func:`~flows._store.locked_stage` (one writer per store
entry) and logs a "started" and a "done in" line. Its outputs go below :func:`_stage_dir`, the
store entry keyed by its inputs, its source and the digest of the code it uses
(:func:`stage_code`, its ``ertchd`` import closure: :mod:`flows._closure`;
:func:`~flows._refs.stage_key`). Long stages show their progress as a Prefect progress
artifact (:func:`_progress_artifact`).
"""

from __future__ import annotations

import functools
import re
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from prefect import get_run_logger, task
from prefect.artifacts import create_progress_artifact, update_progress_artifact
from prefect.cache_policies import NO_CACHE

import flows  # noqa: F401  (offline Prefect settings before prefect is imported)
from ertchd._paths import safe_child
from ertchd._progress import progress_listener
from flows._address import local_root, store_address
from flows._cache import portable, source_digest
from flows._closure import Request, closure_digest, function_imports, import_closure
from flows._refs import FileRef, stage_key
from flows._store import locked_stage


def store_root() -> Path:
    """The folder the stages write into (:func:`~flows._address.local_root`): the store itself for
    a path or ``file://`` URL in ``ERTCHD_STORE``, this machine's cache of an object store."""
    return local_root(store_address()).resolve()


_SOURCES: dict[str, str] = {}
"""Stage -> digest of its task's source, taken when the task is defined (cache and store key)."""

_IMPORTS: dict[str, tuple[Request, ...]] = {}
"""Stage -> the ``ertchd`` imports its task starts from (:func:`flows._closure.function_imports`),
taken when the task is defined, as its source is (a served run's rebuilt function has none)."""


def register_code(stage: str, *fns: Callable[..., Any]) -> None:
    """Record that ``stage`` runs the library code ``fns`` import (:func:`stage_code`)."""
    _IMPORTS[stage] = function_imports(*fns)


def stage_code(stage: str) -> str:
    """The digest of the code ``stage`` uses: the files of its task's ``ertchd`` import closure
    (:func:`flows._closure.closure_digest`, once per process).  It goes into the stage's store
    key (:func:`_stage_dir`) and, as the task's ``code`` argument, into its cache key."""
    return closure_digest(_IMPORTS[stage])


def stage_modules(stage: str) -> tuple[str, ...]:
    """The ``ertchd`` modules of ``stage``'s import closure (what :func:`stage_code` digests)."""
    return import_closure(_IMPORTS[stage])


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
    """A stage task: it runs as :func:`~flows._store.locked_stage` (one writer per store entry),
    logging its start and end; its source digest is recorded for the cache key
    (:func:`flows._cache.call_key`), and its ``ertchd`` imports for the digest of the code it
    uses (:func:`stage_code`).

    Prefect's cache and result persistence are off (``NO_CACHE``, ``persist_result=False``):
    Prefect would read a cached result back with whatever serializer the stored record names,
    pickle included, and the store is shared (:mod:`flows._cache`).  The result, a
    :class:`~flows._refs.FileRef`, comes back in memory; the store entry is the cache.
    """

    def decorate(fn: Callable[..., FileRef]) -> Any:
        _SOURCES[name] = source_digest(fn)
        register_code(name, fn)
        return task(_logged(locked_stage(fn, log=lambda: get_run_logger().info)), name=name,
                    cache_policy=NO_CACHE, persist_result=False, **kwargs)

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
    """The store entry of a call of ``stage`` (its inputs, its task's source, the digest of the
    code it uses, :func:`stage_code`); refused if a symlink in the store leads elsewhere
    (:func:`ertchd._paths.safe_child`).  Paths in the store among the inputs count relative to
    it (:func:`flows._cache.portable`): a moved store keeps its entries."""
    root = store_root()
    key = stage_key(stage, stage_code(stage), source=_SOURCES[stage], **portable(inputs, root))
    return safe_child(root, f"{stage}/{key}", what="store entry")
