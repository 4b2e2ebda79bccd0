"""Benchmark profiles: the paper's protocol, the standard and quick budgets, files and errors."""

import dataclasses
import json

import pytest

from ertchd.bench import (
    BENCHMARK_PLANNERS,
    MIN_RUNS,
    PROFILES,
    Profile,
    get_profile,
    load_profile,
    worst_case_seconds,
)
from ertchd.bench import _profiles as profiles_module
from ertchd.bench._profiles import CONDITION2_PROBLEMS


def test_paper_profile_is_the_papers_protocol():
    p = get_profile("paper")
    assert p.tasks == ("shelf_pick", "box_place", "hook_hang")
    assert p.conditions == ("condition1", "condition2")
    assert p.planners == BENCHMARK_PLANNERS
    assert all(p.n_problems(t, "condition1") == 100 for t in p.tasks)
    assert all(p.n_problems(t, "condition2") is None for t in p.tasks)
    assert p.repeats == 20
    assert [p.time_limit(t) for t in p.tasks] == [60.0, 20.0, 60.0]
    counts = {(t, "condition2"): n for t, n in zip(p.tasks, (6, 8, 7), strict=True)}
    # 8 planners x 20 repeats x (100 + 6 | 8 | 7 problems) x limit
    assert len(p.planners) == 8 and "GMR-RRT-demos" in p.planners and "GMR-RRT" in p.planners
    assert worst_case_seconds(p, counts) == pytest.approx(8 * 20 * (106 * 60 + 108 * 20 + 107 * 60))


def test_quick_fits_ten_minutes_on_two_cores_even_if_everything_times_out():
    q = get_profile("quick")
    assert set(q.planners) == set(BENCHMARK_PLANNERS)
    assert [q.time_limit(t) for t in q.tasks] == [10.0, 5.0, 10.0]
    assert worst_case_seconds(q, workers=2) <= 600 - 60
    assert worst_case_seconds(q) == 16 * (10 + 5 + 10) * 2 == 800  # the docstring's arithmetic
    assert "16 x (10 + 5 + 10) x 2 = 800" in (profiles_module.__doc__ or "")
    t = get_profile("tiny")
    assert t.repeats == 1 and all(t.n_problems(a, c) == 1 for a in t.tasks for c in t.conditions)
    assert {t.time_limit(a) for a in t.tasks} == {2.0}
    assert set(PROFILES) == {"paper", "standard", "quick", "tiny"}


def test_standard_profile_budget_as_documented():
    s = get_profile("standard")
    assert s.planners == BENCHMARK_PLANNERS
    assert [s.time_limit(t) for t in s.tasks] == [60.0, 20.0, 60.0]  # the paper's limits
    assert [s.n_problems(t, "condition1") for t in s.tasks] == [5, 10, 5]
    assert all(s.n_problems(t, "condition2") is None for t in s.tasks)  # all 6 / 8 / 7
    assert s.repeats == 1
    # the docstring's arithmetic: 8 planners x (11 x 60 + 18 x 20 + 12 x 60) s, halved on 2 workers
    assert worst_case_seconds(s) == 8 * (11 * 60 + 18 * 20 + 12 * 60) == 13920
    assert worst_case_seconds(s, workers=2) == 6960.0
    assert "6960 s = 116 min" in (profiles_module.__doc__ or "")
    # every cell has at least the report's evidence threshold of runs
    sizes = {"condition1": None, "condition2": CONDITION2_PROBLEMS}
    for t in s.tasks:
        for c, n in ((c, s.n_problems(t, c) or sizes[c][t]) for c in s.conditions):
            assert n * s.repeats >= MIN_RUNS, (t, c)
    # reduced ERTC-RRTC database, its build bounded by the budget: the docstring's 300 s per task
    assert s.rrtc_experiences < 100 and s.rrtc_time_limit == 10.0
    assert s.rrtc_budget == 300.0 and "at most 300 s per task" in (profiles_module.__doc__ or "")
    assert 2 <= s.trials_per_target <= 3 and s.experiences == 100
    assert (s.ertc_radius, s.ertc_min_frac, s.ertc_max_frac) == (10.0, 0.05, 0.10)


def test_ertc_settings_default_to_the_authors_and_round_trip(tmp_path):
    from ertchd.planners import ERTC

    assert ERTC(None).radius == 10.0  # the authors' value, not OMPL's 5
    for name in PROFILES:
        assert get_profile(name).ertc_radius == 10.0
    p = dataclasses.replace(get_profile("tiny"), ertc_radius=20, ertc_min_frac=0.02, ertc_max_frac=0.05)
    assert isinstance(p.ertc_radius, float)
    d = p.to_dict()
    assert (d["ertc_radius"], d["ertc_min_frac"], d["ertc_max_frac"]) == (20.0, 0.02, 0.05)
    assert Profile.from_dict(json.loads(json.dumps(d))) == p
    js = tmp_path / "r5.json"
    js.write_text(json.dumps({"base": "quick", "name": "r5", "ertc_radius": 5}))
    assert get_profile(str(js)).ertc_radius == 5.0 and get_profile(str(js)).rrtc_budget == 30.0
    toml = tmp_path / "wide.toml"
    toml.write_text('base = "tiny"\nertc_min_frac = 0.10\nertc_max_frac = 0.20\n')
    w = load_profile(toml)
    assert (w.name, w.ertc_radius, w.ertc_min_frac, w.ertc_max_frac) == ("tiny", 10.0, 0.10, 0.20)
    old = get_profile("quick").to_dict()
    for k in ("ertc_radius", "ertc_min_frac", "ertc_max_frac"):
        del old[k]  # a profile written before these fields existed gets the defaults
    assert Profile.from_dict(old) == get_profile("quick")


