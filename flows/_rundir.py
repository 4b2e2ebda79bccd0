"""Run folders: ownership, the one-writer lock, checks before the first stage, verification.

Nothing here imports Prefect, so the command line can refuse a bad ``--out``, ``--workers``
or ``--dask-address`` in well under a second, before the flow (and its API server) starts.

A run folder belongs to ertchd when it holds :data:`RUN_MARKER` (``.ertchd-run.json``): the
run's profile, seed and every file the tool wrote there (``owned``).  Only those files are
ever replaced or deleted; a file in the way of an output that the tool did not write stops
the run instead.  A folder is *this run's* when its marker has the same profile and seed
(rerunning the same command resumes or refreshes it); ``--resume`` continues the run a folder
holds with the profile and seed recorded in it.  :class:`RunLock` (``.ertchd-run.lock``,
holding the writer's PID) keeps a second run out of a folder in use.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import socket
import threading
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

from ertchd._io import atomic_write_json

RUN_MARKER = ".ertchd-run.json"
"""The run folder's ownership record (profile, seed, files written by ertchd)."""
LOCK_NAME = ".ertchd-run.lock"
"""Lock file of the run writing into a folder; holds its PID."""
OUTPUTS_NAME = "outputs.json"
"""Every stage's output (path + SHA-256), the files of the run folder and their SHA-256."""
MARKER_FORMAT = "ertchd-run/1"
DASK_CONNECT_TIMEOUT = 3.0
"""Seconds to wait for a TCP connection to ``--dask-address`` before refusing it."""
PROBE_TIMEOUT = 5.0
"""Seconds a Dask worker waits for the Prefect API's health check."""
_TOOL_FILES = frozenset({RUN_MARKER, LOCK_NAME})


class RunFolderError(ValueError):
    """A run folder, store, worker count or scheduler address that a run cannot use."""


# ------------------------------------------------------------------------------ simple checks
def check_workers(workers: int) -> int:
    """``workers`` if it is a positive integer (0 or -1 would start a cluster with no workers
    and wait forever)."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise RunFolderError(f"--workers must be a positive number of Dask worker processes, got {workers!r}")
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
    from flows._store import library_digest, store_fs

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
    from urllib.parse import urlsplit

    from flows._store import library_digest, store_fs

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


def preflight_cluster(address: str, store: str, timeout: float = 10.0) -> list[str]:
    """:func:`check_cluster` before the flow starts (``ertchd run --dask-address``): the API is
    ``PREFECT_API_URL``, or this run's temporary server when it is unset."""
    import distributed

    api = os.environ.get("PREFECT_API_URL") or None
    try:
        client = distributed.Client(address, timeout=f"{timeout:g}s")
    except (OSError, TimeoutError) as exc:
        raise RunFolderError(f"--dask-address {address!r}: cannot connect to the Dask scheduler "
                             f"({type(exc).__name__}: {exc})") from None
    with client:
        return check_cluster(client, store, api, api is None, log=print)


