"""Did the learned prior help?  ERTC-HD against the same ERTC without experience (ERTC-line).

ERTC-line is ERTC given OMPL ``ERTConnect``'s no-experience default, the straight joint-space
line from start to goal (`ertchd.planners.line_experience`); everything else (tube radius,
micro-experience lengths, checker, problems, seeds) is the same.  So per task and condition
the difference between the two rows is the human-derived experience database's effect, and
nothing else.  One verdict per cell, from the trial table's tests (`significance`):

* **helped** / **hurt**: the success counts differ at `ALPHA` (Fisher's exact test), or they
  do not and the times over all runs (failures at the limit) do (Mann-Whitney U);
* **no significant difference**: neither test at `ALPHA` (with n: a small n shows little);
* **shows nothing**: both planners at 0 % (a tie at 0 % is no evidence).
"""

from __future__ import annotations

from typing import Any

import polars as pl

from ._format import COND_LABEL, lookup, pct, pvalue, sec, task_order
from ._paper import ALPHA

__all__ = ["ABLATION_OF", "prior_verdicts"]

#: Each learned-prior planner and the same planner without its prior.
ABLATION_OF: dict[str, str] = {"ERTC-HD": "ERTC-line", "ERTC-HD-query": "ERTC-line"}


def _verdict(me: dict[str, Any], base: dict[str, Any], test: dict[str, Any] | None) -> tuple[str, str]:
    """``(verdict, phrase)``: the verdict (module docstring) and what the prior did, in words."""
    if me["n_success"] == 0 and base["n_success"] == 0:
        return "shows nothing", "cannot be judged (both at 0 %: a tie at 0 % shows nothing)"
    fisher = test.get("fisher_p") if test else None
    mwu = test.get("mwu_p") if test else None
    if fisher is not None and fisher < ALPHA:
        v = "helped" if me["success_rate"] > base["success_rate"] else "hurt"
        return v, f"{v} (success, Fisher p = {pvalue(fisher)})"
    if mwu is not None and mwu < ALPHA:
        v = "helped" if me["mean_time_all"] < base["mean_time_all"] else "hurt"
        return v, f"{v} (time, Mann–Whitney p = {pvalue(mwu)})"
    p = f"Fisher p = {pvalue(fisher)}, Mann–Whitney p = {pvalue(mwu)}"
    return "no significant difference", f"made no significant difference ({p})"


def _runs(r: dict[str, Any]) -> str:
    """``"k/n (rate, t mean over successes)"`` of a summary row."""
    t = r["mean_time_success"]
    return (f"{r['n_success']}/{r['n']} ({pct(r['success_rate'])}"
            + (f", {sec(t)} mean over successes)" if t is not None else ")"))


def prior_verdicts(summary_df: pl.DataFrame, significance_df: pl.DataFrame,
                   ours: str = "ERTC-HD") -> list[dict[str, Any]]:
    """One verdict per task x condition on whether ``ours``' learned prior helped.

    Parameters
    ----------
    summary_df, significance_df : polars.DataFrame
        `summary` and `significance` (with ``ours`` against its ablation `ABLATION_OF`).
    ours : str
        A planner of `ABLATION_OF`.

    Returns
    -------
    list of dict
        ``task``, ``condition``, ``verdict`` (see the module docstring; "not measured" when
        either planner is missing) and ``sentence``: one sentence with both planners'
        successes out of n, mean times over successes and the test behind the verdict.
    """
    base = ABLATION_OF[ours]
    out = []
    if summary_df.height == 0:
        return out
    for task in task_order(summary_df):
        for cond in ("condition1", "condition2"):
            me = lookup(summary_df, task=task, condition=cond, planner=ours)
            other = lookup(summary_df, task=task, condition=cond, planner=base)
            if me is None and other is None:
                continue
            where = f"{task}, {COND_LABEL.get(cond, cond)}"
            if me is None or other is None:
                missing = ours if me is None else base
                out.append({"task": task, "condition": cond, "verdict": "not measured",
                            "sentence": f"{where}: not measured ({missing} did not run)."})
                continue
            test = lookup(significance_df, task=task, condition=cond, baseline=base) \
                if significance_df.height else None
            verdict, phrase = _verdict(me, other, test)
            out.append({"task": task, "condition": cond, "verdict": verdict,
                        "sentence": f"{where}: the human prior {phrase}; {ours} solved "
                                    f"{_runs(me)}, {base} {_runs(other)}."})
    return out
