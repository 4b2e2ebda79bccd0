"""Checks before the first stage: worker count, scheduler address, the store, every Dask worker.

The one pre-flight of a run (:func:`flows._preflight.preflight`) calls them in its order.
Nothing here imports Prefect, so the command line can refuse a bad ``--workers``,
``--dask-address`` or ``--store`` in well under a second, before the flow (and its API
server) starts.  Every refusal is a :class:`~flows._rundir.RunFolderError` of one line naming
the value and the fix.
"""

from __future__ import annotations

import os
import socket
import uuid
from collections.abc import Callable
from typing import Any
from urllib.parse import urlsplit

from flows._address import StoreAddressError, local_store_path, store_fs
from flows._refs import library_digest
from flows._rundir import RunFolderError, probe_writable

DASK_CONNECT_TIMEOUT = 3.0
"""Seconds to wait for a TCP connection to ``--dask-address`` before refusing it."""
PROBE_TIMEOUT = 5.0
"""Seconds a Dask worker waits for the Prefect API's health check."""


# ------------------------------------------------------------------------- profile, schedule
def check_profile(profile: str | dict[str, Any]) -> Any:
    """The checked :class:`~ertchd.bench.Profile` of a profile name, file or dict (names of
    tasks, conditions and planners, the ``base`` chain), or one line ``--profile: ...``."""
    from ertchd.bench import get_profile

    try:
        return get_profile(profile)
    except ValueError as exc:
        raise RunFolderError(f"--profile: {exc}") from None


def check_cron(cron: str) -> str:
    """``cron`` if Prefect accepts it as a deployment's cron schedule, else one line naming it
    (Prefect's own validator, so that what is checked is what the server will be given)."""
    from prefect.client.schemas.schedules import CronSchedule
    from pydantic import ValidationError

    try:
        CronSchedule(cron=cron)
    except (ValidationError, ValueError) as exc:
        errors = exc.errors(include_url=False) if isinstance(exc, ValidationError) else []
        why = " ".join(str(errors[0]["msg"] if errors else exc).split())
        raise RunFolderError(f"--cron {cron!r} is not a cron schedule ({why}); give five fields "
                             "minute hour day month weekday, e.g. \"0 2 * * *\" (daily at 02:00)") from None
    return cron


# ------------------------------------------------------------------------------ simple checks
MAX_RUN_SECONDS = 86400.0
"""A local run whose worst case (every trial at its limit) is longer than this needs ``--yes``."""


def check_run_size(prof: Any, workers: int, *, yes: bool = False,
                   dask_address: str | None = None) -> float:
    """The run's worst-case trial time on ``workers`` local workers (s); refused past
    `MAX_RUN_SECONDS` unless ``yes`` (a typo such as 1e6 problems must not start a run of
    years).  A run on a Dask cluster (``dask_address``) is not estimated: its size is the
    cluster's."""
    from ertchd.bench import worst_case_seconds

    seconds = worst_case_seconds(prof, workers=workers)
    if dask_address is None and seconds > MAX_RUN_SECONDS and not yes:
        raise RunFolderError(
            f"profile {prof.name!r} may take up to {seconds / 86400:.1f} days of trials on {workers} "
            f"local worker(s) (every trial at its time limit); add --yes to run it anyway, use a "
            "smaller profile, or give --dask-address of a cluster")
    return seconds


