"""Stage outputs in a run folder: placed with copy-on-write semantics, listed, verified.

:func:`publish_run` places every stage output of a run into its folder (:func:`place_file`)
and lists every file with its SHA-256 in :data:`OUTPUTS_NAME`; :func:`verify_run`
(``ertchd verify``) checks the folder against that list.  Only files the folder's marker
(:class:`~flows._rundir.RunMarker`) records as written by ertchd are ever replaced.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import stat
from pathlib import Path
from typing import Any

from ertchd._io import atomic_write_json, file_kind, list_folder, path_digest
from flows._refs import output_files
from flows._rundir import LOCK_NAME, RUN_MARKER, RunFolderError, RunMarker, owned_paths

OUTPUTS_NAME = "outputs.json"
"""Every stage's output (path + SHA-256), the files of the run folder and their SHA-256."""
SMALL_FILE_BYTES = 16 << 20
"""Files up to this size are copied into run folders when the file system cannot reflink;
larger ones are hard-linked and made read-only (store and run share the inode)."""
MAX_MANIFEST_BYTES = 256 << 20
"""Largest ``outputs.json`` :func:`verify_run` reads (the paper profile's is a few MB)."""
_FICLONE = 0x40049409  # ioctl FICLONE (Linux): share the blocks, copy on write


