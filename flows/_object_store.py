"""Store entries in an object store: publish once (manifest last), fetch, shared locations.

A store given by an fsspec URL other than file:// (s3://bucket/ertchd, gs://..., memory://
in tests) has no flock and no rename.  The stages still write with local tools (PyBullet,
Parquet, Rerun, MCAP), so each machine keeps a local cache of the store
(:func:`flows._address.local_root`) in which everything of :mod:`flows._store` works as on
one machine, and the object store is the shared copy:

* publish: a finished entry is uploaded below a prefix unique to this writer,
  ``<stage>/<key>/<token>/``, and then the manifest ``<stage>/<key>.json`` naming that prefix
  and every file's SHA-256 is written, last: the manifest is the completion marker, and an
  object PUT is all or nothing, so a reader sees a complete entry or none.
* first writer wins: a writer that finds a manifest already there (before uploading, or
  after, when another run finished first) keeps that entry and deletes its own upload.  Two
  writers that both find none and both finish write their manifests one after the other;
  each names a complete prefix, and entries are content-addressed by their inputs, so
  either one is right (only the Rerun recordings' bytes differ); the other prefix is left
  behind, unreferenced.
* fetch: a stage whose entry is missing from the local cache downloads the object store's
  copy (every file checked against the manifest) instead of computing it.
* trials: each finished chunk is one Parquet part, uploaded as one object
  (``<stage>/<key>/part-<digest>.parquet``, named by its trial keys); the run reads them back
  into its local cache for the report (:mod:`flows._trial_folder`).
"""

from __future__ import annotations

import json
import os
import shutil
import uuid
from pathlib import Path
from typing import Any

from ertchd._io import path_digest
from ertchd._paths import safe_child
from flows._address import is_object_store, local_root, store_fs
from flows._refs import FileRef, output_files


def object_location(local: Path, address: str | None = None) -> tuple[Any, str, str] | None:
    """(file system, root, relative path) of a local-cache path of the configured object
    store; None for a store on a file system or a path outside the cache."""
    address = address or os.environ.get("ERTCHD_STORE", "")
    if not address or not is_object_store(address):
        return None
    try:
        rel = Path(local).absolute().relative_to(local_root(address))
    except ValueError:
        return None
    fs, root = store_fs(address)
    return fs, root, rel.as_posix()


def _remote_manifest(fs: Any, root: str, rel: str) -> dict[str, Any] | None:
    try:
        doc = json.loads(fs.cat_file(f"{root}/{rel}.json"))
        if isinstance(doc.get("prefix"), str) and isinstance(doc.get("files"), dict):
            return doc
    except (FileNotFoundError, ValueError, KeyError, AttributeError):
        pass
    return None


def upload_entry(final: str | os.PathLike, address: str | None = None) -> str | None:
    """Publish a finished local-cache entry to the object store (see the module docstring).

    Returns
    -------
    str or None
        The URL path of the entry's files in the object store (the prefix the manifest
        names, possibly another writer's), None when the store is not an object store.
    """
    final = Path(final)
    where = object_location(final, address)
    if where is None:
        return None
    fs, root, rel = where
    existing = _remote_manifest(fs, root, rel)
    if existing is not None:
        return f"{root}/{rel}/{existing['prefix']}"
    token = uuid.uuid4().hex[:16]
    prefix = f"{root}/{rel}/{token}"
    if not final.is_dir():
        raise ValueError(f"{final}: store entries are folders")
    files = {}
    for name in output_files(FileRef.of(final)):
        files[name] = path_digest(final / name)
        fs.put_file(str(final / name), f"{prefix}/{name}")
    existing = _remote_manifest(fs, root, rel)
    if existing is not None:  # another writer finished first: its entry stands
        fs.rm(prefix, recursive=True)
        return f"{root}/{rel}/{existing['prefix']}"
    fs.pipe_file(f"{root}/{rel}.json", json.dumps({"prefix": token, "sha256": path_digest(final),
                                                   "files": files}).encode())
    return prefix


def fetch_entry(final: str | os.PathLike, work: str | os.PathLike, address: str | None = None) -> bool:
    """Download the object store's copy of entry ``final`` into the empty folder ``work``.

    Returns
    -------
    bool
        True when the object store has the entry complete and every file matched its
        manifest; False (``work`` emptied again) otherwise.
    """
    final, work = Path(final), Path(work)
    where = object_location(final, address)
    if where is None:
        return False
    fs, root, rel = where
    doc = _remote_manifest(fs, root, rel)
    if doc is None:
        return False
    prefix = f"{root}/{rel}/{doc['prefix']}"
    try:
        for name, digest in doc["files"].items():
            # the manifest is the object store's: a name leaving ``work`` is refused (ValueError)
            dst = safe_child(work, name, what="file name in the object store's manifest")
            dst.parent.mkdir(parents=True, exist_ok=True)
            fs.get_file(f"{prefix}/{name}", str(dst))
            if path_digest(dst) != digest:
                raise ValueError(name)
    except (OSError, ValueError):
        shutil.rmtree(work, ignore_errors=True)
        work.mkdir(parents=True, exist_ok=True)
        return False
    return True


def shared_location(local: str | os.PathLike, address: str | None = None) -> str:
    """Where a Dask worker on another machine finds a file or folder of the local cache.

    A path below a store on a file system is itself (every node mounts the store at the
    same path).  For an object store: the URL of the published copy of a file of an entry
    (``<stage>/<key>/<token>/<file>``), or of a trial folder (``<stage>/<key>``).
    """
    local = Path(local)
    where = object_location(local, address)
    if where is None:
        return str(local)
    fs, root, rel = where
    parts = rel.split("/")
    if len(parts) > 2:  # a file of a published entry
        doc = _remote_manifest(fs, root, "/".join(parts[:2]))
        if doc is None:
            raise FileNotFoundError(f"{local} is not published in the object store")
        rel = "/".join([*parts[:2], doc["prefix"], *parts[2:]])
    return fs.unstrip_protocol(f"{root}/{rel}")

