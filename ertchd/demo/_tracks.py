"""Track storage: the long-format tracks table, its Parquet files, and validation.

One row per (demo, channel, joint, time stamp). Positions are metres in the task frame
(x forward from the body, y to the body's left, z up); a *gap* is a row whose position is NaN
(occluded, out of view, unreadable frame, not detected) and carries ``confidence == 0``. Gaps are
kept as rows so that they can be counted; they are never filled in.

The ground-truth table of a synthetic demo has the same layout without ``channel`` and
``confidence`` and must not contain NaNs.

Per-joint arrays are turned into these tables, and tables into aligned arrays, by
:mod:`ertchd.demo._track_arrays`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import polars as pl

from ertchd._io import atomic_path

__all__ = [
    "CHANNELS",
    "JOINTS",
    "TRACK_SCHEMA",
    "TRUTH_SCHEMA",
    "XYZ",
    "FRAME_RATE_RANGE",
    "MAX_COORDINATE",
    "DemoDataError",
    "GapReport",
    "check_frame_rate",
    "read_tracks",
    "read_truth",
    "validate_tracks",
    "validate_truth",
    "write_tracks",
    "write_truth",
]

CHANNELS: tuple[str, ...] = ("mocap", "rgb", "import")
JOINTS: tuple[str, ...] = ("shoulder", "elbow", "wrist", "hand")
REQUIRED_JOINTS: tuple[str, ...] = ("elbow", "wrist")

TRACK_SCHEMA: dict[str, pl.DataType] = {
    "demo_id": pl.String(),
    "task": pl.String(),
    "target": pl.Int64(),
    "channel": pl.String(),
    "t": pl.Float64(),
    "joint": pl.String(),
    "x": pl.Float64(),
    "y": pl.Float64(),
    "z": pl.Float64(),
    "confidence": pl.Float32(),
}
TRUTH_SCHEMA: dict[str, pl.DataType] = {
    k: v for k, v in TRACK_SCHEMA.items() if k not in ("channel", "confidence")
}

XYZ: tuple[str, ...] = ("x", "y", "z")
"""The position columns, in order."""

FRAME_RATE_RANGE: tuple[float, float] = (1.0, 10_000.0)
"""Accepted frame / sample rates in Hz: below 1 Hz a 3-5 s arm motion has a handful of samples;
above 10 kHz no video or motion-capture camera records (high-speed cameras reach a few kHz).
Applies to ``--fps``, a video container's rate, ``camera.json``'s ``fps`` and the sample
rate of a tracks table (1 / median time step)."""
MAX_COORDINATE = 20.0
"""Largest accepted |x|, |y|, |z| of a tracked joint in metres.  The task frame, a MediaPipe
hip-centred frame and an OpenPose camera frame all put the arm within a few metres of the
origin (the marker tracker accepts depths up to 8 m); 20 m leaves room for a camera placed
away from the origin while refusing unit mistakes (mm read as m) and corrupt values (1e9 m)."""


class DemoDataError(ValueError):
    """Raised for unusable demonstration data (bad files, schema, values, videos)."""


def check_frame_rate(fps: float, source: str, what: str = "frame rate") -> float:
    """``fps`` as a float if it lies in :data:`FRAME_RATE_RANGE`, else a one-line `DemoDataError`.

    Parameters
    ----------
    fps : float
    source : str
        Where the value comes from (``--fps``, a file), for the message.
    what : str
        Name of the value in the message.
    """
    lo, hi = FRAME_RATE_RANGE
    try:
        v = float(fps)
    except (TypeError, ValueError):
        raise DemoDataError(f"{source}: {what} must be a number, got {fps!r}") from None
    if not v > 0:
        raise DemoDataError(f"{source}: {what} = {fps!r} is out of range; need {what} > 0")
    if not (np.isfinite(v) and lo <= v <= hi):
        raise DemoDataError(f"{source}: {what} = {fps!r} Hz is out of range; need {lo:g} <= {what} <= "
                            f"{hi:g} Hz (what a camera records)")
    return v


# --------------------------------------------------------------------------------------------
# Schema checks
# --------------------------------------------------------------------------------------------
def _check_columns(df: pl.DataFrame, schema: Mapping[str, pl.DataType], source: str) -> None:
    missing = [c for c in schema if c not in df.columns]
    if missing:
        raise DemoDataError(f"{source}: missing column(s) {missing}; expected columns {list(schema)}")


def _coerce_types(df: pl.DataFrame, schema: Mapping[str, pl.DataType], source: str) -> pl.DataFrame:
    """Cast lossless-compatible dtypes to the schema; raise on anything else."""
    exprs = []
    for name, want in schema.items():
        have = df.schema[name]
        ok = (
            have == want
            or (want == pl.String() and isinstance(have, pl.Categorical | pl.Enum | pl.Null))
            or (want == pl.Int64() and have.is_integer())
            or (want in (pl.Float64(), pl.Float32()) and (have.is_float() or have.is_integer()))
            or (want != pl.String() and isinstance(have, pl.Null))
        )
        if not ok:
            raise DemoDataError(f"{source}: column {name!r} must be {want}, got {have}")
        exprs.append(pl.col(name).cast(want))
    return df.select(exprs)


def _check_not_null(df: pl.DataFrame, cols: Sequence[str], source: str) -> None:
    for c in cols:
        n = df[c].null_count()
        if n:
            raise DemoDataError(f"{source}: column {c!r} has {n} null value(s)")


def _check_values(df: pl.DataFrame, source: str, *, with_channel: bool) -> None:
    bad_joints = sorted(set(df["joint"].unique().to_list()) - set(JOINTS))
    if bad_joints:
        raise DemoDataError(f"{source}: unknown joint name(s) {bad_joints}; allowed {JOINTS}")
    if with_channel:
        bad = sorted(set(df["channel"].unique().to_list()) - set(CHANNELS))
        if bad:
            raise DemoDataError(f"{source}: unknown channel(s) {bad}; allowed {CHANNELS}")
    t = df["t"].to_numpy()
    if not np.all(np.isfinite(t)):
        raise DemoDataError(f"{source}: time stamps must be finite (found NaN/inf in 't')")
    if (
        df.group_by("demo_id")
        .agg(pl.col("task").n_unique(), pl.col("target").n_unique())
        .filter((pl.col("task") > 1) | (pl.col("target") > 1))
        .height
    ):
        raise DemoDataError(f"{source}: a demo_id maps to more than one task/target")


def _check_monotonic(df: pl.DataFrame, keys: Sequence[str], source: str) -> None:
    d = df.with_columns(_row=pl.int_range(pl.len()), _dt=pl.col("t").diff().over(keys))
    bad = d.filter(pl.col("_dt") <= 0)
    if bad.height:
        r = bad.row(0, named=True)
        where = ", ".join(f"{k}={r[k]!r}" for k in keys)
        raise DemoDataError(
            f"{source}: time stamps not strictly increasing for {where} at row {r['_row']} "
            f"(t={r['t']!r} after a time stamp >= it)"
        )


def _check_coordinates(df: pl.DataFrame, source: str) -> None:
    """Refuse valid samples farther than :data:`MAX_COORDINATE` from the origin on any axis
    (inf is refused here too; NaN rows are gaps)."""
    valid = df.filter(~pl.col("_gap")) if "_gap" in df.columns else df
    for c in XYZ:
        bad = valid.filter(pl.col(c).abs() > MAX_COORDINATE)
        if bad.height:
            r = bad.row(0, named=True)
            raise DemoDataError(
                f"{source}: {c} = {r[c]!r} m of {r['joint']} at t = {r['t']!r} s (demo "
                f"{r['demo_id']!r}) is out of range: positions must lie within ±{MAX_COORDINATE:g} m "
                f"({bad.height} sample(s) outside; metres expected, not mm)"
            )


def _check_sample_rate(df: pl.DataFrame, keys: Sequence[str], source: str) -> None:
    """Refuse a series whose sample rate (1 / median time step) is outside FRAME_RATE_RANGE."""
    rates = (df.group_by(list(keys)).agg(dt=pl.col("t").diff().median())
             .filter(pl.col("dt").is_not_null()))
    lo, hi = FRAME_RATE_RANGE
    bad = rates.filter((pl.col("dt") < 1.0 / hi) | (pl.col("dt") > 1.0 / lo))
    if bad.height:
        r = bad.row(0, named=True)
        where = ", ".join(f"{k}={r[k]!r}" for k in keys)
        raise DemoDataError(
            f"{source}: sample rate {1.0 / r['dt']:.6g} Hz ({where}, median time step {r['dt']!r} s) "
            f"is out of range: a camera records {lo:g} to {hi:g} frames per second"
        )


def _check_required_joints(df: pl.DataFrame, keys: Sequence[str], source: str) -> None:
    present = df.group_by(keys).agg(pl.col("joint").unique())
    for row in present.iter_rows(named=True):
        missing = [j for j in REQUIRED_JOINTS if j not in row["joint"]]
        if missing:
            where = ", ".join(f"{k}={row[k]!r}" for k in keys)
            raise DemoDataError(f"{source}: demo {where} has no {' or '.join(missing)} samples")


# --------------------------------------------------------------------------------------------
# Gap report
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class GapReport:
    """Gap counts of a tracks table.

    Attributes
    ----------
    table : polars.DataFrame
        One row per (demo_id, channel, joint): ``n_samples`` and ``n_gaps``.
    """

    table: pl.DataFrame

    @property
    def total(self) -> int:
        """Total number of gap rows."""
        return int(self.table["n_gaps"].sum()) if self.table.height else 0

    def for_demo(self, demo_id: str, channel: str | None = None) -> dict[str, int]:
        """Gap count per joint of one demo (summed over channels unless ``channel`` given)."""
        t = self.table.filter(pl.col("demo_id") == demo_id)
        if channel is not None:
            t = t.filter(pl.col("channel") == channel)
        out = t.group_by("joint").agg(pl.col("n_gaps").sum())
        return {j: int(n) for j, n in out.iter_rows()}


def validate_tracks(df: pl.DataFrame, *, source: str = "tracks") -> tuple[pl.DataFrame, GapReport]:
    """Validate a tracks table and normalise its gaps.

    Parameters
    ----------
    df : polars.DataFrame
        Table with at least the columns of :data:`TRACK_SCHEMA` (extra columns are dropped).
        Integer/float widths are cast losslessly; nulls in ``x``, ``y``, ``z`` or
        ``confidence`` count as gaps.
    source : str
        Name used in error messages (e.g. the file path).

    Returns
    -------
    tracks : polars.DataFrame
        The table in :data:`TRACK_SCHEMA` order and types. A row with any NaN/null
        coordinate is a gap: all of x, y, z set to NaN and confidence to 0.
    gaps : GapReport
        Gap counts per (demo_id, channel, joint).

    Raises
    ------
    DemoDataError
        Missing columns, wrong types, nulls in key columns, unknown joint or channel names,
        confidence outside [0, 1], non-finite or non-strictly-increasing time stamps per
        (demo_id, channel, joint), a demo without elbow or wrist samples, or a demo whose
        elbow or wrist is all gaps.
    """
    if not isinstance(df, pl.DataFrame):
        raise DemoDataError(f"{source}: expected a polars DataFrame, got {type(df).__name__}")
    _check_columns(df, TRACK_SCHEMA, source)
    df = _coerce_types(df, TRACK_SCHEMA, source)
    _check_not_null(df, ("demo_id", "task", "target", "channel", "t", "joint"), source)
    if df.height == 0:
        raise DemoDataError(f"{source}: no rows")
    _check_values(df, source, with_channel=True)
    keys = ("demo_id", "channel", "joint")
    _check_monotonic(df, keys, source)

    gap = pl.any_horizontal([pl.col(c).is_null() | pl.col(c).is_nan() for c in XYZ])
    df = df.with_columns(_gap=gap)
    df = df.with_columns(
        [pl.when(pl.col("_gap")).then(float("nan")).otherwise(pl.col(c)).alias(c) for c in XYZ]
        + [
            pl.when(pl.col("_gap"))
            .then(0.0)
            .otherwise(pl.col("confidence"))
            .cast(pl.Float32)
            .alias("confidence")
        ]
    )
    _check_coordinates(df, source)
    conf = df.filter(~pl.col("_gap"))["confidence"]
    if conf.null_count() or (conf.is_nan().any() if conf.len() else False):
        raise DemoDataError(f"{source}: confidence must be set (not NaN/null) for valid samples")
    if conf.len() and (conf.min() < 0.0 or conf.max() > 1.0):
        raise DemoDataError(f"{source}: confidence must lie in [0, 1]")

    _check_required_joints(df, ("demo_id", "channel"), source)
    _check_sample_rate(df, ("demo_id", "channel", "joint"), source)
    table = (
        df.group_by(list(keys))
        .agg(n_samples=pl.len(), n_gaps=pl.col("_gap").sum().cast(pl.Int64))
        .sort(list(keys))
    )
    dead = table.filter(
        pl.col("joint").is_in(list(REQUIRED_JOINTS)) & (pl.col("n_gaps") == pl.col("n_samples"))
    )
    if dead.height:
        r = dead.row(0, named=True)
        raise DemoDataError(
            f"{source}: demo {r['demo_id']!r} (channel {r['channel']!r}) has no valid "
            f"{r['joint']} sample: all {r['n_samples']} rows are NaN gaps"
        )
    return df.drop("_gap"), GapReport(table)


def validate_truth(df: pl.DataFrame, *, source: str = "truth") -> pl.DataFrame:
    """Validate a ground-truth table (:data:`TRUTH_SCHEMA`, no NaNs allowed).

    Parameters
    ----------
    df : polars.DataFrame
        Ground-truth rows.
    source : str
        Name used in error messages.

    Returns
    -------
    polars.DataFrame
        The table in schema order and types.
    """
    if not isinstance(df, pl.DataFrame):
        raise DemoDataError(f"{source}: expected a polars DataFrame, got {type(df).__name__}")
    _check_columns(df, TRUTH_SCHEMA, source)
    df = _coerce_types(df, TRUTH_SCHEMA, source)
    _check_not_null(df, list(TRUTH_SCHEMA), source)
    if df.height == 0:
        raise DemoDataError(f"{source}: no rows")
    _check_values(df, source, with_channel=False)
    _check_monotonic(df, ("demo_id", "joint"), source)
    xyz = df.select(XYZ).to_numpy()
    if not np.all(np.isfinite(xyz)):
        raise DemoDataError(f"{source}: ground truth must not contain NaN/inf positions")
    _check_coordinates(df, source)
    _check_required_joints(df, ("demo_id",), source)
    return df


# --------------------------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------------------------
def _atomic_write_parquet(df: pl.DataFrame, path: str | os.PathLike) -> Path:
    with atomic_path(path) as tmp:
        df.write_parquet(tmp, compression="zstd", statistics=True)
    return Path(path)


def _read_parquet(path: str | os.PathLike) -> pl.DataFrame:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"tracks file not found: {path}")
    try:
        return pl.read_parquet(path)
    except Exception as exc:  # polars/pyarrow raise many types for corrupt files
        raise DemoDataError(f"{path}: not a readable Parquet file ({exc})") from exc


def write_tracks(df: pl.DataFrame, path: str | os.PathLike) -> Path:
    """Validate and write a tracks table to Parquet atomically.

    Parameters
    ----------
    df : polars.DataFrame
        Tracks table (see :func:`validate_tracks`).
    path : path-like
        Destination ``.parquet`` file; parent folders are created. The file is written to
        a temporary name in the same folder and moved into place with :func:`os.replace`,
        so readers never see a partial file.

    Returns
    -------
    pathlib.Path
        The written path.
    """
    tracks, _ = validate_tracks(df, source=str(path))
    return _atomic_write_parquet(tracks, path)


def read_tracks(path: str | os.PathLike) -> tuple[pl.DataFrame, GapReport]:
    """Read and validate a tracks Parquet file.

    Parameters
    ----------
    path : path-like
        A file written by :func:`write_tracks` (or any Parquet file with the schema).

    Returns
    -------
    tracks : polars.DataFrame
        Validated table (gaps normalised to NaN positions with confidence 0).
    gaps : GapReport
        Gap counts per (demo_id, channel, joint).

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    DemoDataError
        If the file is not Parquet or fails :func:`validate_tracks`.
    """
    return validate_tracks(_read_parquet(path), source=str(path))


def write_truth(df: pl.DataFrame, path: str | os.PathLike) -> Path:
    """Validate and atomically write a ground-truth table (:data:`TRUTH_SCHEMA`)."""
    return _atomic_write_parquet(validate_truth(df, source=str(path)), path)


def read_truth(path: str | os.PathLike) -> pl.DataFrame:
    """Read and validate a ground-truth Parquet file."""
    return validate_truth(_read_parquet(path), source=str(path))
