"""The rule of every command's ``--out`` folder: a user's files are never replaced by accident.

``ertchd run`` keeps its own marker (``flows._rundir``: the run's profile and seed); the other
commands that write a folder (``ertchd demos``, ``ertchd experiences``, ``ertchd scenes``) keep
this one.  A folder may be written when it is

* new (it and any missing parents are created),
* empty, or
* written by the same command before: its :data:`OUT_MARKER` (``.ertchd-out.json``) names the
  command and lists every file it wrote there (``owned``).

Anything else (another command's folder, a folder of the user's own files, a run folder) is
refused with one line naming the folder and the fix; ``--force`` writes into it anyway.  Even
then only the files the command writes are replaced; nothing else in the folder is deleted.
Without ``--force`` a file in the way of an output that the marker does not list stops the
command before anything is written (:meth:`OutFolder.check_free`).

The marker lists the files a command is about to write before it writes them
(:meth:`OutFolder.claim`), so a command killed halfway still owns what it wrote.

This module imports nothing from ``ertchd`` but :mod:`ertchd._io`.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

from ertchd._io import atomic_write_json, list_folder

__all__ = ["OUT_MARKER", "OutFolder", "OutFolderError", "check_out_path", "open_out_folder"]

OUT_MARKER = ".ertchd-out.json"
"""A command's record of the files it wrote into its ``--out`` folder."""
MARKER_FORMAT = "ertchd-out/1"
_TOOL_NAMES = frozenset({OUT_MARKER})


class OutFolderError(ValueError):
    """An ``--out`` folder the command must not write into; one line naming it and the fix."""


def check_out_path(out: str | os.PathLike[str], hint: str = "--out") -> Path:
    """``out`` can be a folder: it is not a file, nor below one.  Returns it as a Path."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OutFolderError(f"{hint} {out} is a file, not a folder; choose a folder")
    blocker = next((p for p in out.parents if p.exists()), None)
    if blocker is not None and not blocker.is_dir():
        raise OutFolderError(f"{hint} {out}: {blocker} is a file, not a folder")
    return out


def _plain(rel: str) -> str:
    """A relative POSIX path inside the folder, or OutFolderError (a marker entry from disk)."""
    p = PurePosixPath(rel)
    if not rel or p.is_absolute() or ".." in p.parts or str(p) == ".":
        raise ValueError(f"{rel!r} is not a path inside the folder")
    return str(p)


@dataclass
class OutFolder:
    """A command's ``--out`` folder and what the command wrote there.

    Attributes
    ----------
    path : Path
    command : str
        The command, e.g. ``"demos"`` (``ertchd demos``).
    owned : set of str
        Relative POSIX paths of the files the command wrote there.
    force : bool
        Files in the way of an output may be replaced even if the command did not write them.
    """

    path: Path
    command: str
    owned: set[str] = field(default_factory=set)
    force: bool = False

    # -------------------------------------------------------------------------- the marker
    @staticmethod
    def read_marker(folder: Path) -> tuple[str, set[str]] | None:
        """``(command, owned)`` of the marker in ``folder``; None without one."""
        path = folder / OUT_MARKER
        if not path.is_file():
            return None
        try:
            d = json.loads(path.read_text(encoding="utf-8"))
            if d.get("format") != MARKER_FORMAT or not isinstance(d.get("command"), str):
                raise ValueError(f"format {d.get('format')!r}")
            return d["command"], {_plain(str(f)) for f in d.get("owned", [])}
        except (ValueError, TypeError, AttributeError, RecursionError, UnicodeDecodeError) as exc:
            raise OutFolderError(f"{path} is corrupt ({exc}); move the folder away or choose a "
                                 "new --out") from None

    def write_marker(self) -> None:
        """Write the marker atomically (temporary file + rename)."""
        atomic_write_json(self.path / OUT_MARKER, {"format": MARKER_FORMAT, "command": self.command,
                                                   "owned": sorted(self.owned)})

    # ----------------------------------------------------------------------------- writing
    def _is_owned(self, rel: str) -> bool:
        return rel in self.owned

    def in_the_way(self, outputs: Iterable[str]) -> list[str]:
        """Existing files at (or, for a folder output, below) ``outputs`` that the command did
        not write, sorted; folders the command writes as a whole end in ``/``."""
        blocked = []
        for out in outputs:
            rel = out.rstrip("/")
            target = self.path / rel
            if out.endswith("/") and target.is_dir():
                listing = list_folder(target)
                blocked += [f"{rel}/{f}" for f in (*listing.files, *listing.others)
                            if not self._is_owned(f"{rel}/{f}")]
            elif os.path.lexists(target) and not self._is_owned(rel):
                blocked.append(rel)
        return sorted(blocked)

    def check_free(self, outputs: Iterable[str]) -> None:
        """Refuse (without ``force``) when a file the command did not write is in the way of
        one of ``outputs``; nothing is changed."""
        if self.force:
            return
        blocked = self.in_the_way(outputs)
        if blocked:
            shown = ", ".join(blocked[:3]) + (", ..." if len(blocked) > 3 else "")
            raise OutFolderError(f"--out {self.path}: {shown} not written by `ertchd {self.command}` "
                                 "is in the way of its output; move it away, choose a new --out, or "
                                 "add --force to replace it")

    def claim(self, files: Iterable[str]) -> None:
        """Record ``files`` (relative) as the command's before writing them; creates the folder."""
        self.path.mkdir(parents=True, exist_ok=True)
        self.owned |= {_plain(Path(f).as_posix()) for f in files}
        self.write_marker()

    def claim_tree(self, rel: str) -> None:
        """Record every file now below ``rel`` (a folder the command just wrote)."""
        listing = list_folder(self.path / rel)
        self.claim(f"{rel}/{f}" for f in listing.files)

    def place_tree(self, tmp: Path, replaced: Iterable[str] = ()) -> list[str]:
        """Move every file below ``tmp`` to the same place below the folder.

        Files the command wrote before below the folders in ``replaced`` (e.g. an older
        ``recordings/``) that ``tmp`` does not hold again are removed: they are its stale
        outputs.  A file in the way that the command did not write stops before anything moves
        (unless ``force``).

        Returns
        -------
        list of str
            The relative paths placed, sorted.
        """
        new = list_folder(tmp).files
        self.check_free(new)
        self.claim(new)
        fresh = set(new)
        for folder in replaced:
            prefix = folder.rstrip("/") + "/"
            for stale in sorted(f for f in self.owned if f.startswith(prefix) and f not in fresh):
                (self.path / stale).unlink(missing_ok=True)
                self.owned.discard(stale)
        for rel in new:
            target = self.path / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            if target.is_dir() and not target.is_symlink():  # only with force: a folder in the way
                shutil.rmtree(target)
            os.replace(tmp / rel, target)
        self.write_marker()
        for folder in replaced:  # folders emptied of stale files
            _remove_empty_dirs(self.path / folder.rstrip("/"))
        return new


