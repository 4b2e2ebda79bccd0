"""Experience quality in joint space and ERTC-HD-query's per-query experiences (issue 22)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from ertchd.experience import (
    ExperienceDatabase,
    QueryExperiences,
    build_human_database,
    experience_quality,
    quality_summary,
    resample_path,
)
from ertchd.planners import ERTC
from ertchd.robot import fk, ik_family
from ertchd.tasks import PROBLEM_FAMILY, make_problem, task_frame
from ertchd.world import PathAuditor, World, planner_problem


def test_a_straight_line_has_ratio_one_and_no_counter_rotation():
    start, goal = np.array([0.0, 0.1, 0.2, 0.3, 0.5, 0.0]), np.array([1.0, 0.1, 0.2, 0.9, 0.7, 0.6])
    line = np.linspace(start, goal, 101)[None]
    q = experience_quality(line)
    assert_allclose(q["length"], q["straight"], rtol=1e-12)
    assert_allclose(q["length_ratio"], [1.0])
    assert_allclose(q["travel"][0], np.abs(goal - start), atol=1e-12)
    assert_allclose(q["counter_rotation"], [0.0])  # q4 and q6 turn the same way
    assert_allclose(q["min_abs_q5"], [0.5])
    assert_allclose(q["head_step"], q["length"] * 10 / 100, rtol=1e-12)


def test_the_wrist_turning_against_itself_is_counted():
    n = 101
    path = np.zeros((n, 6))
    path[:, 4] = np.linspace(0.3, -0.2, n)           # passes q5 = 0
    path[:, 3] = np.sin(np.linspace(0, np.pi, n))    # q4 out and back by 1 rad
    path[:, 5] = -path[:, 3]                         # q6 against it
    q = experience_quality(path[None])
    assert_allclose(q["counter_rotation"], [2.0], rtol=1e-3)
    assert q["min_abs_q5"][0] < 0.01
    assert q["length_ratio"][0] > 5  # 2 rad on each wrist joint for a 0.5 rad straight line
    s = quality_summary(np.stack([path, np.linspace(path[0], path[-1], n)]))
    assert s["experiences"] == 2 and len(s["median_travel"]) == 6
    with pytest.raises(ValueError, match=r"paths must have shape \(m, N >= 2, 6\)"):
        experience_quality(np.zeros((101, 6)))


@pytest.fixture(scope="module")
def box_db():
    """A small box_place database from the task's own outline as the feature (mocap-like)."""
    feature = resample_path(task_frame("box_place").outline(3), 101)
    db, _ = build_human_database("box_place", "mocap", feature, n=5, seed=0)
    return db


def test_database_records_its_feature_and_query_experience_joins_the_query(box_db):
    assert np.asarray(box_db.metadata["feature"]).shape == (101, 5)
    problem = make_problem("box_place", 3, np.array([0.05, -0.1, 0.02]), "condition1", 0, 0)
    source = QueryExperiences(box_db)
    path = source.experience_for(problem.start, problem.goal)
    assert path is not None and path.shape == (101, 6), source.last_info
    assert_allclose(path[0], problem.start, atol=1e-12)  # the query's own branches at both ends
    assert_allclose(path[-1], problem.goal, atol=1e-12)
    assert set(ik_family(path).tolist()) == {PROBLEM_FAMILY}
    assert source.last_info["query_experience"] and source.last_info["max_jerk"] <= 1.0
    # the query's features map back onto its exact TCP poses, the box's straight-down ones too
    for q in (problem.start, problem.goal):
        assert_allclose(source.frame.tcp_poses(source.feature_of(q)[None])[0], fk(q), atol=1e-12)
    with World(problem.scene) as world, PathAuditor(problem.scene) as auditor:
        res = ERTC(source).solve(planner_problem(problem, world, auditor), 10.0, seed=0, max_iterations=2000)
    assert res.info["experience_source"] == "query"
    assert_allclose(res.info["mapped_experience"], path, atol=1e-9)  # mapping a joined path is identity


def test_query_experiences_fall_back_and_refuse_old_databases(box_db):
    source = QueryExperiences(box_db)
    problem = make_problem("box_place", 3, np.zeros(3), "condition2", 0, 3)
    source.experience_for = lambda start, goal: None  # no feasible rollout: the nearest experience
    with World(problem.scene) as world, PathAuditor(problem.scene) as auditor:
        res = ERTC(source).solve(planner_problem(problem, world, auditor), 10.0, seed=0, max_iterations=50)
    assert res.info["experience_source"] == "database" and res.info["experience_index"] >= 0
    old = ExperienceDatabase(box_db.paths, sources="human", tasks="box_place", channels="mocap", seeds=0)
    with pytest.raises(ValueError, match="has no averaged feature in its metadata"):
        QueryExperiences(old)
