"""Our results against the paper's claims: one small function per claim, each with its evidence.

Every claim function reads the tables held by a `_Claims` and files plain statements under
*holds*, *differs*, *not shown* (too little evidence, with the reason), *bugs* or *not
measured*; `where_we_differ` runs them in the order of `_CLAIMS`, which is the order of the
statements in the report.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import polars as pl

from ._format import lookup, num, pct, pvalue, reduction, reduction_text, sec, task_order
from ._paper import ALPHA, MIN_RUNS, MOSTLY_FAILS, PAPER_RESULTS, REDUCTION_GAP, SUCCESS_GAP, TIME_RATIO

__all__ = ["where_we_differ"]

_EPS = 1e-12  # rates and times closer than this are equal


def _pn(r: Mapping[str, Any]) -> str:
    """Success rate of summary row ``r`` with its number of runs: ``"99 % (n = 20)"``."""
    return f"{pct(r['success_rate'])} (n = {int(r['n'])})"


def _tn(r: Mapping[str, Any]) -> str:
    """Mean time (failures at the limit) of ``r`` with runs and successes."""
    k = int(r["n_success"])
    return f"{sec(r['mean_time_all'])} (n = {int(r['n'])}, {k} success{'' if k == 1 else 'es'})"


def _zero(v: Any) -> bool:
    v = num(v)
    return v is None or v <= _EPS


@dataclass
class _Claims:
    """The tables the claims read and the statements they file."""

    summary: pl.DataFrame
    reductions: pl.DataFrame
    significance: pl.DataFrame
    paper: Mapping[str, Any]
    meta: Mapping[str, Any]
    ours: str
    rrtc: str
    min_runs: int
    holds: list[str] = field(default_factory=list)
    differs: list[str] = field(default_factory=list)
    not_shown: list[str] = field(default_factory=list)
    bugs: list[str] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)
    few_runs: list[str] = field(default_factory=list)

    @property
    def tasks(self) -> list[str]:
        return task_order(self.summary)

    @property
    def conds(self) -> list[str]:
        present = self.summary["condition"].to_list() if self.summary.height else []
        return [cond for cond in ("condition1", "condition2") if cond in present]

    def row(self, task: str, cond: str, planner: str) -> dict[str, Any] | None:
        """The summary row of ``planner`` in ``task`` / ``cond``, or None."""
        return lookup(self.summary, task=task, condition=cond, planner=planner)

    def too_few(self, *rows: Mapping[str, Any]) -> str | None:
        """Reason why ``rows`` (summary rows) are too little evidence, or None."""
        few = [r for r in rows if int(r["n"]) < self.min_runs]
        if not few:
            return None
        return "; ".join(f"{r['planner']}: n = {int(r['n'])} < {self.min_runs}" for r in few)

    def too_few_successes(self, *rows: Mapping[str, Any]) -> str | None:
        """Reason why ``rows`` have too few successes to compare times, or None."""
        few = [r for r in rows if int(r["n_success"]) < self.min_runs]
        if not few:
            return None
        return "; ".join(
            f"{r['planner']}: {int(r['n_success'])} of {int(r['n'])} runs succeeded, < {self.min_runs}"
            for r in few
        )

    def hide(self, text: str, reason: str, few_runs: bool = False) -> None:
        """File ``text`` under "not shown" with ``reason``; ``few_runs``: the reason is that
        a cell has fewer than `min_runs` runs (the report sums those up in one sentence)."""
        self.not_shown.append(f"{text} — {reason}.")
        if few_runs:
            self.few_runs.append(self.not_shown[-1])

    def as_dict(self) -> dict[str, list[str]]:
        return {
            "holds": self.holds,
            "differs": self.differs,
            "not shown": self.not_shown,
            "bugs": self.bugs,
            "not measured": self.missing,
            "too few runs": self.few_runs,
        }


# ----------------------------------------------------------------------------- the claims


def _time_limits(c: _Claims) -> None:
    """Our time limits are the paper's (else no number is directly comparable to Fig. 8)."""
    limits = c.meta.get("time_limits")
    if not isinstance(limits, Mapping):
        return
    theirs = c.paper.get("time_limits", {})
    ran = set(c.tasks) or set(limits)
    diff = {
        t: (limits[t], theirs[t])
        for t in limits
        if t in ran and t in theirs and abs(limits[t] - theirs[t]) > 1e-9
    }
    if diff:
        c.differs.append(
            "Time limits differ from the paper's ("
            + ", ".join(f"{t}: {a:g} s vs {b:g} s" for t, (a, b) in diff.items())
            + "): success rates and times are not directly comparable to Fig. 8."
        )


