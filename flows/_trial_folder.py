"""The trial folder and the trials' inputs where a Dask worker finds them.

On a store on a file system, a trial folder and the databases are paths every node sees.  For
an object store (:mod:`flows._object_store`), each finished chunk is uploaded as one Parquet
part, the run reads the parts back into its local cache, and a worker reads the databases
and models through a local cached download.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ertchd._paths import safe_child
from flows._address import is_object_store


def _url_fs(url: str) -> tuple[Any, str] | None:
    """(file system, path) of an object-store URL; None for a local path or file:// URL."""
    if "://" not in url or not is_object_store(url):
        return None
    import fsspec.core

    return fsspec.core.url_to_fs(url)


@contextmanager
def chunk_folder(folder: str) -> Iterator[str]:
    """The folder a trial chunk writes its Parquet part into: ``folder`` itself on a file
    system; for an object store URL, a local temporary folder whose parts are uploaded (one
    object each) when the block ends without an error."""
    where = _url_fs(folder)
    if where is None:
        yield folder
        return
    import tempfile

    fs, path = where
    with tempfile.TemporaryDirectory(prefix="ertchd-chunk-", dir=_scratch()) as tmp:
        yield tmp
        for part in sorted(Path(tmp).glob("part-*.parquet")):
            fs.put_file(str(part), f"{path}/{part.name}")


def read_trials(folder: str, local: str | os.PathLike) -> Path:
    """The trial folder as a local folder: ``folder`` itself on a file system; for an object
    store URL, ``local`` (its local cache) after downloading the parts it lacks (a part's name
    is the digest of its trial keys, so a part of the same name holds the same trials)."""
    where = _url_fs(folder)
    if where is None:
        return Path(folder)
    fs, path = where
    local = Path(local)
    local.mkdir(parents=True, exist_ok=True)
    for remote in sorted(fs.glob(f"{path}/part-*.parquet")):
        name = remote.rsplit("/", 1)[-1]
        dst = safe_child(local, name, what="trial part in the object store", nested=False)
        if not dst.exists():
            tmp = local / f".{name}.tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}"
            fs.get_file(remote, str(tmp))
            os.replace(tmp, dst)
    return local


def _scratch() -> str:
    """This process's scratch folder: the Dask worker's ``--local-directory`` on a worker."""
    try:
        from distributed import get_worker

        return get_worker().local_directory
    except (ImportError, ValueError):
        import tempfile

        return tempfile.gettempdir()


def local_copy(path: str) -> str:
    """A local file for ``path``: itself for a local path, a cached download (below the
    worker's scratch folder, once per process and file) for an object-store URL."""
    if _url_fs(path) is None:
        return path
    import fsspec

    return fsspec.open_local(f"simplecache::{path}",
                             simplecache={"cache_storage": str(Path(_scratch()) / "ertchd-store-cache")})


def localize_context(context: Any) -> Any:
    """A :class:`~ertchd.bench.TrialContext` whose databases and models are local files
    (:func:`local_copy` of each object-store URL in it)."""
    import dataclasses

    fields = ("human_databases", "rrtc_databases", "gmr_models", "gmr_demo_models")
    if not any(_url_fs(p) for f in fields for p in getattr(context, f).values()):
        return context
    return dataclasses.replace(context, **{f: {k: local_copy(p) for k, p in getattr(context, f).items()}
                                           for f in fields})


def done_trial_keys(folder: str) -> set[str]:
    """Keys of the trials stored in a trial folder (a path, or an object store URL whose
    parts are read in place, key column only)."""
    where = _url_fs(folder)
    if where is None:
        from ertchd.bench import ResultStore

        return ResultStore(folder).done_keys()
    import polars as pl

    fs, path = where
    keys: set[str] = set()
    for part in fs.glob(f"{path}/part-*.parquet"):
        try:
            with fs.open(part, "rb") as fh:
                keys.update(pl.read_parquet(fh, columns=["key"])["key"].to_list())
        except Exception as exc:  # noqa: BLE001 - a damaged part must not stop a resume (as ResultStore)
            import warnings

            warnings.warn(f"skipping unreadable result part {part}: {exc}", RuntimeWarning, stacklevel=2)
    return keys
