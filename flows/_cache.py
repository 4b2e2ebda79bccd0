"""The stages' Prefect cache policy: the task's source and its inputs, stable under ``serve``.

Prefect's ``TASK_SOURCE`` reads a task's source with :func:`inspect.getsource`.  Under
``flow.serve`` the runner sends the flow to a subprocess with cloudpickle, which rebuilds the
task functions with the file name ``<dynamic-code>``: the tasks made at import keep the
source they captured then, but a copy made at run time (``task.with_options(refresh_cache=
True)``, the forced recompute of a damaged output) finds none and falls back to a hash of
the code object, so it stored its cache record under a key no run ever looks up, and every
later run recomputed the stage again.  :class:`StageCachePolicy` holds the digest of the
source, taken once when the task is defined, so every copy of a task computes the same key,
served or not.

It also keys a :class:`~flows._refs.FileRef` input on its ``data_sha256`` (Rerun recordings
left out), so a recomputed upstream stage whose data is unchanged keeps the stages after it
cached.
"""

from __future__ import annotations

import dataclasses
import hashlib
import inspect
import json
from collections.abc import Callable
from pathlib import PurePath
from typing import Any

from prefect.cache_policies import CachePolicy

from flows._refs import FileRef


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


@dataclasses.dataclass
class StageCachePolicy(CachePolicy):
    """Cache key = SHA-256 of the task's source digest (fixed at definition) and its inputs.

    Differences from ``INPUTS + TASK_SOURCE``: the source is not read again at run time (see
    the module docstring), and FileRef inputs count by ``data_sha256``, not by path and full
    hash.
    """

    source: str = ""

    def compute_key(self, task_ctx: Any, inputs: dict[str, Any], flow_parameters: dict[str, Any],
                    **kwargs: Any) -> str:
        blob = json.dumps({"source": self.source, "inputs": stable_inputs(inputs or {})}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()
