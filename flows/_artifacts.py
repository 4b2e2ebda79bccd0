"""What a pipeline run leaves in the Prefect UI: the summary table (success in percent), the
report with Fig. 8 inline, and the run artifact naming the run folder.
"""

from __future__ import annotations

import base64
import re
from pathlib import Path
from typing import Any

from prefect.artifacts import (
    create_markdown_artifact,
    create_table_artifact,
)

import flows  # noqa: F401  (offline Prefect settings before prefect is imported)


def _percent(x: float | None) -> str:
    return "–" if x is None else f"{100.0 * x:.0f} %"


def _seconds(x: float | None) -> str:
    return "–" if x is None else f"{x:.2f} s"


def _embed_images(markdown: str, folder: Path) -> str:
    """Markdown with each relative image link (``![Fig. 8](fig8.png)``) replaced by the image
    inline as a ``data:`` URI: the Prefect UI has no access to the run folder, so a relative
    link is a broken image there.  An image that is missing is left out with a note."""

    def inline(match: re.Match) -> str:
        alt, target = match.group(1), match.group(2)
        if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # already a URL (http:, data:, ...)
            return match.group(0)
        path = folder / target
        if not path.is_file():
            return f"*({alt}: {target} is missing)*"
        mime = {".png": "image/png", ".svg": "image/svg+xml", ".jpg": "image/jpeg"}.get(path.suffix.lower(),
                                                                                      "application/octet-stream")
        return f"![{alt}](data:{mime};base64,{base64.b64encode(path.read_bytes()).decode()})"

    return re.sub(r"!\[([^\]]*)\]\(([^)\s]+)\)", inline, markdown)


MAX_COLUMNS = 7
"""Widest table the Prefect UI's artifact page shows without a horizontal scroll bar; a wider
table of the report is split into tables of its leading key columns and a few more."""


def _split_row(line: str) -> list[str]:
    """The cells of a markdown table row (an escaped ``\\|`` stays in its cell)."""
    return [c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]


def _fit_tables(markdown: str, max_columns: int = MAX_COLUMNS) -> str:
    """``markdown`` with every table wider than ``max_columns`` split into tables that repeat its
    first three columns (the report's task, cond., planner) beside the next few of the others,
    so each fits the page; a table whose rows it cannot split cleanly is left as it is."""
    lines, out, i = markdown.splitlines(), [], 0
    while i < len(lines):
        if not lines[i].lstrip().startswith("|"):
            out.append(lines[i])
            i += 1
            continue
        j = i
        while j < len(lines) and lines[j].lstrip().startswith("|"):
            j += 1
        block, i = [_split_row(line) for line in lines[i:j]], j
        header = block[0]
        if len(header) <= max_columns or len(block) < 2 or any(len(r) != len(header) for r in block):
            out += lines[j - len(block):j]
            continue
        keys = min(3, max_columns - 1)
        rest = list(range(keys, len(header)))
        parts = -(-len(rest) // (max_columns - keys))
        per = -(-len(rest) // parts)  # as even as they go: 9 columns in 3 tables of 3, not 4 + 4 + 1
        for start in range(0, len(rest), per):
            cols = list(range(keys)) + rest[start:start + per]
            if start:
                out.append("")
            for k, row in enumerate(block):
                cells = ["---" for _ in cols] if k == 1 else [row[c] for c in cols]
                out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out) + ("\n" if markdown.endswith("\n") else "")


def _artifacts(run_dir: Path) -> None:
    """The summary table (success in per cent, times in seconds) and the report with Fig. 8
    inline, as keyed artifacts of the flow run; both fit the page (seven columns at most)."""
    import polars as pl

    summ = run_dir / "report" / "summary.csv"
    if summ.exists():
        table = pl.read_csv(summ)
        rows = []
        for r in table.to_dicts():
            ci = (f" [{_percent(r.get('success_ci_lo'))}, {_percent(r.get('success_ci_hi'))}]"
                  if r.get("success_ci_lo") is not None else "")
            mean, sd = r.get("mean_time_all"), r.get("sd_time_all")
            rows.append({"task": r["task"], "cond.": str(r["condition"]).removeprefix("condition"),
                         "planner": r["planner"], "n": r["n"],
                         "success": _percent(r.get("success_rate")) + ci,
                         "time, all runs (mean ± sd)": _seconds(mean) if sd is None or mean is None
                         else f"{mean:.2f} ± {sd:.2f} s",
                         "median": _seconds(r.get("median_time_all"))})
        create_table_artifact(rows, key="ertchd-summary",
                              description="success rate (95 % CI) and planning time per task × condition × "
                                          "planner; failures count at the time limit")
    md = run_dir / "report" / "report.md"
    if md.exists():
        create_markdown_artifact(_fit_tables(_embed_images(md.read_text(), md.parent)), key="ertchd-report",
                                 description="benchmark report with Fig. 8 (report.md in the run folder)")


def _how(state: str) -> str:
    """How a stage ended, as the run artifact says it: cached, computed, or recomputed."""
    if state == "Cached" or state == "0 run":
        return "cached"
    if state == "Recomputed":
        return "recomputed (its cached output was damaged)"
    if state.endswith(" run"):  # the trials: "16 run"
        return f"computed ({state.removesuffix(' run')} trials run now)"
    return "computed" if state == "Completed" else state


def _took(seconds: float | None) -> str:
    if seconds is None:
        return "–"
    if seconds < 60:
        return f"{seconds:.1f} s"
    m, s = divmod(int(round(seconds)), 60)
    return f"{m} min {s} s"


def stage_rows(result: dict[str, Any]) -> list[tuple[str, str, str, str]]:
    """One row per stage of a run's result: (stage, cached or computed, duration, its output's
    path in the run folder)."""
    seconds = result.get("seconds") or {}
    return [(label, _how(state), _took(seconds.get(label)), f"{label}/")
            for label, state in result["stages"].items()]


def _run_artifact(result: dict[str, Any]) -> None:
    """Where the run's outputs are and each stage's row (:func:`stage_rows`), as the artifact
    ``ertchd-run``."""
    run_dir = result["run_dir"]
    rows = stage_rows(result)
    cached = sum(r[1] == "cached" for r in rows)
    lines = ["# ertchd run", "", f"- **run folder**: `{run_dir}`"]
    if result.get("report"):
        lines.append(f"- **report**: `{result['report']}`")
    lines += [f"- **stages**: {cached} of {len(rows)} cached",
              f"- **look at it**: `ertchd view {run_dir}` (the recordings), `ertchd ui {run_dir}` (this UI)",
              f"- **check**: `ertchd verify {run_dir}`", "",
              "| stage | how | took | output (in the run folder) |", "|---|---|---|---|"]
    lines += [f"| {stage} | {how} | {took} | `{path}` |" for stage, how, took, path in rows]
    create_markdown_artifact("\n".join(lines), key="ertchd-run",
                             description="run folder, report, and each stage: cached or computed, how long, "
                                         "where its output is")
