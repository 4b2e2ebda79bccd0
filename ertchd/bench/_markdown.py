"""The Markdown benchmark report: run, results (Fig. 8), the paper beside ours, tests, differences.

`markdown_report` joins one function per section, in report order: `_run_section`,
`_results_section`, `_paper_section`, `_significance_section`, `_differences_section`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import polars as pl

from ._ablation import ABLATION_OF, prior_verdicts
from ._claims import where_we_differ
from ._format import COND_LABEL, lookup, pct, pvalue, reduction, sec, task_order
from ._paper import ALPHA, MIN_RUNS, PAPER_RESULTS

__all__ = ["markdown_report"]

#: Metadata keys the run section shows in its own words or leaves out; the rest it lists as is.
_KNOWN_META = frozenset(
    {
        "profile",
        "seed",
        "n_trials",
        "time_limits",
        "machine",
        "started_at",
        "finished_at",
        "wall_time_s",
        "workers",
        "version",
        "commit",
        "planner_settings",
        "setup",
        "cpuinfo",
        "hostname",
    }
)


def markdown_report(
    summary_df: pl.DataFrame,
    reductions: pl.DataFrame,
    significance_df: pl.DataFrame,
    paper_numbers: Mapping[str, Any] = PAPER_RESULTS,
    meta: Mapping[str, Any] | None = None,
) -> str:
    """The benchmark report: run metadata, results, the paper's numbers beside ours, tests, differences.

    Parameters
    ----------
    summary_df, reductions, significance_df : polars.DataFrame
        Outputs of `summary`, `time_reduction` and `significance`.
    paper_numbers : mapping
        `PAPER_RESULTS` or the same structure.
    meta : mapping, optional
        ``profile`` (name or dict), ``seed``, ``machine`` (`machine_info`), ``time_limits``,
        ``started_at`` / ``finished_at``, ``wall_time_s``, ``n_trials``, ``version``, anything else
        is listed as is.
    """
    meta = dict(meta or {})
    all_sig = significance_df
    significance_df = _main_tests(significance_df)
    diff = where_we_differ(summary_df, reductions, significance_df, paper_numbers, meta)
    return "\n".join(
        ["# ERTC-HD benchmark report", ""]
        + _run_section(summary_df, paper_numbers, meta)
        + _results_section(summary_df)
        + _ablation_section(summary_df, all_sig)
        + _paper_section(summary_df, reductions, paper_numbers)
        + _significance_section(significance_df)
        + _differences_section(diff)
    )


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


def _problems_text(problems: Any) -> str:
    """Problems per task & condition: one number if all cells agree, else ``task/cond: n`` each."""
    if not isinstance(problems, Mapping):
        return str(problems)
    cells = {f"{t}/{c}": n for t, pc in problems.items() for c, n in dict(pc).items()}
    values = set(map(str, cells.values()))
    if len(values) == 1:
        return values.pop()
    return ", ".join(f"{k}: {v}" for k, v in cells.items())


def _machine_text(machine: Mapping[str, Any]) -> str:
    return (
        f"{machine.get('hostname', '?')}: {machine.get('cpu', '?')}, "
        f"{machine.get('cores', '?')} cores, {machine.get('memory_gb', '?')} GB, "
        f"{machine.get('platform', '?')}, Python {machine.get('python', '?')}"
    )


def _run_section(
    summary_df: pl.DataFrame, paper_numbers: Mapping[str, Any], meta: Mapping[str, Any]
) -> list[str]:
    """Profile, seeds, trials, limits, machine, timings, other metadata, the paper's hardware."""
    prof = meta.get("profile")
    prof_name = prof.get("name") if isinstance(prof, Mapping) else prof
    machine = meta.get("machine") or {}
    info = [
        ("profile", str(prof_name or "–")),
        ("root seed", str(meta.get("seed", "–"))),
        (
            "trial seeds",
            "numpy SeedSequence(root, spawn_key=(task, condition, problem, repeat)), "
            "the same for every planner on a problem x repeat",
        ),
        ("trials", str(meta.get("n_trials", int(summary_df["n"].sum()) if summary_df.height else 0))),
    ]
    if isinstance(meta.get("time_limits"), Mapping):
        info.append(("time limits", ", ".join(f"{t} {v:g} s" for t, v in meta["time_limits"].items())))
    if isinstance(prof, Mapping):
        info.append(("repeats", str(prof.get("repeats", "–"))))
        info.append(("problems per task & condition", _problems_text(prof.get("problems"))))
    if machine:
        info.append(("machine", _machine_text(machine)))
    for k in ("started_at", "finished_at", "wall_time_s", "workers", "version", "commit"):
        if k in meta:
            info.append((k.replace("_", " "), str(meta[k])))
    info += [(k, str(v)) for k, v in meta.items() if k not in _KNOWN_META]
    info.append(("paper hardware", str(paper_numbers.get("hardware", "–"))))
    return ["## Run", ""] + [f"- **{k}**: {v}" for k, v in info] + [""]