@pytest.mark.parametrize(
    "change, message",
    [
        ({"ertc_radius": 0}, "ertc_radius must be finite and > 0, got 0"),
        ({"ertc_radius": -5.0}, "ertc_radius must be finite and > 0, got -5.0"),
        ({"ertc_radius": float("inf")}, "ertc_radius must be finite and > 0, got inf"),
        ({"ertc_radius": "ten"}, "ertc_radius must be a number, got 'ten'"),
        ({"ertc_min_frac": float("nan")}, "ertc_min_frac must be finite and > 0, got nan"),
        ({"ertc_min_frac": 0.0}, "ertc_min_frac must be finite and > 0, got 0.0"),
        ({"ertc_max_frac": 1.5}, "ertc_max_frac must be <= 1, got 1.5"),
        ({"ertc_min_frac": 0.1, "ertc_max_frac": 0.1}, r"ertc_min_frac \(0.1\) must be smaller than"),
        ({"ertc_min_frac": 0.3}, r"ertc_min_frac \(0.3\) must be smaller than ertc_max_frac \(0.1\)"),
        ({"rrtc_budget": 0}, "rrtc_budget must be > 0 seconds or null, got 0"),
        ({"rrtc_budget": float("nan")}, "rrtc_budget must be > 0 seconds or null, got nan"),
    ],
)
def test_invalid_ertc_settings_name_field_and_value(change, message):
    with pytest.raises(ValueError, match=message) as info:
        dataclasses.replace(get_profile("tiny"), **change)
    assert "\n" not in str(info.value) and "profile 'tiny'" in str(info.value)


def test_unknown_profile_lists_known_names():
    with pytest.raises(ValueError, match="paper, standard, quick, tiny"):
        get_profile("huge")
    with pytest.raises(ValueError, match="does not exist"):
        get_profile("/nonexistent/profile.toml")


def test_profile_files_json_and_toml(tmp_path):
    js = tmp_path / "mine.json"
    js.write_text(
        json.dumps({"base": "quick", "repeats": 3, "problems": {"box_place": {"condition2": "all"}}})
    )
    p = get_profile(str(js))
    assert p.name == "quick" and p.repeats == 3 and p.time_limit("shelf_pick") == 10.0
    assert p.n_problems("box_place", "condition2") is None
    assert p.n_problems("box_place", "condition1") is None  # not given in the file: all
    toml = tmp_path / "small.toml"
    toml.write_text(
        'name = "small"\ntasks = ["hook_hang"]\nconditions = ["condition1"]\nplanners = ["ERTC-HD"]\n'
        "problems = 4\nrepeats = 2\ntime_limit_scale = 0.5\n\n[time_limits]\nhook_hang = 60\n"
    )
    s = load_profile(toml)
    assert (s.name, s.tasks, s.n_problems("hook_hang", "condition1"), s.time_limit("hook_hang")) == (
        "small",
        ("hook_hang",),
        4,
        30.0,
    )
    assert Profile.from_dict(json.loads(json.dumps(s.to_dict()))) == s
    bad = tmp_path / "bad.json"
    bad.write_text(
        json.dumps({"name": "x", "tasks": ["a"], "conditions": ["c"], "planners": ["p"], "colour": 1})
    )
    with pytest.raises(ValueError, match="unknown profile field"):
        get_profile(bad)


@pytest.mark.parametrize(
    "change",
    [
        {"repeats": 0},
        {"time_limits": {"shelf_pick": 1.0}},
        {"chunk_size": 0},
        {"time_limit_scale": -1},
        {"problems": {"shelf_pick": {"condition1": 0}}},
        {"problems": {"nope": 1}},
        {"planners": ()},
        {"planners": ("A", "A")},
    ],
)
def test_invalid_profiles_raise(change):
    with pytest.raises(ValueError):
        dataclasses.replace(get_profile("tiny"), **change)


def test_only_tasks_keeps_each_tasks_settings():
    from ertchd.bench import get_profile

    quick = get_profile("quick")
    box = quick.only_tasks(["box_place", "box_place"])
    assert box.tasks == ("box_place",)
    assert dict(box.problems) == {"box_place": dict(quick.problems["box_place"])}
    assert get_profile(box.to_dict()) == box  # what a run folder records and --resume reads
    with pytest.raises(ValueError, match="has the tasks"):
        quick.only_tasks(["shelf"])
    with pytest.raises(ValueError, match="none asked for"):
        quick.only_tasks([])
