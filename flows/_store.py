"""One writer per store entry: claim, publish and reuse the content-addressed stage outputs.

A stage writes its outputs below ``<store>/<stage>/<key>/`` (:func:`flows._refs.stage_key`)
and returns a :class:`~flows._refs.FileRef`.  Several runs may share one store (a scheduled
run and one started by hand, two served processes).  Each entry has one writer at a time: a
stage first claims its entry (:func:`claim_dir`), which takes an ``flock`` on
``<store>/<stage>/.<key>.lock`` (:class:`~flows._entry_lock.EntryLock`, waiting while another
run holds it) and gives the run a work folder of its own, ``.<key>.<run>.partial``; the run
publishes it with :func:`publish_dir` (a rename) and a manifest ``.<key>.json`` with the
entry's SHA-256.  A run that finds the entry complete and intact once it holds the lock
reuses it instead (:class:`EntryComplete`), so the second of two overlapping runs waits for
the first and takes its result.  The kernel drops a lock when its process dies (even by
``kill -9``); the partial folder a killed run left behind is adopted by the next writer of
that entry (``resume=True``) or removed.

For an object store (``ERTCHD_STORE=s3://bucket/ertchd``, :mod:`flows._address`) the folder
above is this machine's cache of it: finished entries are uploaded once and fetched by other
machines (:mod:`flows._object_store`).
"""

from __future__ import annotations

import contextvars
import functools
import json
import os
import re
import shutil
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ertchd._io import path_digest, remove_leftovers
from ertchd._watchdog import DriverGone, check_driver_alive
from flows._entry_lock import EntryLock
from flows._object_store import fetch_entry, object_location, upload_entry
from flows._refs import FileRef


class EntryComplete(Exception):  # noqa: N818  (a signal, not an error)
    """Raised by :func:`claim_dir` when the entry is already complete and intact; the stage
    wrapper :func:`locked_stage` returns :attr:`ref` as the stage's result."""

    def __init__(self, ref: FileRef) -> None:
        super().__init__(ref.path)
        self.ref = ref



@dataclass
class _Scope:
    locks: list[EntryLock]
    log: Callable[[str], None] | None
    work: list[Path]


_scope: contextvars.ContextVar[_Scope | None] = contextvars.ContextVar("ertchd_entry_scope", default=None)


@contextmanager
def entry_scope(log: Callable[[str], None] | None = None) -> Iterator[list[EntryLock]]:
    """The span of one stage: entry locks :func:`claim_dir` takes inside it are released when it
    ends, whether the stage returned or failed, and a work folder it left empty is removed (one
    with finished parts stays for the next writer to adopt).  ``log`` gets the lines about
    waiting and reuse."""
    scope = _Scope([], log, [])
    token = _scope.set(scope)
    try:
        yield scope.locks
    finally:
        _scope.reset(token)
        for work in scope.work:
            try:
                work.rmdir()  # only if empty
            except OSError:
                pass
        for lock in reversed(scope.locks):
            lock.release()


def locked_stage(fn: Callable[..., FileRef], log: Callable[[], Callable[[str], None]] | None = None,
                 ) -> Callable[..., FileRef]:
    """Wrap a stage function: run it in an :func:`entry_scope`, and return the reused entry
    when its :func:`claim_dir` finds the entry complete (:class:`EntryComplete`).

    ``log`` (optional) returns the function for lines about waiting and reuse; it is called
    when the stage starts, so it can return the run's logger.
    """

    @functools.wraps(fn)
    def stage(*args: Any, **kwargs: Any) -> FileRef:
        with entry_scope(log() if log is not None else None):
            try:
                return fn(*args, **kwargs)
            except EntryComplete as done:
                return done.ref

    return stage


def _manifest(final: Path) -> Path:
    return final.with_name(f".{final.name}.json")


_MAX_MANIFEST = 4096  # an entry's manifest is one short line; anything longer is not ours
_SHA256 = re.compile(r"[0-9a-f]{64}")


def _recorded_digest(final: Path) -> str | None:
    """The SHA-256 the entry's manifest records, or None for a manifest that is missing, not a
    regular file, too long, not JSON (truncated, empty, garbled, nested too deeply) or not
    exactly ``{"sha256": "<64 hex digits>"}``."""
    try:
        with open(_manifest(final), "rb") as fh:
            raw = fh.read(_MAX_MANIFEST + 1)
        doc = json.loads(raw) if len(raw) <= _MAX_MANIFEST else None
    except (OSError, ValueError, RecursionError):
        return None
    digest = doc.get("sha256") if isinstance(doc, dict) else None
    return digest if isinstance(digest, str) and _SHA256.fullmatch(digest) else None


def complete_entry(final: str | os.PathLike) -> FileRef | None:
    """The entry's reference if it was published (:func:`publish_dir`) and is unchanged since;
    None if it is missing, unfinished, from before manifests, or damaged: a manifest that is
    not exactly what :func:`publish_dir` writes, an entry that is not a folder, or files whose
    SHA-256 differs (a truncated Parquet or npz file, a deleted or added file).  The stage is
    then recomputed and republished over it."""
    final = Path(final)
    recorded = _recorded_digest(final)
    if recorded is None or final.is_symlink() or not final.is_dir():
        return None
    try:
        ref = FileRef.of(final)
    except OSError:  # a file vanished or cannot be read while hashed: damaged
        return None
    return ref if ref.sha256 == recorded else None


