"""The one pre-flight of a pipeline run: every input checked once, before the first stage.

:func:`preflight` checks, in this order, the profile, the seed, ``until``, a user's
demonstrations folder, a user's scene files, ``workers``, the run's worst-case size, the store,
the Dask scheduler address and every worker of its cluster (one probe: the same ertchd, the
store, the Prefect API), and the run folder; it returns what it checked as a frozen
:class:`Preflight`.  Who calls it:

- ``ertchd run`` (:mod:`ertchd.cli._run`), before Prefect is imported, so a refused input
  answers in about a second; it passes the :class:`Preflight` to the flow
  (``pipeline(checked=...)``), which checks nothing again;
- the flow itself (:func:`flows.pipeline.pipeline`) when it is given plain parameters instead:
  a served run (:mod:`flows.serve`, whose parameters come from the deployment) or a call from
  Python; it then knows the run's Prefect API, which the cluster probe checks too;
- ``python -m flows.serve`` before it serves anything (the run folder of each served run is
  made, and checked, when that run starts).

Nothing here imports Prefect.  Every refusal is one line: a
:class:`~flows._rundir.RunFolderError`, a :class:`~ertchd.world.SceneSpecError` naming the
scene file, or a :class:`~ertchd.demo.UserDemoError` (one line per problem of the folder).
"""

from __future__ import annotations

import datetime as _dt
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flows._checks import (
    check_cluster,
    check_dask_address,
    check_profile,
    check_run_size,
    check_store,
    check_workers,
)
from flows._rundir import RunFolderError, check_run_dir

UNTIL = ("experiences", "report")
"""Where a run may stop: after the experience databases, or at the end (trials, report, plans)."""


@dataclass(frozen=True)
class Preflight:
    """A run's inputs as :func:`preflight` checked them (build one with that function only).

    Attributes
    ----------
    profile : ertchd.bench.Profile
        The checked profile (its tasks restricted as asked).
    seed : int
        The run's seed (>= 0).
    run_dir : pathlib.Path
        The run folder (absolute): new, empty, or this run's.
    until : {"experiences", "report"}
        Where the run stops.
    workers : int
        Stage processes, and local Dask workers when there is no ``dask_address``.
    dask_address : str or None
        The existing Dask cluster whose every worker was probed, or None (a local cluster).
    store : str
        The stage store's address, checked writable.
    user : dict or None
        Task -> ``{"source", "tracker", "fingerprint"}`` of a user's checked demonstrations
        (None: the built-in ones).
    scenes : dict of str to str
        Task -> the checked scene JSON text of a user's scene file (empty: the tasks' own).
    cluster : tuple of str
        The probed Dask workers' addresses (empty without ``dask_address``).
    """

    profile: Any
    seed: int
    run_dir: Path
    until: str
    workers: int
    dask_address: str | None
    store: str
    user: dict[str, dict[str, str]] | None
    scenes: dict[str, str]
    cluster: tuple[str, ...] = ()


