"""`ertchd.planners.PathSimplifier`: OMPL's shortcutting and smoothing of a solved path, audited."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from ertchd.planners import (
    JointSpace,
    PathSimplifier,
    Problem,
    SimplifySettings,
    joint_travel,
    path_length,
    validate_path,
)


class Wall:
    """The unit square with a wall ``0.45 <= x <= 0.55`` for ``y <= 0.7``: a path from the left
    to the right goes over its top.  Motions are checked every ``step``, against the wall grown
    by ``margin`` (the planning checker's safety margin, as the ``World``'s)."""

    def __init__(self, step: float = 0.01, margin: float = 0.0) -> None:
        self.step = step
        self.margin = margin

    def is_valid(self, q: np.ndarray) -> bool:
        x, y, m = float(q[0]), float(q[1]), self.margin
        inside = 0.0 <= x <= 1.0 and 0.0 <= y <= 1.0
        return inside and not (0.45 - m <= x <= 0.55 + m and y <= 0.7 + m)

    def check_motion(self, q0: np.ndarray, q1: np.ndarray) -> bool:
        q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
        k = max(math.ceil(float(np.linalg.norm(q1 - q0)) / self.step), 1)
        return all(self.is_valid(q0 + (j / k) * (q1 - q0)) for j in range(1, k + 1))


START, GOAL = np.array([0.1, 0.1]), np.array([0.9, 0.1])


def zigzag() -> np.ndarray:
    """A valid path around the wall that zigzags on both sides (what a tree search returns)."""
    pts = [START, [0.2, 0.4], [0.05, 0.5], [0.3, 0.6], [0.15, 0.8], [0.4, 0.85], [0.5, 0.95],
           [0.6, 0.8], [0.85, 0.9], [0.7, 0.6], [0.95, 0.5], [0.8, 0.3], GOAL]
    return np.array(pts, dtype=float)


def problem(planning: Wall | None = None, audit: object | None = None) -> Problem:
    planning = planning or Wall(step=0.01, margin=0.01)
    audit = audit or Wall(step=0.001)  # the independent, finer re-check
    return Problem(JointSpace([0.0, 0.0], [1.0, 1.0]), START, GOAL, planning, planning,
                   recheck_validity=audit, recheck_motion=audit)


def test_the_zigzag_is_a_valid_path():
    assert validate_path(zigzag(), Wall(0.001, 0.01), Wall(0.001, 0.01), start=START, goal=GOAL).valid


def test_a_planning_checker_without_margin_grazes_the_corners_and_the_audit_catches_it():
    coarse = Wall(step=0.05)
    res = PathSimplifier().simplify(problem(planning=coarse), zigzag(), np.random.default_rng(0))
    # the candidate cuts a corner between two coarse checks: refused, the raw path kept
    assert not res.simplified and not res.audit.valid and res.audit.invalid_segments
    assert path_length(res.candidate) < res.raw_length
    assert_array_equal(res.path, zigzag())


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_simplified_path_is_shorter_keeps_the_ends_and_passes_the_audit(seed):
    raw = zigzag()
    res = PathSimplifier().simplify(problem(), raw, np.random.default_rng(seed))
    assert res.simplified and res.audit is not None and res.audit.valid
    assert res.length < res.raw_length
    assert res.length <= path_length(raw)
    assert_allclose(res.raw_length, path_length(raw))
    assert_array_equal(res.path[0], START)
    assert_array_equal(res.path[-1], GOAL)
    assert_array_equal(res.raw_path, raw)
    # the independent, finer re-check accepts it, and it still goes over the wall
    assert validate_path(res.path, Wall(0.0005), Wall(0.0005), space=problem().space,
                         start=START, goal=GOAL).valid
    assert res.path[:, 1].max() > 0.7
    # shortest possible: over the wall's two top corners
    best = 2 * math.dist([0.1, 0.1], [0.45, 0.7]) + 0.1  # exact corners, margin 0
    assert best - 1e-9 <= res.length < 0.6 * res.raw_length
    assert_allclose(res.travel, joint_travel(res.path))
    assert_allclose(res.raw_travel, joint_travel(raw))
    assert res.travel.sum() < res.raw_travel.sum()
    assert res.checks.motions > 0 and res.time_s >= 0.0


def test_the_same_seed_gives_the_same_path():
    a = PathSimplifier().simplify(problem(), zigzag(), np.random.default_rng(7))
    b = PathSimplifier().simplify(problem(), zigzag(), np.random.default_rng(7))
    assert_allclose(a.path, b.path, rtol=0, atol=0)
    assert a.checks == b.checks and a.rounds == b.rounds


class Strict:
    """An auditor that accepts only the raw path's own motions."""

    def __init__(self, raw: np.ndarray) -> None:
        self.pairs = {(tuple(a), tuple(b)) for a, b in zip(raw[:-1], raw[1:], strict=True)}

    def is_valid(self, q: np.ndarray) -> bool:
        return True

    def check_motion(self, q0: np.ndarray, q1: np.ndarray) -> bool:
        return (tuple(q0), tuple(q1)) in self.pairs


def test_a_candidate_that_fails_the_audit_keeps_the_raw_path():
    raw = zigzag()
    res = PathSimplifier().simplify(problem(audit=Strict(raw)), raw, np.random.default_rng(0))
    assert not res.simplified and res.audit is not None and not res.audit.valid
    assert_array_equal(res.path, raw)
    assert_allclose(res.length, res.raw_length)
    assert path_length(res.candidate) < res.raw_length  # there was a shorter one, refused
    assert "failed the audit" in res.message and "kept the raw path" in res.message


def test_a_straight_path_is_kept_as_it_is():
    raw = np.array([[0.1, 0.9], [0.9, 0.9]])
    p = Problem(JointSpace([0.0, 0.0], [1.0, 1.0]), raw[0], raw[-1], Wall(), Wall())
    res = PathSimplifier().simplify(p, raw, np.random.default_rng(0))
    assert not res.simplified and res.audit is None
    assert_array_equal(res.path, raw)


def test_the_time_bound_stops_it_and_returns_the_raw_path():
    raw = zigzag()
    res = PathSimplifier(SimplifySettings(max_time=1e-9)).simplify(problem(), raw,
                                                                     np.random.default_rng(0))
    assert res.stopped == "time" and not res.simplified
    assert_array_equal(res.path, raw)


def test_the_rounds_bound_is_kept():
    res = PathSimplifier(SimplifySettings(max_rounds=1)).simplify(problem(), zigzag(),
                                                                  np.random.default_rng(0))
    assert res.rounds == 1 and res.simplified


@pytest.mark.parametrize("bad", [{"max_rounds": 0}, {"max_time": 0.0}, {"max_time": math.inf},
                                 {"range_ratio": 1.5}, {"bspline_steps": -1}, {"max_rounds": 2.0}])
def test_bad_settings_are_refused(bad):
    with pytest.raises(ValueError):
        SimplifySettings(**bad)


def test_a_malformed_path_is_refused():
    with pytest.raises(ValueError, match="path must be"):
        PathSimplifier().simplify(problem(), np.zeros((1, 2)), np.random.default_rng(0))
    with pytest.raises(ValueError, match="path must be"):
        PathSimplifier().simplify(problem(), np.zeros((3, 3)), np.random.default_rng(0))