def _remove_empty_dirs(top: Path) -> None:
    if not top.is_dir() or top.is_symlink():
        return
    for dirpath, _, _ in sorted(os.walk(top), key=lambda x: -len(x[0])):
        try:
            os.rmdir(dirpath)
        except OSError:
            pass  # not empty: it holds files


def open_out_folder(out: str | os.PathLike[str], command: str, *, force: bool = False,
                    adopt: Iterable[str] | None = None) -> OutFolder:
    """Check ``out`` against the rule (module docstring), without writing anything.

    Parameters
    ----------
    out : path
    command : str
        The command writing it, e.g. ``"scenes"``.
    force : bool
        Write into a folder that is not new, empty or the command's own; files in the way of
        outputs are then replaced (others stay).
    adopt : iterable of str, optional
        For folders written before the marker existed: the files the command can tell it
        wrote (e.g. those a demonstrations manifest lists); given, a folder without a marker
        is the command's with these files.

    Returns
    -------
    OutFolder

    Raises
    ------
    OutFolderError
        ``out`` is a file or below one, holds another command's output, or holds other files.
    """
    path = check_out_path(out)
    folder = OutFolder(path, command, force=bool(force))
    if not path.exists():
        return folder
    marker = OutFolder.read_marker(path)
    if marker is not None:
        other, owned = marker
        if other == command:
            folder.owned = owned
            return folder
        if not force:
            raise OutFolderError(f"--out {path} holds the output of `ertchd {other}`, not of `ertchd "
                                 f"{command}`; choose a new folder, or add --force to write into it")
        return folder
    if adopt is not None:
        folder.owned = {_plain(Path(f).as_posix()) for f in adopt}
        return folder
    entries = sorted(p.name for p in path.iterdir() if p.name not in _TOOL_NAMES)
    if entries and not force:
        shown = ", ".join(entries[:3]) + (", ..." if len(entries) > 3 else "")
        raise OutFolderError(f"--out {path} is not empty ({shown}) and was not written by `ertchd "
                             f"{command}` ({OUT_MARKER} missing); choose a new or empty folder, or "
                             "add --force to write into it (only the files it writes are replaced)")
    return folder