def preflight(profile: str | dict[str, Any] | Any = "quick", *, seed: int = 0,
              out: str | os.PathLike | None = None, until: str = "report",
              demos: str | os.PathLike | None = None, tracker: str = "marker",
              scenes: Sequence[str | os.PathLike] | None = None, workers: int = 2,
              dask_address: str | None = None, store: str | None = None, yes: bool = False,
              api: tuple[str | None, bool] | None = None, check_out: bool = True,
              log: Callable[[str], None] | None = None) -> Preflight:
    """Check everything a run could fail on before its first stage, once.

    Parameters
    ----------
    profile : str, dict or ertchd.bench.Profile
        A profile name, file, or profile as data (:func:`flows._checks.check_profile`).
    seed : int
        The run's seed; refused below 0.
    out : path, optional
        The run folder; default ``runs/<profile>-<time>`` below the current folder.
    until : {"report", "experiences"}
    demos : path, optional
        A user's demonstrations folder, scanned fully (every problem, one line each).
    tracker : {"marker", "mediapipe"}
        Who tracks the videos among ``demos``.
    scenes : list of path, optional
        A user's scene files, each of a task of the profile.
    workers : int
        At most this machine's cores for a local cluster.
    dask_address : str, optional
        An existing Dask scheduler: reachable, and every worker probed
        (:func:`flows._checks.check_cluster`).
    store : str, optional
        The stage store (default ``ERTCHD_STORE``).
    yes : bool
        Accept a run whose worst case on the local workers is past a day.
    api : (str or None, bool), optional
        The Prefect API the workers will report to and whether it is this run's temporary
        server; default ``PREFECT_API_URL``, or (not known yet: the flow starts it) a temporary
        one.  The flow passes its own (:func:`flows._dask.run_api_url`).
    check_out : bool
        False: leave the run folder unchecked (``flows.serve``, whose runs each make their own).
    log : callable, optional
        Gets the cluster's one-line description once its workers passed.

    Returns
    -------
    Preflight

    Raises
    ------
    ertchd.demo.UserDemoError
        A problem of ``demos`` (one line per problem).
    ValueError
        Anything else, one line (a :class:`~flows._rundir.RunFolderError`, a scene file's
        :class:`~ertchd.world.SceneSpecError`).
    """
    prof = check_profile(profile)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise RunFolderError(f"--seed must be an integer >= 0, got {seed}")
    if until not in UNTIL:
        raise RunFolderError(f"--until {until!r}: choose experiences or report")
    user = scan_demos(demos, prof.tasks, tracker)
    scene_texts = load_scenes([str(f) for f in scenes or ()], prof.tasks)
    check_workers(workers, dask_address)
    check_run_size(prof, workers, yes=yes, dask_address=dask_address)
    store = os.environ["ERTCHD_STORE"] if store is None else str(store)
    check_store(store)
    cluster: tuple[str, ...] = ()
    if dask_address:
        check_dask_address(dask_address)
        # Every worker: the same ertchd, the store, the Prefect API (one line if one lacks any).
        cluster = tuple(probe_cluster(dask_address, store, api, log=log))
    run_dir = Path(out or Path("runs") / f"{prof.name}-{_dt.datetime.now():%Y%m%d-%H%M%S}").absolute()
    if check_out:
        run_dir = check_run_dir(run_dir, prof.to_dict(), seed).absolute()
    return Preflight(profile=prof, seed=seed, run_dir=run_dir, until=until, workers=workers,
                     dask_address=dask_address, store=store, user=user, scenes=scene_texts,
                     cluster=cluster)


def probe_cluster(address: str, store: str, api: tuple[str | None, bool] | None = None,
                  timeout: float = 10.0, log: Callable[[str], None] | None = None) -> list[str]:
    """:func:`flows._checks.check_cluster` on the cluster at ``address``; ``api`` as for
    :func:`preflight`.  Returns the worker addresses."""
    import distributed

    if api is None:
        url = os.environ.get("PREFECT_API_URL") or None
        api = (url, url is None)
    try:
        client = distributed.Client(address, timeout=f"{timeout:g}s")
    except (OSError, TimeoutError) as exc:
        raise RunFolderError(f"--dask-address {address!r}: cannot connect to the Dask scheduler "
                             f"({type(exc).__name__}: {exc})") from None
    with client:
        return check_cluster(client, store, api[0], api[1], log=log)


def load_scenes(scenes: Sequence[str] | None, tasks: Any) -> dict[str, str]:
    """Task name → checked scene JSON text of each of a user's scene files."""
    from ertchd.bench import user_scenes
    from ertchd.tasks import load_scene_file
    from ertchd.world import SceneSpecError

    tdefs = [load_scene_file(f) for f in scenes or ()]
    for f, tdef in zip(scenes or (), tdefs, strict=True):
        if tdef.name not in tasks:
            raise SceneSpecError(f"{f}: a scene of {tdef.name}, which this run does not include; add "
                                 f"the task (--task {tdef.name}) or leave the scene out")
    return user_scenes(tdefs)


def scan_demos(demos: str | os.PathLike | None, tasks: Any, tracker: str) -> dict[str, dict[str, str]] | None:
    """The checked user demonstrations per task (None: the built-in ones)."""
    if demos is None:
        return None
    from ertchd.demo import scan_user_demonstrations

    found = scan_user_demonstrations(demos, list(tasks), tracker=tracker)
    return {t: {"source": str(Path(demos).resolve()), "tracker": tracker, "fingerprint": d.fingerprint()}
            for t, d in found.items()}
