"""Tests of ertchd.planners on synthetic joint spaces with analytic obstacles."""

from __future__ import annotations

import functools
import math
import time

import numpy as np
import pytest

from ertchd.planners import (
    ERTC,
    GMRRRT,
    LINE_WAYPOINTS,
    OMPL_STATUS_MAP,
    CountingChecker,
    ExperienceSet,
    GaussianMixtureRegression,
    JointSpace,
    MotionValidator,
    OMPLPlanner,
    Planner,
    PlanStatus,
    Problem,
    RRTConnect,
    StateValidityChecker,
    check_time_limit,
    line_experience,
    map_experience,
    select_experience,
    validate_path,
)

# --------------------------------------------------------------------------- fixtures


class DenseChecker:
    """Base: a state predicate plus a motion check sampling the segment every ``step``."""

    step = 0.005

    def __init__(self) -> None:
        self.states = 0

    def free(self, q: np.ndarray) -> bool:
        raise NotImplementedError

    def is_valid(self, q: np.ndarray) -> bool:
        self.states += 1
        return self.free(np.asarray(q, float))

    def check_motion(self, q0: np.ndarray, q1: np.ndarray) -> bool:
        q0 = np.asarray(q0, float)
        q1 = np.asarray(q1, float)
        k = max(math.ceil(float(np.linalg.norm(q1 - q0)) / self.step), 1)
        return all(self.is_valid(q0 + (j / k) * (q1 - q0)) for j in range(1, k + 1))


class Wall2D(DenseChecker):
    """Unit square with a wall ``0.45 <= x <= 0.55``, open for ``0.45 <= y <= 0.55``."""

    def __init__(self, gap: bool = True) -> None:
        super().__init__()
        self.gap = gap

    def free(self, q: np.ndarray) -> bool:
        if 0.45 <= q[0] <= 0.55:
            return self.gap and 0.45 <= q[1] <= 0.55
        return True


class Balls6D(DenseChecker):
    """Balls in [-pi, pi]^6."""

    step = 0.05

    def __init__(self, centers: np.ndarray, radius: float) -> None:
        super().__init__()
        self.centers = np.asarray(centers, float)
        self.r2 = radius * radius

    def free(self, q: np.ndarray) -> bool:
        return bool(np.all(np.sum((self.centers - q) ** 2, axis=1) >= self.r2))


SPACE2 = JointSpace([0.0, 0.0], [1.0, 1.0])
SPACE6 = JointSpace(np.full(6, -np.pi), np.full(6, np.pi))
START2 = np.array([0.1, 0.1])
GOAL2 = np.array([0.9, 0.9])
BALLS = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [1.5, -1.0, 0.5, 0.0, 1.0, -0.5],
        [-1.5, 1.0, -0.5, 0.5, -1.0, 0.5],
        [0.5, 1.5, -1.5, -1.0, 0.0, 1.0],
    ]
)
START6 = np.full(6, -2.0)
GOAL6 = np.full(6, 2.0)


def wall_problem(gap: bool = True, start=START2, goal=GOAL2) -> Problem:
    w = Wall2D(gap)
    return Problem(SPACE2, start, goal, w, w, name="wall2d")


def balls_problem() -> Problem:
    b = Balls6D(BALLS, 1.0)
    return Problem(SPACE6, START6, GOAL6, b, b, name="balls6d")


def through_gap(start, goal, n_pts: int = 101) -> np.ndarray:
    """Polyline start -> gap centre -> goal, resampled to ``n_pts`` waypoints."""
    s, g, m = np.asarray(start, float), np.asarray(goal, float), np.array([0.5, 0.5])
    half = n_pts // 2
    a = np.linspace(s, m, half + 1)
    b = np.linspace(m, g, n_pts - half)[1:]
    return np.vstack([a, b])


def gap_database() -> ExperienceSet:
    paths = np.stack(
        [
            through_gap([0.12, 0.1], [0.88, 0.9]),
            through_gap([0.1, 0.9], [0.9, 0.1]),
            np.linspace([0.2, 0.2], [0.3, 0.8], 101),
        ]
    )
    return ExperienceSet(paths, name="gap")


