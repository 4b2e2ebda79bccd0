"""Content-addressed stage outputs, file references and the library digest for cache keys.

Large data never goes through Prefect: a task writes its outputs below
``<store>/<stage>/<key>/`` and returns a :class:`FileRef` (path + SHA-256), which is what
Prefect persists.  ``key`` is a hash of the stage's inputs, the source of the stage's task and
the digest of the ``ertchd`` library code, so the same inputs and code always land in the same
folder, and an edit in ``ertchd/`` moves every downstream stage to a new one.

Several runs may share one store (a scheduled run and one started by hand, two served
processes).  Each entry has one writer at a time: a stage first claims its entry (:func:`claim_dir`),
which takes an ``flock`` on ``<store>/<stage>/.<key>.lock`` (waiting while another run holds
it) and gives the run a work folder of its own, ``.<key>.<run>.partial``; the run publishes it
with :func:`publish_dir` (a rename) and a manifest ``.<key>.json`` with the entry's SHA-256.  A
run that finds the entry complete and intact once it holds the lock reuses it instead
(:class:`EntryComplete`), so the second of two overlapping runs waits for the first and takes
its result.  The kernel drops a lock when its process dies (even by ``kill -9``); the
partial folder a killed run left behind is adopted by the next writer of that entry
(``resume=True``) or removed.

The store's address (``ERTCHD_STORE``, ``ertchd run --store``) is a path or a ``file://`` URL
(a folder: everything above, also on a shared file system for a Dask cluster) or another
fsspec URL, an object store (``s3://bucket/ertchd``): then the folder above is this machine's
cache of it, finished entries are uploaded once and fetched by other machines, and trial
parts go straight to it (see "object stores" below).
"""

from __future__ import annotations

import contextvars
import errno
import fcntl
import functools
import hashlib
import json
import os
import shutil
import time
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

NOT_REPRODUCIBLE_SUFFIXES = frozenset({".rrd"})
"""Outputs whose bytes differ between two runs on the same inputs: Rerun recordings (their
chunk and row ids are time-based).  Nothing downstream reads them, so they are left out of
:attr:`FileRef.data_sha256`, the digest downstream cache keys use."""


