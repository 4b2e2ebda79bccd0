"""Benchmark: trial specs, the runner and its result store, statistics, reports, one planning query.

Modules, in the order a benchmark runs:

- `_profiles`: benchmark profiles (tasks, conditions, planners, problems, repeats, time limits).
- `_specs`: `TrialSpec` and `trial_specs`, each trial's seed from one root seed, `chunks`.
- `_execute`: `TrialExecutor`, one trial: a planner on a problem, the path re-checked densely.
- `_metrics`: path length and smoothness, a ``PlanResult`` as the executor's row fields.
- `_schema`: the trial row (`ROW_SCHEMA`) and its validation.
- `_store`: `ResultStore`, trial rows in atomically written Parquet parts; atomic files.
- `_runner`: `run_trials`, the chunked, resumable runner (`ChunkJob` for fan-out back-ends).
- `_stats`: summaries, time reductions, bootstrap CIs, significance tests.
- `_paper`: the paper's numbers and the thresholds of our statements about them.
- `_claims`: `where_we_differ`, one function per claim of the paper.
- `_figure`: `fig8` and `times_plot` (every run's time per planner), with their captions.
- `_markdown`: `markdown_report`, one function per section.
- `_arena`: OMPL benchmark logs and the Planner Arena database.
- `_planners`: `make_planner`, every planner built from its name and its loaded inputs.
- `_report`: `write_report`, the report folder; `report_stage`, the pipeline's report stage.
- `_plan`: `plan_query`, one planning query in a user's cell.
- `_plans`: `plans_stage`, the pipeline's plan recordings (one ERTC-HD plan per task).
"""

from ertchd.bench._arena import OMPL_STATUS_NAMES, format_log, write_arena_db, write_logs
from ertchd.bench._claims import where_we_differ
from ertchd.bench._execute import CHANNEL_OF_CONDITION, TrialContext, TrialExecutor, problem_ids, user_scenes
from ertchd.bench._figure import fig8
from ertchd.bench._markdown import markdown_report
from ertchd.bench._metrics import measures_from_result, path_length, path_smoothness, simplified_measures
from ertchd.bench._paper import MIN_RUNS, PAPER_RESULTS
from ertchd.bench._plan import EXIT_CODES, PlanQueryError, plan_query
from ertchd.bench._planners import PLANNER_INPUTS, PlannerInputs, make_planner, planner_inputs
from ertchd.bench._plans import plans_stage
from ertchd.bench._profiles import (
    ABLATION_PLANNERS,
    BENCHMARK_PLANNERS,
    PAPER_PLANNERS,
    PAPER_TIME_LIMITS,
    PROFILES,
    Profile,
    get_profile,
    load_profile,
    worst_case_seconds,
)
from ertchd.bench._report import report_stage, write_report
from ertchd.bench._runner import ChunkJob, make_row, run_trials
from ertchd.bench._schema import ROW_SCHEMA, RowSchemaError, rows_frame, validate_row
from ertchd.bench._specs import TrialSpec, chunks, trial_seed, trial_specs
from ertchd.bench._stats import bootstrap_ci, significance, summary, time_reduction
from ertchd.bench._store import ResultStore

__all__ = [
    "ABLATION_PLANNERS",
    "BENCHMARK_PLANNERS",
    "CHANNEL_OF_CONDITION",
    "EXIT_CODES",
    "MIN_RUNS",
    "OMPL_STATUS_NAMES",
    "PAPER_PLANNERS",
    "PAPER_RESULTS",
    "PAPER_TIME_LIMITS",
    "PLANNER_INPUTS",
    "PROFILES",
    "ROW_SCHEMA",
    "ChunkJob",
    "PlanQueryError",
    "PlannerInputs",
    "Profile",
    "ResultStore",
    "RowSchemaError",
    "TrialContext",
    "TrialExecutor",
    "TrialSpec",
    "bootstrap_ci",
    "chunks",
    "fig8",
    "format_log",
    "get_profile",
    "load_profile",
    "make_planner",
    "make_row",
    "markdown_report",
    "measures_from_result",
    "path_length",
    "path_smoothness",
    "simplified_measures",
    "plan_query",
    "planner_inputs",
    "plans_stage",
    "problem_ids",
    "report_stage",
    "rows_frame",
    "run_trials",
    "significance",
    "summary",
    "time_reduction",
    "trial_seed",
    "trial_specs",
    "user_scenes",
    "validate_row",
    "where_we_differ",
    "worst_case_seconds",
    "write_arena_db",
    "write_logs",
    "write_report",
]
