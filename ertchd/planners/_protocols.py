"""What planners see of a collision checker: two protocols, and the one check counter.

Planners never talk to a simulator or a robot model: they see a `StateValidityChecker` and a
`MotionValidator` (anything with the two methods, e.g. the PyBullet ``World``) and count every
call through `CountingChecker`, so ``PlanResult.checks`` is the same whatever checker is
plugged in.  `CheckCounts` is the package's one counter type: the planners' snapshots and the
``World``'s live counters (which its compiled kernels update in place) are both one.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

__all__ = ["ChainValidator", "CheckCounts", "CountingChecker", "MotionValidator",
           "StateValidityChecker"]


@runtime_checkable
class StateValidityChecker(Protocol):
    """Anything that tells whether a single configuration is valid (collision-free)."""

    def is_valid(self, q: NDArray[np.float64]) -> bool:
        """Return True when configuration ``q`` (shape (n,)) is valid."""
        ...


@runtime_checkable
class MotionValidator(Protocol):
    """Anything that tells whether the straight joint-space segment ``q0 -> q1`` is valid.

    Convention (OMPL's): the implementation may assume ``q0`` is valid, and must check ``q1``
    and the interior of the segment densely enough for the application. The planners here call
    it only with a valid ``q0``, except `validate_path`, which checks every waypoint separately.
    """

    def check_motion(self, q0: NDArray[np.float64], q1: NDArray[np.float64]) -> bool:
        """Return True when the segment from ``q0`` (n,) to ``q1`` (n,) is valid."""
        ...


@runtime_checkable
class ChainValidator(Protocol):
    """Optional, beside `MotionValidator`: checks a chain of motions in one call.

    ``valid_prefix(path)`` must give the same answer (and, for a counting checker, the same
    counts) as calling ``check_motion(path[m], path[m + 1])`` for ``m = 0, 1, …`` and stopping
    at the first rejected motion; it returns how many motions were accepted
    (``len(path) - 1``: all).  A checker with compiled motion checks (e.g. the ``World``'s
    fast path) saves a Python call per motion; planners that check chains (ERTC's
    micro-experiences) use it when the motion validator has it.
    """

    def valid_prefix(self, path: NDArray[np.float64]) -> int:
        """Number of leading motions of ``path`` (k, n) that are valid."""
        ...


def _counter(i: int, doc: str) -> property:
    """A `CheckCounts` field: column ``i`` of its row, read as int."""

    def get(self: CheckCounts) -> int:
        return int(self._row[i])

    def set_(self: CheckCounts, value: int) -> None:
        self._row[i] = value

    return property(get, set_, doc=doc)


class CheckCounts:
    """Numbers of collision checks: a planner's calls, or what a checker evaluated.

    The counts live in a small float array (exact below 2**53), so a checker's compiled code
    can update them in place (`over`) and a single check pays no Python attribute update.
    ``PlanResult.checks`` holds a planner's calls (``states``, ``motions``; the rest 0); a
    ``World``'s ``counters`` all five fields.

    Parameters
    ----------
    states, motions, fast, fallback, covered : int, optional
        Initial counts (see the attributes).

    Attributes
    ----------
    states : int
        Configuration checks (``is_valid`` calls of a planner; for a ``World`` also the states
        inside its motion checks).
    motions : int
        Motion (segment) checks.
    fast : int
        States a fast checker decided without its exact judge (a subset of ``states``).
    fallback : int
        States a fast checker left undecided, decided by its exact judge.
    covered : int
        States the exact-only check evaluates for the same calls: ``states``, except that an
        accepted motion counts its whole dense grid (a fast checker certifies what it skips).
    """

    __slots__ = ("_row",)
    FIELDS: tuple[str, ...] = ("states", "motions", "fast", "fallback", "covered")

    def __init__(self, states: int = 0, motions: int = 0, fast: int = 0, fallback: int = 0,
                 covered: int = 0) -> None:
        self._row = np.array([states, motions, fast, fallback, covered], dtype=float)

    @classmethod
    def over(cls, row: NDArray[np.float64]) -> CheckCounts:
        """Counters kept in ``row[:5]`` (zeroed): a view that compiled kernels write to."""
        out = cls.__new__(cls)
        out._row = row
        row[:5] = 0.0
        return out

    states = _counter(0, "Configuration checks.")
    motions = _counter(1, "Motion (segment) checks.")
    fast = _counter(2, "States decided without the exact judge.")
    fallback = _counter(3, "States left to the exact judge.")
    covered = _counter(4, "States the exact-only check evaluates for the same calls.")

    @property
    def total(self) -> int:
        """``states + motions``."""
        return self.states + self.motions

    def as_tuple(self) -> tuple[int, int, int, int, int]:
        """``(states, motions, fast, fallback, covered)``."""
        return tuple(int(v) for v in self._row[:5])  # type: ignore[return-value]

    def as_dict(self) -> dict[str, int]:
        """The five counts by field name."""
        return dict(zip(self.FIELDS, self.as_tuple(), strict=True))

    def copy(self) -> CheckCounts:
        """A snapshot that later checks do not change."""
        return CheckCounts(*self.as_tuple())

    def reset(self) -> None:
        """Zero every count (in place, so kernels writing to the row keep counting here)."""
        self._row[:5] = 0.0

    def __eq__(self, other: object) -> bool:
        return isinstance(other, CheckCounts) and self.as_tuple() == other.as_tuple()

    __hash__ = None  # type: ignore[assignment]  # mutable

    def __getstate__(self) -> tuple[int, ...]:
        return self.as_tuple()

    def __setstate__(self, state: tuple[int, ...]) -> None:
        self._row = np.array(state, dtype=float)

    def __repr__(self) -> str:
        return "CheckCounts(" + ", ".join(f"{k}={v}" for k, v in self.as_dict().items()) + ")"


class CountingChecker:
    """Adapter that forwards to a validity checker and a motion validator and counts calls.

    Parameters
    ----------
    validity : StateValidityChecker
    motion : MotionValidator

    Attributes
    ----------
    states : int
        Number of `is_valid` calls so far.
    motions : int
        Number of `check_motion` calls so far.
    """

    # Plain int attributes, not a CheckCounts: this is on every planner's hot path.
    __slots__ = ("_is_valid", "_check_motion", "_valid_prefix", "states", "motions")

    def __init__(self, validity: StateValidityChecker, motion: MotionValidator) -> None:
        self._is_valid: Callable[[NDArray[np.float64]], bool] = validity.is_valid
        self._check_motion: Callable[[NDArray[np.float64], NDArray[np.float64]], bool] = motion.check_motion
        self._valid_prefix: Callable[[NDArray[np.float64]], int] | None = (
            motion.valid_prefix if isinstance(motion, ChainValidator) else None)
        self.states = 0
        self.motions = 0

    def is_valid(self, q: NDArray[np.float64]) -> bool:
        """Forward to the wrapped checker, counting the call."""
        self.states += 1
        return bool(self._is_valid(q))

    def check_motion(self, q0: NDArray[np.float64], q1: NDArray[np.float64]) -> bool:
        """Forward to the wrapped motion validator, counting the call."""
        self.motions += 1
        return bool(self._check_motion(q0, q1))

    def valid_prefix(self, path: NDArray[np.float64], deadline: float = math.inf) -> int:
        """Number of leading motions of the chain ``path`` (k, n) that are valid, stopping at
        the first invalid one; each motion checked is counted as a `check_motion` call.

        One call to the motion validator's own ``valid_prefix`` when it has one
        (`ChainValidator`); otherwise `check_motion` motion by motion, stopping (with the
        motions accepted so far) once ``time.perf_counter()`` reaches ``deadline``, so an
        expensive checker keeps a planner's time limit.
        """
        last = len(path) - 1
        if self._valid_prefix is not None:
            accepted = int(self._valid_prefix(path))
            self.motions += accepted if accepted == last else accepted + 1
            return accepted
        clock = time.perf_counter
        for m in range(last):
            if clock() >= deadline or not self.check_motion(path[m], path[m + 1]):
                return m
        return last

    def counts(self) -> CheckCounts:
        """Snapshot of the counters."""
        return CheckCounts(self.states, self.motions)