@functools.cache
def fitted_gmr(dim: int = 2) -> GaussianMixtureRegression:
    rng = np.random.default_rng(0)
    if dim == 2:
        base = through_gap(START2, GOAL2)
    else:
        base = np.linspace(START6, GOAL6, 101)
    paths = base[None] + rng.normal(0.0, 0.01, size=(20, 1, dim))
    return GaussianMixtureRegression(n_components=6, seed=0).fit(paths)


def make_planner(kind: str, dim: int = 2) -> Planner:
    if kind == "rrtc":
        return RRTConnect()
    if kind == "ertc":
        if dim == 2:
            return ERTC(gap_database())
        return ERTC(ExperienceSet(np.linspace(START6, GOAL6, 101)[None]))
    if kind == "gmrrrt":
        return GMRRRT(fitted_gmr(dim))
    if kind == "ompl":
        return OMPLPlanner("RRTConnect")
    raise ValueError(kind)


KINDS = ["rrtc", "ertc", "gmrrrt", "ompl"]


def assert_good_path(res, problem: Problem) -> None:
    assert res.status is PlanStatus.EXACT, res.message
    assert res.solved
    assert res.path_valid is True
    assert res.path is not None and res.path.ndim == 2 and res.path.shape[1] == problem.space.dim
    np.testing.assert_allclose(res.path[0], problem.start, atol=1e-12)
    np.testing.assert_allclose(res.path[-1], problem.goal, atol=1e-12)
    assert validate_path(res.path, problem.validity, problem.motion, space=problem.space)
    assert res.checks.total > 0
    assert res.planning_time > 0.0


# ------------------------------------------------------------------------------ space


def test_joint_space_basics() -> None:
    sp = JointSpace([-1.0, 0.0, 2.0], [1.0, 1.0, 4.0])
    assert sp.dim == 3
    assert sp.extent == pytest.approx(math.sqrt(4 + 1 + 4))
    assert sp.contains([0.0, 0.5, 3.0])
    assert not sp.contains([0.0, 1.5, 3.0])
    assert not sp.contains([0.0, np.nan, 3.0])
    assert not sp.contains([0.0, 0.5])
    assert sp.distance([0, 0, 2], [0, 1, 2]) == pytest.approx(1.0)
    np.testing.assert_allclose(sp.distance(np.zeros((2, 3)), np.ones(3)), [math.sqrt(3)] * 2)
    np.testing.assert_allclose(sp.interpolate([0, 0, 2], [1, 1, 4], 0.5), [0.5, 0.5, 3.0])
    assert sp.interpolate([0, 0, 2], [1, 1, 4], [0.0, 1.0]).shape == (2, 3)
    rng = np.random.default_rng(0)
    qs = sp.sample_uniform(rng, 1000)
    assert qs.shape == (1000, 3) and sp.contains_all(qs)
    assert sp.contains(sp.sample_uniform(rng))
    np.testing.assert_allclose(sp.clip([5.0, -5.0, 3.0]), [1.0, 0.0, 3.0])
    assert sp.contains(sp.sample_uniform_near(rng, [1.0, 1.0, 4.0], 0.5))
    for lo, hi in (([0.0], [0.0]), ([0.0, 1.0], [1.0]), ([np.nan], [1.0]), ([], [])):
        with pytest.raises(ValueError):
            JointSpace(lo, hi)


def test_protocols_and_counting() -> None:
    w = Wall2D()
    assert isinstance(w, StateValidityChecker) and isinstance(w, MotionValidator)
    for kind in KINDS:
        assert isinstance(make_planner(kind), Planner)
    c = CountingChecker(w, w)
    assert c.is_valid(np.array([0.1, 0.1])) and not c.is_valid(np.array([0.5, 0.2]))
    assert not c.check_motion(np.array([0.1, 0.2]), np.array([0.9, 0.2]))
    assert (c.states, c.motions) == (2, 1)
    assert c.counts().total == 3


