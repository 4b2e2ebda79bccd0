"""Run folders: ownership (the marker), the one-writer lock, checks of ``--out``.

Nothing here imports Prefect, so the command line can refuse a bad ``--out`` in well under a
second, before the flow (and its API server) starts.

A run folder belongs to ertchd when it holds :data:`RUN_MARKER` (``.ertchd-run.json``): the
run's profile, seed and every file the tool wrote there (``owned``).  Only those files are
ever replaced or deleted; a file in the way of an output that the tool did not write stops
the run instead.  A folder is *this run's* when its marker has the same profile and seed
(rerunning the same command resumes or refreshes it); ``--resume`` continues the run a folder
holds with the profile and seed recorded in it.  :class:`RunLock` (``.ertchd-run.lock``,
holding the writer's PID) keeps a second run out of a folder in use.

The checks of the other inputs before the first stage are in :mod:`flows._checks`; placing
the stage outputs into the folder, ``outputs.json`` and ``ertchd verify`` in
:mod:`flows._outputs`.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import sys
import threading
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ertchd._io import atomic_write_json
from ertchd._outdir import OutFolderError, check_out_path
from ertchd._paths import UnsafePathError, plain_name, safe_child

RUN_MARKER = ".ertchd-run.json"
"""The run folder's ownership record (profile, seed, files written by ertchd)."""
LOCK_NAME = ".ertchd-run.lock"
"""Lock file of the run writing into a folder; holds its PID."""
MARKER_FORMAT = "ertchd-run/1"
_TOOL_FILES = frozenset({RUN_MARKER, LOCK_NAME})


class RunFolderError(ValueError):
    """A run folder, store, worker count or scheduler address that a run cannot use."""