def check_workers(workers: int, dask_address: str | None = None) -> int:
    """``workers`` if it is a positive integer (0 or -1 would start a cluster with no workers
    and wait forever)."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise RunFolderError(f"--workers must be a positive number of Dask worker processes, got {workers!r}")
    cores = os.cpu_count() or 1
    if dask_address is None and workers > cores:
        # Time limits are wall time: oversubscribed workers would measure a slower machine.
        raise RunFolderError(f"--workers {workers} is more than this machine's {cores} cores: the "
                             "planners' time limits are wall time, so the trials would measure a "
                             f"slower machine; use --workers {cores} or fewer, or --dask-address")
    return workers


def check_dask_address(address: str, timeout: float = DASK_CONNECT_TIMEOUT) -> str:
    """Check that a Dask scheduler address is well formed and accepts a TCP connection.

    Parameters
    ----------
    address : str
        ``tcp://host:port`` (``tls://`` and a bare ``host:port`` too).
    timeout : float
        Seconds for the connection attempt.

    Raises
    ------
    RunFolderError
        Malformed address, unknown host, or nothing listening within ``timeout``.
    """
    url = urlsplit(address if "://" in address else f"tcp://{address}")
    if url.scheme not in ("tcp", "tls") or not url.hostname:
        raise RunFolderError(f"--dask-address {address!r} is not a scheduler address like tcp://host:8786")
    try:
        port = url.port or 8786
    except ValueError:
        raise RunFolderError(f"--dask-address {address!r} has an invalid port") from None
    try:
        with socket.create_connection((url.hostname, port), timeout=timeout):
            pass
    except socket.gaierror:
        raise RunFolderError(f"--dask-address {address!r}: unknown host {url.hostname!r}") from None
    except OSError as exc:
        why = "timed out" if isinstance(exc, TimeoutError) else (exc.strerror or str(exc)).lower()
        raise RunFolderError(f"--dask-address {address!r}: no Dask scheduler reachable at "
                             f"{url.hostname}:{port} ({why} after at most {timeout:g} s)") from None
    return address


# ------------------------------------------------------------------- Dask workers on other nodes
def probe_worker(api_url: str | None, store: str, token: str, digest: str) -> dict[str, str]:
    """Run on a Dask worker: what it lacks of what the trials need (an empty dict: nothing).

    Parameters
    ----------
    api_url : str or None
        The run's Prefect API (None: not checked).
    store : str
        The store's address (a path or URL, as the driver has it).
    token : str
        Name of the file the driver wrote below ``<store>/.ertchd-probe/``.
    digest : str
        The driver's ``ertchd`` code digest.
    """
    problems: dict[str, str] = {}
    mine = library_digest()
    if mine != digest:
        problems["code"] = (f"runs other ertchd code (digest {mine}, the run's is {digest}); "
                            "install the same ertchd version on every node")
    if api_url is not None:
        import httpx

        try:
            httpx.get(f"{api_url.rstrip('/')}/health", timeout=PROBE_TIMEOUT).raise_for_status()
        except Exception as exc:  # noqa: BLE001 - any failure is the one line below
            problems["api"] = f"cannot reach the Prefect API at {api_url} ({type(exc).__name__}: {exc})"
    try:
        fs, root = store_fs(store)
        probe_dir = f"{root}/.ertchd-probe"
        if not fs.exists(f"{probe_dir}/{token}"):
            problems["store"] = (f"does not see this run's store {store} (the driver's token file is "
                                 "not there: a different folder of the same name?)")
        else:
            mark = f"{probe_dir}/{token}.{uuid.uuid4().hex[:8]}"
            fs.pipe_file(mark, b"ok")
            fs.rm_file(mark)
    except Exception as exc:  # noqa: BLE001
        problems["store"] = f"cannot use the store {store} ({type(exc).__name__}: {exc})"
    return problems


def _this_machine() -> set[str]:
    """Addresses of this machine (loopback, its interfaces, its name)."""
    import psutil

    found = {"localhost", socket.gethostname()}
    for addrs in psutil.net_if_addrs().values():
        found.update(a.address.split("%")[0] for a in addrs if a.family in (socket.AF_INET, socket.AF_INET6))
    return found


SERVER_HINT = ("start `prefect server start --host 0.0.0.0` on a node every worker reaches and run with "
               "PREFECT_API_URL=http://<that host>:4200/api")


def check_cluster(client: Any, store: str, api_url: str | None, api_is_temporary: bool,
                  log: Callable[[str], None] | None = None) -> list[str]:
    """Probe every worker of ``client``'s cluster (:func:`probe_worker`) before the trials.

    Parameters
    ----------
    client : distributed.Client
    store : str
        The store's address.
    api_url : str or None
        The Prefect API the workers will report to; None when it is not known yet (this
        run's temporary server, started with the flow).
    api_is_temporary : bool
        The API is (or will be) this run's temporary server, which listens on 127.0.0.1:
        then every worker must run on this machine.
    log : callable, optional
        Gets one line describing the cluster when every check passed.

    Returns
    -------
    list of str
        The worker addresses.

    Raises
    ------
    RunFolderError
        No worker, or a worker that lacks something: one line naming it and the fix.
    """
    workers = sorted(client.scheduler_info(n_workers=-1).get("workers", {}))
    if not workers:
        raise RunFolderError(f"the Dask cluster at {client.scheduler.address} has no workers; start "
                             f"some with `dask worker {client.scheduler.address}`")
    if api_is_temporary:
        here = _this_machine()
        for w in workers:
            if urlsplit(w).hostname not in here:
                raise RunFolderError(f"Dask worker {w} runs on another machine and cannot reach this "
                                     "run's temporary Prefect server (it listens on 127.0.0.1 only); "
                                     f"{SERVER_HINT}")
    fs, root = store_fs(store)
    token = f"{os.getpid()}-{uuid.uuid4().hex}"
    token_path = f"{root}/.ertchd-probe/{token}"
    fs.makedirs(f"{root}/.ertchd-probe", exist_ok=True)
    fs.pipe_file(token_path, b"ertchd store probe")
    try:
        try:
            found = client.run(probe_worker, api_url, store, token, library_digest())
        except ModuleNotFoundError as exc:
            raise RunFolderError(f"a Dask worker cannot import {exc.name!r}: install ertchd (the same "
                                 "version as here) on every worker node") from None
    finally:
        fs.rm_file(token_path)
    fixes = {"code": "",
             "store": "; give every node the same store: a shared file system mounted at the same path "
                      "(--store file:///mnt/shared/ertchd) or an object store (--store s3://bucket/ertchd)",
             "api": f"; {SERVER_HINT}" if api_is_temporary else
                    "; check PREFECT_API_URL and that the server listens on an address the workers reach "
                    "(prefect server start --host 0.0.0.0)"}
    for worker, problems in sorted(found.items()):
        for what in ("code", "store", "api"):
            if what in problems:
                raise RunFolderError(f"Dask worker {worker} {problems[what]}{fixes[what]}")
    if log is not None:
        api = api_url or "this run's temporary server"
        log(f"Dask cluster {client.scheduler.address}: {len(workers)} worker(s) run this ertchd, see the "
            f"store {store} and report to the Prefect API at {api}")
    return workers


# ------------------------------------------------------------------------------------ the store
def check_store(store: str | os.PathLike) -> str:
    """The stage store can be used: a writable folder (or one that can be created; nothing is
    created here) for a path or ``file://`` URL, an object store that accepts and deletes a
    probe object for any other fsspec URL.

    Returns
    -------
    str
        The store's address as given.
    """
    address = str(store)
    try:
        local = local_store_path(address)
    except StoreAddressError as exc:
        raise RunFolderError(str(exc)) from None
    if local is not None:
        existing = next(p for p in (local, *local.parents) if p.exists())
        if not existing.is_dir():
            raise RunFolderError(f"the stage store ERTCHD_STORE={address}: {existing} is a file, "
                                 "not a folder")
        probe_writable(existing, f"the stage store ERTCHD_STORE={address}:")
        return address
    try:
        fs, root = store_fs(address)
        probe = f"{root}/.ertchd-probe-{os.getpid()}-{uuid.uuid4().hex[:8]}"
        fs.pipe_file(probe, b"probe")
        fs.rm_file(probe)
    except StoreAddressError as exc:
        raise RunFolderError(str(exc)) from None
    except Exception as exc:  # noqa: BLE001 - any failure of the file system is this one line
        raise RunFolderError(f"the stage store {address} cannot be written ({type(exc).__name__}: "
                             f"{exc}); check the URL and the credentials") from None
    return address

