"""Dask clusters beyond one machine: a scheduler without ertchd, workers without a Prefect
server of their own, and a check of every worker before the first trial.

Three things a hand-started cluster (``dask scheduler``, ``dask worker``) needs that a
temporary local one gets for free:

* **The scheduler unpickles every task graph** (distributed >= 2023.4), and a Prefect task
  submitted by prefect-dask carries the task, its parameters and the parent flow by
  reference to ``flows.pipeline`` and ``ertchd``: a scheduler without ertchd fails with
  "Error during deserialization of the task graph".  :class:`ClusterTaskRunner` submits each
  task as ``pickle.loads(payload)``, where unpickling ``payload`` *runs* the task
  (:class:`_Call`'s ``__reduce__``): the scheduler sees a standard-library function and a
  byte string, and the worker calls that function like any task, in its thread pool.  Only
  tasks without Dask futures in their arguments are wrapped (the trial chunks have none);
  others go as prefect-dask sends them.
* **Task runs report to the run's Prefect API.**  prefect-dask ships the driver's Prefect
  settings with each task, and the worker enters them before it makes a client
  (``prefect.context.hydrated_context``); with no API URL in them and none in its own
  environment (a hand-started worker has none), every worker process starts a temporary
  API server of its own (uvicorn on 127.0.0.1, its own database, its task runs invisible in
  the run's UI).  :func:`api_for_workers` puts the API URL into the shipped settings:
  ``PREFECT_API_URL`` when set, else this run's temporary server, which listens on
  127.0.0.1 only, so it serves workers on this machine alone.  Prefect has no way to run a
  task without an API: a worker on another machine needs a server it can reach
  (``prefect server start --host 0.0.0.0``).
* **Every worker must see the same store.**  :func:`flows._checks.check_cluster` runs a
  probe on every worker before the first stage, once (:func:`flows._preflight.preflight`):
  the worker's ``ertchd`` code digest equals the driver's, the Prefect API answers, and the
  store holds a token file the driver wrote just before (a worker with a local folder of the
  same name would otherwise store its trials where the driver never looks) and accepts a
  file.  Any failure is one line naming the worker, the problem and the fix.
"""

from __future__ import annotations

import os
import pickle
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import distributed
from prefect_dask import DaskTaskRunner
from prefect_dask.client import PrefectDaskClient


# ------------------------------------------------------------------ tasks the scheduler cannot read
class _Call:
    """``fn(**kwargs)`` as a pickle: unpickling it calls ``fn`` (see the module docstring)."""

    def __init__(self, fn: Callable[..., Any], kwargs: dict[str, Any]) -> None:
        self.fn, self.kwargs = fn, kwargs

    def __reduce__(self) -> tuple[Any, ...]:
        return _call, (self.fn, self.kwargs)


def _call(fn: Callable[..., Any], kwargs: dict[str, Any]) -> Any:
    return fn(**kwargs)


def _has_futures(obj: Any) -> bool:
    if isinstance(obj, distributed.Future):
        return True
    if isinstance(obj, dict):
        return any(_has_futures(v) for v in obj.values())
    if isinstance(obj, (list, tuple, set, frozenset)):
        return any(_has_futures(v) for v in obj)
    return False


class _OpaqueSubmit(distributed.Client):
    """Between prefect-dask's client and Dask's: packs prefect-dask's call into bytes."""

    def submit(self, func: Callable[..., Any], *args: Any, key: Any = None, pure: bool = True,
               **kwargs: Any) -> Any:
        dask_kw = {k: kwargs.pop(k) for k in ("workers", "resources", "retries", "priority",
                                              "fifo_timeout", "allow_other_workers", "actor", "actors")
                   if k in kwargs}
        if args or not callable(func) or _has_futures(kwargs):
            return super().submit(func, *args, key=key, pure=pure, **dask_kw, **kwargs)
        import cloudpickle

        payload = cloudpickle.dumps(_Call(func, kwargs))
        name = getattr(func, "__name__", "task")
        return super().submit(pickle.loads, payload, key=key or f"{name}-{uuid.uuid4().hex}",
                              pure=False, **dask_kw)


class _OpaqueClient(PrefectDaskClient, _OpaqueSubmit):
    """prefect-dask's client whose task graphs a scheduler without ertchd can read."""


class ClusterTaskRunner(DaskTaskRunner):
    """:class:`prefect_dask.DaskTaskRunner` on an existing scheduler whose environment may lack
    ertchd (see the module docstring)."""

    @property
    def client(self) -> PrefectDaskClient:
        if not self._client and self.address:
            self._client = self._exit_stack.enter_context(_OpaqueClient(self.address, **self.client_kwargs))
        return super().client


# ---------------------------------------------------------------------------- the API on workers
@contextmanager
def api_for_workers(api_url: str) -> Iterator[str]:
    """Inside this block, the Prefect settings shipped with each task (and the environment of
    local worker processes started in it) name ``api_url``, so workers report to it instead
    of starting a temporary server each."""
    from prefect.settings import PREFECT_API_URL, temporary_settings

    previous = os.environ.get("PREFECT_API_URL")
    os.environ["PREFECT_API_URL"] = api_url
    try:
        with temporary_settings(updates={PREFECT_API_URL: api_url}):
            yield api_url
    finally:
        if previous is None:
            os.environ.pop("PREFECT_API_URL", None)
        else:
            os.environ["PREFECT_API_URL"] = previous


def run_api_url() -> tuple[str, bool]:
    """The API URL workers should use and whether it is this run's temporary server
    (reachable from this machine only)."""
    from prefect.context import get_run_context
    from prefect.settings import PREFECT_API_URL

    url = PREFECT_API_URL.value()
    if url:
        return str(url), False
    return str(get_run_context().client.api_url).rstrip("/"), True
