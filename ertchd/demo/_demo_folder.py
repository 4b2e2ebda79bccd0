"""A demonstrations folder on disk: its manifest, its per-demo folders, and reading it back.

The layout, shared by the demonstrations stage (:func:`ertchd.demo.record_demonstrations`) and
a user's imported demonstrations (:func:`ertchd.demo.import_user_demonstrations`)::

    <out_dir>/
      manifest.json        format, task, channel, seed, settings, demos with sha256 of files
      <demo_id>/           one folder per demo
        demo.json          the demo's entry and the settings fingerprint it was made with
        tracks.parquet     the tracks (plus the producer's other files: truth, camera, video)

Atomic and verifiable: a demo is produced in a temporary folder and renamed into place
(:func:`write_demo_folder`), so nothing half-written stays; a folder whose ``demo.json`` has
the same settings fingerprint and whose files match their sha256 is complete and can be
skipped (:func:`existing_entry`). :func:`load_demonstrations` reads a folder back (checking
every file against the manifest), :func:`tracking_error_table` compares its tracks with the
ground truth.
"""

from __future__ import annotations

import json
import os
import shutil
import uuid
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import polars as pl

from ertchd._io import atomic_write_json, file_digest, replace_folder
from ertchd._paths import safe_child

from ._track_arrays import DemoArrays, demo_arrays
from ._tracker import tracking_error
from ._tracks import DemoDataError, read_tracks, read_truth

__all__ = [
    "DEMO_META_NAME",
    "FORMAT",
    "MANIFEST_NAME",
    "DemoEntry",
    "DemoManifest",
    "Demonstrations",
    "existing_entry",
    "folder_hashes",
    "load_demonstrations",
    "tracking_error_table",
    "write_demo_folder",
]

MANIFEST_NAME = "manifest.json"
DEMO_META_NAME = "demo.json"
FORMAT = "ertchd-demos/1"


# --------------------------------------------------------------------------------------------
# Manifest
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DemoEntry:
    """One demo of a manifest.

    Attributes
    ----------
    demo_id : str
    target, trial : int
    folder : str
        Folder name relative to the output folder.
    duration : float
        Demo duration (s).
    n_samples : int
        Tracks time stamps (mocap samples or video frames).
    gaps : dict[str, int]
        Gap count per tracked joint (rgb: markers not found; mocap: 0).
    min_clearance : float
        Smallest held-object clearance (m) of the ground-truth hand in the nominal scene.
    files : dict[str, str]
        File name -> sha256 (hex) of every file of the demo except ``demo.json``.
    """

    demo_id: str
    target: int
    trial: int
    folder: str
    duration: float
    n_samples: int
    gaps: dict[str, int]
    min_clearance: float
    files: dict[str, str]

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> DemoEntry:
        """Inverse of :func:`dataclasses.asdict`."""
        return cls(
            str(d["demo_id"]), int(d["target"]), int(d["trial"]), str(d["folder"]), float(d["duration"]),
            int(d["n_samples"]), {str(k): int(v) for k, v in d["gaps"].items()}, float(d["min_clearance"]),
            {str(k): str(v) for k, v in d["files"].items()},
        )