# ----------------------------------------------------------------------- easy problems


@pytest.mark.parametrize("kind", KINDS)
def test_solves_wall_2d(kind: str) -> None:
    problem = wall_problem()
    res = make_planner(kind).solve(problem, time_limit=10.0, seed=1)
    assert_good_path(res, problem)
    assert res.seed == 1 and res.problem == "wall2d"
    if kind in ("rrtc", "ompl"):  # OMPL goes through problem.motion too
        assert res.checks.motions > 0 and res.tree_sizes[1] > 0


@pytest.mark.parametrize("kind", KINDS)
def test_solves_balls_6d(kind: str) -> None:
    problem = balls_problem()
    res = make_planner(kind, dim=6).solve(problem, time_limit=10.0, seed=2)
    assert_good_path(res, problem)


def test_checks_are_counted_by_the_planner() -> None:
    problem = wall_problem()
    res = RRTConnect().solve(problem, 5.0, seed=0)
    # every `is_valid` reaching the checker came from the planner, its motion checks or the
    # final re-check; the planner's own count must be positive and not exceed them
    assert 0 < res.checks.states <= problem.validity.states
    assert res.checks.motions > 0
    assert res.tree_sizes[0] >= 1 and res.tree_sizes[1] >= 1
    assert res.iterations >= 1


@pytest.mark.parametrize("name", ["RRT", "BKPIECE1"])
def test_ompl_other_planners(name: str) -> None:
    problem = wall_problem()
    res = OMPLPlanner(name).solve(problem, time_limit=10.0, seed=0)
    assert_good_path(res, problem)
    assert res.info["motion_validator"] == "problem.motion"


def test_ompl_own_motion_validator() -> None:
    problem = wall_problem()
    res = OMPLPlanner("RRTConnect", motion_validator=False, resolution=0.002).solve(problem, 10.0, seed=0)
    assert_good_path(res, problem)
    assert res.checks.motions == 0 and res.checks.states > 0
    assert res.info["resolution"] == pytest.approx(0.002)


def test_ompl_status_map_covers_every_status() -> None:
    from ompl import base as ob

    names = {s.name for s in ob.PlannerStatus.PlannerStatusType} - {"TYPE_COUNT"}
    assert names <= set(OMPL_STATUS_MAP)
    with pytest.raises(ValueError):
        OMPLPlanner("NoSuchPlanner")
    with pytest.raises(ValueError):
        OMPLPlanner("RRTConnect", params={"no_such_param": 1})
    res = OMPLPlanner("RRT", params={"goal_bias": 0.2}).solve(wall_problem(), 10.0, seed=0)
    assert res.solved


# -------------------------------------------------------------------------------- ERTC


def test_select_and_map_experience() -> None:
    starts = np.array([[0.0, 0.0], [1.0, 1.0]])
    goals = np.array([[1.0, 1.0], [0.0, 0.1]])
    i, rev, cost = select_experience(starts, goals, [0.0, 0.1], [1.0, 1.0])
    assert (i, rev) == (1, True) and cost == pytest.approx(0.0)
    i, rev, _ = select_experience(starts, goals, [0.0, 0.0], [1.0, 1.0])
    assert (i, rev) == (0, False)
    e = np.linspace([0.0, 0.0], [1.0, 0.0], 11)
    m = map_experience(e, [0.0, 1.0], [2.0, 1.0])
    np.testing.assert_allclose(m[0], [0.0, 1.0])
    np.testing.assert_allclose(m[-1], [2.0, 1.0])
    np.testing.assert_allclose(m[5], [1.0, 1.0])


def test_ertc_returns_mapped_experience() -> None:
    problem = wall_problem()
    db = gap_database()
    res = ERTC(db).solve(problem, 5.0, seed=0)
    assert_good_path(res, problem)
    assert res.info["experience_index"] == 0
    assert res.info["experience_reversed"] is False
    assert res.info["mapped_returned"] is True
    assert res.info["solved_by"] == "mapping"
    expected = map_experience(db.paths[0], problem.start, problem.goal)
    np.testing.assert_allclose(res.path, expected, atol=1e-12)
    assert res.iterations == 0
    assert res.checks.motions == 100