def _results_section(summary_df: pl.DataFrame) -> list[str]:
    """The summary table behind Fig. 8, one row per task, condition and planner, and the figure."""
    has_ci = "success_ci_lo" in summary_df.columns
    header = [
        "task",
        "cond.",
        "planner",
        "n",
        "success",
        "time (all runs)",
        "time (successes)",
        "median [q25, q75]",
        "p95",
        "state checks",
        "invalid paths",
    ]
    rows = [_result_row(r, has_ci) for r in summary_df.iter_rows(named=True)]
    return [
        "## Results (Fig. 8)",
        "",
        "Success = the planner returned a path that passed the independent dense re-check. Time over all "
        "runs counts every non-success at the time limit (the reading of the paper's \"mean calculation "
        'time"); the mean over successful runs is beside it. CI: 95 % percentile bootstrap.',
        "",
        _md_table(header, rows),
        "",
        "![Fig. 8](fig8.png)",
        "",
    ]


def _result_row(r: Mapping[str, Any], has_ci: bool) -> list[str]:
    succ = pct(r["success_rate"])
    t_all = f"{sec(r['mean_time_all'], 2)} ± {sec(r['sd_time_all'], 2)}"
    if has_ci:
        succ += f" [{pct(r['success_ci_lo'])}, {pct(r['success_ci_hi'])}]"
        t_all += f" [{sec(r['mean_time_all_ci_lo'], 2)}, {sec(r['mean_time_all_ci_hi'], 2)}]"
    return [
        r["task"],
        COND_LABEL.get(r["condition"], r["condition"]),
        r["planner"],
        str(r["n"]),
        succ,
        t_all,
        f"{sec(r['mean_time_success'], 2)} ± {sec(r['sd_time_success'], 2)}",
        f"{sec(r['median_time_all'], 2)} [{sec(r['q25_time_all'], 2)}, {sec(r['q75_time_all'], 2)}]",
        sec(r["p95_time_all"], 2),
        "–" if r["mean_state_checks"] is None else f"{r['mean_state_checks']:.0f}",
        str(r["n_invalid_path"]),
    ]


def _n_of(*rows: Mapping[str, Any] | None) -> str:
    """Runs behind each of ``rows``, ``"10 / 8"`` (``"–"`` for a missing row)."""
    return " / ".join("–" if r is None else str(int(r["n"])) for r in rows)


def _paper_section(
    summary_df: pl.DataFrame, reductions: pl.DataFrame, paper_numbers: Mapping[str, Any]
) -> list[str]:
    """The paper's numbers beside ours, with the runs behind ours."""
    rows = (
        _paper_rows_ertchd(summary_df, paper_numbers)
        + _paper_rows_gmrrrt(summary_df, paper_numbers)
        + _paper_rows_reduction(summary_df, reductions, paper_numbers)
        + _paper_rows_overall(summary_df, reductions, paper_numbers)
    )
    return [
        "## Against the paper",
        "",
        "The paper's RRTC is our RRT-Connect; OMPL-RRTConnect (OMPL's implementation) is a peer check "
        "that the paper does not have.",
        "",
        _md_table(["quantity", "paper", "ours", "n (runs behind ours)"], rows),
        "",
        f'Statements in "Where we differ" need at least {MIN_RUNS} runs per cell; see there.',
        "",
    ]


