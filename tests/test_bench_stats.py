"""Benchmark statistics on synthetic trial rows with answers computed by hand."""

import math

import numpy as np
import polars as pl
import pytest
from scipy import stats

from ertchd.bench import TrialSpec, bootstrap_ci, make_row, rows_frame, significance, summary, time_reduction

LIMIT = 10.0


def _row(
    planner,
    time_s,
    ok=True,
    valid=True,
    task="shelf_pick",
    cond="condition1",
    pid="p0",
    rep=0,
    status=None,
    limit=LIMIT,
):
    spec = TrialSpec(task, cond, planner, pid, int(pid[1:]), rep, 1000 + rep, limit)
    if ok:
        m = {
            "status": "EXACT",
            "time_s": time_s,
            "state_checks": 100,
            "motion_checks": 10,
            "n_waypoints": 3,
            "path_length": 2.0,
            "smoothness": 0.5,
            "tree_start": 4,
            "tree_goal": 5,
            "path_valid": valid,
        }
    else:
        m = {
            "status": status or "TIMEOUT",
            "time_s": time_s,
            "state_checks": 300,
            "motion_checks": 30,
            "n_waypoints": 0,
            "tree_start": 40,
            "tree_goal": 50,
        }
    return make_row(spec, m | {"hostname": "h", "memory_mb": 1.0})


@pytest.fixture
def table():
    rows = [
        # ERTC-HD: successes at 1, 2, 3 s and one timeout -> 75 %, all-runs mean (1+2+3+10)/4 = 4
        _row("ERTC-HD", 1.0, rep=0),
        _row("ERTC-HD", 2.0, rep=1),
        _row("ERTC-HD", 3.0, pid="p1", rep=0),
        _row("ERTC-HD", LIMIT, ok=False, pid="p1", rep=1),
        # RRT-Connect: 4 s, 6 s and two timeouts -> 50 %, all-runs mean 7.5
        _row("RRT-Connect", 4.0, rep=0),
        _row("RRT-Connect", 6.0, rep=1),
        _row("RRT-Connect", LIMIT, ok=False, pid="p1", rep=0),
        _row("RRT-Connect", LIMIT, ok=False, pid="p1", rep=1),
        # GMR-RRT: one valid path at 2 s, one path failing the re-check, an invalid input (0.01 s)
        _row("GMR-RRT", 2.0, rep=0),
        _row("GMR-RRT", 5.0, valid=False, rep=1),
        _row("GMR-RRT", 0.01, ok=False, status="INVALID_INPUT", pid="p1", rep=0),
    ]
    return rows_frame(rows)


def test_summary_by_hand(table):
    s = summary(table)
    assert s["planner"].to_list() == ["ERTC-HD", "GMR-RRT", "RRT-Connect"]  # the paper's order
    e = s.filter(pl.col("planner") == "ERTC-HD").row(0, named=True)
    assert (e["n"], e["n_success"], e["n_problems"], e["n_timeout"], e["n_invalid_path"]) == (4, 3, 2, 1, 0)
    assert e["success_rate"] == pytest.approx(0.75)
    assert e["mean_time_success"] == pytest.approx(2.0)
    assert e["sd_time_success"] == pytest.approx(1.0)
    assert e["median_time_success"] == pytest.approx(2.0)
    assert e["mean_time_all"] == pytest.approx(4.0)
    assert e["sd_time_all"] == pytest.approx(np.std([1, 2, 3, 10], ddof=1))
    assert e["median_time_all"] == pytest.approx(2.5)
    assert e["q25_time_all"] == pytest.approx(1.75)  # linear: 1 + 0.75 * (2 - 1)
    assert e["q75_time_all"] == pytest.approx(4.75)  # 3 + 0.25 * (10 - 3)
    assert e["p95_time_all"] == pytest.approx(8.95)  # 3 + 0.85 * (10 - 3)
    assert e["mean_state_checks"] == pytest.approx((3 * 100 + 300) / 4)
    assert e["success_sd_problems"] == pytest.approx(np.std([1.0, 0.5], ddof=1))
    assert e["time_limit_s"] == LIMIT
    r = s.filter(pl.col("planner") == "RRT-Connect").row(0, named=True)
    assert r["success_rate"] == pytest.approx(0.5) and r["mean_time_all"] == pytest.approx(7.5)
    assert r["mean_time_success"] == pytest.approx(5.0)


def test_invalid_paths_are_reported_not_counted(table):
    g = summary(table).filter(pl.col("planner") == "GMR-RRT").row(0, named=True)
    assert g["n"] == 3 and g["n_exact"] == 2 and g["n_invalid_input"] == 1
    assert g["n_invalid_path"] == 1
    assert g["n_success"] == 1 and g["success_rate"] == pytest.approx(1 / 3)
    # the invalid path and the invalid input count at the time limit
    assert g["mean_time_all"] == pytest.approx((2.0 + LIMIT + LIMIT) / 3)
    assert g["mean_time_success"] == pytest.approx(2.0)
    assert g["mean_path_length"] == pytest.approx(2.0)


