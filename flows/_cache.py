"""The stages' cache: a JSON index from a call's key to its store entry, never Prefect's records.

A stage call's key (:func:`call_key`) is the SHA-256 of its task's source digest, taken once
when the task is defined, and of its inputs, a :class:`~flows._refs.FileRef` counted by its
``data_sha256`` (Rerun recordings left out), so a recomputed upstream stage whose data is
unchanged keeps the stages after it cached, served or not.  (Under ``flow.serve`` the runner
rebuilds task functions with cloudpickle under the file name ``<dynamic-code>``, where
:func:`inspect.getsource` finds nothing: the digest is fixed at definition for that reason.)

Why not Prefect's cache: Prefect persists a cached result as a record whose own metadata names
the serializer to read it with, and honours it, so a record in the shared store set to
``"serializer": {"type": "pickle"}`` ran the code of its payload on the next run.  The store is
shared between runs, machines and object stores: nothing ertchd reads from it is unpickled.
The stages therefore run with Prefect's caching and result persistence off, and the cache is
the content-addressed store itself (:mod:`flows._store`): :func:`record_entry` writes
``<store>/index/<stage>/<call key>.json`` = ``{"entry": "<stage>/<entry key>"}`` after a stage,
and :func:`lookup_entry` reads it back with :func:`json.loads` only, accepting nothing but that
exact shape (an entry of the same stage, a 16-hex-digit key, no symlink on the way), so the
worst a forged index can do is name another genuine entry of the same stage, whose files are
still checked against its manifest before they are used.
"""

from __future__ import annotations

import dataclasses
import hashlib
import inspect
import json
import re
from collections.abc import Callable
from pathlib import Path, PurePath
from typing import Any

from ertchd._io import atomic_write_json
from ertchd._paths import UnsafePathError, safe_child
from flows._refs import FileRef

INDEX = "index"
"""The index's folder below the store root."""

_ENTRY_KEY = re.compile(r"[0-9a-f]{16}")
_CALL_KEY = re.compile(r"[0-9a-f]{64}")
_MAX_RECORD = 4096  # an index record is one short line; anything longer is not ours


def source_digest(fn: Callable[..., Any]) -> str:
    """SHA-256 (16 hex digits) of a function's source text."""
    return hashlib.sha256(inspect.getsource(fn).encode()).hexdigest()[:16]


def stable_inputs(value: Any) -> Any:
    """JSON-ready form of a stage input: FileRefs by their data digest, dataclasses by field.

    Raises
    ------
    TypeError
        For a value without a stable form (an object whose ``str`` would carry its address).
    """
    if isinstance(value, FileRef):
        return {"FileRef": value.key}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {type(value).__name__: {f.name: stable_inputs(getattr(value, f.name))
                                       for f in dataclasses.fields(value)}}
    if isinstance(value, dict):
        return {str(k): stable_inputs(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [stable_inputs(v) for v in value]
    if isinstance(value, PurePath):
        return str(value)
    if value is None or isinstance(value, (str, int, float, bool)):
        return value
    raise TypeError(f"stage input of type {type(value).__name__} has no stable cache key; "
                    "pass plain data, a dataclass or a FileRef")


STORE_MARK = "<store>"
"""How :func:`portable` writes the store's root in a key."""


def portable(value: Any, root: str | Path) -> Any:
    """``value`` with every path below the store ``root`` (a string or a path, at any depth of
    dicts, lists and tuples) written relative to it as ``<store>/<stage>/<key>/...``.

    Keys are computed from this form, so the keys of stages that take paths in the store (the
    trial context of the trials and plans stages names the databases by path) do not depend on
    where the store is: a copied or moved store is served from its new place.
    """
    prefixes = {str(Path(root)), str(Path(root).resolve())}

    def walk(v: Any) -> Any:
        if isinstance(v, dict):
            return {k: walk(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return type(v)(walk(x) for x in v)
        if isinstance(v, (str, PurePath)):
            text = str(v)
            for prefix in prefixes:
                if text == prefix or text.startswith(prefix + "/"):
                    return STORE_MARK + text[len(prefix):]
        return v

    return walk(value)


def call_key(source: str, inputs: dict[str, Any], root: str | Path | None = None) -> str:
    """The cache key of a stage call: SHA-256 of its task's source digest and its inputs
    (paths below the store ``root``, if given, relative to it: :func:`portable`)."""
    stable = stable_inputs(inputs or {})
    if root is not None:
        stable = portable(stable, root)
    blob = json.dumps({"source": source, "inputs": stable}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()


def _index_file(root: Path, stage: str, key: str) -> Path:
    if not _CALL_KEY.fullmatch(key):
        raise ValueError(f"call key {key!r} is not a SHA-256 hex digest")
    return safe_child(root, f"{INDEX}/{stage}/{key}.json", what=f"cache index of stage {stage!r}")


def lookup_entry(root: str | Path, stage: str, key: str) -> Path | None:
    """The store entry recorded for call ``key`` of ``stage``, or None.

    None also for a record that is not exactly ``{"entry": "<stage>/<16 hex digits>"}`` (read
    as JSON text, nothing else), or whose entry is reached through a symlink: such
    a record is ignored and the stage runs (and then overwrites it).  The entry need not
    exist (a deleted entry is recomputed and counted so).
    """
    root = Path(root)
    try:
        f = _index_file(root, stage, key)
        with open(f, "rb") as fh:
            raw = fh.read(_MAX_RECORD + 1)
        record = json.loads(raw) if len(raw) <= _MAX_RECORD else None
    except (OSError, ValueError, RecursionError):
        return None
    if not isinstance(record, dict) or set(record) != {"entry"} or not isinstance(record["entry"], str):
        return None
    stage_part, _, entry_key = record["entry"].partition("/")
    if stage_part != stage or not _ENTRY_KEY.fullmatch(entry_key):
        return None
    try:
        return safe_child(root, record["entry"], what=f"store entry of stage {stage!r}")
    except UnsafePathError:
        return None


def record_entry(root: str | Path, stage: str, key: str, entry: str | Path) -> bool:
    """Record that call ``key`` of ``stage`` produced store entry ``entry`` (atomically).

    Only an entry ``<root>/<stage>/<16 hex digits>`` is recorded (True); anything else, e.g.
    a trial folder or a test's output elsewhere, is not (False): it is not served by key.
    """
    root, entry = Path(root).resolve(), Path(entry).resolve()
    if entry.parent != root / stage or not _ENTRY_KEY.fullmatch(entry.name):
        return False
    atomic_write_json(_index_file(root, stage, key), {"entry": f"{stage}/{entry.name}"})
    return True
