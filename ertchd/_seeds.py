"""Named seed streams: every random choice flows from one root seed, each consumer its own stream.

A stream is ``SeedSequence(root, spawn_key=(crc32(name), *keys))``: streams with different
names are statistically independent, so nothing a planner's database or model is built from
can coincide with a benchmark problem even though both come from the same root seed (and the
same distribution, as the paper asks for ERTC-RRTC's training problems).  Names in use:

``problems/benchmark``
    Condition 1's benchmark problems (furniture offsets and targets).
``problems/rrtc-training``
    The simplified condition-1-like problems whose RRT-Connect solutions form ERTC-RRTC's
    database.
``planner/rrtc-training``
    RRT-Connect's seeds while building that database.
``experiences/draws``
    The human-derived databases' start/goal draws (per task and channel).
``problems/validation``
    Fresh condition-1 problems for checks outside the benchmark (``benchmarks/prior_ablation.py``:
    does the human prior help?), so that no setting is chosen on the benchmark's own draws.
``paths/simplify``
    The path simplifier's random choices (``ertchd.planners.PathSimplifier``) after a solve,
    rooted at the planner's seed (a trial's seed, ``ertchd plan --seed``): the same seed gives
    the same simplified path, and its draws are not the planner's.

Trials keep their own derivation (``ertchd.bench.trial_seed``: root + task, condition, problem,
repeat); demonstrations draw from the root seed in ``ertchd.demo``.
"""

from __future__ import annotations

import zlib

import numpy as np

__all__ = ["STREAMS", "stream_generator", "stream_seed", "stream_sequence"]

STREAMS = ("problems/benchmark", "problems/rrtc-training", "planner/rrtc-training",
           "experiences/draws", "problems/validation", "paths/simplify")
"""The known stream names (a typo must not silently create a new stream)."""


def _key(value: int | str) -> int:
    if isinstance(value, str):
        return zlib.crc32(value.encode("utf-8"))
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
        raise ValueError(f"stream keys must be non-negative ints or strings, got {value!r}")
    return int(value)


def stream_sequence(root: int, stream: str, *keys: int | str) -> np.random.SeedSequence:
    """The :class:`numpy.random.SeedSequence` of ``stream`` (one of :data:`STREAMS`) and ``keys``.

    Raises
    ------
    ValueError
        For a negative or non-integer root, an unknown stream name or a bad key.
    """
    if isinstance(root, bool) or not isinstance(root, int | np.integer) or root < 0:
        raise ValueError(f"root seed must be a non-negative int, got {root!r}")
    if stream not in STREAMS:
        raise ValueError(f"unknown seed stream {stream!r}; known: {', '.join(STREAMS)}")
    return np.random.SeedSequence(int(root), spawn_key=(_key(stream), *(_key(k) for k in keys)))


def stream_generator(root: int, stream: str, *keys: int | str) -> np.random.Generator:
    """A :class:`numpy.random.Generator` on :func:`stream_sequence`."""
    return np.random.default_rng(stream_sequence(root, stream, *keys))


def stream_seed(root: int, stream: str, *keys: int | str) -> int:
    """A 32-bit integer seed from :func:`stream_sequence`, for APIs that take an int."""
    return int(stream_sequence(root, stream, *keys).generate_state(1, dtype=np.uint32)[0])