@dataclass(frozen=True)
class DemoManifest:
    """The manifest of a demonstrations folder (``manifest.json``).

    Attributes
    ----------
    path : pathlib.Path
        The output folder.
    task, channel : str
    seed : int
        The one seed all randomness flows from.
    trials_per_target : int
    targets : tuple[int, ...]
    settings : dict
        Settings fingerprint (rates, durations, camera and render settings for rgb).
    demos : tuple[DemoEntry, ...]
        In (target, trial) order.
    complete : bool
        False while a run is in progress (or was interrupted).
    n_written, n_skipped : int
        Demos produced / found complete by the call that wrote the manifest.
    """

    path: Path
    task: str
    channel: str
    seed: int
    trials_per_target: int
    targets: tuple[int, ...]
    settings: dict[str, Any]
    demos: tuple[DemoEntry, ...] = ()
    complete: bool = True
    n_written: int = 0
    n_skipped: int = 0

    @property
    def min_clearance(self) -> float:
        """Smallest ground-truth clearance over all demos (m); inf without demos."""
        return min((d.min_clearance for d in self.demos), default=float("inf"))

    @property
    def total_gaps(self) -> int:
        """Gap rows over all demos and joints."""
        return sum(sum(d.gaps.values()) for d in self.demos)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable form (without ``path``)."""
        return {
            "format": FORMAT,
            "task": self.task,
            "channel": self.channel,
            "seed": self.seed,
            "trials_per_target": self.trials_per_target,
            "targets": list(self.targets),
            "settings": self.settings,
            "complete": self.complete,
            "n_written": self.n_written,
            "n_skipped": self.n_skipped,
            "n_demos": len(self.demos),
            "min_clearance": self.min_clearance if self.demos else None,
            "demos": [asdict(d) for d in self.demos],
        }

    @classmethod
    def load(cls, out_dir: str | os.PathLike) -> DemoManifest:
        """Read ``out_dir/manifest.json``.

        Raises
        ------
        FileNotFoundError
            No manifest.
        DemoDataError
            Corrupt or foreign manifest.
        """
        out_dir = Path(out_dir)
        path = out_dir / MANIFEST_NAME
        if not path.is_file():
            raise FileNotFoundError(f"no demonstrations manifest in {out_dir} ({MANIFEST_NAME} missing)")
        try:
            d = json.loads(path.read_text())
            if d.get("format") != FORMAT:
                raise DemoDataError(f"{path}: not an {FORMAT} manifest (format {d.get('format')!r})")
            return cls(
                out_dir, str(d["task"]), str(d["channel"]), int(d["seed"]), int(d["trials_per_target"]),
                tuple(int(t) for t in d["targets"]), dict(d["settings"]),
                tuple(DemoEntry.from_dict(e) for e in d["demos"]), bool(d["complete"]),
                int(d.get("n_written", 0)), int(d.get("n_skipped", 0)),
            )
        except DemoDataError:
            raise
        except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError, ValueError,
                AttributeError) as exc:
            raise DemoDataError(f"{path}: corrupt manifest ({type(exc).__name__}: {exc})") from exc


# --------------------------------------------------------------------------------------------
# Files: hashing and atomic writes
# --------------------------------------------------------------------------------------------
def folder_hashes(folder: Path) -> dict[str, str]:
    """File name -> sha256 (hex) of every file of a demo folder except ``demo.json``."""
    return {p.name: file_digest(p) for p in sorted(folder.iterdir())
            if p.is_file() and p.name != DEMO_META_NAME}


def existing_entry(folder: Path, settings: dict[str, Any]) -> DemoEntry | None:
    """The entry of a complete, unchanged demo folder made with ``settings``, else None."""
    meta = folder / DEMO_META_NAME
    if not meta.is_file():
        return None
    try:
        d = json.loads(meta.read_text())
        if d.get("settings") != json.loads(json.dumps(settings)):  # tuples are lists in JSON
            return None
        entry = DemoEntry.from_dict(d["entry"])
    except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError, ValueError, AttributeError):
        return None
    try:
        if folder_hashes(folder) != entry.files:
            return None
    except OSError:
        return None
    return entry


def write_demo_folder(out: Path, demo_id: str, settings: dict[str, Any],
                      produce: Callable[[Path], DemoEntry]) -> DemoEntry:
    """Produce one demo in a temporary folder (``produce(tmp)`` writes its files and returns its
    entry), add ``demo.json`` and rename it into ``out/demo_id``; nothing half-written stays.

    ``demo_id`` comes from input data (a tracks table's ``demo_id`` column, a file name): it
    must be one plain name, and ``out/demo_id`` no symlink (:func:`ertchd._paths.safe_child`),
    since the folder there is replaced.
    """
    final = safe_child(out, demo_id, what="demo_id", nested=False)
    tmp = out / f".{demo_id}.{uuid.uuid4().hex}.tmp"
    tmp.mkdir()
    try:
        entry = produce(tmp)
        atomic_write_json(tmp / DEMO_META_NAME, {"settings": settings, "entry": asdict(entry)}, indent=2)
        replace_folder(tmp, final)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return entry


# --------------------------------------------------------------------------------------------
# Reading back
# --------------------------------------------------------------------------------------------
class Demonstrations(list):
    """Demonstrations loaded by :func:`load_demonstrations`: a list of per-demo arrays.

    The list holds one :class:`DemoArrays` per demo in manifest order — ``t`` (T,),
    ``elbow`` / ``wrist`` (T, 3) with NaN rows at gaps, plus the other joints and the
    confidences — so it can be passed to :func:`ertchd.feature.average_feature` as it is.

    Attributes
    ----------
    tracks : polars.DataFrame
        All demos' tracks in one table.
    manifest : DemoManifest
    """

    def __init__(self, arrays: Sequence[DemoArrays], tracks: pl.DataFrame, manifest: DemoManifest) -> None:
        super().__init__(arrays)
        self.tracks = tracks
        self.manifest = manifest

    @property
    def arrays(self) -> list[DemoArrays]:
        """The per-demo arrays as a plain list."""
        return list(self)


def _checked_folder(out: Path, entry: DemoEntry, verify: bool) -> Path:
    folder = out / entry.folder
    if not folder.is_dir():
        raise DemoDataError(f"{out}: demo folder {entry.folder!r} listed in the manifest is missing")
    if verify:
        for name, digest in entry.files.items():
            path = folder / name
            if not path.is_file():
                raise DemoDataError(f"{path}: listed in the manifest but missing")
            if file_digest(path) != digest:
                raise DemoDataError(f"{path}: content differs from the manifest (sha256 mismatch)")
    return folder


def load_demonstrations(out_dir: str | os.PathLike, *, verify: bool = True) -> Demonstrations:
    """Load the demonstrations of a folder written by :func:`ertchd.demo.record_demonstrations`.

    Parameters
    ----------
    out_dir : path-like
    verify : bool
        Check every file against its sha256 in the manifest.

    Returns
    -------
    Demonstrations
        A list of :class:`DemoArrays` (``t`` (T,), ``elbow`` (T, 3), ``wrist`` (T, 3), …)
        with the combined tracks table as ``.tracks``.

    Raises
    ------
    FileNotFoundError
        No manifest.
    DemoDataError
        Corrupt manifest, missing or altered files, invalid tracks.
    """
    out = Path(out_dir)
    man = DemoManifest.load(out)
    arrays, tables = [], []
    for entry in man.demos:
        folder = _checked_folder(out, entry, verify)
        tracks, _ = read_tracks(folder / "tracks.parquet")
        tables.append(tracks)
        # A user's folder (channel "user") mixes tracked videos ("rgb") and imports ("import").
        arrays.append(demo_arrays(tracks, entry.demo_id, None if man.channel == "user" else man.channel))
    combined = pl.concat(tables) if tables else pl.DataFrame()
    return Demonstrations(arrays, combined, man)


_ERROR_SCHEMA = {
    "demo_id": pl.String, "target": pl.Int64, "x": pl.Float64, "y": pl.Float64, "z": pl.Float64,
    "pitch": pl.Float64, "yaw": pl.Float64, "n": pl.Int64, "gaps": pl.Int64,
}


def tracking_error_table(
    out_dir: str | os.PathLike,
    *,
    joint: str = "wrist",
    lowpass_hz: float | None = None,
    verify: bool = True,
) -> pl.DataFrame:
    """Per-axis mean absolute tracking error of each demo and overall (:func:`tracking_error`).

    Parameters
    ----------
    out_dir : path-like
        A folder written by :func:`ertchd.demo.record_demonstrations`.
    joint : str
        Joint of the position errors (the paper: the wrist).
    lowpass_hz : float, optional
        Low-pass both series first (e.g. 1.0, the paper's feature filter).
    verify : bool
        Check files against the manifest's sha256.

    Returns
    -------
    polars.DataFrame
        Columns ``demo_id``, ``target``, ``x``, ``y``, ``z`` (m), ``pitch``, ``yaw`` (rad),
        ``n`` (valid samples), ``gaps`` (samples skipped); one row per demo, then a row
        ``demo_id = "overall"`` (target null) averaging over all valid samples.
    """
    out = Path(out_dir)
    man = DemoManifest.load(out)
    rows, tracks_all, truth_all = [], [], []
    for entry in man.demos:
        folder = _checked_folder(out, entry, verify)
        tracks, _ = read_tracks(folder / "tracks.parquet")
        truth = read_truth(folder / "truth.parquet")
        try:
            e = tracking_error(tracks, truth, joint=joint, lowpass_hz=lowpass_hz, channel=man.channel)
        except ValueError:  # no sample where elbow and wrist were both found
            e = {k: float("nan") for k in ("x", "y", "z", "pitch", "yaw")}
            e |= {"n": 0, "gaps": tracks["t"].n_unique()}
        rows.append({"demo_id": entry.demo_id, "target": entry.target} | e)
        tracks_all.append(tracks)
        truth_all.append(truth)
    if not rows:
        return pl.DataFrame(schema=_ERROR_SCHEMA)
    overall = tracking_error(pl.concat(tracks_all), pl.concat(truth_all), joint=joint,
                             lowpass_hz=lowpass_hz, channel=man.channel)
    rows.append({"demo_id": "overall", "target": None} | overall)
    return pl.DataFrame(rows, schema=_ERROR_SCHEMA)