def test_ertc_uses_reversed_experience() -> None:
    problem = wall_problem(start=[0.9, 0.1], goal=[0.1, 0.9])
    res = ERTC(gap_database()).solve(problem, 5.0, seed=0)
    assert_good_path(res, problem)
    assert res.info["experience_index"] == 1
    assert res.info["experience_reversed"] is True
    assert res.info["mapped_returned"] is True


def test_ertc_starts_and_goals_override_endpoints() -> None:
    db = gap_database()
    starts = db.paths[:, 0].copy()
    goals = db.paths[:, -1].copy()
    starts[2], goals[2] = START2, GOAL2  # claim experience 2 is the nearest one
    res = ERTC(ExperienceSet(db.paths, starts=starts, goals=goals)).solve(wall_problem(), 5.0, seed=0)
    assert res.info["experience_index"] == 2


@pytest.mark.parametrize("seed", [0, 1])
def test_ertc_repairs_invalid_experience(seed: int) -> None:
    start, goal = np.array([0.1, 0.3]), np.array([0.9, 0.3])
    problem = wall_problem(start=start, goal=goal)
    db = ExperienceSet(np.linspace(start, goal, 101)[None])  # straight through the wall
    mapped = map_experience(db.paths[0], start, goal)
    assert not validate_path(mapped, problem.validity, problem.motion)
    res = ERTC(db).solve(problem, 10.0, seed=seed)
    assert_good_path(res, problem)
    assert res.info["mapped_returned"] is False
    assert res.info["solved_by"] in ("start_tree", "goal_tree", "connect")
    assert res.path.shape != mapped.shape or not np.allclose(res.path, mapped)
    assert res.tree_sizes[0] + res.tree_sizes[1] > 2


def test_ertc_repairs_in_6d() -> None:
    problem = balls_problem()  # the straight experience crosses the ball at the origin
    db = ExperienceSet(np.linspace(START6, GOAL6, 101)[None])
    res = ERTC(db).solve(problem, 10.0, seed=0)
    assert_good_path(res, problem)
    assert res.info["mapped_returned"] is False


def test_ertc_without_database_follows_the_straight_line() -> None:
    """ERTC(None): OMPL ERTConnect's no-experience default, the joint-space line start → goal."""
    start, goal = np.array([0.1, 0.5]), np.array([0.9, 0.5])  # through the gap: the line is free
    res = ERTC(None).solve(wall_problem(start=start, goal=goal), 5.0, seed=0)
    assert res.solved and res.info["solved_by"] == "mapping"
    assert res.info["experience_index"] == -1 and res.info["selection_cost"] == 0.0
    np.testing.assert_allclose(res.path, np.linspace(start, goal, LINE_WAYPOINTS), atol=1e-12)
    np.testing.assert_allclose(line_experience(start, goal, 3), [start, (start + goal) / 2, goal])
    with pytest.raises(ValueError, match="n_waypoints must be an integer >= 2"):
        line_experience(start, goal, 1)


@pytest.mark.parametrize("seed", [0, 1])
def test_ertc_without_database_repairs_the_line(seed: int) -> None:
    """Through the wall the line is the reference the trees morph: the same search as a
    database holding only that line."""
    start, goal = np.array([0.1, 0.3]), np.array([0.9, 0.3])
    problem = wall_problem(start=start, goal=goal)
    res = ERTC(None).solve(problem, 10.0, seed=seed, max_iterations=400)
    assert_good_path(res, problem)
    assert res.info["mapped_returned"] is False
    same = ERTC(ExperienceSet(line_experience(start, goal)[None])).solve(
        problem, 10.0, seed=seed, max_iterations=400)
    np.testing.assert_array_equal(res.path, same.path)
    assert res.iterations == same.iterations


