"""The trial row: one row per planner run, its polars schema and its validation.

One row per trial; `ROW_SCHEMA` holds the polars dtypes. Fields marked *spec* are filled by the
runner from the `TrialSpec` (`ertchd.bench._specs`); *auto* fields are filled by the runner
unless the executor gives them; the executor returns the rest (`measures_from_result` in
`ertchd.bench._metrics` builds them from a ``PlanResult``).

==================  =================  ===========================================================
column              dtype              meaning
==================  =================  ===========================================================
key                 String             `TrialSpec.key` (*spec*), unique
task                String             task name (*spec*)
condition           String             ``condition1`` / ``condition2`` (*spec*)
planner             String             planner name (*spec*)
problem_id          String             problem id, e.g. ``shelf_pick/c1/003`` (*spec*)
problem_index       Int64              position of the problem in its set (*spec*)
repeat              Int64              repeat number, 0-based (*spec*)
seed                Int64              planner seed, same for all planners on problem x repeat (*spec*)
status              String             ``EXACT`` / ``TIMEOUT`` / ``INVALID_INPUT`` / ``FAILURE``
solved              Boolean            the planner claims a solution (``status == "EXACT"``)
time_s              Float64            planning wall-clock seconds (re-check excluded)
time_limit_s        Float64            time limit of the trial (*spec*)
state_checks        Int64              configuration collision checks inside the world
                                       (including those inside motion checks)
motion_checks       Int64              segment (motion) checks
path_length         Float64, null      joint-space length of the path in rad (null: no path)
smoothness          Float64, null      OMPL's ``PathGeometric::smoothness`` (`path_smoothness`)
n_waypoints         Int64              waypoints of the returned path (0: no path)
tree_start          Int64              nodes in the start tree
tree_goal           Int64              nodes in the goal tree (0 for single-tree planners)
path_valid          Boolean, null      independent dense re-check of the path (null: no path)
experience_index    Int64, null        experience ERTC used (null for other planners)
experience_direct   Boolean, null      ERTC returned the mapped experience itself
simplified_length   Float64, null      joint-space length in rad of the path after simplification
                                       (`ertchd.planners.PathSimplifier`, after the timed solve):
                                       the simplified path when it passed the re-check, else the
                                       raw one (null: no path that passed the re-check, or
                                       simplification off)
simplified_valid    Boolean, null      the re-check of the simplified candidate (null: nothing
                                       shorter to re-check, or no simplification)
simplify_time_s     Float64, null      seconds of the simplification and its re-check (not in
                                       ``time_s``)
memory_mb           Float64, null      resident memory of the process after the trial, MB, as
                                       OMPL's benchmark records it (*auto*)
message             String             planner message (default ``""``)
hostname            String             machine that ran the trial (*auto*)
started_at          Datetime(us, UTC)  trial start time (*auto*)
==================  =================  ===========================================================

A trial counts as a *success* only when ``solved`` and ``path_valid`` is not False: a returned
path that fails the re-check is a planner bug, counted separately (see `ertchd.bench._stats`).

Columns added after the first stored results are nullable, so older trial parts still read
(`conform` gives them nulls): ``simplified_length``, ``simplified_valid``, ``simplify_time_s``.
"""

from __future__ import annotations

import datetime as _dt
import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
import polars as pl

__all__ = ["ROW_SCHEMA", "STATUSES", "RowSchemaError", "conform", "rows_frame", "validate_row"]

#: Allowed values of the ``status`` column.
STATUSES: tuple[str, ...] = ("EXACT", "TIMEOUT", "INVALID_INPUT", "FAILURE")

#: polars dtypes of a trial row, in column order (see the module docstring).
ROW_SCHEMA: dict[str, pl.DataType] = {
    "key": pl.String(),
    "task": pl.String(),
    "condition": pl.String(),
    "planner": pl.String(),
    "problem_id": pl.String(),
    "problem_index": pl.Int64(),
    "repeat": pl.Int64(),
    "seed": pl.Int64(),
    "status": pl.String(),
    "solved": pl.Boolean(),
    "time_s": pl.Float64(),
    "time_limit_s": pl.Float64(),
    "state_checks": pl.Int64(),
    "motion_checks": pl.Int64(),
    "path_length": pl.Float64(),
    "smoothness": pl.Float64(),
    "n_waypoints": pl.Int64(),
    "tree_start": pl.Int64(),
    "tree_goal": pl.Int64(),
    "path_valid": pl.Boolean(),
    "experience_index": pl.Int64(),
    "experience_direct": pl.Boolean(),
    "simplified_length": pl.Float64(),
    "simplified_valid": pl.Boolean(),
    "simplify_time_s": pl.Float64(),
    "memory_mb": pl.Float64(),
    "message": pl.String(),
    "hostname": pl.String(),
    "started_at": pl.Datetime("us", "UTC"),
}

_SIMPLIFIED = ("simplified_length", "simplified_valid", "simplify_time_s")
_NULLABLE = frozenset(
    {"path_length", "smoothness", "path_valid", "experience_index", "experience_direct", "memory_mb",
     *_SIMPLIFIED}
)
_DEFAULTS: dict[str, Any] = {
    **dict.fromkeys(_SIMPLIFIED),
    "path_length": None,
    "smoothness": None,
    "path_valid": None,
    "experience_index": None,
    "experience_direct": None,
    "memory_mb": None,
    "message": "",
}

class RowSchemaError(ValueError):
    """A trial row does not match `ROW_SCHEMA`."""


