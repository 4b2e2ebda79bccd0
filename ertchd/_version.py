"""Which ertchd this is: the package version and, in a git checkout, the commit.

Light on purpose (the standard library only): ``ertchd --version`` and the run folder's record
(:mod:`flows._rundir`) ask it without importing the library.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

__all__ = ["git_commit", "version_line"]


def git_commit(root: str | os.PathLike[str] | None = None, timeout: float = 3.0) -> tuple[str, bool] | None:
    """``(commit, dirty)`` of the git checkout this package runs from, or None.

    Parameters
    ----------
    root : path, optional
        The folder that must be the top of a git work tree (default: the one holding the
        ``ertchd`` package).
    timeout : float
        Seconds each git call may take.

    Returns
    -------
    tuple of (str, bool) or None
        The commit's hash and whether tracked files differ from it; None when ``root`` is not
        the top of a git work tree (ertchd installed into site-packages, an archive), or git is
        missing or slower than ``timeout``.
    """
    # ertchd/_version.py -> the checkout
    root = Path(root).resolve() if root is not None else Path(__file__).resolve().parents[1]

    def git(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True,
                              timeout=timeout, check=False)

    try:
        top = git("rev-parse", "--show-toplevel")
        if top.returncode != 0 or Path(top.stdout.strip()).resolve() != root:
            return None
        head = git("rev-parse", "HEAD")
        if head.returncode != 0:
            return None
        status = git("status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.SubprocessError):
        return None
    return head.stdout.strip(), bool(status.returncode == 0 and status.stdout.strip())


def version_line(commit: tuple[str, bool] | None = None) -> str:
    """``ertchd 0.1.0 (git 1a2b3c4d5e6f, uncommitted changes)``, or without the parenthesis
    where the package is not a git checkout.  ``commit`` defaults to :func:`git_commit`."""
    from ertchd import __version__

    commit = git_commit() if commit is None else commit
    if not commit:
        return f"ertchd {__version__}"
    head, dirty = commit
    return f"ertchd {__version__} (git {head[:12]}" + (", uncommitted changes)" if dirty else ")")
