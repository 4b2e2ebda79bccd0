"""Checks with the ``rerun`` command-line tool installed with rerun-sdk.

``rerun rrd verify`` loads an ``.rrd`` the way the viewer does; ``rerun mcap convert`` turns an
MCAP file into an ``.rrd`` (Foxglove protobuf schemas become Rerun archetypes, other channels
are kept as reflected or raw messages); ``rerun rrd print`` lists the chunks per entity.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

from ertchd._io import atomic_path

__all__ = ["RerunToolError", "convert_mcap", "rerun_cli", "rrd_entities", "verify_rrd"]

_TIMEOUT_S = 300
_CHUNK_LINE = re.compile(r"^Chunk\(\S+\) with \d+ rows \([^)]*\) - (?P<entity>.+?) - "
                         r"data columns: \[(?P<cols>[^\]]*)\]")


class RerunToolError(RuntimeError):
    """The ``rerun`` tool failed; the message holds its command line and output."""


def rerun_cli() -> list[str]:
    """The command that runs the ``rerun`` CLI of this environment.

    The ``rerun`` script beside the running interpreter, else the one on ``PATH``, else
    ``python -m rerun``.
    """
    local = Path(sys.executable).with_name("rerun")
    if local.is_file() and os.access(local, os.X_OK):
        return [str(local)]
    found = shutil.which("rerun")
    if found:
        return [found]
    return [sys.executable, "-m", "rerun"]


def _run(args: Sequence[str], what: str) -> str:
    cmd = [*rerun_cli(), *args]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=_TIMEOUT_S, check=False,
                              stdin=subprocess.DEVNULL)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise RerunToolError(f"{what}: could not run {' '.join(cmd)}: {exc}") from exc
    output = (proc.stdout + proc.stderr).strip()
    if proc.returncode != 0:
        raise RerunToolError(f"{what} failed (exit {proc.returncode}): {' '.join(cmd)}\n{output}")
    return output


def verify_rrd(path: str | os.PathLike) -> str:
    """Run ``rerun rrd verify path``; raise :class:`RerunToolError` with its output on failure.

    Returns the tool's output (e.g. "1 file verified without error.").
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no such .rrd file: {path}")
    return _run(["rrd", "verify", str(path)], f"rerun rrd verify {path}")


def convert_mcap(mcap_path: str | os.PathLike, rrd_path: str | os.PathLike, *,
                 application_id: str | None = None, recording_id: str | None = None,
                 timeline_type: str = "duration") -> Path:
    """Convert an MCAP file to ``.rrd`` with ``rerun mcap convert`` (written atomically).

    ``timeline_type="duration"`` (default) shows the MCAP log times as durations from 0, which
    suits this project's relative time stamps; "timestamp" reads them as Unix time.
    Returns the ``.rrd`` path; raises :class:`RerunToolError` with the tool's output on failure.
    """
    mcap_path, rrd_path = Path(mcap_path), Path(rrd_path)
    if not mcap_path.is_file():
        raise FileNotFoundError(f"no such .mcap file: {mcap_path}")
    extra = ["--timeline-type", timeline_type]
    if application_id:
        extra += ["--application-id", application_id]
    if recording_id:
        extra += ["--recording-id", recording_id]
    with atomic_path(rrd_path) as tmp:
        _run(["mcap", "convert", str(mcap_path), "-o", str(tmp), *extra], f"rerun mcap convert {mcap_path}")
    return rrd_path


def rrd_entities(path: str | os.PathLike, store: str = "Recording") -> dict[str, set[str]]:
    """Entity paths of an ``.rrd`` with their data columns, from ``rerun rrd print``.

    Parameters
    ----------
    store : {"Recording", "Blueprint"}
        Which store's entities: the logged data, or the blueprint (view layout) saved with it.
    """
    out: dict[str, set[str]] = {}
    kind, expect_kind = None, False
    for line in _run(["rrd", "print", str(path)], f"rerun rrd print {path}").splitlines():
        text = line.strip()
        if expect_kind:
            kind, expect_kind = text.rstrip(","), False
        elif text.startswith("store_id: StoreId("):
            expect_kind = True
        elif kind == store and (m := _CHUNK_LINE.match(text)):
            out.setdefault(m["entity"], set()).update(c for c in m["cols"].split() if c)
    return out