@pytest.mark.parametrize(
    "paths, fragment",
    [
        (np.zeros((0, 101, 2)), "empty"),
        (np.zeros((1, 101, 3)), "joints"),
        (np.zeros((101, 2)), "shape"),
        (np.zeros((1, 1, 2)), "at least 2"),
        (np.full((1, 101, 2), np.nan), "NaN"),
    ],
)
def test_ertc_bad_database(paths: np.ndarray, fragment: str) -> None:
    res = ERTC(ExperienceSet(paths)).solve(wall_problem(), 1.0, seed=0)
    assert res.status is PlanStatus.INVALID_INPUT
    assert res.path is None and res.path_valid is None
    assert fragment in res.message


def test_ertc_database_without_paths_and_bad_ends() -> None:
    res = ERTC(object()).solve(wall_problem(), 1.0, seed=0)
    assert res.status is PlanStatus.INVALID_INPUT and "paths" in res.message
    db = ExperienceSet(np.zeros((2, 101, 2)), starts=np.zeros((3, 2)))
    res = ERTC(db).solve(wall_problem(), 1.0, seed=0)
    assert res.status is PlanStatus.INVALID_INPUT and "starts" in res.message
    with pytest.raises(ValueError):
        ERTC(db, min_frac=0.2, max_frac=0.1)
    with pytest.raises(ValueError):
        ERTC(db, radius=-1.0)


# --------------------------------------------------------------------------------- GMR


def test_gmr_recovers_mean_curve() -> None:
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 1.0, 101)
    curve = np.stack([0.5 + 0.3 * np.sin(2 * np.pi * t), 0.2 + 0.6 * t, np.cos(np.pi * t)], 1)
    paths = curve[None] + rng.normal(0.0, 0.01, size=(30, 1, 3)) + rng.normal(0.0, 0.005, size=(30, 101, 3))
    gmr = GaussianMixtureRegression(n_components=10, seed=0).fit(ExperienceSet(paths))
    assert gmr.fitted and gmr.dim == 3
    tq = np.linspace(0.02, 0.98, 25)
    mean, cov = gmr.predict(tq)
    assert mean.shape == (25, 3) and cov.shape == (25, 3, 3)
    truth = np.stack([0.5 + 0.3 * np.sin(2 * np.pi * tq), 0.2 + 0.6 * tq, np.cos(np.pi * tq)], 1)
    assert np.max(np.abs(mean - truth)) < 0.03
    assert np.all(np.linalg.eigvalsh(cov) > -1e-12)
    assert np.all(np.sqrt(np.diagonal(cov, axis1=1, axis2=2)) < 0.05)
    m1, c1 = gmr.predict(0.5)
    assert m1.shape == (3,) and c1.shape == (3, 3)
    np.testing.assert_allclose(m1, gmr.predict([0.5])[0][0])
    # same seed, same model
    again = GaussianMixtureRegression(n_components=10, seed=0).fit(paths)
    np.testing.assert_allclose(again.means_, gmr.means_)


def test_gmr_errors() -> None:
    with pytest.raises(RuntimeError):
        GaussianMixtureRegression().predict(0.5)
    with pytest.raises(ValueError):
        GaussianMixtureRegression().fit(np.zeros((0, 10, 2)))
    res = GMRRRT(GaussianMixtureRegression()).solve(wall_problem(), 1.0, seed=0)
    assert res.status is PlanStatus.INVALID_INPUT and "not fitted" in res.message
    res = GMRRRT(fitted_gmr(6)).solve(wall_problem(), 1.0, seed=0)
    assert res.status is PlanStatus.INVALID_INPUT and "outputs" in res.message


def test_gmrrrt_uses_gmr_samples() -> None:
    res = GMRRRT(fitted_gmr(2), bias=1.0).solve(wall_problem(), 10.0, seed=0)
    assert res.solved and res.info["gmr_samples"] > 0
    res = GMRRRT(fitted_gmr(2), bias=0.0).solve(wall_problem(), 10.0, seed=0)
    assert res.solved and res.info["gmr_samples"] == 0