def claim_dir(final: str | os.PathLike, resume: bool = False) -> Path:
    """Become the one writer of store entry ``final`` and get this run's own work folder.

    1. Take the entry's :class:`EntryLock` (waiting while another run writes the entry); it
       is held until the enclosing :func:`entry_scope` (the stage) ends.
    2. If the entry is complete and intact (:func:`complete_entry`), raise
       :class:`EntryComplete`: the stage returns that entry (another run made it meanwhile).
    3. For an object store, if it holds the entry (made on another machine), download it
       (:func:`fetch_entry`), publish it here and raise :class:`EntryComplete`.
    4. Otherwise return an empty folder ``.<key>.<run>.partial`` beside ``final``, unique to
       this call.  With ``resume``, the partial folder a killed run left (the newest, if
       several) becomes this folder, so finished parts are kept, without the temporary files
       and folders its writers were killed in (:func:`~ertchd._io.remove_leftovers`); other
       leftovers are removed (no live run can be writing them: it would hold the lock).

    Raises
    ------
    RuntimeError
        Outside an :func:`entry_scope` (stage tasks get one from :func:`locked_stage`).
    """
    final = Path(final)
    scope = _scope.get()
    if scope is None:
        raise RuntimeError(f"claim_dir({final}) outside a stage: wrap the stage with locked_stage")
    scope.locks.append(EntryLock(final, log=scope.log).acquire())
    done = complete_entry(final)
    if done is not None:
        if (log := scope.log) is not None:
            log(f"store entry {final.parent.name}/{final.name} was completed by another run; reusing it")
        raise EntryComplete(done)
    mine = final.with_name(f".{final.name}.{os.getpid()}-{uuid.uuid4().hex[:8]}.partial")
    # ".<key>.partial" and ".<key>.<pid>.tmp" are the work folders of earlier versions; ".old"
    # is an entry a killed publish_dir had moved aside, ".<key>.json.<run>.tmp" its manifest
    # cut off by a kill or a full disk.
    leftovers = sorted((p for p in final.parent.glob(f".{final.name}.*")
                        if p.name.endswith((".partial", ".tmp", ".old"))),
                       key=lambda p: p.lstat().st_mtime)
    if resume:
        partials = [p for p in leftovers if p.name.endswith(".partial") and p.is_dir()
                    and not p.is_symlink()]
        if partials:
            partials[-1].rename(mine)
            leftovers.remove(partials[-1])
            remove_leftovers(mine)  # a demo cut off mid-video, an atomic writer's temp file
    for p in leftovers:
        _remove(p)
    mine.mkdir(parents=True, exist_ok=True)
    scope.work.append(mine)
    fetched = _fetch_for_claim(final, mine)  # an object store's copy, made by another machine's run
    if fetched is not None:
        if (log := scope.log) is not None:
            log(f"store entry {final.parent.name}/{final.name} was fetched from the object store")
        raise EntryComplete(FileRef.of(publish_dir(fetched, final)))
    return mine


def _fetch_for_claim(final: Path, mine: Path) -> Path | None:
    """The object store's copy of ``final`` downloaded into a work folder (``mine`` if it is
    empty, else a new one, and ``mine``'s adopted parts are dropped); None if there is none."""
    if object_location(final) is None:
        return None
    target = mine if not any(mine.iterdir()) else final.with_name(
        f".{final.name}.{os.getpid()}-{uuid.uuid4().hex[:8]}.partial")
    target.mkdir(parents=True, exist_ok=True)
    if fetch_entry(final, target):
        if target != mine:
            shutil.rmtree(mine, ignore_errors=True)
        return target
    if target != mine:
        shutil.rmtree(target, ignore_errors=True)
    return None




def _remove(path: Path) -> None:
    """Remove a file, a link or a folder, whichever ``path`` is (errors ignored)."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


def publish_dir(tmp: Path, final: Path) -> Path:
    """Move a completed work folder onto ``final`` and record its digest in the manifest.

    Call while holding the entry (:func:`claim_dir`).  Temporary files and folders left in
    ``tmp`` (:func:`~ertchd._io.is_temp_name`: a writer killed or failed mid-file) are removed
    first: an entry holds only finished files.  For an object store, the entry is then
    uploaded (:func:`upload_entry`).  An older ``final`` (a damaged entry
    being recomputed) is renamed aside and removed after the new one is in place: readers
    that opened its files keep reading them, and the entry is missing only between two
    renames rather than for a whole ``rmtree``.
    """
    tmp, final = Path(tmp), Path(final)
    try:
        check_driver_alive(f"store entry {final.parent.name}/{final.name}")
    except DriverGone:
        _remove(tmp)  # a dead run's work: gone, and the entry stays as it was
        raise
    if tmp.is_dir():
        remove_leftovers(tmp)
    final.parent.mkdir(parents=True, exist_ok=True)
    old = None
    if final.exists() or final.is_symlink():
        old = final.with_name(f".{final.name}.{os.getpid()}-{uuid.uuid4().hex[:8]}.old")
        final.rename(old)
    tmp.rename(final)
    if old is not None:
        _remove(old)
    manifest = _manifest(final)
    if manifest.is_dir() and not manifest.is_symlink():  # a damaged store: a folder in its way
        shutil.rmtree(manifest, ignore_errors=True)
    part = manifest.with_name(f"{manifest.name}.{os.getpid()}-{uuid.uuid4().hex[:8]}.tmp")
    try:
        part.write_text(json.dumps({"sha256": path_digest(final)}))
        os.replace(part, manifest)
    except BaseException:  # a full disk, a kill: no half-written manifest stays behind
        part.unlink(missing_ok=True)
        raise
    upload_entry(final)  # the shared copy, for an object store (nothing otherwise)
    return final
