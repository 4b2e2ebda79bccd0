"""Experience database: joint-space path experiences with provenance, stored as Parquet.

File layout (format version 1): one row per experience with columns ``source``
("human" or "rrtc"), ``task``, ``channel``, ``seed`` (int, nullable), ``start`` and ``goal``
(fixed-size arrays of ``dof`` floats) and ``path`` (fixed-size array ``(n_points, dof)``);
the Parquet key-value metadata ``ertchd.experience_db`` holds JSON with ``format_version``,
``robot``, ``code_version``, ``n_experiences``, ``n_points``, ``dof``, ``content_sha256``
(see :func:`content_hash`) and free ``metadata``.
Saving writes a temporary file beside the target and renames it over the target
(``os.replace``), so readers never see a partial file.  Loading checks the header's shape
(at least one experience, two waypoints, the robot's number of joints), that every value is
finite and inside the robot's joint limits, and the content hash: a file with a few bytes
overwritten (Parquet pages carry no checksum) is refused, not planned with.  Files written
before the hash existed (no ``content_sha256``) are still read.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping, Sequence
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import Any

import numpy as np
import polars as pl
from numpy.typing import ArrayLike, NDArray

from ertchd._io import atomic_path
from ertchd.planners import select_experience
from ertchd.robot import JOINT_LIMITS

__all__ = [
    "FORMAT_VERSION",
    "METADATA_KEY",
    "SOURCES",
    "ExperienceDatabase",
    "ExperienceDatabaseError",
]

FORMAT_VERSION = 1
"""Version of the file layout written by :meth:`ExperienceDatabase.save`."""
METADATA_KEY = "ertchd.experience_db"
"""Parquet key-value metadata key of the database header."""
SOURCES: tuple[str, ...] = ("human", "rrtc")
"""Allowed experience sources: DMPs from human demonstrations, or RRT-Connect solutions."""


class ExperienceDatabaseError(ValueError):
    """An experience database file that cannot be used (corrupt, wrong robot/version/shape)."""


LIMIT_TOLERANCE = 1e-6
"""Slack (rad) of the joint-limit check on load: planners and IK keep paths inside the limits
up to rounding."""


def _robot_limits(robot: str) -> NDArray[np.float64] | None:
    """Joint limits (dof, 2) of a robot this package knows, or None."""
    if robot == "elfin5":
        return JOINT_LIMITS
    return None


def content_hash(paths: NDArray[np.float64], starts: NDArray[np.float64], goals: NDArray[np.float64],
                 sources: Sequence[str], tasks: Sequence[str], channels: Sequence[str],
                 seeds: Sequence[int | None]) -> str:
    """SHA-256 of a database's content: the arrays as little-endian float64 and the per-experience
    labels as JSON (independent of the Parquet encoding)."""
    h = hashlib.sha256()
    for a in (paths, starts, goals):
        _update_array(h, a)
    h.update(json.dumps([list(sources), list(tasks), list(channels), list(seeds)]).encode())
    return h.hexdigest()


def _update_array(h: Any, a: ArrayLike) -> None:
    """Feed an array to hash ``h`` as its shape's text, then its values as little-endian
    float64: the same numbers give the same digest on any machine and in any memory layout."""
    arr = np.ascontiguousarray(a, dtype="<f8")
    h.update(str(arr.shape).encode())
    h.update(arr.tobytes())


def array_digest(a: ArrayLike) -> str:
    """SHA-256 (hex) of an array's shape and float64 values (as :func:`content_hash` hashes
    each of its arrays)."""
    h = hashlib.sha256()
    _update_array(h, a)
    return h.hexdigest()


def _code_version() -> str:
    try:
        return importlib_metadata.version("ertchd")
    except importlib_metadata.PackageNotFoundError:
        return "unknown"


def _per_experience(value: Any, m: int, name: str) -> list[Any]:
    if isinstance(value, str) or value is None or np.isscalar(value):
        return [value] * m
    out = list(value)
    if len(out) != m:
        raise ValueError(f"{name} has {len(out)} entries for {m} experiences")
    return out


class ExperienceDatabase:
    """Path experiences for the experience-based planners (``.paths``, ``.starts``, ``.goals``).

    Parameters
    ----------
    paths : array_like, shape (m, N, dof)
        Joint-space paths, N waypoints each (101 in the paper).
    sources : str or sequence of str
        "human" or "rrtc", per experience or one for all.
    tasks, channels : str or sequence of str
        Task name and data channel (e.g. "mocap", "rgb"), per experience or one for all.
    seeds : int, None or sequence of (int or None), optional
        Seed each experience was generated with.
    starts, goals : array_like, shape (m, dof), optional
        Start/goal used by :meth:`nearest`; default the first/last waypoints.
    robot : str, default "elfin5"
    code_version : str, optional
        Default the installed ``ertchd`` version.
    metadata : mapping, optional
        Extra JSON-serializable header entries (e.g. generation statistics).
    """

    def __init__(
        self,
        paths: ArrayLike,
        *,
        sources: str | Sequence[str],
        tasks: str | Sequence[str],
        channels: str | Sequence[str],
        seeds: int | None | Sequence[int | None] = None,
        starts: ArrayLike | None = None,
        goals: ArrayLike | None = None,
        robot: str = "elfin5",
        code_version: str | None = None,
        metadata: Mapping[str, Any] | None = None,
    ) -> None:
        p = np.array(paths, dtype=float)
        if p.ndim != 3 or p.shape[1] < 2 or p.shape[2] < 1:
            raise ValueError(f"paths must have shape (m, N >= 2, dof), got {p.shape}")
        if not np.all(np.isfinite(p)):
            raise ValueError("paths contain NaN or infinite values")
        m, _, dof = p.shape
        ends = []
        for name, v, default in (("starts", starts, p[:, 0]), ("goals", goals, p[:, -1])):
            a = default.copy() if v is None else np.array(v, dtype=float)
            if a.shape != (m, dof) or not np.all(np.isfinite(a)):
                raise ValueError(f"{name} must be finite with shape ({m}, {dof}), got {a.shape}")
            ends.append(a)
        self.sources = [str(s) for s in _per_experience(sources, m, "sources")]
        bad = sorted(set(self.sources) - set(SOURCES))
        if bad:
            raise ValueError(f"unknown experience source(s) {bad}; allowed: {list(SOURCES)}")
        self.tasks = [str(s) for s in _per_experience(tasks, m, "tasks")]
        self.channels = [str(s) for s in _per_experience(channels, m, "channels")]
        self.seeds = [None if s is None else int(s) for s in _per_experience(seeds, m, "seeds")]
        for a in (p, *ends):
            a.setflags(write=False)
        self._paths, self._starts, self._goals = p, ends[0], ends[1]
        self.robot = str(robot)
        self.code_version = _code_version() if code_version is None else str(code_version)
        self.metadata = dict(metadata or {})
        json.dumps(self.metadata)  # fail early on what save() could not write

    @property
    def paths(self) -> NDArray[np.float64]:
        """Paths, shape (m, N, dof), read-only."""
        return self._paths

    @property
    def starts(self) -> NDArray[np.float64]:
        """Starts, shape (m, dof), read-only."""
        return self._starts

    @property
    def goals(self) -> NDArray[np.float64]:
        """Goals, shape (m, dof), read-only."""
        return self._goals

    def __len__(self) -> int:
        return self._paths.shape[0]

    def __repr__(self) -> str:
        m, n_pts, dof = self._paths.shape
        return (
            f"ExperienceDatabase({m} experiences x {n_pts} waypoints x {dof} joints, "
            f"robot={self.robot!r}, sources={sorted(set(self.sources))})"
        )

    def nearest(self, start: ArrayLike, goal: ArrayLike) -> tuple[int, bool, float]:
        """Experience whose endpoints are nearest to a query (OMPL Lightning's metric).

        Distance of experience ``i``: ``min(d(s, s_i) + d(g, g_i), d(s, g_i) + d(g, s_i))``
        with Euclidean ``d``: the rule ERTC selects by (delegates to
        :func:`ertchd.planners.select_experience`).

        Parameters
        ----------
        start, goal : array_like, shape (dof,)

        Returns
        -------
        index : int
        reversed : bool
            True when the experience is to be used backwards (second term smaller).
        distance : float
        """
        if len(self) == 0:
            raise ValueError("experience database is empty")
        dof = self._paths.shape[2]
        s = np.asarray(start, dtype=float)
        g = np.asarray(goal, dtype=float)
        if s.shape != (dof,) or g.shape != (dof,):
            raise ValueError(f"start and goal must have shape ({dof},), got {s.shape}, {g.shape}")

        return select_experience(self._starts, self._goals, s, g)

    def path(self, index: int, reversed: bool = False) -> NDArray[np.float64]:
        """Path ``index``, shape (N, dof), backwards when ``reversed``."""
        p = self._paths[index]
        return p[::-1] if reversed else p

    # --- persistence -------------------------------------------------------------------

    def _header(self) -> dict[str, Any]:
        m, n_pts, dof = self._paths.shape
        return {
            "format_version": FORMAT_VERSION,
            "robot": self.robot,
            "code_version": self.code_version,
            "n_experiences": m,
            "n_points": n_pts,
            "dof": dof,
            "content_sha256": content_hash(self._paths, self._starts, self._goals, self.sources,
                                           self.tasks, self.channels, self.seeds),
            "metadata": self.metadata,
        }

    def to_frame(self) -> pl.DataFrame:
        """The database as a polars DataFrame, one row per experience."""
        return pl.DataFrame(
            [
                pl.Series("source", self.sources, dtype=pl.String),
                pl.Series("task", self.tasks, dtype=pl.String),
                pl.Series("channel", self.channels, dtype=pl.String),
                pl.Series("seed", self.seeds, dtype=pl.Int64),
                pl.Series("start", self._starts),
                pl.Series("goal", self._goals),
                pl.Series("path", self._paths),
            ]
        )

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the database to a Parquet file atomically; returns the path."""
        target = Path(path)
        if not target.parent.is_dir():
            raise FileNotFoundError(f"directory {target.parent} does not exist")
        with atomic_path(target) as tmp:
            self.to_frame().write_parquet(tmp, metadata={METADATA_KEY: json.dumps(self._header())})
        return target

    @classmethod
    def load(
        cls, path: str | os.PathLike[str], expected_robot: str | None = "elfin5"
    ) -> ExperienceDatabase:
        """Read a database written by :meth:`save`.

        Parameters
        ----------
        path : path-like
        expected_robot : str or None, default "elfin5"
            Robot the caller plans for; None accepts any.

        Raises
        ------
        FileNotFoundError
            No such file.
        ExperienceDatabaseError
            Not a readable Parquet file, no database header, another robot, an unsupported
            format version, a header shape that is impossible (no experiences, fewer than
            two waypoints, a joint count other than the robot's), columns whose shapes
            disagree with the header, non-finite values or values outside the robot's joint
            limits (:data:`LIMIT_TOLERANCE`), or content that differs from the header's hash.
        """
        src = Path(path)
        header, df = _read_file(src)
        robot, m, n_pts, dof, limits = _check_header(src, header, expected_robot)
        arrays = _read_arrays(src, df, (m, n_pts, dof))
        _check_values(src, arrays, robot, limits)
        labels = [df[c].to_list() for c in ("source", "task", "channel", "seed")]
        _check_content_hash(src, header, arrays, labels)
        try:
            return cls(
                arrays["path"],
                sources=df["source"].to_list(),
                tasks=df["task"].to_list(),
                channels=df["channel"].to_list(),
                seeds=df["seed"].to_list(),
                starts=arrays["start"],
                goals=arrays["goal"],
                robot=robot,
                code_version=header.get("code_version"),
                metadata=header.get("metadata") or {},
            )
        except ValueError as exc:
            raise ExperienceDatabaseError(f"{src}: {exc}") from exc


_COLUMNS = ("source", "task", "channel", "seed", "start", "goal", "path")
"""Columns of a database file, in the order :meth:`ExperienceDatabase.to_frame` writes them."""


def _read_file(src: Path) -> tuple[Any, pl.DataFrame]:
    """The header (parsed JSON) and the rows of a database file, unchecked beyond that.

    Raises
    ------
    FileNotFoundError
        No such file.
    ExperienceDatabaseError
        Not a readable Parquet file, no :data:`METADATA_KEY` metadata, or a header that is not
        JSON.
    """
    if not src.is_file():
        raise FileNotFoundError(f"experience database {src} does not exist")
    try:
        kv = pl.read_parquet_metadata(src)
        df = pl.read_parquet(src)
    except Exception as exc:  # polars raises several error types for bad files
        raise ExperienceDatabaseError(
            f"{src} is not a readable Parquet file ({type(exc).__name__}: {exc})"
        ) from exc
    if METADATA_KEY not in kv:
        raise ExperienceDatabaseError(
            f"{src} is not an ertchd experience database (no {METADATA_KEY!r} metadata)"
        )
    try:
        header = json.loads(kv[METADATA_KEY])
    except ValueError as exc:
        raise ExperienceDatabaseError(f"{src}: corrupt database header ({exc})") from exc
    return header, df


def _check_header(
    src: Path, header: Any, expected_robot: str | None
) -> tuple[Any, int, int, int, NDArray[np.float64] | None]:
    """The robot, shape ``(m, n_points, dof)`` and joint limits a database header declares.

    Checks, in order: the fields exist, the format version, the robot (unless
    ``expected_robot`` is None), the counts are ints, at least one experience, at least two
    waypoints, and the robot's joint count when the robot is known (:func:`_robot_limits`).

    Returns
    -------
    robot : object
        The header's robot (a str in files :meth:`ExperienceDatabase.save` wrote).
    m, n_points, dof : int
    limits : ndarray, shape (dof, 2), or None
        The robot's joint limits; None for a robot this package does not know.

    Raises
    ------
    ExperienceDatabaseError
        The first check that fails, naming the header field.
    """
    try:
        version = header["format_version"]
        robot = header["robot"]
        m, n_pts, dof = header["n_experiences"], header["n_points"], header["dof"]
    except (KeyError, TypeError) as exc:
        raise ExperienceDatabaseError(f"{src}: corrupt database header ({exc})") from exc
    if version != FORMAT_VERSION:
        raise ExperienceDatabaseError(
            f"{src}: format version {version!r} is not supported "
            f"(this code reads version {FORMAT_VERSION})"
        )
    if expected_robot is not None and robot != expected_robot:
        raise ExperienceDatabaseError(
            f"{src}: database is for robot {robot!r}, expected {expected_robot!r}"
        )
    for name, v in (("n_experiences", m), ("n_points", n_pts), ("dof", dof)):
        if isinstance(v, bool) or not isinstance(v, int):
            raise ExperienceDatabaseError(f"{src}: corrupt database header ({name} = {v!r})")
    if m < 1:
        raise ExperienceDatabaseError(f"{src}: the database holds no experiences (header: "
                                      f"n_experiences = {m}); rebuild it")
    if n_pts < 2:
        raise ExperienceDatabaseError(f"{src}: header n_points = {n_pts}; a path needs >= 2 waypoints")
    limits = _robot_limits(str(robot))
    if limits is not None and dof != limits.shape[0]:
        raise ExperienceDatabaseError(
            f"{src}: header dof = {dof}, but robot {robot!r} has {limits.shape[0]} joints"
        )
    return robot, m, n_pts, dof, limits


def _read_arrays(
    src: Path, df: pl.DataFrame, shape: tuple[int, int, int]
) -> dict[str, NDArray[np.float64]]:
    """The ``path`` (m, n_points, dof), ``start`` and ``goal`` (m, dof) columns as float arrays.

    Parameters
    ----------
    src : Path
        The file, for the messages.
    df : polars.DataFrame
        Its rows.
    shape : tuple of int
        ``(m, n_points, dof)`` from the header.

    Raises
    ------
    ExperienceDatabaseError
        A missing column, a row count other than ``m``, a column that is not a numeric array
        or whose shape differs from the header's.
    """
    m, n_pts, dof = shape
    missing = [c for c in _COLUMNS if c not in df.columns]
    if missing:
        raise ExperienceDatabaseError(f"{src}: missing column(s) {missing}")
    if df.height != m:
        raise ExperienceDatabaseError(
            f"{src}: {df.height} rows but the header says {m} experiences"
        )
    arrays = {}
    for col, want in (("path", (m, n_pts, dof)), ("start", (m, dof)), ("goal", (m, dof))):
        try:
            a = np.asarray(df[col].to_numpy(), dtype=float)
        except (ValueError, TypeError, pl.exceptions.PolarsError) as exc:
            raise ExperienceDatabaseError(
                f"{src}: column {col!r} is not a numeric array ({exc})"
            ) from exc
        if a.shape != want:
            raise ExperienceDatabaseError(
                f"{src}: column {col!r} has shape {a.shape}, the header says {want}"
            )
        arrays[col] = a
    return arrays


def _check_values(src: Path, arrays: Mapping[str, NDArray[np.float64]], robot: Any,
                  limits: NDArray[np.float64] | None) -> None:
    """Refuse non-finite values, and values outside ``limits`` (:data:`LIMIT_TOLERANCE`).

    Parameters
    ----------
    src : Path
        The file, for the messages.
    arrays : mapping of str to ndarray, each shape (..., dof)
        The columns, checked in order.
    robot : object
        The header's robot, for the message.
    limits : ndarray, shape (dof, 2), or None
        Joint limits; None skips the range check.

    Raises
    ------
    ExperienceDatabaseError
        Naming the column and, for a value out of range, the experience, joint and value.
    """
    for col, a in arrays.items():
        if not np.all(np.isfinite(a)):
            raise ExperienceDatabaseError(f"{src}: column {col!r} holds NaN or infinite values "
                                          "(corrupt file)")
        if limits is not None:
            lo, hi = limits[:, 0] - LIMIT_TOLERANCE, limits[:, 1] + LIMIT_TOLERANCE
            out = (a < lo) | (a > hi)
            if out.any():
                where = np.argwhere(out)[0]
                joint = int(where[-1])
                raise ExperienceDatabaseError(
                    f"{src}: column {col!r}, experience {int(where[0])}: joint {joint + 1} = "
                    f"{float(a[tuple(where)])!r} rad is outside {robot}'s limits [{limits[joint, 0]}, "
                    f"{limits[joint, 1]}] ({int(out.sum())} value(s) out; corrupt file?)"
                )


def _check_content_hash(src: Path, header: Mapping[str, Any],
                        arrays: Mapping[str, NDArray[np.float64]], labels: Sequence[list[Any]]) -> None:
    """Refuse content whose :func:`content_hash` differs from the header's ``content_sha256``.

    A header without the hash (files written before it existed) passes.

    Parameters
    ----------
    src : Path
        The file, for the message.
    header : mapping
        The parsed header.
    arrays : mapping of str to ndarray
        ``path`` (m, N, dof), ``start`` and ``goal`` (m, dof).
    labels : sequence of list
        The ``source``, ``task``, ``channel`` and ``seed`` columns.

    Raises
    ------
    ExperienceDatabaseError
        The hashes differ (the file is corrupt).
    """
    stored = header.get("content_sha256")
    if stored is None:
        return
    actual = content_hash(arrays["path"], arrays["start"], arrays["goal"], *labels)
    if actual != stored:
        raise ExperienceDatabaseError(
            f"{src}: content does not match the header's hash (sha256 {actual[:12]}... vs "
            f"{str(stored)[:12]}...): the file is corrupt; rebuild it"
        )
