"""Stage outputs by reference, content digests, and the keys of store entries.

Large data never goes through Prefect: a task writes its outputs below
``<store>/<stage>/<key>/`` and returns a :class:`FileRef` (path + SHA-256), which is what
Prefect persists.  ``key`` (:func:`stage_key`) is a hash of the stage's inputs, the source of
the stage's task and the digest of the ``ertchd`` code the stage uses (its import closure,
:mod:`flows._closure`), so the same inputs and code always land in the same folder, and an
edit in ``ertchd/`` moves the stages that use the edited code (and those after them) to new
ones.  :func:`library_digest`, of the whole library, answers "the same ertchd?" (the Dask
workers' check, the report's "code" line).
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from ertchd._io import files_digest, is_temp_name, path_digest

NOT_REPRODUCIBLE_SUFFIXES = frozenset({".rrd"})
"""Outputs whose bytes differ between two runs on the same inputs: Rerun recordings (their
chunk and row ids are time-based).  Nothing downstream reads them, so they are left out of
:attr:`FileRef.data_sha256`, the digest downstream cache keys use."""


@dataclass(frozen=True)
class FileRef:
    """A stage output by reference: its path and the SHA-256 of its content.

    ``sha256`` covers every file (what :meth:`ok` and ``ertchd verify`` check);
    ``data_sha256`` leaves out the files that are not byte-reproducible
    (:data:`NOT_REPRODUCIBLE_SUFFIXES`) and is what downstream stages' cache keys and store
    keys use, so recomputing a stage with the same data keeps everything after it cached.
    """

    path: str
    sha256: str
    data_sha256: str = ""

    @staticmethod
    def of(path: str | os.PathLike) -> FileRef:
        p = Path(path).resolve()
        if not p.exists():
            raise FileNotFoundError(f"stage output {p} was not written")
        return FileRef(str(p), path_digest(p), path_digest(p, skip=NOT_REPRODUCIBLE_SUFFIXES))

    @property
    def key(self) -> str:
        """The digest a downstream stage keys on (``data_sha256``; ``sha256`` for a reference
        made before that field existed)."""
        return self.data_sha256 or self.sha256

    def ok(self) -> bool:
        """True when the file still exists with the recorded content (a cached result whose
        file was deleted or corrupted is recomputed)."""
        p = Path(self.path)
        return p.exists() and path_digest(p) == self.sha256


def output_files(ref: FileRef) -> list[str]:
    """Relative paths of the files of a stage output (``""`` for a single file).

    A writer's temporary file or folder (:func:`ertchd._io.is_temp_name`), which an entry
    published by an older version may hold, is never an output: it is left out.
    """
    src = Path(ref.path)
    if src.is_file():
        return [""]
    rels = (f.relative_to(src) for f in src.rglob("*") if f.is_file())
    return sorted(str(r) for r in rels if not any(is_temp_name(part) for part in r.parts))


@lru_cache(maxsize=1)
def library_digest() -> str:
    """SHA-256 over the source and data files of the installed ``ertchd`` package."""
    import ertchd

    root = Path(ertchd.__file__).parent
    return files_digest(root, (f for f in sorted(root.rglob("*")) if f.is_file() and f.suffix in
                               {".py", ".urdf", ".json"} and "__pycache__" not in f.parts))[:16]


def stage_key(stage: str, code: str, **inputs: Any) -> str:
    """A short, stable key of a stage's inputs: JSON of the inputs and ``code``, the digest of
    the code the stage uses (:func:`flows._stage_tasks.stage_code`)."""
    blob = json.dumps({"stage": stage, "code": code, **inputs}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]