# ------------------------------------------------------------------ determinism, limits


@pytest.mark.parametrize("kind", KINDS)
def test_same_seed_same_path(kind: str) -> None:
    problem = wall_problem(start=[0.1, 0.3], goal=[0.9, 0.3])  # ERTC must search here
    planner = make_planner(kind)
    a = planner.solve(problem, 10.0, seed=5)
    b = planner.solve(problem, 10.0, seed=5)
    assert a.solved and b.solved
    np.testing.assert_array_equal(a.path, b.path)
    assert a.checks == b.checks
    c = planner.solve(problem, 10.0, seed=6)
    assert c.solved
    assert c.path.shape != a.path.shape or not np.array_equal(c.path, a.path)


@pytest.mark.parametrize("kind", KINDS)
def test_time_limit_respected(kind: str) -> None:
    problem = wall_problem(gap=False, start=[0.1, 0.3], goal=[0.9, 0.3])
    res = make_planner(kind).solve(problem, time_limit=0.5, seed=0)
    assert res.status is PlanStatus.TIMEOUT, res.message
    assert res.path is None and res.path_valid is None
    assert 0.5 <= res.planning_time <= 0.6


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf"), "soon"])
def test_bad_time_limit_raises(kind: str, bad) -> None:
    with pytest.raises(ValueError, match="time_limit"):
        make_planner(kind).solve(wall_problem(), bad, seed=0)


def test_check_time_limit() -> None:
    assert check_time_limit(2) == 2.0


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize(
    "start, goal, fragment",
    [
        ([0.5, 0.2], GOAL2, "collision"),
        ([-0.1, 0.2], GOAL2, "outside the joint limits"),
        (START2, [np.nan, 0.5], "NaN"),
        (START2, [0.9, 0.9, 0.1], "shape"),
        (START2, [0.5, 0.8], "goal is invalid"),
    ],
)
def test_invalid_inputs(kind: str, start, goal, fragment: str) -> None:
    problem = wall_problem(start=start, goal=goal)
    res = make_planner(kind).solve(problem, 1.0, seed=0)
    assert res.status is PlanStatus.INVALID_INPUT
    assert res.path is None and res.path_valid is None
    assert fragment in res.message
    assert res.planning_time < 0.5


# ---------------------------------------------------------------------------- validate


def test_validate_path_reports() -> None:
    w = Wall2D()
    good = np.array([[0.1, 0.1], [0.5, 0.5], [0.9, 0.9]])
    rep = validate_path(good, w, w, space=SPACE2, start=START2, goal=GOAL2)
    assert rep and rep.valid and rep.message == "ok"
    bad = np.array([[0.1, 0.2], [0.5, 0.2], [0.9, 0.2], [1.2, 0.2]])
    rep = validate_path(bad, w, w, space=SPACE2)
    assert not rep
    assert rep.invalid_states == [1]
    assert rep.invalid_segments == [0, 1]  # both segments touching the waypoint in the wall
    assert rep.out_of_bounds == [3]
    # a segment that jumps the wall between two valid waypoints
    hop = np.array([[0.4, 0.2], [0.6, 0.2]])
    rep = validate_path(hop, w, w)
    assert not rep and rep.invalid_states == [] and rep.invalid_segments == [0]
    assert not validate_path(good, w, w, start=[0.0, 0.0])
    assert not validate_path(np.zeros((0, 2)), w, w)
    assert not validate_path(np.array([[np.nan, 0.1]]), w, w)


def test_recheck_checkers_are_used() -> None:
    class Reject(DenseChecker):
        def free(self, q: np.ndarray) -> bool:
            return True

        def check_motion(self, q0, q1) -> bool:
            return False

    w = Wall2D()
    problem = Problem(SPACE2, START2, GOAL2, w, w, recheck_validity=w, recheck_motion=Reject())
    res = RRTConnect().solve(problem, 5.0, seed=0)
    assert res.solved and res.path_valid is False
    assert res.info["validation"].invalid_segments