def _planner_bugs(c: _Claims) -> None:
    """Returned paths that failed the independent dense re-check (counted as failures)."""
    for r in c.summary.filter(pl.col("n_invalid_path") > 0).iter_rows(named=True):
        c.bugs.append(
            f"{r['planner']} returned {r['n_invalid_path']} path(s) that failed the independent dense "
            f"re-check in {r['task']} / {r['condition']} (n = {int(r['n'])}); they are counted as failures."
        )


def _best_in_every_cell(c: _Claims) -> None:
    """ERTC-HD has the highest success rate and the lowest mean time in every task and condition."""
    for task in c.tasks:
        for cond in c.conds:
            cell = c.summary.filter((pl.col("task") == task) & (pl.col("condition") == cond))
            me = lookup(cell, planner=c.ours)
            if me is None:
                c.missing.append(f"{c.ours} in {task} / {cond}")
                continue
            others = cell.filter(pl.col("planner") != c.ours)
            few = c.too_few(me, *others.iter_rows(named=True))
            _highest_success(c, f"{task} / {cond}", me, others, few)
            _lowest_time(c, f"{task} / {cond}", me, others, few)


def _highest_success(
    c: _Claims, where: str, me: Mapping[str, Any], others: pl.DataFrame, few: str | None
) -> None:
    """No planner has a higher success rate than ours in one cell (a tie at 0 % shows nothing)."""
    better = others.filter(pl.col("success_rate") > me["success_rate"] + _EPS)
    if better.height:
        who = ", ".join(f"{r['planner']} {_pn(r)}" for r in better.iter_rows(named=True))
        txt = f"{c.ours} does not have the highest success rate in {where}: {_pn(me)} vs {who}"
        if few:
            c.hide(txt, few, few_runs=True)
        else:
            c.differs.append(txt + ".")
        return
    tied_rows = others.filter((pl.col("success_rate") - me["success_rate"]).abs() <= _EPS)
    tied = ", ".join(f"{r['planner']} {_pn(r)}" for r in tied_rows.iter_rows(named=True))
    txt = f"{c.ours} has the highest success rate in {where}: {_pn(me)}" + (
        f", tied with {tied}" if tied else ""
    )
    if few:
        c.hide(txt, few, few_runs=True)
    elif _zero(me["success_rate"]):
        c.hide(txt, "tie at 0 %")
    else:
        c.holds.append(txt + ".")


def _lowest_time(
    c: _Claims, where: str, me: Mapping[str, Any], others: pl.DataFrame, few: str | None
) -> None:
    """No planner has a lower mean time than ours in one cell (the faster need successes)."""
    faster = others.filter(pl.col("mean_time_all") < me["mean_time_all"] - _EPS)
    if faster.height == 0:
        txt = f"{c.ours} has the lowest mean time in {where}: {_tn(me)}"
        reason = few or c.too_few_successes(me)
        if reason:
            c.hide(txt, reason, few_runs=bool(few))
        else:
            c.holds.append(txt + ".")
        return
    who = ", ".join(f"{r['planner']} {_tn(r)}" for r in faster.iter_rows(named=True))
    txt = f"{c.ours} is not the fastest in {where}: {_tn(me)} vs {who}"
    reason = few or c.too_few_successes(*faster.iter_rows(named=True))
    if reason:
        c.hide(txt, reason, few_runs=bool(few))
    else:
        c.differs.append(txt + ".")


def _ertchd_condition1(c: _Claims) -> None:
    """ERTC-HD's condition-1 success rate, and its mean time over successful runs, are the
    paper's (within the thresholds), each judged on its own.

    The time is the mean over successes: a mean over all runs with failures at the limit
    would put a cell without successes beside the paper's time as if it were a time.
    """
    for task, ref in c.paper.get("ertchd_condition1", {}).items():
        me = c.row(task, "condition1", c.ours)
        if me is None:
            continue
        where = f"{c.ours} condition 1, {task}"
        s, k = num(me["success_rate"]), int(me["n_success"])
        few = c.too_few(me)
        txt = f"{where}: success {_pn(me)}; paper {pct(ref['success'])}"
        if few:
            c.hide(txt, few, few_runs=True)
        elif s is not None and abs(s - ref["success"]) <= SUCCESS_GAP:
            c.holds.append(txt + ".")
        else:
            c.differs.append(txt + f": differs by more than {100 * SUCCESS_GAP:.0f} pp.")
        t = num(me["mean_time_success"])
        txt = (
            f"{where}: mean time over successes {sec(t)} (n = {int(me['n'])}, {k} "
            f"success{'' if k == 1 else 'es'}); paper {sec(ref['time_s'])}"
        )
        reason = few or c.too_few_successes(me)
        if reason:
            c.hide(txt, reason, few_runs=bool(few))
        elif t is not None and t > 0 and 1 / TIME_RATIO <= t / ref["time_s"] <= TIME_RATIO:
            c.holds.append(txt + ".")
        else:
            c.differs.append(txt + f": differs by more than a factor {TIME_RATIO:g}.")


