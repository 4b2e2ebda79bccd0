"""The one decision on paths built from input data: a plain relative name inside its root.

Ids in a tracks table, entries of a run folder's marker, names in a manifest or a store index,
scene and take names all come from files someone else may have written.  Every path ertchd
builds from them to write or delete goes through :func:`safe_child`, so an id such as
``"/../../../tmp/victim"``, an entry ``"../../file"`` or a sub-folder replaced by a symlink to
a user's folder is refused with one line instead of reaching outside the run or the store.

This module sits below every other one: it imports nothing from ``ertchd``.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path, PurePosixPath

__all__ = ["UnsafePathError", "check_no_symlinks", "plain_name", "safe_child"]


class UnsafePathError(ValueError):
    """A path from input data that would leave its root or pass through a symlink."""


def check_no_symlinks(root: str | os.PathLike[str], path: str | os.PathLike[str], *, what: str) -> Path:
    """Refuse ``path`` (below ``root``) if any existing component after ``root`` is a symlink.

    Each component is checked with ``lstat`` (not ``stat``, which follows links); components
    that do not exist yet are fine (they will be created as real folders or files).

    Raises
    ------
    UnsafePathError
        Naming the symlink and the fix.
    """
    root, path = Path(root), Path(path)
    rel = path.relative_to(root)
    here = root
    for part in rel.parts:
        here = here / part
        try:
            mode = os.lstat(here).st_mode
        except FileNotFoundError:
            break  # nothing below a missing component exists either
        if stat.S_ISLNK(mode):
            raise UnsafePathError(f"{what}: {here} is a symlink; ertchd writes and deletes only real "
                                  f"files and folders below {root}: remove the symlink and rerun")
    return path


_FIX = "use a plain name of letters, digits, '-', '_' and '.'"


def plain_name(name: str | os.PathLike[str], *, what: str, nested: bool = True, fix: str = _FIX) -> str:
    """``name`` itself if it is a plain relative name (the rule of :func:`safe_child` without a
    root: for checking input data before anything is written).

    Raises
    ------
    UnsafePathError
        An empty or absolute name, a ``..`` or ``.`` or empty component, a NUL byte, a
        non-text name, or (``nested`` False) more than one component.
    """
    try:
        text = os.fspath(name)
    except TypeError:
        text = name  # type: ignore[assignment]
    if not isinstance(text, str):
        raise UnsafePathError(f"{what} {text!r} is not a text name; {fix}")
    reason = None
    if not text.strip():
        reason = "it is empty"
    elif "\0" in text:
        reason = "it holds a NUL byte"
    elif text.startswith(("/", "\\")) or Path(text).is_absolute():
        reason = "it is absolute"
    elif any(p in ("", ".", "..") for p in text.replace("\\", "/").split("/")):
        reason = "it has an empty, '.' or '..' part"
    elif not nested and len(PurePosixPath(text).parts) != 1:
        reason = "it has more than one part"
    if reason is not None:
        kind = "a single name" if not nested else "a relative path"
        raise UnsafePathError(f"{what} {text!r} is not {kind} ({reason}); {fix}")
    return text


def safe_child(root: str | os.PathLike[str], name: str | os.PathLike[str], *, what: str,
               nested: bool = True, fix: str = _FIX) -> Path:
    """``root / name`` if ``name`` is a plain relative name that stays inside ``root``.

    Parameters
    ----------
    root : path-like
        The folder the name is relative to (a run folder, the store, a take folder).  The root
        itself is the user's choice and is not checked.
    name : str or path-like
        The name from input data (``/``-separated when ``nested``).
    what : str
        What the name is, for the message (``"demo_id in tracks.parquet"``).
    nested : bool
        Allow ``a/b`` (a file below a sub-folder); False for a single component (an id).
    fix : str
        What the user should do about a bad name (the message's end).

    Returns
    -------
    pathlib.Path
        ``root / name``.

    Raises
    ------
    UnsafePathError
        One line naming the input and the fix: a name :func:`plain_name` refuses, or a
        symlink on the way (each existing component below ``root`` checked with ``lstat``).
    """
    text = plain_name(name, what=what, nested=nested, fix=fix)
    return check_no_symlinks(root, Path(root).joinpath(*PurePosixPath(text).parts), what=f"{what} {text!r}")