def test_trees_are_reported_for_inspection() -> None:
    """RRT-Connect and ERTC hand back their trees (nodes, parents) rooted at start and goal."""
    start, goal = np.array([0.1, 0.3]), np.array([0.9, 0.3])
    problem = wall_problem(start=start, goal=goal)
    db = ExperienceSet(np.linspace(start, goal, 101)[None])
    for planner in (RRTConnect(), ERTC(db)):
        res = planner.solve(problem, 10.0, seed=1)
        (s_nodes, s_par), (g_nodes, g_par) = res.info["trees"]
        np.testing.assert_allclose(s_nodes[0], start)
        np.testing.assert_allclose(g_nodes[0], goal)
        assert (len(s_nodes), len(g_nodes)) == res.tree_sizes
        assert s_par[0] == -1 and np.all(s_par[1:] < np.arange(1, len(s_par)))


# --------------------------------------------------------------------------- planner base, counter, tree


def test_a_planner_writes_only_its_core_and_the_base_checks_times_and_rechecks():
    from ertchd.planners import Outcome

    calls = []

    class Straight(Planner):
        name = "straight"

        def _solve(self, problem, checker, rng, deadline):
            calls.append(deadline)
            assert checker.is_valid(problem.start)  # counted like the input checks
            return Outcome(PlanStatus.EXACT, path=np.array([problem.start, problem.goal]))

    wall = Wall2D()
    blocked = Problem(JointSpace(np.zeros(2), np.ones(2)), [0.1, 0.1], [0.9, 0.1], wall, wall)
    res = Straight().solve(blocked, 1.0, seed=3)
    assert res.solved and res.planner == "straight" and res.seed == 3
    assert res.path_valid is False  # the re-check sees the wall the core ignored
    assert res.checks.states == 3 and res.checks.motions == 0  # start, goal, core's one
    bad = Problem(JointSpace(np.zeros(2), np.ones(2)), [0.5, 0.1], [0.9, 0.1], wall, wall)
    res = Straight().solve(bad, 1.0)
    assert res.status is PlanStatus.INVALID_INPUT and "start is invalid" in res.message
    assert len(calls) == 1  # the core never saw the bad problem
    with pytest.raises(ValueError, match="time_limit"):
        Straight().solve(blocked, 0.0)


def test_check_counts_is_one_counter_for_planners_and_checkers():
    import pickle

    from ertchd.planners import CheckCounts

    row = np.full(9, 7.0)
    live = CheckCounts.over(row)
    assert live.as_tuple() == (0, 0, 0, 0, 0) and row[5] == 7.0  # only its five columns
    row[0] += 4
    row[1] += 2
    assert (live.states, live.motions, live.total) == (4, 2, 6)
    snap = live.copy()
    row[0] += 1
    assert snap.states == 4 and live.states == 5
    assert pickle.loads(pickle.dumps(snap)) == snap == CheckCounts(4, 2)
    live.reset()
    assert live == CheckCounts() and live.as_dict()["covered"] == 0


def test_node_buffer_nearest_is_the_exact_nearest_first_on_ties():
    from ertchd.planners._tree import NodeBuffer

    rng = np.random.default_rng(5)
    pts = rng.uniform(-3.0, 3.0, (700, 6))
    tree = NodeBuffer(6, capacity=4)  # grows several times
    for p in pts:
        tree.add(p, -1)
    for q in rng.uniform(-3.0, 3.0, (300, 6)):
        assert tree.nearest(q) == int(np.argmin(((pts - q) ** 2).sum(axis=1)))
    tree.add(pts[10], 0)  # a duplicate of node 10: the first one wins
    assert tree.nearest(pts[10]) == 10
    assert tree.nearest(np.asfortranarray(pts)[42]) == 42  # a strided row is fine