def _gmrrrt_drop(c: _Claims) -> None:
    """GMR-RRT's success rate drops from condition 2 (motion capture) to condition 1 (RGB)."""
    for task, ref in c.paper.get("gmrrrt_success", {}).items():
        if task not in c.tasks:
            continue
        c1, c2 = c.row(task, "condition1", "GMR-RRT"), c.row(task, "condition2", "GMR-RRT")
        if c1 is None or c2 is None:
            c.missing.append(f"GMR-RRT condition 1 and 2 in {task}")
            continue
        s1, s2 = num(c1["success_rate"]), num(c2["success_rate"])
        txt = (
            f"GMR-RRT success in {task}, condition 2 -> 1: {_pn(c2)} -> {_pn(c1)} "
            f"(paper {pct(ref['condition2'])} -> {pct(ref['condition1'])})"
        )
        few = c.too_few(c1, c2)
        if few:
            c.hide(txt, few, few_runs=True)
        elif _zero(s1) and _zero(s2):
            c.hide(txt, "tie at 0 %")
        elif s1 is not None and s2 is not None and s1 < s2:
            c.holds.append(txt + ": the drop holds.")
        else:
            c.differs.append(txt + ": no drop.")


def _time_reductions(c: _Claims) -> None:
    """ERTC-HD's condition-1 time reductions are the paper's (both planners need successes)."""
    for base, per_task in c.paper.get("reduction_condition1", {}).items():
        for task, ref in per_task.items():
            if task not in c.tasks:
                continue
            red = reduction(c.reductions, task, base)
            me, other = c.row(task, "condition1", c.ours), c.row(task, "condition1", base)
            if red is None or me is None or other is None:
                c.missing.append(f"time reduction vs {base} in {task}")
                continue
            txt = (
                f"Time reduction of {c.ours} vs {base}, {task}, condition 1: {reduction_text(red)} "
                f"({_tn(me)} vs {_tn(other)}; paper {pct(ref)})"
            )
            few = c.too_few(me, other)
            reason = few or c.too_few_successes(me, other)
            if reason:
                c.hide(txt, reason, few_runs=bool(few))
            elif red <= 0:
                c.differs.append(txt + f": {c.ours} is not faster.")
            elif abs(red - ref) > REDUCTION_GAP:
                c.differs.append(
                    txt + f": faster, but the reduction differs by more than {100 * REDUCTION_GAP:.0f} pp."
                )
            else:
                c.holds.append(txt + ".")


def _rrtc_mostly_fails(c: _Claims) -> None:
    """RRTC almost always fails in tasks 1 and 3 (success below `MOSTLY_FAILS`)."""
    for task in c.paper.get("rrtc_mostly_fails", ()):
        for cond in c.conds:
            r = c.row(task, cond, c.rrtc)
            if r is None:
                continue
            s = num(r["success_rate"]) or 0.0
            txt = f"{c.rrtc} in {task} / {cond}: success {_pn(r)}"
            few = c.too_few(r)
            if few:
                c.hide(txt, few, few_runs=True)
            elif s < MOSTLY_FAILS:
                c.holds.append(
                    txt + f" (almost always fails, < {100 * MOSTLY_FAILS:.0f} %, as in the paper)."
                )
            else:
                c.differs.append(
                    txt + "; the paper reports it almost always failed "
                    f"(we use < {100 * MOSTLY_FAILS:.0f} %)."
                )


def _rrtc_beats_gmrrrt(c: _Claims) -> None:
    """RRTC has a higher success rate than GMR-RRT in task 2 (box place), condition 1."""
    a, b = c.row("box_place", "condition1", c.rrtc), c.row("box_place", "condition1", "GMR-RRT")
    if a is None or b is None:
        return
    txt = f"{c.rrtc} vs GMR-RRT in box_place / condition 1: {_pn(a)} vs {_pn(b)}"
    few = c.too_few(a, b)
    if few:
        c.hide(txt, few, few_runs=True)
    elif _zero(a["success_rate"]) and _zero(b["success_rate"]):
        c.hide(txt, "tie at 0 %")
    elif a["success_rate"] > b["success_rate"]:
        c.holds.append(txt + " (RRTC better, as in the paper).")
    else:
        c.differs.append(txt + "; the paper found RRTC better here.")


