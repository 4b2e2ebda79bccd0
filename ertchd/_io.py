"""Files: the one atomic writer and the one file digest of the library.

Digests (:func:`file_digest`, :func:`files_digest`, :func:`path_digest`) are SHA-256 of the
bytes as read from disk, a folder's as each file's relative path then its bytes: the store's
entries, a run's ``outputs.json``, the trial specs' names and the digests of the library's
source all hash files this one way, so the same file gives the same digest wherever it is
asked for.

Every output is written to a hidden temporary sibling and moved into place with
``os.replace``, so a reader sees the old file or the new one, never half of one, and a writer
that fails (or is interrupted) leaves nothing behind.  Temporary names are
``.{name}.tmp-{pid}-{random}.tmp``: hidden, never matched by a glob for the final suffix
(``*.rrd``, ``*.parquet``), and recognised by :func:`is_temp_name` (as are the hidden
``*.tmp``, ``*.partial`` and ``*.old`` folders of the folder writers) so that a clean-up after
a kill can remove them (:func:`remove_temps`, :func:`remove_leftovers`) and nothing publishes
them.

This module sits below every other one: it imports nothing from ``ertchd``.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import stat
import tempfile
import uuid
from collections.abc import Iterable, Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["FolderListing", "atomic_path", "atomic_write_json", "atomic_write_text", "file_digest",
           "file_kind", "files_digest", "is_temp_name", "list_folder", "path_digest", "remove_leftovers",
           "remove_temps", "replace_folder", "temp_sibling"]


def _umask() -> int:
    try:  # Linux: read it without changing it (os.umask is process-wide and racy)
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_LEFTOVER_ENDINGS = (".tmp", ".partial", ".old")


def is_temp_name(name: str) -> bool:
    """True for the hidden name of a writer's temporary file or folder: :func:`temp_sibling`'s
    ``.{name}.tmp-{pid}-{random}{suffix}``, and any hidden name ending in ``.tmp``, ``.partial``
    or ``.old`` (a demo folder being written, a store entry's work folder, a folder that
    :func:`replace_folder` moved aside) or starting ``.partial-``.  No output has such a name."""
    return name.startswith(".") and (".tmp-" in name or name.endswith(_LEFTOVER_ENDINGS)
                                     or name.startswith(".partial-"))


def temp_sibling(path: str | os.PathLike[str], *, keep_suffix: bool = False) -> Path:
    """Create an empty temporary file beside ``path`` and return its path.

    ``keep_suffix``: end the name with ``path``'s suffix instead of ``.tmp``, for writers that
    choose the format by it (OpenCV's ``imwrite`` and ``VideoWriter``, ``numpy.savez``).
    Parent folders are created.  The file gets the permissions a plain ``open(path, "w")``
    would give (``0o666 & ~umask``), not ``mkstemp``'s private 0600.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    suffix = path.suffix if keep_suffix and path.suffix else ".tmp"
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.tmp-{os.getpid()}-", suffix=suffix, dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~_umask())
    finally:
        os.close(fd)
    return Path(tmp)


@contextmanager
def atomic_path(path: str | os.PathLike[str], *, durable: bool = False,
                keep_suffix: bool = False) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; move it onto ``path`` if the block succeeds.

    Parameters
    ----------
    path : path-like
        Final destination.
    durable : bool
        Flush the file to disk (``fsync``) before the rename, so that a power cut cannot leave
        an empty file under the final name (benchmark results; recordings need not).
    keep_suffix : bool
        The temporary name ends with ``path``'s suffix (see :func:`temp_sibling`).

    Yields
    ------
    pathlib.Path
        The temporary file to write (it exists and is empty; writers may truncate it or write a
        new file under the same name).

    Notes
    -----
    On any exception (including ``KeyboardInterrupt``) the temporary file is deleted and the
    exception propagates; ``path`` is untouched.
    """
    tmp = temp_sibling(path, keep_suffix=keep_suffix)
    try:
        yield tmp
        if durable:
            with open(tmp, "rb+") as fh:
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str, *, durable: bool = False) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns the path."""
    with atomic_path(path, durable=durable) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def atomic_write_json(path: str | os.PathLike[str], obj: Any, *, indent: int = 1,
                      allow_nan: bool = False, durable: bool = False) -> Path:
    """Write ``obj`` as JSON to ``path`` atomically; returns the path.

    ``allow_nan=False`` by default: NaN and infinity are not JSON, and a reader in another
    language would refuse the file.
    """
    text = json.dumps(obj, indent=indent, allow_nan=allow_nan) + "\n"
    return atomic_write_text(path, text, durable=durable)


def replace_folder(tmp: str | os.PathLike[str], folder: str | os.PathLike[str]) -> Path:
    """Move the finished folder ``tmp`` onto ``folder``, replacing an old one.

    The old folder is first moved aside (``.{name}.{random}.old``) and deleted only after the
    new one is in place; if the move fails, the old folder is put back.
    """
    tmp, folder = Path(tmp), Path(folder)
    old = None
    if folder.exists():
        old = folder.with_name(f".{folder.name}.{uuid.uuid4().hex[:12]}.old")
        os.replace(folder, old)
    try:
        os.replace(tmp, folder)
    except BaseException:
        if old is not None:
            os.replace(old, folder)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return folder


def file_digest(path: str | os.PathLike[str], algorithm: str = "sha256") -> str:
    """Hex digest of a file's bytes (:func:`hashlib.file_digest`, read in blocks)."""
    with open(path, "rb") as fh:
        return hashlib.file_digest(fh, algorithm).hexdigest()


def files_digest(root: str | os.PathLike[str], files: Iterable[str | os.PathLike[str]]) -> str:
    """SHA-256 (hex) over ``files`` in the order given: each file's path relative to ``root``,
    then its bytes (read in blocks).

    The caller chooses and orders the files (sorted, for a digest independent of the listing
    order); :func:`path_digest` is the digest of a whole folder.
    """
    root = Path(root)
    h = hashlib.sha256()
    for f in files:
        f = Path(f)
        h.update(str(f.relative_to(root)).encode())
        with open(f, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    return h.hexdigest()


def path_digest(path: str | os.PathLike[str], skip: frozenset[str] = frozenset()) -> str:
    """SHA-256 (hex) of a file (:func:`file_digest`), or of a folder's files at every depth
    (:func:`files_digest`, sorted by path).

    Parameters
    ----------
    path : path
        A file or a folder.
    skip : frozenset of str
        Suffixes of files left out of a folder's digest (e.g. ``{".rrd"}``).
    """
    path = Path(path)
    if path.is_file():
        return file_digest(path)
    return files_digest(path, sorted(p for p in path.rglob("*") if p.is_file() and p.suffix not in skip))


def remove_temps(folder: str | os.PathLike[str]) -> list[Path]:
    """Delete the temporary files a killed writer left in ``folder``; returns what was removed."""
    removed = []
    for p in Path(folder).iterdir():
        if is_temp_name(p.name) and p.is_file():
            with suppress(FileNotFoundError):
                p.unlink()
                removed.append(p)
    return removed


def remove_leftovers(folder: str | os.PathLike[str]) -> list[Path]:
    """Delete, at every depth below ``folder``, the temporary files and folders
    (:func:`is_temp_name`) a killed writer left; returns what was removed.

    Symbolic links are not followed (a link with a temp name is itself removed).  A store
    entry's work folder goes through this before it is published, so a demo cut off while its
    video was being written never becomes part of an entry.
    """
    removed = []
    stack = [Path(folder)]
    while stack:
        with os.scandir(stack.pop()) as entries:
            for entry in entries:
                path = Path(entry.path)
                is_dir = entry.is_dir(follow_symlinks=False)
                if is_temp_name(entry.name):
                    with suppress(FileNotFoundError):
                        shutil.rmtree(path) if is_dir else path.unlink()
                        removed.append(path)
                elif is_dir:
                    stack.append(path)
    return sorted(removed)


_KINDS = ((stat.S_ISLNK, "a symbolic link"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"))


def file_kind(mode: int) -> str:
    """What an ``lstat`` mode is, in words: "a file", "a folder", "a FIFO", "a symbolic link"..."""
    if stat.S_ISREG(mode):
        return "a file"
    if stat.S_ISDIR(mode):
        return "a folder"
    return next((text for test, text in _KINDS if test(mode)), "not a regular file")


@dataclass
class FolderListing:
    """Everything below a folder, from :func:`list_folder`.

    Attributes
    ----------
    files : list of str
        Relative POSIX paths of the regular files, sorted.
    others : dict
        Relative path -> what it is ("a FIFO", "a symbolic link", ...) of every entry that is
        neither a regular file nor a folder; nothing of these was opened or followed.
    """

    files: list[str] = field(default_factory=list)
    others: dict[str, str] = field(default_factory=dict)


def list_folder(root: str | os.PathLike[str]) -> FolderListing:
    """Every entry below ``root`` by ``lstat``: regular files, and everything else by kind.

    Nothing is opened and no symbolic link is followed, so a FIFO, a device or a link to one
    cannot make a reader hang, and a link cannot lead the walk outside ``root``.
    """
    root = Path(root)
    out = FolderListing()
    stack = [Path()]
    while stack:
        rel = stack.pop()
        with os.scandir(root / rel) as entries:
            for entry in entries:
                sub = rel / entry.name
                mode = entry.stat(follow_symlinks=False).st_mode
                if stat.S_ISDIR(mode):
                    stack.append(sub)
                elif stat.S_ISREG(mode):
                    out.files.append(sub.as_posix())
                else:
                    out.others[sub.as_posix()] = file_kind(mode)
    out.files.sort()
    return out