def _probe_writable(folder: Path, what: str) -> None:
    """Create and remove a file in ``folder``; a one-line error if that is not possible."""
    probe = folder / f".ertchd-probe-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    try:
        fd = os.open(probe, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise RunFolderError(f"{what} {folder} is not writable ({exc.strerror or exc}); "
                             "choose a folder you can write to") from None


def check_store(store: str | os.PathLike) -> str:
    """The stage store can be used: a writable folder (or one that can be created; nothing is
    created here) for a path or ``file://`` URL, an object store that accepts and deletes a
    probe object for any other fsspec URL.

    Returns
    -------
    str
        The store's address as given.
    """
    from flows._store import StoreAddressError, local_store_path, store_fs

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
        _probe_writable(existing, f"the stage store ERTCHD_STORE={address}:")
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


# ------------------------------------------------------------------------------------ marker
def _normal(obj: Any) -> Any:
    """JSON round trip (tuples -> lists, keys -> str) so that profiles compare by value."""
    return json.loads(json.dumps(obj, sort_keys=True))


@dataclass
class RunMarker:
    """The content of :data:`RUN_MARKER`."""

    profile: dict[str, Any]
    seed: int
    owned: list[str] = field(default_factory=list)

    @classmethod
    def read(cls, run_dir: Path) -> RunMarker | None:
        """The marker of ``run_dir``, None if it has none."""
        path = Path(run_dir) / RUN_MARKER
        if not path.is_file():
            return None
        try:
            d = json.loads(path.read_text())
            if d.get("format") != MARKER_FORMAT:
                raise ValueError(f"format {d.get('format')!r}")
            return cls(dict(d["profile"]), int(d["seed"]), [str(f) for f in d.get("owned", [])])
        except (ValueError, KeyError, TypeError, AttributeError) as exc:
            raise RunFolderError(f"{path} is corrupt ({exc}); move the folder away or fix the file") from None

    def write(self, run_dir: Path) -> None:
        """Write atomically (temporary file + rename)."""
        path = Path(run_dir) / RUN_MARKER
        atomic_write_json(path, {"format": MARKER_FORMAT, "profile": self.profile, "seed": self.seed,
                                 "owned": sorted(set(self.owned))}, allow_nan=True)

    def same_run(self, profile: dict[str, Any], seed: int) -> bool:
        """True when ``profile`` (a `Profile.to_dict`) and ``seed`` are the ones recorded."""
        return _normal(self.profile) == _normal(profile) and self.seed == int(seed)


def _entries(run_dir: Path) -> list[str]:
    return sorted(p.name for p in run_dir.iterdir() if p.name not in _TOOL_FILES)


def resume_settings(run_dir: str | os.PathLike) -> tuple[dict[str, Any], int]:
    """Profile (as a dict) and seed of the run in ``run_dir``, for ``--resume``."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise RunFolderError(f"--resume: {run_dir} is not a folder; nothing to resume")
    marker = RunMarker.read(run_dir)
    if marker is None:
        raise RunFolderError(f"--resume: {run_dir} holds no ertchd run ({RUN_MARKER} missing); "
                             "nothing to resume")
    return marker.profile, marker.seed


def check_run_dir(run_dir: str | os.PathLike, profile: dict[str, Any], seed: int) -> Path:
    """Refuse a ``--out`` that this run must not write into, without writing anything.

    Accepted: a folder that does not exist yet (its parent must be creatable), an empty
    folder, or a folder whose :data:`RUN_MARKER` records the same profile and seed.

    Raises
    ------
    RunFolderError
        ``--out`` is a file, a non-empty folder without a marker (another tool's or an
        older run's files), or the folder of a run with another profile or seed.
    """
    run_dir = Path(run_dir)
    if run_dir.exists() and not run_dir.is_dir():
        raise RunFolderError(f"--out {run_dir} is a file, not a folder; choose a folder for the run")
    if not run_dir.exists():
        parent = next((p for p in run_dir.parents if p.exists()), None)
        if parent is not None and not parent.is_dir():
            raise RunFolderError(f"--out {run_dir}: {parent} is a file, not a folder")
        return run_dir
    marker = RunMarker.read(run_dir)
    if marker is None:
        entries = _entries(run_dir)
        if entries:
            shown = ", ".join(entries[:3]) + (", ..." if len(entries) > 3 else "")
            raise RunFolderError(f"--out {run_dir} is not empty ({shown}) and holds no ertchd run "
                                 f"({RUN_MARKER} missing); choose a new or empty folder")
        return run_dir
    if not marker.same_run(profile, seed):
        raise RunFolderError(
            f"--out {run_dir} holds another run (profile {marker.profile.get('name')!r}, "
            f"seed {marker.seed}); "
            "choose a new folder, or add --resume to continue that run"
        )
    return run_dir


def open_run_dir(run_dir: str | os.PathLike, profile: dict[str, Any], seed: int) -> Path:
    """:func:`check_run_dir`, then create the folder, check that it is writable and record the
    run in its marker.  Call with the folder's :class:`RunLock` held."""
    run_dir = check_run_dir(run_dir, profile, seed)
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RunFolderError(f"cannot create --out {run_dir} ({exc.strerror or exc})") from None
    _probe_writable(run_dir, "--out")
    marker = RunMarker.read(run_dir) or RunMarker(_normal(profile), int(seed))
    marker.write(run_dir)
    return run_dir.resolve()


# -------------------------------------------------------------------------------------- lock
_held: dict[Path, list[Any]] = {}  # resolved lock path -> [fd, depth]; re-entrant per process
_held_guard = threading.Lock()


class RunLock:
    """Exclusive, re-entrant (within a process) lock of a run folder.

    The lock is an ``flock`` on :data:`LOCK_NAME`, which holds the owner's PID: the kernel
    drops it when the process dies (even by ``kill -9``), so a killed run never blocks the
    next one, and a second live run is refused with the first one's PID.  The command line
    takes it before Prefect starts; the flow takes it again (same process) for the run.

    A folder the lock created is removed again on the last release if the run left nothing
    in it but its marker (it failed before publishing an output), and so are the parent
    folders created with it; a folder that existed before is never removed.
    """

    def __init__(self, run_dir: str | os.PathLike) -> None:
        self.run_dir = Path(run_dir)
        self.path = (self.run_dir / LOCK_NAME).absolute()
        self._created: list[Path] = []  # folders this lock created, innermost first

    def acquire(self) -> RunLock:
        """Take the lock (creating the folder if needed)."""
        with _held_guard:
            if self.path in _held:
                _held[self.path][1] += 1
                return self
            if self.run_dir.exists() and not self.run_dir.is_dir():
                raise RunFolderError(f"--out {self.run_dir} is a file, not a folder; "
                                     "choose a folder for the run")
            if not self.run_dir.exists():
                missing = [p for p in (self.run_dir, *self.run_dir.parents) if not p.exists()]
                try:
                    self.run_dir.mkdir(parents=True)
                    self._created = missing
                except OSError as exc:
                    raise RunFolderError(f"cannot create --out {self.run_dir} "
                                         f"({exc.strerror or exc})") from None
            while True:
                try:
                    fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
                except OSError as exc:
                    self._undo_dir()
                    raise RunFolderError(f"--out {self.run_dir} is not writable ({exc.strerror or exc}); "
                                         "choose a folder you can write to") from None
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except OSError as exc:
                    if exc.errno not in (errno.EAGAIN, errno.EACCES):
                        os.close(fd)
                        raise
                    pid = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
                    os.close(fd)
                    raise RunFolderError(f"--out {self.run_dir} is in use by another ertchd run (PID {pid}); "
                                         "wait for it to finish or choose another folder") from None
                # The holder may have removed the file between our open and flock: retry on the new one.
                try:
                    same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
                except FileNotFoundError:
                    same = False
                if same:
                    break
                os.close(fd)
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            _held[self.path] = [fd, 1]
        return self

    def _undo_dir(self) -> None:
        """Remove the folders this lock created if the run left nothing but its marker."""
        if not self._created:
            return
        try:
            if [p.name for p in self.run_dir.iterdir()] == [RUN_MARKER]:
                (self.run_dir / RUN_MARKER).unlink()
        except OSError:
            return
        for folder in self._created:
            try:
                folder.rmdir()  # only if empty: never a folder holding other files
            except OSError:
                break
        self._created = []

    def release(self) -> None:
        """Release one level; the last one removes the lock file and drops the lock."""
        with _held_guard:
            entry = _held.get(self.path)
            if entry is None:
                return
            entry[1] -= 1
            if entry[1] > 0:
                return
            del _held[self.path]
            try:
                os.unlink(self.path)
            except OSError:
                pass
            os.close(entry[0])
            self._undo_dir()  # a folder this lock created and no output filled: leave no trace

    def __enter__(self) -> RunLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


# ----------------------------------------------------------------------------- verification
def verify_run(run_dir: str | os.PathLike) -> tuple[int, list[str]]:
    """Check a run folder against its ``outputs.json``.

    Parameters
    ----------
    run_dir : path-like

    Returns
    -------
    n_checked : int
        Files (or, for an ``outputs.json`` without a file list, stage outputs) checked.
    problems : list of str
        One line per missing or changed file; empty when the folder is intact.

    Raises
    ------
    RunFolderError
        Not a folder, or no readable ``outputs.json``.
    """
    from flows._store import sha256_path

    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise RunFolderError(f"{run_dir} is not a folder")
    path = run_dir / OUTPUTS_NAME
    try:
        doc = json.loads(path.read_text())
        outputs = doc["outputs"]
    except FileNotFoundError:
        raise RunFolderError(f"{run_dir} has no {OUTPUTS_NAME}: not a finished ertchd run") from None
    except (ValueError, KeyError, TypeError) as exc:
        raise RunFolderError(f"{path} is corrupt ({exc})") from None
    problems: list[str] = []
    files = doc.get("files")
    if isinstance(files, dict):
        for rel, digest in sorted(files.items()):
            f = run_dir / rel
            if not f.is_file():
                problems.append(f"missing: {rel}")
            elif sha256_path(f) != digest:
                problems.append(f"changed: {rel} (SHA-256 differs from {OUTPUTS_NAME})")
        return len(files), problems
    for name, ref in sorted(outputs.items()):  # outputs.json written before the file list existed
        target = run_dir / name
        if not target.exists():
            problems.append(f"missing: {name}")
        elif sha256_path(target) != ref.get("sha256"):
            problems.append(f"changed: {name} (SHA-256 differs from {OUTPUTS_NAME})")
    return len(outputs), problems


# ---------------------------------------------------------------------------------- publish
def publish_run(run_dir: str | os.PathLike, refs: dict[str, Any], states: dict[str, str]) -> dict[str, str]:
    """Place every stage output into the run folder and write ``outputs.json``.

    Only files ertchd wrote into this folder before (the marker's ``owned`` list) are
    replaced or removed; a file in the way that the tool did not write stops with a
    `RunFolderError` before anything is changed.  The marker records the new files before
    they are placed, so a run killed halfway still knows what it wrote.

    Parameters
    ----------
    run_dir : path-like
        A folder opened by :func:`open_run_dir`.
    refs : dict of str to FileRef
        Output name (a path relative to the run folder) -> stage output in the store.
    states : dict of str to str
        How each stage ended (recorded in ``outputs.json``).

    Returns
    -------
    dict of str to str
        Relative path -> SHA-256 of every file placed (also in ``outputs.json``).
    """
    import dataclasses

    from flows._store import output_files, place_file, sha256_path

    run_dir = Path(run_dir)
    marker = RunMarker.read(run_dir)
    if marker is None:
        raise RunFolderError(f"{run_dir} has no {RUN_MARKER}: open it with open_run_dir first")
    owned = set(marker.owned)
    sources: dict[str, Path] = {}
    for name, ref in refs.items():
        for rel in output_files(ref):
            sources[f"{name}/{rel}" if rel else name] = Path(ref.path) / rel if rel else Path(ref.path)
    for rel in [*sources, OUTPUTS_NAME]:
        dst = run_dir / rel
        for parent in [*reversed(Path(rel).parents[:-1])]:
            p = run_dir / parent
            if p.exists() and not p.is_dir():
                raise RunFolderError(f"{p} is a file that ertchd did not write where an output folder goes; "
                                     "move it away (nothing was replaced)")
        if (dst.exists() or dst.is_symlink()) and rel not in owned:
            raise RunFolderError(f"{dst} was not written by ertchd; move it away (nothing was replaced)")
    marker.owned = sorted(owned | set(sources) | {OUTPUTS_NAME})
    marker.write(run_dir)
    for rel, src in sources.items():
        dst = run_dir / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        if dst.exists() or dst.is_symlink():
            dst.unlink()
        place_file(src, dst)
    for rel in sorted(owned - set(sources) - {OUTPUTS_NAME}):  # outputs an earlier run made, gone now
        stale = run_dir / rel
        if stale.is_file() or stale.is_symlink():
            stale.unlink()
        for parent in Path(rel).parents[:-1]:
            try:
                (run_dir / parent).rmdir()  # only if empty: never a folder holding other files
            except OSError:
                break
    files = {rel: sha256_path(run_dir / rel) for rel in sorted(sources)}
    doc = {"outputs": {k: dataclasses.asdict(v) for k, v in refs.items()}, "stages": states, "files": files}
    atomic_write_json(run_dir / OUTPUTS_NAME, doc, allow_nan=True)
    marker.owned = sorted(set(sources) | {OUTPUTS_NAME})
    marker.write(run_dir)
    return files