def probe_writable(folder: Path, what: str) -> None:
    """Create and remove a file in ``folder``; a one-line error if that is not possible."""
    probe = folder / f".ertchd-probe-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    try:
        fd = os.open(probe, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise RunFolderError(f"{what} {folder} is not writable ({exc.strerror or exc}); "
                             "choose a folder you can write to") from None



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
    run: dict[str, Any] = field(default_factory=dict)
    """Where and with what the run was made (:func:`run_record`): ``started_at`` (the first
    opening), ``opened_at``, ``pid``, ``commit``, ``prefect_home``, ``store``, and ``ended`` (how
    the last opening ended, :meth:`RunLock.release`); read by ``ertchd runs`` and ``ertchd ui``,
    never by the checks (a marker without it is the same run)."""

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
            owned = d.get("owned", [])
            if not isinstance(owned, list):
                raise ValueError("'owned' is not a list")
            # ertchd deletes and replaces what "owned" names: only plain names below the folder
            owned = [plain_name(f, what="'owned' entry", fix="ertchd writes only below the run folder: "
                                "move the folder away or remove the entry") for f in owned]
            run = d.get("run")
            return cls(dict(d["profile"]), int(d["seed"]), owned, dict(run) if isinstance(run, dict) else {})
        except UnsafePathError as exc:
            raise RunFolderError(f"{path}: {exc}") from None
        except (ValueError, KeyError, TypeError, AttributeError) as exc:
            raise RunFolderError(f"{path} is corrupt ({exc}); move the folder away or fix the file") from None

    def write(self, run_dir: Path) -> None:
        """Write atomically (temporary file + rename)."""
        path = Path(run_dir) / RUN_MARKER
        doc = {"format": MARKER_FORMAT, "profile": self.profile, "seed": self.seed}
        if self.run:
            doc["run"] = self.run
        doc["owned"] = sorted(set(self.owned))
        atomic_write_json(path, doc, allow_nan=True)

    def same_run(self, profile: dict[str, Any], seed: int) -> bool:
        """True when ``profile`` (a `Profile.to_dict`) and ``seed`` are the ones recorded."""
        return _normal(self.profile) == _normal(profile) and self.seed == int(seed)


def owned_paths(run_dir: Path, names: Any, what: str = f"'owned' entry in {RUN_MARKER}") -> list[Path]:
    """``run_dir / name`` for each name (:func:`ertchd._paths.safe_child`: plain, relative, no
    symlink on the way), or a `RunFolderError` naming the first bad one and the fix."""
    try:
        return [safe_child(run_dir, n, what=what) for n in names]
    except UnsafePathError as exc:
        raise RunFolderError(f"{run_dir}: {exc}; nothing was replaced") from None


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
    try:  # the rule every command's --out shares (ertchd._outdir); the marker is the run's own
        run_dir = check_out_path(run_dir)
    except OutFolderError as exc:
        raise RunFolderError(str(exc)) from None
    if not run_dir.exists():
        return run_dir
    marker = RunMarker.read(run_dir)
    if marker is None:
        entries = _entries(run_dir)
        if entries:
            shown = ", ".join(entries[:3]) + (", ..." if len(entries) > 3 else "")
            raise RunFolderError(f"--out {run_dir} is not empty ({shown}) and holds no ertchd run "
                                 f"({RUN_MARKER} missing); choose a new or empty folder")
        return run_dir
    owned_paths(run_dir, marker.owned)  # a sub-folder replaced by a symlink: refused before any stage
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
    probe_writable(run_dir, "--out")
    marker = RunMarker.read(run_dir) or RunMarker(_normal(profile), int(seed))
    marker.run = run_record(marker.run)
    marker.write(run_dir)
    return run_dir.resolve()


def run_record(earlier: dict[str, Any] | None = None) -> dict[str, Any]:
    """The marker's ``run`` entry for a run opened now: ``started_at`` kept from ``earlier``
    (a resumed run started then), ``opened_at`` now (UTC, ISO 8601), the git ``commit`` of the
    code (and ``commit_dirty``) when it is a checkout, and the ``prefect_home`` and ``store``
    this process uses (:func:`flows.configure_prefect`), so ``ertchd ui RUN`` finds the run's
    Prefect history from any folder."""
    import datetime as _dt

    from ertchd._version import git_commit

    now = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    rec: dict[str, Any] = {"started_at": (earlier or {}).get("started_at") or now, "opened_at": now,
                           "pid": os.getpid()}
    if (commit := git_commit()) is not None:
        rec["commit"], rec["commit_dirty"] = commit
    for key, env in (("prefect_home", "PREFECT_HOME"), ("store", "ERTCHD_STORE")):
        if os.environ.get(env):
            rec[key] = os.environ[env]
    return rec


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
                    # O_NOFOLLOW: a lock file replaced by a symlink must not truncate its target
                    fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
                except OSError as exc:
                    self._undo_dir()
                    if exc.errno == errno.ELOOP:
                        raise RunFolderError(f"--out {self.run_dir}: {LOCK_NAME} is a symlink; ertchd "
                                             "writes only real files in a run folder: remove it") from None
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

    def release(self, exc: BaseException | None = None) -> None:
        """Release one level; the last one records how the run ended (:meth:`_record_end`),
        removes the lock file and drops the lock.

        ``exc`` is the exception the run ends with; by default the one being handled, if any
        (a release in a ``finally`` or ``except`` block sees it).
        """
        with _held_guard:
            entry = _held.get(self.path)
            if entry is None:
                return
            entry[1] -= 1
            if entry[1] > 0:
                return
            del _held[self.path]
            self._record_end(exc if exc is not None else sys.exc_info()[1])
            try:
                os.unlink(self.path)
            except OSError:
                pass
            os.close(entry[0])
            self._undo_dir()  # a folder this lock created and no output filled: leave no trace

    def _record_end(self, exc: BaseException | None) -> None:
        """Write ``ended`` into the marker's ``run`` record, if this process opened the run
        (:func:`open_run_dir`): ``finished``, ``stopped`` (Ctrl-C, a termination signal, an
        exit) or ``failed`` with the error's first line.  Never raises: it is bookkeeping."""
        import datetime as _dt

        try:
            marker = RunMarker.read(self.run_dir)
        except RunFolderError:
            return
        if marker is None or marker.run.get("pid") != os.getpid() or "ended" in marker.run:
            return
        # a stop, or an error raised while a stop unwound (an API call failing under a stopping
        # server): the exception or one it was raised during is a stop's
        chain, seen = [], exc
        while seen is not None and len(chain) < 20:
            chain.append(seen)
            seen = seen.__cause__ or seen.__context__
        names = {c.__name__ for e in chain for c in type(e).__mro__}
        if exc is None or (isinstance(exc, SystemExit) and exc.code in (0, None)):
            how: dict[str, Any] = {"state": "finished"}
        elif names & {"KeyboardInterrupt", "SystemExit", "TerminationSignal"}:
            how = {"state": "stopped"}
        else:
            text = " ".join(str(exc).split())
            how = {"state": "failed", "error": f"{type(exc).__name__}: {text}"[:300]}
        how["at"] = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        marker.run["ended"] = how
        try:
            marker.write(self.run_dir)
        except OSError:
            pass

    def __enter__(self) -> RunLock:
        return self.acquire()

    def __exit__(self, exc_type: Any, exc: BaseException | None, tb: Any) -> None:
        self.release(exc)
