"""Fig. 8 of the paper: success rate and mean calculation time per task, condition and planner."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import polars as pl

from ertchd._io import atomic_path
from ertchd.tasks import TASK_NAMES

from ._format import lookup, num, planner_order, task_label, task_order

__all__ = ["fig8"]

_WIDTH = 0.38  # bar width; condition 1 left of the planner's tick, condition 2 right
_COLOURS = {"condition1": ("black", -_WIDTH / 2), "condition2": ("0.6", _WIDTH / 2)}
_LABELS = {"condition1": "condition 1", "condition2": "condition 2"}


def fig8(
    summary_df: pl.DataFrame,
    path: str | os.PathLike[str],
    planners: Sequence[str] | None = None,
    dpi: int = 100,
    figsize: tuple[float, float] = (10.0, 9.0),
) -> Path:
    """Draw the paper's Fig. 8 layout and save it as a PNG atomically.

    Rows are tasks; the left column is the mean success rate (error bar: sd over problems of
    the per-problem success rate), the right column the mean calculation time over all runs
    with failures at the time limit (error bar: sd; dashed line: the limit). Bars are grouped by
    planner, condition 1 black, condition 2 grey. The image is ``figsize * dpi`` pixels.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    tasks = task_order(summary_df) or list(TASK_NAMES)
    names = list(planners) if planners is not None else planner_order(summary_df)
    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(tasks), 2, squeeze=False)
    for i, task in enumerate(tasks):
        _draw_task(axes[i][0], axes[i][1], summary_df, task, names, last=i == len(tasks) - 1)
    axes[0][0].set_title("Mean success rate", fontsize=10)
    axes[0][1].set_title("Mean calculation time (failures at the limit)", fontsize=10)
    axes[0][1].legend(fontsize=7, loc="upper right", frameon=False)
    fig.subplots_adjust(left=0.1, right=0.98, top=0.95, bottom=0.1, hspace=0.3, wspace=0.25)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    return Path(path)


def _bars(
    summary_df: pl.DataFrame, task: str, cond: str, names: Sequence[str], dx: float
) -> tuple[dict[str, list[float]], float | None]:
    """Bar positions and heights of one condition in one task row, and the cell's time limit.

    Returns ``({"x", "success", "success_sd", "time", "time_sd"}: lists, limit)``; planners
    without a row in ``summary_df`` get no bar, success is in percent.
    """
    bars: dict[str, list[float]] = {k: [] for k in ("x", "success", "success_sd", "time", "time_sd")}
    limit = None
    for j, name in enumerate(names):
        r = lookup(summary_df, task=task, condition=cond, planner=name)
        if r is None:
            continue
        limit = num(r["time_limit_s"]) or limit
        bars["x"].append(j + dx)
        bars["success"].append(100 * (num(r["success_rate"]) or 0.0))
        bars["success_sd"].append(100 * (num(r["success_sd_problems"]) or 0.0))
        bars["time"].append(num(r["mean_time_all"]) or 0.0)
        bars["time_sd"].append(num(r["sd_time_all"]) or 0.0)
    return bars, limit


def _draw_task(
    ax_s: Any, ax_t: Any, summary_df: pl.DataFrame, task: str, names: Sequence[str], last: bool
) -> None:
    """One row of Fig. 8: success bars on ``ax_s``, time bars and the time limit on ``ax_t``.

    Planner names label the x axis of the ``last`` row only.
    """
    limit = None
    for cond, (colour, dx) in _COLOURS.items():
        bars, cond_limit = _bars(summary_df, task, cond, names, dx)
        limit = cond_limit or limit
        if not bars["x"]:
            continue
        for ax, key in ((ax_s, "success"), (ax_t, "time")):
            ax.bar(
                bars["x"],
                bars[key],
                _WIDTH,
                yerr=bars[f"{key}_sd"],
                color=colour,
                capsize=2,
                label=_LABELS[cond],
                error_kw={"ecolor": "0.3", "lw": 0.8},
            )
    if limit:
        ax_t.axhline(limit, color="0.4", ls="--", lw=0.8)
    ax_s.set_ylim(0, 105)
    ax_t.set_ylim(bottom=0)
    ax_s.set_ylabel(f"{task_label(task)}\nsuccess rate (%)", fontsize=8)
    ax_t.set_ylabel("mean time (s)", fontsize=8)
    for ax in (ax_s, ax_t):
        ax.set_xticks(range(len(names)))
        ax.set_xticklabels(names if last else [""] * len(names), rotation=20, fontsize=8)
        ax.tick_params(axis="y", labelsize=8)
        ax.grid(axis="y", color="0.9", lw=0.6)
        ax.set_axisbelow(True)
