"""Checks of the fields of a benchmark profile (:class:`ertchd.bench.Profile`).

One function per field (or group of alike fields), in the order ``Profile.__post_init__``
applies them: each takes the profile's name (for the message) and the value, and returns the
value normalised to its plain type or raises a one-line `ValueError` naming the profile, the
field and the value.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = [
    "UPPER_BOUNDS",
    "ertc_fracs",
    "ertc_radius",
    "name_list",
    "norm_count",
    "positive",
    "positive_int",
    "problem_counts",
    "rrtc_budget",
    "rrtc_time_limit",
    "time_limit_scale",
    "time_limits",
]


UPPER_BOUNDS: dict[str, float] = {
    "problems": 1000,          # per task and condition; the paper: 100
    "repeats": 1000,           # the paper: 20
    "chunk_size": 10_000,
    "trials_per_target": 100,  # the paper: 10
    "experiences": 10_000,     # the paper: 100
    "rrtc_experiences": 10_000,
    "rrtc_time_limit": 3600.0,
    "rrtc_budget": 7 * 86400.0,
    "ertc_radius": 100.0,      # rad; the authors: 10, OMPL: 5
    "time_limit_scale": 100.0,
    "time_limits": 3600.0,     # s per trial; the paper: 60 / 20 / 60
}
"""The largest value each field takes: far above any protocol (the paper's in the comments),
low enough that a typo (1e9 repeats, a 1e300 s limit) is refused before anything runs."""
MIN_TIME_LIMIT = 0.01
"""Shortest trial time limit, s: below it no planner finishes even its set-up."""


def _at_most(profile: str, attr: str, value: float) -> None:
    hi = UPPER_BOUNDS[attr]
    if value > hi:
        raise ValueError(f"profile {profile!r}: {attr} = {value!r} is above its bound {hi:g}; "
                         "choose a smaller value (the bounds: ertchd.bench._profile_fields.UPPER_BOUNDS)")


def norm_count(value: Any, where: str) -> int | None:
    """A problem count: a whole number >= 1 as an int, or None for None / "all" (any case)."""
    if value is None or (isinstance(value, str) and value.lower() == "all"):
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or value != int(value) or value < 1:
        raise ValueError(
            f"{where}: number of problems must be a positive integer, 'all' or None, got {value!r}"
        )
    return int(value)


def positive(profile: str, attr: str, value: Any) -> float:
    """``value`` as a float if it is a finite number > 0, else a one-line `ValueError`."""
    try:
        if isinstance(value, bool):
            raise TypeError
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"profile {profile!r}: {attr} must be a number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"profile {profile!r}: {attr} must be finite and > 0, got {value!r}")
    return v


def name_list(profile: str, attr: str, value: Any) -> tuple[str, ...]:
    """``tasks``, ``conditions`` or ``planners`` as a tuple of str: not empty, no duplicates."""
    if isinstance(value, str):
        value = (value,)
    value = tuple(str(v) for v in value)
    if not value:
        raise ValueError(f"profile {profile!r}: {attr} must not be empty")
    if len(set(value)) != len(value):
        raise ValueError(f"profile {profile!r}: duplicate entries in {attr}: {list(value)}")
    return value


def problem_counts(profile: str, problems: Any, tasks: tuple[str, ...],
                    conditions: tuple[str, ...]) -> dict[str, dict[str, int | None]]:
    """``problems`` as ``{task: {condition: n or None}}``: one count (or None/"all") for every
    cell, or per task, or per task and condition; only the profile's tasks and conditions."""
    if problems is None or isinstance(problems, int | float | str):
        n = norm_count(problems, f"profile {profile!r}")
        problems = {t: {c: n for c in conditions} for t in tasks}
    norm: dict[str, dict[str, int | None]] = {}
    for task, per_cond in dict(problems).items():
        if task not in tasks:
            raise ValueError(
                f"profile {profile!r}: problems given for unknown task {task!r}; "
                f"tasks are {list(tasks)}"
            )
        if per_cond is None or isinstance(per_cond, int | float | str):
            per_cond = {c: per_cond for c in conditions}
        for cond in per_cond:
            if cond not in conditions:
                raise ValueError(
                    f"profile {profile!r}: problems given for unknown condition "
                    f"{cond!r}; conditions are {list(conditions)}"
                )
        norm[task] = {c: norm_count(v, f"profile {profile!r} {task}/{c}") for c, v in per_cond.items()}
        for n in norm[task].values():
            if n is not None:
                _at_most(profile, "problems", n)
    return norm


def positive_int(profile: str, attr: str, value: Any) -> int:
    """``value`` as an int if it is a whole number >= 1 (not a bool)."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) \
            or int(value) != value or value < 1:
        raise ValueError(f"profile {profile!r}: {attr} must be a positive integer, got {value!r}")
    if attr in UPPER_BOUNDS:
        _at_most(profile, attr, value)
    return int(value)


def rrtc_time_limit(profile: str, value: Any) -> float:
    """``rrtc_time_limit`` as a float if it is finite and > 0."""
    if not (math.isfinite(float(value)) and value > 0):
        raise ValueError(f"profile {profile!r}: rrtc_time_limit must be > 0, got {value!r}")
    _at_most(profile, "rrtc_time_limit", float(value))
    return float(value)


def rrtc_budget(profile: str, value: Any) -> float | None:
    """``rrtc_budget`` as a float if it is a finite number > 0 (not a bool), or None."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not (math.isfinite(value) and value > 0):
        raise ValueError(f"profile {profile!r}: rrtc_budget must be > 0 seconds or null, "
                         f"got {value!r}")
    _at_most(profile, "rrtc_budget", float(value))
    return float(value)


def ertc_radius(profile: str, value: float) -> None:
    """ERTC's tube radius: at most `UPPER_BOUNDS`' (a positive number is checked before)."""
    _at_most(profile, "ertc_radius", value)


def ertc_fracs(profile: str, min_frac: float, max_frac: float) -> None:
    """ERTC's micro-experience length fractions: ``min_frac < max_frac <= 1``."""
    if max_frac > 1.0:
        raise ValueError(f"profile {profile!r}: ertc_max_frac must be <= 1, got {max_frac!r}")
    if not min_frac < max_frac:
        raise ValueError(
            f"profile {profile!r}: ertc_min_frac ({min_frac!r}) must be smaller than "
            f"ertc_max_frac ({max_frac!r})"
        )


def time_limit_scale(profile: str, value: Any) -> float:
    """``time_limit_scale`` as a float if it is finite and > 0."""
    scale = float(value)
    if not math.isfinite(scale) or scale <= 0:
        raise ValueError(f"profile {profile!r}: time_limit_scale must be > 0, got {value!r}")
    _at_most(profile, "time_limit_scale", scale)
    return scale


def time_limits(profile: str, value: Any, tasks: tuple[str, ...]) -> dict[str, float]:
    """``time_limits`` as ``{task: seconds}``: one for every task, each finite and > 0."""
    limits = {str(k): float(v) for k, v in dict(value).items()}
    missing = [t for t in tasks if t not in limits]
    if missing:
        raise ValueError(f"profile {profile!r}: no time limit for task(s) {missing}")
    bad = {k: v for k, v in limits.items() if not math.isfinite(v) or v <= 0}
    if bad:
        raise ValueError(f"profile {profile!r}: time limits must be finite and > 0, got {bad}")
    short = {k: v for k, v in limits.items() if v < MIN_TIME_LIMIT}
    if short:
        raise ValueError(f"profile {profile!r}: time limits must be at least {MIN_TIME_LIMIT} s, "
                         f"got {short}")
    for v in limits.values():
        _at_most(profile, "time_limits", v)
    return limits
