"""The resumable result store: trial rows in atomically written Parquet part files.

Every finished chunk of trials becomes one part file, written to a hidden temporary file beside
it and renamed into place, so a killed run leaves whole parts (and temporary files that
`ResultStore.clean` deletes) and restarts where it stopped without losing or repeating a trial.
"""

from __future__ import annotations

import hashlib
import os
import warnings
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import polars as pl

from ertchd._io import atomic_path, is_temp_name, remove_temps
from ertchd._watchdog import check_driver_alive

from ._schema import ROW_SCHEMA, conform, rows_frame

__all__ = ["ResultStore"]




class ResultStore:
    """Trial rows in a folder of Parquet part files, one per finished chunk.

    Parameters
    ----------
    folder : path
        Created if missing.

    Notes
    -----
    A part is named ``part-<16 hex digits of SHA-256 over the chunk's sorted keys>.parquet``
    and written to a hidden temporary file in the same folder that is renamed into place, so a
    reader sees either the whole part or none of it; re-running a chunk (e.g. a retried task)
    overwrites its part with the same name. Temporary files left by a kill are ignored by
    readers and deleted by `clean`. Rows whose key appears in several parts are kept once.
    One run at a time per folder: `clean` would delete the temporary files of a concurrent run.
    """

    def __init__(self, folder: str | os.PathLike[str]) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)

    def __repr__(self) -> str:
        return f"ResultStore({str(self.folder)!r})"

    def parts(self) -> list[Path]:
        """Finished part files, sorted by name."""
        return sorted(p for p in self.folder.glob("part-*.parquet") if not is_temp_name(p.name))

    def clean(self) -> list[Path]:
        """Delete temporary files left by an interrupted write; returns what was removed."""
        return remove_temps(self.folder)

    @staticmethod
    def part_name(keys: Iterable[str]) -> str:
        """File name of the part holding ``keys``."""
        digest = hashlib.sha256("\n".join(sorted(keys)).encode("utf-8")).hexdigest()[:16]
        return f"part-{digest}.parquet"

    def write(self, rows: Sequence[Mapping[str, Any]]) -> Path | None:
        """Validate ``rows`` and store them as one part atomically (None for no rows)."""
        df = rows_frame(rows)
        if df.height == 0:
            return None
        keys = df["key"].to_list()
        if len(set(keys)) != len(keys):
            raise ValueError("duplicate keys within one chunk")
        path = self.folder / self.part_name(keys)
        with atomic_path(path, durable=True) as tmp:
            df.write_parquet(tmp)
            check_driver_alive(f"trial part {path.name}")  # raising here removes tmp
        return path

    def _read(self, path: Path, columns: list[str] | None = None) -> pl.DataFrame | None:
        try:
            return pl.read_parquet(path, columns=columns)
        except Exception as exc:  # noqa: BLE001 - a damaged part must not stop a resume
            warnings.warn(f"skipping unreadable result part {path}: {exc}", RuntimeWarning, stacklevel=3)
            return None

    def done_keys(self) -> set[str]:
        """Keys of every stored trial."""
        keys: set[str] = set()
        for p in self.parts():
            df = self._read(p, ["key"])
            if df is not None:
                keys.update(df["key"].to_list())
        return keys

    def stored_specs(self) -> pl.DataFrame:
        """``key``, ``seed`` and ``time_limit_s`` of every stored trial (one row per key)."""
        cols = ["key", "seed", "time_limit_s"]
        frames = [df.select(cols) for p in self.parts() if (df := self._read(p, cols)) is not None]
        if not frames:
            return pl.DataFrame(schema={c: ROW_SCHEMA[c] for c in cols})
        return pl.concat(frames, how="vertical").unique(subset="key", keep="first", maintain_order=True)

    def table(self) -> pl.DataFrame:
        """All stored rows with `ROW_SCHEMA`, one per key, sorted by key."""
        frames = [conform(df, str(p)) for p in self.parts() if (df := self._read(p)) is not None]
        if not frames:
            return pl.DataFrame(schema=ROW_SCHEMA)
        return (
            pl.concat(frames, how="vertical")
            .unique(subset="key", keep="first", maintain_order=True)
            .sort("key")
        )