def test_time_reduction_by_hand(table):
    red = time_reduction(summary(table))
    r = red.filter(pl.col("baseline") == "RRT-Connect").row(0, named=True)
    assert r["reduction"] == pytest.approx(1 - 4.0 / 7.5)
    assert (r["t_ours"], r["t_baseline"]) == (pytest.approx(4.0), pytest.approx(7.5))
    assert set(red["baseline"]) == {"GMR-RRT", "RRT-Connect"}
    only = time_reduction(summary(table), baselines=["GMR-RRT"], metric="mean_time_success")
    assert only.height == 1 and only["reduction"][0] == pytest.approx(1 - 2.0 / 2.0)
    with pytest.raises(ValueError):
        time_reduction(summary(table), metric="nope")


def test_bootstrap_ci_covers_truth_and_is_deterministic():
    rng = np.random.default_rng(1)
    x = rng.normal(5.0, 1.0, 400)
    lo, hi = bootstrap_ci(x, "mean", n_boot=2000, seed=3)
    assert lo < 5.0 < hi and hi - lo < 0.4
    assert bootstrap_ci(x, "mean", n_boot=2000, seed=3) == (lo, hi)
    assert bootstrap_ci(x, "mean", n_boot=2000, seed=4) != (lo, hi)
    succ = rng.permutation(np.arange(500) < 350)  # exactly 70 % successes
    slo, shi = bootstrap_ci(succ, "mean", n_boot=2000, seed=0)
    assert slo < 0.7 < shi
    mlo, mhi = bootstrap_ci(x, "median", n_boot=500, seed=0)
    clo, chi = bootstrap_ci(x, np.median, n_boot=500, seed=0)
    assert (mlo, mhi) == pytest.approx((clo, chi)) and mlo < 5.0 < mhi
    assert all(math.isnan(v) for v in bootstrap_ci([], "mean"))


def test_summary_bootstrap_columns(table):
    s1 = summary(table, n_boot=200, seed=9)
    s2 = summary(table, n_boot=200, seed=9)
    assert s1.equals(s2)
    e = s1.filter(pl.col("planner") == "ERTC-HD").row(0, named=True)
    assert e["success_ci_lo"] <= 0.75 <= e["success_ci_hi"]
    assert e["mean_time_all_ci_lo"] <= 4.0 <= e["mean_time_all_ci_hi"]


def test_significance_matches_scipy():
    fast = [_row("ERTC-HD", 1.0 + 0.05 * i, rep=i) for i in range(20)]
    slow = [_row("RRT-Connect", LIMIT, ok=False, rep=i) for i in range(15)]
    slow += [_row("RRT-Connect", 8.0 + 0.1 * i, rep=15 + i) for i in range(5)]
    same = [_row("GMR-RRT", 1.0 + 0.05 * i, rep=i) for i in range(20)]
    sig = significance(rows_frame(fast + slow + same), ours="ERTC-HD")
    r = sig.filter(pl.col("baseline") == "RRT-Connect").row(0, named=True)
    ta = [1.0 + 0.05 * i for i in range(20)]
    tb = [LIMIT] * 15 + [8.0 + 0.1 * i for i in range(5)]
    ref = stats.mannwhitneyu(ta, tb, alternative="two-sided")
    assert r["mwu_p"] == pytest.approx(ref.pvalue) and r["mwu_u"] == pytest.approx(ref.statistic)
    assert r["fisher_p"] == pytest.approx(stats.fisher_exact([[20, 0], [5, 15]]).pvalue)
    assert r["mwu_p"] < 1e-3 and r["fisher_p"] < 1e-3
    assert (r["success_ours"], r["success_baseline"]) == (1.0, 0.25)
    g = sig.filter(pl.col("baseline") == "GMR-RRT").row(0, named=True)
    assert g["mwu_p"] == pytest.approx(1.0) and g["fisher_p"] == pytest.approx(1.0)
    one = significance(rows_frame(fast + slow), ours="ERTC-HD", baseline="RRT-Connect")
    assert one.height == 1
    # identical samples (all failures at the limit) give p = 1 rather than nan
    fails = [_row(p, LIMIT, ok=False, rep=i) for p in ("ERTC-HD", "RRT-Connect") for i in range(3)]
    assert significance(rows_frame(fails))["mwu_p"][0] == 1.0


def test_the_length_after_simplification_is_averaged_over_successes():
    """``mean_simplified_length``: over the successful runs that have one (a row stored before
    the column, or with simplification off, has none)."""
    rows = [_row("ERTC-HD", 1.0, rep=0) | {"simplified_length": 1.0},
            _row("ERTC-HD", 1.0, rep=1) | {"simplified_length": 1.5},
            _row("ERTC-HD", 1.0, rep=2),
            _row("ERTC-HD", 1.0, rep=3, valid=False) | {"simplified_length": 0.1},
            _row("ERTC-HD", LIMIT, ok=False, rep=4)]
    e = summary(rows_frame(rows)).row(0, named=True)
    assert e["mean_path_length"] == pytest.approx(2.0)
    assert e["mean_simplified_length"] == pytest.approx(1.25)