def place_file(src: Path, dst: Path) -> str:
    """Put one store file into a run folder with copy-on-write semantics.

    A reflink where the file system supports it (btrfs, XFS, ...); otherwise a copy for
    files up to :data:`SMALL_FILE_BYTES`, and a read-only hard link for larger ones.  No way
    lets a later change of the store file (bit rot, a recompute writing in place) alter an
    earlier run's copy silently: copies are independent, and a read-only link cannot be
    written through by accident; ``ertchd verify RUN`` finds any difference.  A copy that
    fails (a full disk) removes what it had written: no half-copied file stays under ``dst``.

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
        try:
            return _fill(fin, fout, src, dst)
        except BaseException:  # a full disk, a kill: no half-copied file under the final name
            fout.close()
            dst.unlink(missing_ok=True)
            raise


def _fill(fin: Any, fout: Any, src: Path, dst: Path) -> str:
    """The body of :func:`place_file` once ``dst`` is created (as ``fout``, closed here)."""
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


# ----------------------------------------------------------------------------- verification
def _read_manifest(run_dir: Path) -> dict[str, Any]:
    """``outputs.json`` of ``run_dir`` as a dict with ``outputs`` (and ``files`` when listed),
    checked for shape; never opens anything but a regular file."""
    path = run_dir / OUTPUTS_NAME
    try:
        st = path.lstat()
    except FileNotFoundError:
        raise RunFolderError(f"{run_dir} has no {OUTPUTS_NAME}: not a finished ertchd run") from None
    if not stat.S_ISREG(st.st_mode):
        raise RunFolderError(f"{path} is {file_kind(st.st_mode)}, not a file; a run writes "
                             f"{OUTPUTS_NAME} as a regular file: rerun the same command")
    if st.st_size > MAX_MANIFEST_BYTES:
        raise RunFolderError(f"{path} is {st.st_size} bytes, more than a run writes "
                             f"({MAX_MANIFEST_BYTES >> 20} MiB); rerun the same command")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except RecursionError:
        raise RunFolderError(f"{path} is corrupt (nested too deeply); rerun the same command "
                             "to write it again") from None
    except (ValueError, UnicodeDecodeError) as exc:
        raise RunFolderError(f"{path} is corrupt ({exc}); rerun the same command") from None
    outputs = doc.get("outputs") if isinstance(doc, dict) else None
    if not isinstance(outputs, dict):
        raise RunFolderError(f"{path} is corrupt (no 'outputs' object); rerun the same command")
    files = doc.get("files")
    if "files" in doc:
        if not isinstance(files, dict) or not all(
                isinstance(k, str) and isinstance(v, str) for k, v in files.items()):
            raise RunFolderError(f"{path} is corrupt ('files' is not an object of path: SHA-256); "
                                 "rerun the same command")
        if not files:
            raise RunFolderError(f"{path}: the manifest lists no files, so nothing can be "
                                 "checked; rerun the same command to write it again")
        outside = next((k for k in files if Path(k).is_absolute() or ".." in Path(k).parts
                        or k in ("", ".")), None)
        if outside is not None:
            raise RunFolderError(f"{path} is corrupt (it lists {outside!r}, not a path inside the "
                                 "run folder); rerun the same command")
    return doc


def verify_run(run_dir: str | os.PathLike) -> tuple[int, list[str]]:
    """Check a whole run folder against its ``outputs.json``.

    Every file listed must be there as a regular file with its SHA-256; every regular file of
    the folder must be listed (besides ``outputs.json`` and the run's marker and lock), so a
    file added later (a forged trial part that would change the statistics) is found; an entry
    that is not a regular file (a FIFO, a device, a symbolic link) is reported without being
    opened or followed.

    Parameters
    ----------
    run_dir : path-like

    Returns
    -------
    n_checked : int
        Files (or, for an ``outputs.json`` without a file list, stage outputs) checked.
    problems : list of str
        One line per missing, changed, extra or irregular entry; empty when the folder is
        intact.

    Raises
    ------
    RunFolderError
        Not a folder, or no readable ``outputs.json``: missing, not a regular file, corrupt
        (not JSON, nested too deeply, an entry outside the folder), or one that lists no files.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise RunFolderError(f"{run_dir} is not a folder")
    doc = _read_manifest(run_dir)
    listing = list_folder(run_dir)
    problems = [f"not a regular file: {rel} ({kind}; a run writes only regular files)"
                for rel, kind in sorted(listing.others.items())]
    irregular = set(listing.others)
    present = set(listing.files)
    files = doc.get("files")
    if files is not None:
        for rel, digest in sorted(files.items()):
            key = Path(rel).as_posix()
            if key in irregular:
                continue  # reported above
            if key not in present:
                problems.append(f"missing: {rel}")
            elif path_digest(run_dir / key) != digest:
                problems.append(f"changed: {rel} (SHA-256 differs from {OUTPUTS_NAME})")
        listed = {Path(rel).as_posix() for rel in files} | {OUTPUTS_NAME, RUN_MARKER, LOCK_NAME}
        problems += [f"extra: {rel} (not listed in {OUTPUTS_NAME}; remove it or rerun the run)"
                     for rel in sorted(present - listed)]
        return len(files), problems
    outputs = doc["outputs"]
    for name, ref in sorted(outputs.items()):  # outputs.json written before the file list existed
        target = run_dir / name
        if any(k == name or k.startswith(f"{name}/") for k in irregular):
            continue
        if not target.exists():
            problems.append(f"missing: {name}")
        elif path_digest(target) != (ref.get("sha256") if isinstance(ref, dict) else None):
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
    run_dir = Path(run_dir)
    marker = RunMarker.read(run_dir)
    if marker is None:
        raise RunFolderError(f"{run_dir} has no {RUN_MARKER}: open it with open_run_dir first")
    owned = set(marker.owned)
    sources: dict[str, Path] = {}
    for name, ref in refs.items():
        for rel in output_files(ref):
            sources[f"{name}/{rel}" if rel else name] = Path(ref.path) / rel if rel else Path(ref.path)
    # Every path written or deleted below, checked before anything changes (a name from a
    # marker or a store listing, a sub-folder replaced by a symlink).
    owned_paths(run_dir, [*sources, OUTPUTS_NAME, *owned], what="output")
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
    files = {rel: path_digest(run_dir / rel) for rel in sorted(sources)}
    doc = {"outputs": {k: dataclasses.asdict(v) for k, v in refs.items()}, "stages": states, "files": files}
    atomic_write_json(run_dir / OUTPUTS_NAME, doc, allow_nan=True)
    marker.owned = sorted(set(sources) | {OUTPUTS_NAME})
    marker.write(run_dir)
    return files
