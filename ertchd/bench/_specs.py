"""Trial specifications and their seeds: what a benchmark runs, derived from one root seed.

A benchmark is a list of `TrialSpec` (task x condition x problem x repeat x planner). Every
trial's seed is derived from the root seed and the trial's task, condition, problem and repeat
(`trial_seed`), so all planners see the same seed on the same problem and repeat, and seeds do
not depend on the profile's ordering.
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ertchd.tasks import CONDITIONS, TASK_NAMES

from ._profiles import Profile

__all__ = ["TrialSpec", "chunks", "trial_seed", "trial_specs"]


@dataclass(frozen=True)
class TrialSpec:
    """One planner run on one problem.

    Attributes
    ----------
    task, condition, planner, problem_id : str
    problem_index : int
        Position of the problem in its (task, condition) problem list.
    repeat : int
        0-based repeat number.
    seed : int
        Planner seed (uint32); identical for every planner on the same problem and repeat.
    time_limit : float
        Seconds.
    """

    task: str
    condition: str
    planner: str
    problem_id: str
    problem_index: int
    repeat: int
    seed: int
    time_limit: float

    @property
    def key(self) -> str:
        """Stable unique id ``task|condition|problem_id|planner|rNNNN``."""
        return f"{self.task}|{self.condition}|{self.problem_id}|{self.planner}|r{self.repeat:04d}"

    def row_fields(self) -> dict[str, Any]:
        """The row fields that come from the spec (*spec* in `ertchd.bench._schema`)."""
        return {
            "key": self.key,
            "task": self.task,
            "condition": self.condition,
            "planner": self.planner,
            "problem_id": self.problem_id,
            "problem_index": self.problem_index,
            "repeat": self.repeat,
            "seed": self.seed,
            "time_limit_s": float(self.time_limit),
        }


def _stable_index(name: str, canonical: Sequence[str]) -> int:
    """Position in ``canonical`` or, for other names, a stable number >= 2**16 from CRC-32."""
    if name in canonical:
        return canonical.index(name)
    return (1 << 16) + zlib.crc32(name.encode("utf-8"))


def trial_seed(root: int, task: str, condition: str, problem_index: int, repeat: int) -> int:
    """Seed of ``(task, condition, problem, repeat)``: ``SeedSequence(root, spawn_key=...)``.

    Task and condition enter by their position in `TASK_NAMES` / `CONDITIONS` (a CRC-32 for other
    names), so seeds do not depend on the profile's ordering or on the planner.
    """
    if isinstance(root, bool) or not isinstance(root, int | np.integer) or root < 0:
        raise ValueError(f"root seed must be a non-negative int, got {root!r}")
    ss = np.random.SeedSequence(
        int(root),
        spawn_key=(
            _stable_index(task, TASK_NAMES),
            _stable_index(condition, CONDITIONS),
            int(problem_index),
            int(repeat),
        ),
    )
    return int(ss.generate_state(1, dtype=np.uint32)[0])


def trial_specs(
    profile: Profile, problem_ids: Mapping[tuple[str, str], Sequence[str]], seed: int = 0
) -> list[TrialSpec]:
    """All trials of ``profile``, ordered task, condition, problem, repeat, planner.

    Parameters
    ----------
    profile : Profile
    problem_ids : mapping of (task, condition) to list of str
        The ids of each problem set, in set order; the profile takes the first ``n`` or all.
    seed : int
        Root seed; every trial seed is derived from it with `trial_seed`.

    Raises
    ------
    KeyError
        A (task, condition) of the profile has no problem list.
    ValueError
        The profile asks for more problems than the list has, or ids repeat.
    """
    specs: list[TrialSpec] = []
    for task in profile.tasks:
        limit = profile.time_limit(task)
        for cond in profile.conditions:
            try:
                ids = list(problem_ids[(task, cond)])
            except KeyError:
                raise KeyError(
                    f"no problem ids for ({task!r}, {cond!r}); given: {sorted(problem_ids)}"
                ) from None
            if len(set(ids)) != len(ids):
                raise ValueError(f"duplicate problem ids for ({task!r}, {cond!r})")
            n = profile.n_problems(task, cond)
            if n is not None:
                if n > len(ids):
                    raise ValueError(
                        f"profile {profile.name!r} asks for {n} problems of ({task!r}, {cond!r}) "
                        f"but only {len(ids)} are given"
                    )
                ids = ids[:n]
            for p_idx, pid in enumerate(ids):
                for rep in range(profile.repeats):
                    s = trial_seed(seed, task, cond, p_idx, rep)
                    specs.extend(
                        TrialSpec(task, cond, planner, str(pid), p_idx, rep, s, limit)
                        for planner in profile.planners
                    )
    return specs


def chunks(specs: Sequence[TrialSpec], size: int) -> list[list[TrialSpec]]:
    """Consecutive chunks of at most ``size`` specs."""
    if isinstance(size, bool) or int(size) != size or size < 1:
        raise ValueError(f"chunk size must be a positive integer, got {size!r}")
    size = int(size)
    return [list(specs[i : i + size]) for i in range(0, len(specs), size)]