def test_node_buffer_index_gives_the_scans_answer_ties_and_duplicates_included():
    """Past ``KD_MIN_TAIL`` nodes the k-d tree (plus the scan of the newest nodes) answers
    every query exactly as the brute-force scan over all nodes: same distances, first index
    on ties, through several rebuilds."""
    from ertchd.planners._tree import NodeBuffer, _nearest

    rng = np.random.default_rng(11)
    for dim, n in ((6, 6000), (2, 3000)):
        pts = rng.uniform(-3.0, 3.0, (n, dim))
        pts[100:200] = pts[:100]  # exact duplicates
        pts[300:500] = np.round(pts[300:500])  # grid points: equal distances to grid queries
        pts[600:900] = pts[599]  # one point many times
        tree = NodeBuffer(dim, capacity=4)
        builds, mismatches = set(), 0
        for i, p in enumerate(pts):
            tree.add(p, -1)
            if i % 53 == 0 and i > 0:
                qs = np.vstack([rng.uniform(-3.0, 3.0, (3, dim)), pts[rng.integers(i + 1, size=2)],
                                np.round(rng.uniform(-3.0, 3.0, (2, dim))), pts[599][None]])
                for q in qs:
                    want = _nearest(tree._cols, 0, tree.size, q, np.empty(tree.capacity))
                    mismatches += tree.nearest(q) != want
                builds.add(tree._indexed)
        assert mismatches == 0
        assert len(builds - {0}) >= 3  # the index was built and rebuilt
        assert tree.nearest(pts[599]) == 599 and tree.nearest(pts[150]) == 50
    # degenerate queries answer as the scan does: every distance overflowing to inf (the
    # first node), a NaN in the query (the scan's first node)
    far = NodeBuffer(2)
    for p in rng.normal(size=(600, 2)) * 1e200:
        far.add(p, -1)
    for q in (np.zeros(2), np.array([np.nan, 0.0])):
        assert far.nearest(q) == _nearest(far._cols, 0, far.size, q, np.empty(far.capacity)) == 0


class SlowWall2D(Wall2D):
    """The same answers as `Wall2D`, each state check ~20 µs slower."""

    def free(self, q: np.ndarray) -> bool:
        t_end = time.perf_counter() + 2e-5
        while time.perf_counter() < t_end:
            pass
        return super().free(q)


@pytest.mark.parametrize("kind", ["rrtc", "ertc", "gmrrrt"])
def test_an_iteration_cap_gives_the_same_search_whatever_the_checker_speed(kind: str) -> None:
    """With ``max_iterations`` a search stops after the same work: the same trees from a
    fast and a slow checker with the same answers, the shorter run's trees a prefix of the
    longer's, and the stop reported as the iteration limit."""
    start, goal = [0.1, 0.3], [0.9, 0.3]
    fast, slow = (Problem(SPACE2, start, goal, w, w) for w in (Wall2D(False), SlowWall2D(False)))
    planner = make_planner(kind)
    a = planner.solve(fast, 30.0, seed=2, max_iterations=40)
    b = planner.solve(slow, 30.0, seed=2, max_iterations=40)
    c = planner.solve(fast, 30.0, seed=2, max_iterations=80)
    assert a.status is PlanStatus.TIMEOUT and "iteration limit (40)" in a.message
    assert a.iterations == b.iterations == 40 and c.iterations == 80
    assert b.planning_time > a.planning_time
    assert a.checks == b.checks
    for (na, pa), (nb, pb), (nc, pc) in zip(a.info["trees"], b.info["trees"], c.info["trees"],
                                             strict=True):
        np.testing.assert_array_equal(na, nb)
        np.testing.assert_array_equal(pa, pb)
        np.testing.assert_array_equal(nc[: len(na)], na)
        np.testing.assert_array_equal(pc[: len(pa)], pa)


@pytest.mark.parametrize("bad", [0, -3, 2.5, True, "10"])
def test_bad_iteration_caps_and_planners_without_iterations_refuse(bad) -> None:
    with pytest.raises(ValueError, match="max_iterations must be a positive integer"):
        RRTConnect().solve(wall_problem(), 1.0, max_iterations=bad)
    with pytest.raises(ValueError, match="does not count iterations"):
        OMPLPlanner("RRTConnect").solve(wall_problem(), 1.0, max_iterations=10)