def _paper_rows_ertchd(summary_df: pl.DataFrame, paper_numbers: Mapping[str, Any]) -> list[list[str]]:
    """ERTC-HD's condition-1 success rate and mean time per task."""
    rows = []
    for task, ref in paper_numbers.get("ertchd_condition1", {}).items():
        me = lookup(summary_df, task=task, condition="condition1", planner="ERTC-HD")
        rows.append(
            [
                f"ERTC-HD success, {task}, cond. 1",
                pct(ref["success"]),
                pct(None if me is None else me["success_rate"]),
                _n_of(me),
            ]
        )
        rows.append(
            [
                f"ERTC-HD mean time, {task}, cond. 1",
                sec(ref["time_s"]),
                sec(None if me is None else me["mean_time_all"]),
                _n_of(me),
            ]
        )
    return rows


def _paper_rows_gmrrrt(summary_df: pl.DataFrame, paper_numbers: Mapping[str, Any]) -> list[list[str]]:
    """GMR-RRT's success rate in condition 2 and condition 1 per task."""
    rows = []
    for task, ref in paper_numbers.get("gmrrrt_success", {}).items():
        c2 = lookup(summary_df, task=task, condition="condition2", planner="GMR-RRT")
        c1 = lookup(summary_df, task=task, condition="condition1", planner="GMR-RRT")
        rows.append(
            [
                f"GMR-RRT success, {task}, cond. 2 → 1",
                f"{pct(ref['condition2'])} → {pct(ref['condition1'])}",
                f"{pct(None if c2 is None else c2['success_rate'])} → "
                f"{pct(None if c1 is None else c1['success_rate'])}",
                _n_of(c2, c1),
            ]
        )
    return rows


def _paper_rows_reduction(
    summary_df: pl.DataFrame, reductions: pl.DataFrame, paper_numbers: Mapping[str, Any]
) -> list[list[str]]:
    """ERTC-HD's condition-1 time reduction per baseline and task (OMPL-RRTConnect: ours only)."""
    base_names = reductions["baseline"].to_list() if reductions.height else []
    extra = [("OMPL-RRTConnect", None)] if "OMPL-RRTConnect" in base_names else []
    rows = []
    for base, per_task in [*paper_numbers.get("reduction_condition1", {}).items(), *extra]:
        for task in per_task or task_order(summary_df):
            me = lookup(summary_df, task=task, condition="condition1", planner="ERTC-HD")
            other = lookup(summary_df, task=task, condition="condition1", planner=base)
            rows.append(
                [
                    f"time reduction vs {base}, {task}, cond. 1",
                    "–" if per_task is None else pct(per_task[task]),
                    pct(reduction(reductions, task, base)),
                    _n_of(me, other),
                ]
            )
    return rows


def _paper_rows_overall(
    summary_df: pl.DataFrame, reductions: pl.DataFrame, paper_numbers: Mapping[str, Any]
) -> list[list[str]]:
    """Range of the time reduction per baseline over all tasks and conditions."""
    rows = []
    for base, (lo, hi) in paper_numbers.get("overall_reduction", {}).items():
        reds = (
            reductions.filter(pl.col("baseline") == base)["reduction"].to_list() if reductions.height else []
        )
        vals = [v for v in reds if v is not None]
        ours = f"{pct(min(vals))} – {pct(max(vals))}" if vals else "–"
        cells = summary_df.filter(pl.col("planner").is_in(["ERTC-HD", base])) if summary_df.height else None
        n_range = "–"
        if cells is not None and cells.height:
            n_range = f"{int(cells['n'].min())}–{int(cells['n'].max())}"
        rows.append(
            [f"time reduction vs {base}, all tasks & conditions", f"{pct(lo)} – {pct(hi)}", ours, n_range]
        )
    return rows