def sha256_path(path: Path, skip: frozenset[str] = frozenset()) -> str:
    """SHA-256 of a file, or of a folder's files (names and contents, sorted).

    ``skip``: suffixes of files left out of a folder's digest (e.g.
    :data:`NOT_REPRODUCIBLE_SUFFIXES`).
    """
    h = hashlib.sha256()
    path = Path(path)
    files = [path] if path.is_file() else sorted(p for p in path.rglob("*")
                                                 if p.is_file() and p.suffix not in skip)
    for f in files:
        if path.is_dir():
            h.update(str(f.relative_to(path)).encode())
        with open(f, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    return h.hexdigest()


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
        return FileRef(str(p), sha256_path(p), sha256_path(p, skip=NOT_REPRODUCIBLE_SUFFIXES))

    @property
    def key(self) -> str:
        """The digest a downstream stage keys on (``data_sha256``; ``sha256`` for a reference
        made before that field existed)."""
        return self.data_sha256 or self.sha256

    def ok(self) -> bool:
        """True when the file still exists with the recorded content (a cached result whose
        file was deleted or corrupted is recomputed)."""
        p = Path(self.path)
        return p.exists() and sha256_path(p) == self.sha256


@lru_cache(maxsize=1)
def library_digest() -> str:
    """SHA-256 over the source and data files of the installed ``ertchd`` package."""
    import ertchd

    root = Path(ertchd.__file__).parent
    h = hashlib.sha256()
    for f in sorted(root.rglob("*")):
        if f.is_file() and f.suffix in {".py", ".urdf", ".json"} and "__pycache__" not in f.parts:
            h.update(str(f.relative_to(root)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def stage_key(stage: str, **inputs: Any) -> str:
    """A short, stable key of a stage's inputs (JSON of the inputs + the library digest)."""
    blob = json.dumps({"stage": stage, "code": library_digest(), **inputs}, sort_keys=True,
                      default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def stage_dir(store: Path, stage: str, key: str) -> Path:
    return Path(store) / stage / key


# ------------------------------------------------------------------------------ store address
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


# ------------------------------------------------------------------------- one writer per entry
LOCK_WAIT_LOG_SECONDS = 30.0
"""While waiting for an entry's lock, a line at least this often."""


class EntryComplete(Exception):  # noqa: N818  (a signal, not an error)
    """Raised by :func:`claim_dir` when the entry is already complete and intact; the stage
    wrapper :func:`locked_stage` returns :attr:`ref` as the stage's result."""

    def __init__(self, ref: FileRef) -> None:
        super().__init__(ref.path)
        self.ref = ref


class EntryLock:
    """Exclusive ``flock`` on ``<stage>/.<key>.lock``, the one writer of a store entry.

    Each :meth:`acquire` opens the file anew, so two runs conflict whether they are two
    processes or two threads of one.  The file holds the holder's PID (for the wait message)
    and is never deleted: deleting it would let a third run lock a new file while the second
    still waits on the old one.
    """

    def __init__(self, final: str | os.PathLike, log: Callable[[str], None] | None = None) -> None:
        self.final = Path(final)
        self.path = self.final.with_name(f".{self.final.name}.lock")
        self.log = log
        self._fd: int | None = None

    def acquire(self, poll: float = 0.25) -> EntryLock:
        """Take the lock, waiting while another run holds it (a line to ``log`` at once and
        then every :data:`LOCK_WAIT_LOG_SECONDS`)."""
        log = self.log
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        t0 = time.monotonic()
        next_log = t0
        try:
            while True:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    break
                except OSError as exc:
                    if exc.errno not in (errno.EAGAIN, errno.EACCES):
                        raise
                now = time.monotonic()
                if log is not None and now >= next_log:
                    pid = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
                    log(f"waiting for store entry {self.final.parent.name}/{self.final.name}: another "
                        f"run (PID {pid}) is writing it ({now - t0:.0f} s so far)")
                    next_log = now + LOCK_WAIT_LOG_SECONDS
                time.sleep(poll)
        except BaseException:
            os.close(fd)
            raise
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is not None:
            fd, self._fd = self._fd, None
            os.close(fd)  # closing the last descriptor drops the flock

    def __enter__(self) -> EntryLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


@dataclass
class _Scope:
    locks: list[EntryLock]
    log: Callable[[str], None] | None
    work: list[Path]


_scope: contextvars.ContextVar[_Scope | None] = contextvars.ContextVar("ertchd_entry_scope", default=None)


@contextmanager
def entry_scope(log: Callable[[str], None] | None = None) -> Iterator[list[EntryLock]]:
    """The span of one stage: entry locks :func:`claim_dir` takes inside it are released when it
    ends, whether the stage returned or failed, and a work folder it left empty is removed (one
    with finished parts stays for the next writer to adopt).  ``log`` gets the lines about
    waiting and reuse."""
    scope = _Scope([], log, [])
    token = _scope.set(scope)
    try:
        yield scope.locks
    finally:
        _scope.reset(token)
        for work in scope.work:
            try:
                work.rmdir()  # only if empty
            except OSError:
                pass
        for lock in reversed(scope.locks):
            lock.release()


def locked_stage(fn: Callable[..., FileRef], log: Callable[[], Callable[[str], None]] | None = None,
                 ) -> Callable[..., FileRef]:
    """Wrap a stage function: run it in an :func:`entry_scope`, and return the reused entry
    when its :func:`claim_dir` finds the entry complete (:class:`EntryComplete`).

    ``log`` (optional) returns the function for lines about waiting and reuse; it is called
    when the stage starts, so it can return the run's logger.
    """

    @functools.wraps(fn)
    def stage(*args: Any, **kwargs: Any) -> FileRef:
        with entry_scope(log() if log is not None else None):
            try:
                return fn(*args, **kwargs)
            except EntryComplete as done:
                return done.ref

    return stage


def _manifest(final: Path) -> Path:
    return final.with_name(f".{final.name}.json")


def complete_entry(final: str | os.PathLike) -> FileRef | None:
    """The entry's reference if it was published (:func:`publish_dir`) and is unchanged since;
    None if it is missing, unfinished, from before manifests, or damaged."""
    final = Path(final)
    try:
        recorded = json.loads(_manifest(final).read_text())["sha256"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if not final.exists():
        return None
    ref = FileRef.of(final)
    return ref if ref.sha256 == recorded else None


def claim_dir(final: str | os.PathLike, resume: bool = False) -> Path:
    """Become the one writer of store entry ``final`` and get this run's own work folder.

    1. Take the entry's :class:`EntryLock` (waiting while another run writes the entry); it
       is held until the enclosing :func:`entry_scope` (the stage) ends.
    2. If the entry is complete and intact (:func:`complete_entry`), raise
       :class:`EntryComplete`: the stage returns that entry (another run made it meanwhile).
    3. For an object store, if it holds the entry (made on another machine), download it
       (:func:`fetch_entry`), publish it here and raise :class:`EntryComplete`.
    4. Otherwise return an empty folder ``.<key>.<run>.partial`` beside ``final``, unique to
       this call.  With ``resume``, the partial folder a killed run left (the newest, if
       several) becomes this folder, so finished parts are kept; other leftovers are removed
       (no live run can be writing them: it would hold the lock).

    Raises
    ------
    RuntimeError
        Outside an :func:`entry_scope` (stage tasks get one from :func:`locked_stage`).
    """
    final = Path(final)
    scope = _scope.get()
    if scope is None:
        raise RuntimeError(f"claim_dir({final}) outside a stage: wrap the stage with locked_stage")
    scope.locks.append(EntryLock(final, log=scope.log).acquire())
    done = complete_entry(final)
    if done is not None:
        if (log := scope.log) is not None:
            log(f"store entry {final.parent.name}/{final.name} was completed by another run; reusing it")
        raise EntryComplete(done)
    mine = final.with_name(f".{final.name}.{os.getpid()}-{uuid.uuid4().hex[:8]}.partial")
    # ".<key>.partial" and ".<key>.<pid>.tmp" are the work folders of earlier versions; ".old"
    # is an entry a killed publish_dir had moved aside.
    leftovers = sorted((p for p in final.parent.glob(f".{final.name}.*") if p.is_dir()
                        and p.name.endswith((".partial", ".tmp", ".old"))),
                       key=lambda p: p.stat().st_mtime)
    if resume:
        partials = [p for p in leftovers if p.name.endswith(".partial")]
        if partials:
            partials[-1].rename(mine)
            leftovers.remove(partials[-1])
    for p in leftovers:
        shutil.rmtree(p, ignore_errors=True)
    mine.mkdir(parents=True, exist_ok=True)
    scope.work.append(mine)
    fetched = _fetch_for_claim(final, mine)  # an object store's copy, made by another machine's run
    if fetched is not None:
        if (log := scope.log) is not None:
            log(f"store entry {final.parent.name}/{final.name} was fetched from the object store")
        raise EntryComplete(FileRef.of(publish_dir(fetched, final)))
    return mine


def _fetch_for_claim(final: Path, mine: Path) -> Path | None:
    """The object store's copy of ``final`` downloaded into a work folder (``mine`` if it is
    empty, else a new one, and ``mine``'s adopted parts are dropped); None if there is none."""
    if _object_location(final) is None:
        return None
    target = mine if not any(mine.iterdir()) else final.with_name(
        f".{final.name}.{os.getpid()}-{uuid.uuid4().hex[:8]}.partial")
    target.mkdir(parents=True, exist_ok=True)
    if fetch_entry(final, target):
        if target != mine:
            shutil.rmtree(mine, ignore_errors=True)
        return target
    if target != mine:
        shutil.rmtree(target, ignore_errors=True)
    return None


fresh_dir = claim_dir
"""The name stages used before :func:`claim_dir` (which it now is, lock included)."""


def publish_dir(tmp: Path, final: Path) -> Path:
    """Move a completed work folder onto ``final`` and record its digest in the manifest.

    Call while holding the entry (:func:`claim_dir`).  For an object store, the entry is then
    uploaded (:func:`upload_entry`).  An older ``final`` (a damaged entry
    being recomputed) is renamed aside and removed after the new one is in place: readers
    that opened its files keep reading them, and the entry is missing only between two
    renames rather than for a whole ``rmtree``.
    """
    tmp, final = Path(tmp), Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    old = None
    if final.exists():
        old = final.with_name(f".{final.name}.{os.getpid()}-{uuid.uuid4().hex[:8]}.old")
        final.rename(old)
    tmp.rename(final)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    manifest = _manifest(final)
    part = manifest.with_name(f"{manifest.name}.{os.getpid()}-{uuid.uuid4().hex[:8]}.tmp")
    part.write_text(json.dumps({"sha256": sha256_path(final)}))
    os.replace(part, manifest)
    upload_entry(final)  # the shared copy, for an object store (nothing otherwise)
    return final


SMALL_FILE_BYTES = 16 << 20
"""Files up to this size are copied into run folders when the file system cannot reflink;
larger ones are hard-linked and made read-only (store and run share the inode)."""
_FICLONE = 0x40049409  # ioctl FICLONE (Linux): share the blocks, copy on write


def place_file(src: Path, dst: Path) -> str:
    """Put one store file into a run folder with copy-on-write semantics.

    A reflink where the file system supports it (btrfs, XFS, ...); otherwise a copy for
    files up to :data:`SMALL_FILE_BYTES`, and a read-only hard link for larger ones.  No way
    lets a later change of the store file (bit rot, a recompute writing in place) alter an
    earlier run's copy silently: copies are independent, and a read-only link cannot be
    written through by accident; ``ertchd verify RUN`` finds any difference.

    Returns
    -------
    str
        ``"reflink"``, ``"copy"`` or ``"link"``.
    """
    src, dst = Path(src), Path(dst)
    with open(src, "rb") as fin:
        try:
            fout = open(dst, "xb")
        except FileExistsError:
            raise FileExistsError(f"{dst} exists") from None
        with fout:
            try:
                import fcntl

                fcntl.ioctl(fout.fileno(), _FICLONE, fin.fileno())
                shutil.copystat(src, dst)
                return "reflink"
            except (OSError, ImportError):
                pass
            if src.stat().st_size <= SMALL_FILE_BYTES:
                shutil.copyfileobj(fin, fout, 1 << 20)
                fout.close()
                shutil.copystat(src, dst)
                return "copy"
    dst.unlink()
    os.chmod(src, 0o444)  # both names see this inode: neither may be written through
    try:
        os.link(src, dst)
        return "link"
    except OSError:
        shutil.copy2(src, dst)
        return "copy"


def output_files(ref: FileRef) -> list[str]:
    """Relative paths of the files of a stage output (``""`` for a single file)."""
    src = Path(ref.path)
    if src.is_file():
        return [""]
    return sorted(str(f.relative_to(src)) for f in src.rglob("*") if f.is_file())


def materialize(ref: FileRef, target: Path) -> Path:
    """Place a stage output into a fresh location (no existing file is replaced); see
    :func:`place_file`.  Run folders use :func:`flows._rundir.publish_run`, which knows
    which existing files the tool may replace."""
    src = Path(ref.path)
    target = Path(target)
    for rel in output_files(ref):
        s, d = (src, target) if rel == "" else (src / rel, target / rel)
        d.parent.mkdir(parents=True, exist_ok=True)
        place_file(s, d)
    return target


# ---------------------------------------------------------------------------- object stores
# A store given by an fsspec URL other than file:// (s3://bucket/ertchd, gs://..., memory://
# in tests) has no flock and no rename.  The stages still write with local tools (PyBullet,
# Parquet, Rerun, MCAP), so each machine keeps a local cache of the store (local_root) in
# which everything above works as on one machine, and the object store is the shared copy:
#
# * publish: a finished entry is uploaded below a prefix unique to this writer,
#   <stage>/<key>/<token>/, and then the manifest <stage>/<key>.json naming that prefix and
#   every file's SHA-256 is written, last: the manifest is the completion marker, and an
#   object PUT is all or nothing, so a reader sees a complete entry or none.
# * first writer wins: a writer that finds a manifest already there (before uploading, or
#   after, when another run finished first) keeps that entry and deletes its own upload.  Two
#   writers that both find none and both finish write their manifests one after the other;
#   each names a complete prefix, and entries are content-addressed by their inputs, so
#   either one is right (only the Rerun recordings' bytes differ); the other prefix is left
#   behind, unreferenced.
# * fetch: a stage whose entry is missing from the local cache downloads the object store's
#   copy (every file checked against the manifest) instead of computing it.
# * trials: each finished chunk is one Parquet part, uploaded as one object
#   (<stage>/<key>/part-<digest>.parquet, named by its trial keys); the run reads them back
#   into its local cache for the report.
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
    home = Path(os.environ.get("ERTCHD_HOME", ".ertchd")).absolute()
    return home / STORE_CACHE / hashlib.sha256(address.encode()).hexdigest()[:16]


def _object_location(local: Path, address: str | None = None) -> tuple[Any, str, str] | None:
    """(file system, root, relative path) of a local-cache path of the configured object
    store; None for a store on a file system or a path outside the cache."""
    address = address or os.environ.get("ERTCHD_STORE", "")
    if not address or not is_object_store(address):
        return None
    try:
        rel = Path(local).absolute().relative_to(local_root(address))
    except ValueError:
        return None
    fs, root = store_fs(address)
    return fs, root, rel.as_posix()


def _remote_manifest(fs: Any, root: str, rel: str) -> dict[str, Any] | None:
    try:
        doc = json.loads(fs.cat_file(f"{root}/{rel}.json"))
        if isinstance(doc.get("prefix"), str) and isinstance(doc.get("files"), dict):
            return doc
    except (FileNotFoundError, ValueError, KeyError, AttributeError):
        pass
    return None


def upload_entry(final: str | os.PathLike, address: str | None = None) -> str | None:
    """Publish a finished local-cache entry to the object store (see the comment above).

    Returns
    -------
    str or None
        The URL path of the entry's files in the object store (the prefix the manifest
        names, possibly another writer's), None when the store is not an object store.
    """
    final = Path(final)
    where = _object_location(final, address)
    if where is None:
        return None
    fs, root, rel = where
    existing = _remote_manifest(fs, root, rel)
    if existing is not None:
        return f"{root}/{rel}/{existing['prefix']}"
    token = uuid.uuid4().hex[:16]
    prefix = f"{root}/{rel}/{token}"
    if not final.is_dir():
        raise ValueError(f"{final}: store entries are folders")
    files = {}
    for name in output_files(FileRef.of(final)):
        files[name] = sha256_path(final / name)
        fs.put_file(str(final / name), f"{prefix}/{name}")
    existing = _remote_manifest(fs, root, rel)
    if existing is not None:  # another writer finished first: its entry stands
        fs.rm(prefix, recursive=True)
        return f"{root}/{rel}/{existing['prefix']}"
    fs.pipe_file(f"{root}/{rel}.json", json.dumps({"prefix": token, "sha256": sha256_path(final),
                                                   "files": files}).encode())
    return prefix


def fetch_entry(final: str | os.PathLike, work: str | os.PathLike, address: str | None = None) -> bool:
    """Download the object store's copy of entry ``final`` into the empty folder ``work``.

    Returns
    -------
    bool
        True when the object store has the entry complete and every file matched its
        manifest; False (``work`` emptied again) otherwise.
    """
    final, work = Path(final), Path(work)
    where = _object_location(final, address)
    if where is None:
        return False
    fs, root, rel = where
    doc = _remote_manifest(fs, root, rel)
    if doc is None:
        return False
    prefix = f"{root}/{rel}/{doc['prefix']}"
    try:
        for name, digest in doc["files"].items():
            dst = work / name
            dst.parent.mkdir(parents=True, exist_ok=True)
            fs.get_file(f"{prefix}/{name}", str(dst))
            if sha256_path(dst) != digest:
                raise ValueError(name)
    except (OSError, ValueError):
        shutil.rmtree(work, ignore_errors=True)
        work.mkdir(parents=True, exist_ok=True)
        return False
    return True


def shared_location(local: str | os.PathLike, address: str | None = None) -> str:
    """Where a Dask worker on another machine finds a file or folder of the local cache.

    A path below a store on a file system is itself (every node mounts the store at the
    same path).  For an object store: the URL of the published copy of a file of an entry
    (``<stage>/<key>/<token>/<file>``), or of a trial folder (``<stage>/<key>``).
    """
    local = Path(local)
    where = _object_location(local, address)
    if where is None:
        return str(local)
    fs, root, rel = where
    parts = rel.split("/")
    if len(parts) > 2:  # a file of a published entry
        doc = _remote_manifest(fs, root, "/".join(parts[:2]))
        if doc is None:
            raise FileNotFoundError(f"{local} is not published in the object store")
        rel = "/".join([*parts[:2], doc["prefix"], *parts[2:]])
    return fs.unstrip_protocol(f"{root}/{rel}")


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
        if not (local / name).exists():
            tmp = local / f".{name}.tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}"
            fs.get_file(remote, str(tmp))
            os.replace(tmp, local / name)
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

    fields = ("human_databases", "rrtc_databases", "gmr_models")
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
