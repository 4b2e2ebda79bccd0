"""Benchmark statistics on the trial table (polars): summaries, time reductions, CIs, tests.

Conventions
-----------
success
    ``solved`` and ``path_valid`` is not False. A run whose returned path fails the independent
    re-check is a planner bug: it is *not* a success, it is counted in ``n_invalid_path``.
time over all runs (``*_time_all``)
    ``time_s`` for successes and the trial's time limit for every other run (timeouts, invalid
    inputs, failures, invalid paths). This is the reading of the paper's "mean calculation time"
    used for Fig. 8 and the time reductions; the mean over successful runs only
    (``*_time_success``) is reported beside it.
quantiles
    Linear interpolation between order statistics (numpy's default); sd is the sample sd
    (ddof = 1, null for a single run).
"""

from __future__ import annotations

import math
import warnings
import zlib
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import polars as pl
from scipy import stats as _st

from ertchd.tasks import CONDITIONS, TASK_NAMES

from ._profiles import PLANNERS

__all__ = [
    "GROUP",
    "bootstrap_ci",
    "order_frame",
    "significance",
    "summary",
    "time_reduction",
    "with_outcomes",
]

#: Grouping columns of every summary.
GROUP: tuple[str, ...] = ("task", "condition", "planner")


def with_outcomes(table: pl.DataFrame) -> pl.DataFrame:
    """Add ``invalid_path``, ``success`` and ``time_all`` (failures at the time limit) columns."""
    invalid = (pl.col("solved") & (pl.col("path_valid") == False)).fill_null(False)  # noqa: E712
    return (
        table.with_columns(invalid.alias("invalid_path"))
        .with_columns((pl.col("solved") & ~pl.col("invalid_path")).alias("success"))
        .with_columns(
            pl.when(pl.col("success"))
            .then(pl.col("time_s"))
            .otherwise(pl.col("time_limit_s"))
            .alias("time_all")
        )
    )


def _rank(values: Sequence[str], canonical: Sequence[str]) -> dict[str, int]:
    extra = sorted(v for v in set(values) if v not in canonical)
    order = [c for c in canonical if c in set(values)] + extra
    return {v: i for i, v in enumerate(order)}


def order_frame(df: pl.DataFrame, planners: Sequence[str] | None = None) -> pl.DataFrame:
    """Sort by task (paper order), condition, planner (``planners`` or the paper's order)."""
    if df.height == 0:
        return df
    by = []
    for col, canon in (("task", TASK_NAMES), ("condition", CONDITIONS),
                       ("planner", planners or PLANNERS)):
        if col in df.columns:
            r = _rank(df[col].unique().to_list(), canon)
            by.append(pl.col(col).replace_strict(r, return_dtype=pl.Int64))
    return df.sort(by) if by else df