def _coerce(name: str, value: Any, dtype: pl.DataType, key: str) -> Any:
    def fail(expected: str) -> RowSchemaError:
        return RowSchemaError(
            f"trial {key!r}: field {name!r} must be {expected}, got {type(value).__name__} {value!r}"
        )

    if value is None:
        if name in _NULLABLE:
            return None
        raise fail("non-null")
    if isinstance(dtype, pl.String):
        if not isinstance(value, str):
            raise fail("a str")
        return str(value)
    if isinstance(dtype, pl.Boolean):
        if not isinstance(value, bool | np.bool_):
            raise fail("a bool")
        return bool(value)
    if isinstance(dtype, pl.Int64):
        if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
            raise fail("an int")
        return int(value)
    if isinstance(dtype, pl.Float64):
        if isinstance(value, bool | np.bool_) or not isinstance(
            value, int | float | np.integer | np.floating
        ):
            raise fail("a float")
        v = float(value)
        if math.isnan(v) and name in _NULLABLE:
            return None
        return v
    if isinstance(dtype, pl.Datetime):
        if isinstance(value, str):
            try:
                value = _dt.datetime.fromisoformat(value)
            except ValueError:
                raise fail("a datetime or ISO-8601 string") from None
        if not isinstance(value, _dt.datetime):
            raise fail("a datetime")
        if value.tzinfo is None:
            value = value.replace(tzinfo=_dt.UTC)
        return value.astimezone(_dt.UTC)
    raise AssertionError(f"unhandled dtype {dtype}")  # pragma: no cover


def validate_row(row: Mapping[str, Any]) -> dict[str, Any]:
    """Check one trial row against `ROW_SCHEMA` and return it normalised, in schema order.

    Optional fields (path_length, smoothness, path_valid, experience_index, experience_direct,
    simplified_length, simplified_valid, simplify_time_s, memory_mb, message) take their
    defaults when missing; ``solved`` defaults to
    ``status == "EXACT"``.

    Raises
    ------
    RowSchemaError
        Unknown or missing fields, wrong types, nulls in non-nullable fields, or inconsistent
        values (unknown status, ``solved`` disagreeing with ``status``, negative counts or
        times, a ``path_valid`` / ``path_length`` without a path, a solution without a path).
    """
    key = str(row.get("key", "<no key>"))
    unknown = sorted(set(row) - set(ROW_SCHEMA))
    if unknown:
        raise RowSchemaError(f"trial {key!r}: unknown field(s) {unknown}; row fields are {list(ROW_SCHEMA)}")
    full = dict(_DEFAULTS)
    if "status" in row and "solved" not in row:
        full["solved"] = row["status"] == "EXACT"
    full.update(row)
    missing = [k for k in ROW_SCHEMA if k not in full]
    if missing:
        raise RowSchemaError(f"trial {key!r}: missing field(s) {missing}")
    out = {name: _coerce(name, full[name], dtype, key) for name, dtype in ROW_SCHEMA.items()}

    def bad(msg: str) -> RowSchemaError:
        return RowSchemaError(f"trial {key!r}: {msg}")

    if out["status"] not in STATUSES:
        raise bad(f"status must be one of {list(STATUSES)}, got {out['status']!r}")
    if out["solved"] != (out["status"] == "EXACT"):
        raise bad(f"solved={out['solved']} contradicts status {out['status']!r}")
    for name in ("time_s", "time_limit_s"):
        if not math.isfinite(out[name]) or out[name] < 0:
            raise bad(f"{name} must be finite and >= 0, got {out[name]!r}")
    for name in ("simplified_length", "simplify_time_s"):
        if out[name] is not None and not (math.isfinite(out[name]) and out[name] >= 0):
            raise bad(f"{name} must be finite and >= 0, got {out[name]!r}")
    if out["time_limit_s"] <= 0:
        raise bad("time_limit_s must be > 0")
    for name in (
        "state_checks",
        "motion_checks",
        "n_waypoints",
        "tree_start",
        "tree_goal",
        "repeat",
        "problem_index",
        "seed",
    ):
        if out[name] < 0:
            raise bad(f"{name} must be >= 0, got {out[name]}")
    if out["n_waypoints"] == 0:
        for name in ("path_valid", "path_length", "smoothness", *_SIMPLIFIED):
            if out[name] is not None:
                raise bad(f"{name} must be null when there is no path (n_waypoints == 0)")
        if out["solved"]:
            raise bad("solved but no path (n_waypoints == 0)")
    return out


def rows_frame(rows: Iterable[Mapping[str, Any]]) -> pl.DataFrame:
    """Validate ``rows`` and build a DataFrame with `ROW_SCHEMA` (empty rows give an empty frame)."""
    valid = [validate_row(r) for r in rows]
    if not valid:
        return pl.DataFrame(schema=ROW_SCHEMA)
    return pl.from_dicts(valid, schema=ROW_SCHEMA)


def conform(df: pl.DataFrame, source: str) -> pl.DataFrame:
    """Cast a stored frame to `ROW_SCHEMA` (missing nullable columns become null)."""
    cols = []
    for name, dtype in ROW_SCHEMA.items():
        if name in df.columns:
            cols.append(pl.col(name).cast(dtype))
        elif name in _NULLABLE:
            cols.append(pl.lit(None, dtype=dtype).alias(name))
        else:
            raise RowSchemaError(f"{source}: column {name!r} missing")
    return df.select(cols)