def _main_tests(significance_df: pl.DataFrame) -> pl.DataFrame:
    """The tests of the report's own planner (the first block of `write_report`'s
    significance table, ERTC-HD's); the extensions' tests against ERTC-line follow it."""
    if "ours" not in significance_df.columns or significance_df.height == 0:
        return significance_df
    return significance_df.filter(pl.col("ours") == significance_df["ours"][0])


def _ablation_section(summary_df: pl.DataFrame, significance_df: pl.DataFrame) -> list[str]:
    """One sentence per task and condition: did the human prior help (ERTC-HD vs ERTC-line,
    and ERTC-HD-query vs ERTC-line when it ran)?"""
    lines: list[str] = []
    ran = set(summary_df["planner"].to_list()) if summary_df.height else set()
    for ours, base in ABLATION_OF.items():
        if ours not in ran and ours != "ERTC-HD":
            continue
        sig = significance_df
        if "ours" in sig.columns and sig.height:
            sig = sig.filter(pl.col("ours") == ours)
        verdicts = prior_verdicts(summary_df, sig, ours=ours)
        if verdicts:
            lines += [f"### {ours} vs {base}", ""] + _bullets([v["sentence"] for v in verdicts])
    if not lines:
        return []
    return [
        "## Did the human prior help?",
        "",
        "ERTC-line is the same ERTC (radius, micro-experience lengths, checker, problems and "
        "seeds) given no experience: OMPL ERTConnect's default, the straight joint-space line "
        "from start to goal.  The difference is the human-derived experiences' effect.  "
        f"Tests: Fisher's exact test on successes, then Mann–Whitney U on the time over all runs "
        f"(failures at the limit), at alpha = {ALPHA}.",
        "",
    ] + lines


def _significance_section(significance_df: pl.DataFrame) -> list[str]:
    """Fisher's exact test on successes and Mann–Whitney U on times, ERTC-HD vs each baseline."""
    rows = [
        [
            r["task"],
            COND_LABEL.get(r["condition"], r["condition"]),
            r["baseline"],
            f"{r['n_ours']} vs {r['n_baseline']}",
            f"{pct(r['success_ours'])} vs {pct(r['success_baseline'])}",
            pvalue(r["fisher_p"]),
            pvalue(r["mwu_p"]),
        ]
        for r in significance_df.iter_rows(named=True)
    ]
    header = [
        "task",
        "cond.",
        "baseline",
        "n (ours vs baseline)",
        "success (ours vs baseline)",
        "Fisher p",
        "Mann–Whitney p",
    ]
    return [
        "## Significance (ERTC-HD vs each baseline)",
        "",
        "Two-sided Mann–Whitney U on the time over all runs (failures at the limit) and Fisher's exact test "
        "on success counts, per task and condition (no correction for multiple comparisons).",
        "",
        _md_table(header, rows),
        "",
    ]


def _bullets(statements: Sequence[str], empty: str | None = None) -> list[str]:
    items = [f"- {s}" for s in statements] or ([f"- {empty}"] if empty else [])
    return items + [""]


def _differences_section(diff: Mapping[str, list[str]]) -> list[str]:
    """`where_we_differ`'s statements: bugs, differs, holds, not shown (and why), not measured."""
    lines = ["## Where we differ", ""]
    if diff["bugs"]:
        lines += ["**Planner bugs (reported, not counted as success):**", ""] + _bullets(diff["bugs"])
    lines += ["**Differs from the paper:**", ""] + _bullets(diff["differs"], "nothing")
    lines += ["**Holds as in the paper:**", ""] + _bullets(diff["holds"], "nothing")
    if diff["not shown"]:
        lines += [
            "**Not shown (too little evidence):**",
            "",
            f"A statement needs at least {MIN_RUNS} runs in every cell it compares ({MIN_RUNS} successes "
            'for time statements) and a success rate above 0 % for a "highest success" statement.',
            "",
        ] + _bullets(diff["not shown"])
    if diff["not measured"]:
        lines += ["**Not measured in this run:**", ""] + _bullets(diff["not measured"])
    return lines