def bootstrap_ci(
    values: Any,
    stat: str | Callable[[np.ndarray], float] = "mean",
    n_boot: int = 2000,
    seed: int = 0,
    level: float = 0.95,
) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of ``stat`` over ``values`` (`scipy.stats.bootstrap`).

    ``scipy.stats.bootstrap(method="percentile")`` draws ``n_boot`` resamples of ``values``
    with replacement, as one ``(n_boot, n)`` block of indices from
    ``numpy.random.default_rng(seed)``, and returns the ``(1 - level) / 2`` and
    ``(1 + level) / 2`` quantiles (linear interpolation) of the statistic over the resamples.
    One value gives ``(stat, stat)`` without resampling (scipy needs two; every resample of one
    value is that value).

    Parameters
    ----------
    values : array_like, shape (n,)
        Samples (booleans give a success-rate CI with ``stat="mean"``).
    stat : {"mean", "median"} or callable
        Statistic of one resample (a callable gets a 1-D array).
    n_boot : int
        Number of resamples.
    seed : int
        Seed of the resampling; the same seed gives the same interval.
    level : float
        Coverage, e.g. 0.95 for the 2.5 % and 97.5 % percentiles.

    Returns
    -------
    (float, float)
        Lower and upper bound; ``(nan, nan)`` for no values.
    """
    x = np.asarray(values, dtype=float).ravel()
    if x.size == 0:
        return (math.nan, math.nan)
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), got {level!r}")
    if int(n_boot) < 1:
        raise ValueError(f"n_boot must be >= 1, got {n_boot!r}")
    if stat == "mean":
        fn, vectorized = np.mean, True
    elif stat == "median":
        fn, vectorized = np.median, True
    elif callable(stat):
        fn, vectorized = (lambda a: float(stat(a))), False
    else:
        raise ValueError(f"stat must be 'mean', 'median' or a callable, got {stat!r}")
    if x.size == 1:
        v = float(fn(x))
        return (v, v)
    # scipy also returns the standard error (ddof = 1) of the resampled statistic, unused here
    # and undefined for one resample: silence its warnings for that case.
    with warnings.catch_warnings(), np.errstate(invalid="ignore", divide="ignore"):
        warnings.filterwarnings("ignore", "Degrees of freedom <= 0", RuntimeWarning)
        res = _st.bootstrap(
            (x,),
            fn,
            n_resamples=int(n_boot),
            vectorized=vectorized,
            confidence_level=level,
            method="percentile",
            rng=np.random.default_rng(seed),
        )
    return (float(res.confidence_interval.low), float(res.confidence_interval.high))


def _group_seed(seed: int, parts: Sequence[Any]) -> np.random.SeedSequence:
    return np.random.SeedSequence(int(seed), spawn_key=(zlib.crc32("|".join(map(str, parts)).encode()),))


def _bootstrap_columns(
    df: pl.DataFrame, group: list[str], n_boot: int, seed: int, level: float
) -> pl.DataFrame:
    """Bootstrap CIs of the success rate and of the mean time over all runs, one row per group.

    Each group's two resampling seeds are spawned from ``seed`` and the group's name
    (`_group_seed`), so a group's CI does not depend on which other groups the table holds.
    """
    ci = []
    for key, sub in df.group_by(group):
        ss = _group_seed(seed, key)
        s1, s2 = (int(s.generate_state(1)[0]) for s in ss.spawn(2))
        lo_s, hi_s = bootstrap_ci(sub["success"].cast(pl.Float64).to_numpy(), "mean", n_boot, s1, level)
        lo_t, hi_t = bootstrap_ci(sub["time_all"].to_numpy(), "mean", n_boot, s2, level)
        ci.append(
            dict(
                zip(group, key, strict=True),
                success_ci_lo=lo_s,
                success_ci_hi=hi_s,
                mean_time_all_ci_lo=lo_t,
                mean_time_all_ci_hi=hi_t,
            )
        )
    return pl.from_dicts(ci)


def summary(
    table: pl.DataFrame,
    n_boot: int = 0,
    seed: int = 0,
    level: float = 0.95,
    planners: Sequence[str] | None = None,
) -> pl.DataFrame:
    """Per task x condition x planner statistics.

    Parameters
    ----------
    table : polars.DataFrame
        Trial rows (`ertchd.bench._schema.ROW_SCHEMA`).
    n_boot : int
        Bootstrap resamples for the CI columns; 0 leaves them out.
    seed, level : int, float
        Bootstrap seed (each group derives its own from it and its name) and coverage.
    planners : sequence of str, optional
        Planner order of the result (default: the paper's).

    Returns
    -------
    polars.DataFrame
        One row per group with columns: task, condition, planner, n, n_problems, n_success,
        success_rate, success_sd_problems (sd over problems of the per-problem success rate),
        n_exact, n_timeout, n_invalid_input, n_failure, n_invalid_path, time_limit_s,
        mean_time_success, sd_time_success, median_time_success, mean_time_all, sd_time_all,
        median_time_all, q25_time_all, q75_time_all, p95_time_all, mean_state_checks,
        mean_motion_checks, mean_path_length, mean_smoothness, mean_simplified_length (the
        length after simplification, over the successful runs that have one), and with
        ``n_boot > 0`` success_ci_lo, success_ci_hi, mean_time_all_ci_lo, mean_time_all_ci_hi.
    """
    df = with_outcomes(table)
    group = list(GROUP)
    ok = pl.col("success")
    t_ok = pl.col("time_s").filter(ok)
    t_all = pl.col("time_all")
    status = pl.col("status")
    out = df.group_by(group).agg(
        pl.len().cast(pl.Int64).alias("n"),
        pl.col("problem_id").n_unique().cast(pl.Int64).alias("n_problems"),
        ok.sum().cast(pl.Int64).alias("n_success"),
        ok.cast(pl.Float64).mean().alias("success_rate"),
        (status == "EXACT").sum().cast(pl.Int64).alias("n_exact"),
        (status == "TIMEOUT").sum().cast(pl.Int64).alias("n_timeout"),
        (status == "INVALID_INPUT").sum().cast(pl.Int64).alias("n_invalid_input"),
        (status == "FAILURE").sum().cast(pl.Int64).alias("n_failure"),
        pl.col("invalid_path").sum().cast(pl.Int64).alias("n_invalid_path"),
        pl.col("time_limit_s").max().alias("time_limit_s"),
        t_ok.mean().alias("mean_time_success"),
        t_ok.std().alias("sd_time_success"),
        t_ok.median().alias("median_time_success"),
        t_all.mean().alias("mean_time_all"),
        t_all.std().alias("sd_time_all"),
        t_all.median().alias("median_time_all"),
        t_all.quantile(0.25, interpolation="linear").alias("q25_time_all"),
        t_all.quantile(0.75, interpolation="linear").alias("q75_time_all"),
        t_all.quantile(0.95, interpolation="linear").alias("p95_time_all"),
        pl.col("state_checks").cast(pl.Float64).mean().alias("mean_state_checks"),
        pl.col("motion_checks").cast(pl.Float64).mean().alias("mean_motion_checks"),
        pl.col("path_length").filter(ok).mean().alias("mean_path_length"),
        pl.col("smoothness").filter(ok).mean().alias("mean_smoothness"),
        pl.col("simplified_length").filter(ok).mean().alias("mean_simplified_length"),
    )
    per_problem = (
        df.group_by([*group, "problem_id"])
        .agg(ok.cast(pl.Float64).mean().alias("_rate"))
        .group_by(group)
        .agg(pl.col("_rate").std().alias("success_sd_problems"))
    )
    out = out.join(per_problem, on=group, how="left")
    cols = [c for c in out.columns if c != "success_sd_problems"]
    cols.insert(cols.index("success_rate") + 1, "success_sd_problems")
    out = out.select(cols)
    if n_boot > 0:
        out = out.join(_bootstrap_columns(df, group, n_boot, seed, level), on=group, how="left")
    return order_frame(out, planners)


def time_reduction(
    summary_df: pl.DataFrame,
    ours: str = "ERTC-HD",
    metric: str = "mean_time_all",
    baselines: Sequence[str] | None = None,
) -> pl.DataFrame:
    """``1 - t_ours / t_baseline`` per baseline, task and condition (the paper's "76 % reduction").

    Parameters
    ----------
    summary_df : polars.DataFrame
        Output of `summary`.
    ours : str
        Planner whose time is compared.
    metric : str
        Time column, ``mean_time_all`` (failures at the limit, default) or ``mean_time_success``.
    baselines : sequence of str, optional
        Default: every other planner in the summary.

    Returns
    -------
    polars.DataFrame
        task, condition, baseline, t_ours, t_baseline, reduction (fraction; null when either
        time is missing or the baseline time is 0), success_ours, success_baseline.
    """
    if metric not in summary_df.columns:
        raise ValueError(f"unknown time column {metric!r}")
    base = summary_df.filter(pl.col("planner") != ours)
    if baselines is not None:
        base = base.filter(pl.col("planner").is_in(list(baselines)))
    mine = summary_df.filter(pl.col("planner") == ours).select(
        "task", "condition", pl.col(metric).alias("t_ours"), pl.col("success_rate").alias("success_ours")
    )
    out = base.select(
        "task",
        "condition",
        pl.col("planner").alias("baseline"),
        pl.col(metric).alias("t_baseline"),
        pl.col("success_rate").alias("success_baseline"),
    ).join(mine, on=["task", "condition"], how="inner")
    red = (
        pl.when(pl.col("t_baseline") > 0).then(1.0 - pl.col("t_ours") / pl.col("t_baseline")).otherwise(None)
    )
    out = out.with_columns(red.alias("reduction")).select(
        "task",
        "condition",
        "baseline",
        "t_ours",
        "t_baseline",
        "reduction",
        "success_ours",
        "success_baseline",
    )
    return order_frame(out.rename({"baseline": "planner"})).rename({"planner": "baseline"})


def significance(
    table: pl.DataFrame, ours: str = "ERTC-HD", baseline: str | Sequence[str] | None = None
) -> pl.DataFrame:
    """Two-sided tests of ``ours`` against each baseline per task x condition.

    Times: Mann-Whitney U on the time over all runs (failures at the time limit). Success:
    Fisher's exact test on the 2x2 table of successes and non-successes.

    Returns
    -------
    polars.DataFrame
        task, condition, baseline, n_ours, n_baseline, success_ours, success_baseline,
        mwu_u (U of ``ours``), mwu_p, fisher_odds_ratio, fisher_p, ours. Tests with an empty
        side are null; identical samples give p = 1.
    """
    df = with_outcomes(table)
    if baseline is None:
        names = [p for p in df["planner"].unique().to_list() if p != ours]
    elif isinstance(baseline, str):
        names = [baseline]
    else:
        names = list(baseline)
    rows = []
    cells = df.select("task", "condition").unique().rows()
    for task, cond in cells:
        cell = df.filter((pl.col("task") == task) & (pl.col("condition") == cond))
        a = cell.filter(pl.col("planner") == ours)
        for name in names:
            b = cell.filter(pl.col("planner") == name)
            row: dict[str, Any] = {
                "task": task,
                "condition": cond,
                "baseline": name,
                "n_ours": a.height,
                "n_baseline": b.height,
                "success_ours": None,
                "success_baseline": None,
                "mwu_u": None,
                "mwu_p": None,
                "fisher_odds_ratio": None,
                "fisher_p": None,
            }
            if a.height and b.height:
                sa, sb = int(a["success"].sum()), int(b["success"].sum())
                row["success_ours"], row["success_baseline"] = sa / a.height, sb / b.height
                ta, tb = a["time_all"].to_numpy(), b["time_all"].to_numpy()
                if np.all(np.concatenate([ta, tb]) == ta[0]):
                    row["mwu_u"], row["mwu_p"] = a.height * b.height / 2.0, 1.0
                else:
                    res = _st.mannwhitneyu(ta, tb, alternative="two-sided")
                    row["mwu_u"], row["mwu_p"] = float(res.statistic), float(res.pvalue)
                fr = _st.fisher_exact([[sa, a.height - sa], [sb, b.height - sb]], alternative="two-sided")
                row["fisher_odds_ratio"], row["fisher_p"] = float(fr.statistic), float(fr.pvalue)
            rows.append(row)
    schema = {
        "task": pl.String,
        "condition": pl.String,
        "baseline": pl.String,
        "n_ours": pl.Int64,
        "n_baseline": pl.Int64,
        "success_ours": pl.Float64,
        "success_baseline": pl.Float64,
        "mwu_u": pl.Float64,
        "mwu_p": pl.Float64,
        "fisher_odds_ratio": pl.Float64,
        "fisher_p": pl.Float64,
    }
    out = pl.from_dicts(rows, schema=schema) if rows else pl.DataFrame(schema=schema)
    out = order_frame(out.rename({"baseline": "planner"})).rename({"planner": "baseline"})
    return out.with_columns(pl.lit(ours, dtype=pl.String).alias("ours"))