def _peer_check(c: _Claims) -> None:
    """Our RRT-Connect and OMPL's succeed equally often (peer check, not in the paper)."""
    for task in c.tasks:
        for cond in c.conds:
            a, b = c.row(task, cond, c.rrtc), c.row(task, cond, "OMPL-RRTConnect")
            if a is None or b is None or abs(a["success_rate"] - b["success_rate"]) <= SUCCESS_GAP:
                continue
            txt = (
                f"Peer check: our {c.rrtc} and OMPL-RRTConnect differ in {task} / {cond}: "
                f"{_pn(a)} vs {_pn(b)}"
            )
            few = c.too_few(a, b)
            if few:
                c.hide(txt, few, few_runs=True)
            else:
                c.differs.append(txt + " success.")


def _not_significant(c: _Claims) -> None:
    """ERTC-HD's condition-1 time differences that are not significant at `ALPHA`."""
    if not c.significance.height:
        return
    ns = c.significance.filter((pl.col("mwu_p") >= ALPHA) & (pl.col("condition") == "condition1"))
    for (base,), sub in ns.group_by(["baseline"], maintain_order=True):
        shown, hidden = [], []
        for r in sub.iter_rows(named=True):
            na, nb = int(r["n_ours"]), int(r["n_baseline"])
            cell = f"{r['task']} (p = {pvalue(r['mwu_p'])}, n = {na} vs {nb})"
            (hidden if min(na, nb) < c.min_runs else shown).append(cell)
        head = (
            f"{c.ours} vs {base}, condition 1: the time difference is not significant at alpha = {ALPHA} "
            "(two-sided Mann-Whitney U) in "
        )
        if shown:
            c.differs.append(head + ", ".join(shown) + ".")
        if hidden:
            c.hide(head + ", ".join(hidden), f"fewer than {c.min_runs} runs per planner", few_runs=True)


#: The claims in report order.
_CLAIMS: tuple[Callable[[_Claims], None], ...] = (
    _time_limits,
    _planner_bugs,
    _best_in_every_cell,
    _ertchd_condition1,
    _gmrrrt_drop,
    _time_reductions,
    _rrtc_mostly_fails,
    _rrtc_beats_gmrrrt,
    _peer_check,
    _not_significant,
)


def where_we_differ(
    summary_df: pl.DataFrame,
    reductions: pl.DataFrame,
    significance_df: pl.DataFrame,
    paper: Mapping[str, Any] = PAPER_RESULTS,
    meta: Mapping[str, Any] | None = None,
    ours: str = "ERTC-HD",
    rrtc: str = "RRT-Connect",
    min_runs: int = MIN_RUNS,
) -> dict[str, list[str]]:
    """Plain statements comparing our results with the paper's claims, each with its evidence.

    A statement goes under ``"holds"`` or ``"differs"`` only with evidence: every cell it
    compares has at least ``min_runs`` runs; a "highest success" statement needs a success
    rate above 0 (a tie at 0 % shows nothing); a statement about times (lowest mean time,
    time reductions) needs at least ``min_runs`` successes of every planner it compares, since
    the mean of runs that all hit the time limit is the limit.  Anything else is listed under
    ``"not shown"`` with the reason (``"ERTC-HD: n = 2 < 5"``, ``"tie at 0 %"``).  Every
    number carries its number of runs (``"99 % (n = 20)"``).

    The claims, in order: the time limits are the paper's; planner bugs (paths failing the
    re-check); ERTC-HD best in every cell (success, then time); ERTC-HD's condition-1 success
    and its mean time over successes;
    GMR-RRT's drop from condition 2 to 1; the time reductions; RRTC almost always fails in
    tasks 1 and 3; RRTC beats GMR-RRT in task 2; our RRT-Connect against OMPL's; time
    differences that are not significant.

    Parameters
    ----------
    summary_df, reductions, significance_df : polars.DataFrame
        Outputs of `summary`, `time_reduction` and `significance`.
    paper : mapping
        `PAPER_RESULTS` or the same structure.
    meta : mapping, optional
        Run metadata; ``time_limits`` is compared with the paper's.
    ours, rrtc : str
        Names of ERTC-HD and of the paper's RRTC in the table.
    min_runs : int
        Runs (and, for time claims, successes) a cell needs (default `MIN_RUNS`).

    Returns
    -------
    dict
        ``{"holds": [...], "differs": [...], "not shown": [...], "bugs": [...],
        "not measured": [...], "too few runs": [...]}``; "too few runs" is the part of
        "not shown" hidden because a cell has fewer than ``min_runs`` runs (the report says
        so in one sentence instead of a line each).  Claims are made only about the tasks
        that ran.
    """
    c = _Claims(summary_df, reductions, significance_df, paper, meta or {}, ours, rrtc, int(min_runs))
    for claim in _CLAIMS:
        claim(c)
    return c.as_dict()
