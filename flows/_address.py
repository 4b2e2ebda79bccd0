"""The store's address: a folder (a path or ``file://`` URL) or an object store (fsspec URL).

The store's address (``ERTCHD_STORE``, ``ertchd run --store``) is a path or a ``file://`` URL
(a folder, also on a shared file system for a Dask cluster) or another fsspec URL, an object
store (``s3://bucket/ertchd``): then :func:`local_root` is this machine's cache of it
(:mod:`flows._object_store`).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

from ertchd._home import ertchd_home


class StoreAddressError(ValueError):
    """An ``ERTCHD_STORE`` / ``--store`` value that names no usable store."""


def store_address() -> str:
    """The store as configured: ``ERTCHD_STORE`` (a path or a URL; see :func:`local_store_path`)."""
    return os.environ["ERTCHD_STORE"]


def local_store_path(address: str) -> Path | None:
    """The folder of a store on a POSIX file system, None for an object store.

    A plain path and a ``file://`` URL (``file:///mnt/shared/ertchd``: a shared file system
    mounted at the same path on every node) are folders: everything works as on one machine
    (``flock`` per entry, renames).  Any other fsspec URL (``s3://bucket/prefix``,
    ``gs://...``, ``memory://`` in tests) is an object store (:func:`store_fs`).

    Raises
    ------
    StoreAddressError
        A ``file://`` URL with a host part (``file://host/path``), which names no local path.
    """
    if "://" not in address:
        return Path(address).absolute()
    from urllib.parse import unquote, urlsplit

    url = urlsplit(address)
    if url.scheme != "file":
        return None
    if url.netloc not in ("", "localhost"):
        raise StoreAddressError(f"--store {address!r}: a file:// URL names a path on every node "
                                f"(file:///mnt/shared/ertchd), not a host ({url.netloc!r})")
    return Path(unquote(url.path)).absolute()


def store_fs(address: str) -> tuple[Any, str]:
    """The fsspec file system and root path of a store address (a path or any fsspec URL)."""
    import fsspec
    import fsspec.core

    local = local_store_path(address)
    if local is not None:
        return fsspec.filesystem("file"), str(local)
    try:
        fs, root = fsspec.core.url_to_fs(address)
    except (ImportError, ValueError) as exc:
        raise StoreAddressError(f"--store {address!r}: {exc}") from None
    return fs, root.rstrip("/")

STORE_CACHE = "store-cache"
"""Folder below ``ERTCHD_HOME`` holding each machine's cache of an object store."""


def is_object_store(address: str) -> bool:
    """True for an fsspec URL that is not a ``file://`` URL (:func:`local_store_path`)."""
    return local_store_path(address) is None


def local_root(address: str) -> Path:
    """The folder the stages write into: the store itself for a path or ``file://`` URL,
    ``ERTCHD_HOME/store-cache/<sha256 of the URL>`` (this machine's cache) for an object store."""
    local = local_store_path(address)
    if local is not None:
        return local
    home = ertchd_home().absolute()
    return home / STORE_CACHE / hashlib.sha256(address.encode()).hexdigest()[:16]

