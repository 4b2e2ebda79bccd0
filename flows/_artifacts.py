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


def _artifacts(run_dir: Path) -> None:
    """The summary table (success in per cent, times in seconds) and the report with Fig. 8
    inline, as keyed artifacts of the flow run."""
    import polars as pl

    summ = run_dir / "report" / "summary.csv"
    if summ.exists():
        table = pl.read_csv(summ)
        rows = []
        for r in table.to_dicts():
            ci = (f" [{_percent(r.get('success_ci_lo'))}, {_percent(r.get('success_ci_hi'))}]"
                  if r.get("success_ci_lo") is not None else "")
            rows.append({"task": r["task"], "condition": r["condition"], "planner": r["planner"], "n": r["n"],
                         "success": _percent(r.get("success_rate")) + ci,
                         "mean time (all runs)": _seconds(r.get("mean_time_all")),
                         "sd": _seconds(r.get("sd_time_all")), "median": _seconds(r.get("median_time_all"))})
        create_table_artifact(rows, key="ertchd-summary",
                              description="success rate (95 % CI) and planning time per task × condition × "
                                          "planner; failures count at the time limit")
    md = run_dir / "report" / "report.md"
    if md.exists():
        create_markdown_artifact(_embed_images(md.read_text(), md.parent), key="ertchd-report",
                                 description="benchmark report with Fig. 8")


def _run_artifact(result: dict[str, Any]) -> None:
    """Where the run's outputs are and how each stage ended, as the artifact ``ertchd-run``."""
    lines = ["# ertchd run", "", f"- **run folder**: `{result['run_dir']}`"]
    if result.get("report"):
        lines.append(f"- **report**: `{result['report']}`")
    lines += ["- **check**: `ertchd verify " + result["run_dir"] + "`", "", "| stage | ended |", "|---|---|"]
    lines += [f"| {k} | {v} |" for k, v in result["stages"].items()]
    create_markdown_artifact("\n".join(lines), key="ertchd-run", description="run folder, report and stages")
