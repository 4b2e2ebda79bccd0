"""Benchmark profiles: which tasks, conditions, planners, problems, repeats and time limits to run.

Four built-in profiles live in `PROFILES`:

``paper``
    The paper's protocol (§IV-B, docs/protocol.md §1): condition 1 = 100 problems per task,
    condition 2 = all problems (6 / 8 / 7), 20 runs per problem, time limits 60 / 20 / 60 s,
    the paper's four planners plus OMPL's RRT-Connect as a peer check of ours, ERTC-line,
    ERTC without experience (the ablation: does the human prior help?), ERTC-HD-query
    (ERTC-HD with the DMPs rolled out for each query; beyond the paper) and GMR-RRT-demos
    (GMR-RRT with its mixture fitted to the demonstrations themselves; beyond the paper).
``standard``
    Numbers worth reading on 2 cores in about an hour: the paper's time limits
    (60 / 20 / 60 s) and all eight planners, condition 1 = 5 / 10 / 5 problems, condition 2 = all (6 / 8 / 7),
    1 run each, so every cell has at least 5 runs (the report's evidence threshold,
    ``MIN_RUNS`` in `ertchd.bench._paper`).  Budget, 2 workers:

    * worst case (`worst_case_seconds`, every trial at its limit):
      ``8 planners x (11 x 60 + 18 x 20 + 12 x 60) s = 8 x 1740 s = 13920`` planner-seconds,
      6960 s = 116 min on 2 workers.
    * expected: RRT-Connect and OMPL-RRTConnect almost always time out on the shelf and the
      hooks (OMPL: 3 % of nominal runs at 60 s, ``benchmarks/scene_difficulty.py``), and so do
      ERTC-RRTC and GMR-RRT in most cells (the standard profile's table in docs/results.md).  Per
      problem, the paper's five planners together, failures at the limit: shelf ~ 15 + 55 + 45
      + 58 + 58 = 230 s, box ~ 1 + 1 + 20 + 3 + 5 = 30 s, hook ~ 30 + 58 + 60 + 59 + 59 = 265 s,
      ERTC-line and ERTC-HD-query ~ 5 + 40 / 0.1 + 0.1 / 8 + 20 s (issue 22's fresh
      problems), and GMR-RRT-demos ~ 20 / 15 / 60 s (condition 2, ``benchmarks/gmr_sources.py``),
      so ``11 x 295 + 18 x 45 + 12 x 353 = 8291`` planner-seconds, ~69 min on 2 workers.
    * before the trials, one process: 2 demonstrations per target and channel
      (42 RGB demonstrations of 2.5-5 s at 60 fps, rendered at ~40 frames/s: ~5 min),
      100 human-derived experiences per database (~2 s each), the ERTC-RRTC database (below,
      at most ~11 min) and the plan recordings and report (~2 min): ~17 min, ~86 min in all.
    * measured (commit 0e0ea62, 2026-12-23, a quiet 2-core machine, 328 trials;
      ``benchmarks/results/standard-s0-0e0ea62/``): **57.5 min** cold, of which the stages
      6.7 min (the three ERTC-RRTC databases 2.4 min) and the trials 50.4 min.  The fast
      checker made both estimates above pessimistic: ERTC-HD now solves every condition-1
      problem of this profile, and RRT-Connect most shelf ones.

    ERTC-RRTC's database is reduced: the paper uses 100 RRT-Connect experiences.  Here: up to
    20 experiences, 10 s per draw, at most 300 s per task (``rrtc_budget``, a bound on the
    build).  Measured at 0e0ea62: 20 of 20 simplified shelf draws solved (74 s), 20 of 20 box
    draws (24 s), 20 of 23 hook draws (140 s).  (With the old ~15 k checks per second our
    RRT-Connect solved only 3 of 23 shelf and 2 of 61 hook draws at 10 s, hence the bound.)
    ERTC-RRTC's numbers here are those of that 20-experience database.
``quick``
    The whole pipeline within about 10 min on 2 cores: one demonstration per target and
    channel (6 / 8 / 7 per task), 100 human-derived experiences, up to 10 RRT-Connect
    experiences within 30 s per task (a bound; the hooks seldom get one), then 2 problems per
    task and condition, 1 repeat, time limits 10 / 5 / 10 s, all eight planners: 96 trials, at
    most ``16 x (10 + 5 + 10) x 2 = 800`` planner-seconds = 6.7 min on 2 workers (see
    `worst_case_seconds`) if every trial timed out.
``tiny``
    For tests and smoke runs: 1 problem, 1 repeat, 2 s per trial.

Every number is a field: ``dataclasses.replace(PROFILES["quick"], repeats=3)`` or a JSON/TOML file
(`load_profile`) tunes a profile without code changes.  ERTC's settings (tubular radius,
micro-experience length fractions) are fields too and reach the ERTC planners (ERTC-HD,
ERTC-HD-query, ERTC-line and ERTC-RRTC) through the trial executor; the default radius is the authors' 10
(OMPL's is 5).
"""

from __future__ import annotations

import dataclasses
import json
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ertchd.bench import _profile_fields as check
from ertchd.tasks import CONDITIONS, TASK_NAMES, TASKS

__all__ = [
    "ABLATION_PLANNERS",
    "BENCHMARK_PLANNERS",
    "CONDITION2_PROBLEMS",
    "EXTENSION_PLANNERS",
    "PAPER_PLANNERS",
    "PAPER_TIME_LIMITS",
    "PROFILES",
    "Profile",
    "check_profile_names",
    "get_profile",
    "load_profile",
    "worst_case_seconds",
]

# Task names in the paper's order and the conditions (1 = RGB skeleton data + randomised scene,
# 2 = motion capture + nominal scene) are the tasks': ``ertchd.tasks.TASK_NAMES``, ``CONDITIONS``.
#: Planners of the paper plus OMPL's RRT-Connect (peer check of our RRT-Connect).
PAPER_PLANNERS: tuple[str, ...] = ("ERTC-HD", "ERTC-RRTC", "GMR-RRT", "RRT-Connect", "OMPL-RRTConnect")
#: The same ERTC without a learned prior (OMPL ERTConnect's no-experience default, the
#: straight joint-space line): the ablation that says whether the human prior helps.
ABLATION_PLANNERS: tuple[str, ...] = ("ERTC-line",)
#: Beyond the paper, each its own row: ERTC-HD with the DMPs rolled out for each query
#: (``ertchd.experience.QueryExperiences``), and GMR-RRT with its mixture fitted to the
#: condition's demonstrations mapped one by one to the robot instead of the paper's 100
#: experiences (``ertchd.experience.fit_demo_gmr``, issue 26).
EXTENSION_PLANNERS: tuple[str, ...] = ("ERTC-HD-query", "GMR-RRT-demos")
#: What every built-in profile runs, in display order: the paper's planners, each extension
#: beside the planner it extends, the ablation beside ERTC-HD.
BENCHMARK_PLANNERS: tuple[str, ...] = ("ERTC-HD", "ERTC-HD-query", "ERTC-line", "ERTC-RRTC", "GMR-RRT",
                                       "GMR-RRT-demos", "RRT-Connect", "OMPL-RRTConnect")
assert set(BENCHMARK_PLANNERS) == {*PAPER_PLANNERS, *EXTENSION_PLANNERS, *ABLATION_PLANNERS}
#: Planner names the trial executor (``_execute.TrialExecutor``) knows.
PLANNERS: tuple[str, ...] = (*BENCHMARK_PLANNERS, "OMPL-BKPIECE1")
#: Time limit per task in seconds (paper §IV-B): each task's ``TaskDef.time_limit``.
PAPER_TIME_LIMITS: dict[str, float] = {t: d.time_limit for t, d in TASKS.items()}
#: Number of condition-2 problems per task (one per object / slot / hook): ``TaskDef.n_targets``.
CONDITION2_PROBLEMS: dict[str, int] = {t: d.n_targets for t, d in TASKS.items()}
#: ERTC's tubular radius used by the authors (docs/protocol.md §5; OMPL's ``ERTConnect`` default is 5).
ERTC_RADIUS = 10.0
#: ERTC's micro-experience length bounds as fractions of the experience (paper §III-E: 5 %–10 %).
ERTC_MIN_FRAC, ERTC_MAX_FRAC = 0.05, 0.10


@dataclass(frozen=True)
class Profile:
    """What one benchmark run covers.

    Parameters
    ----------
    name : str
        Label recorded in results and reports.
    tasks : sequence of str
        Task names, in report order.
    conditions : sequence of str
        Condition names, e.g. ``("condition1", "condition2")``.
    planners : sequence of str
        Planner names as the executor knows them.
    problems : mapping, int or None
        Problems per task and condition: ``{task: {condition: n}}`` where ``n`` is a positive
        int (the first ``n`` problems of the set) or None (all of them). A task or condition
        missing from the mapping means all. A single int or None applies to every cell.
    repeats : int
        Runs per planner and problem (the paper: 20).
    time_limits : mapping of str to float
        Time limit in seconds per task, before scaling; every task needs one.
    time_limit_scale : float, optional
        Factor applied to every time limit (default 1).
    chunk_size : int, optional
        Trials per stored chunk (one Parquet part file, one task when fanned out).
    trials_per_target : int, optional
        Demonstrations per target and channel (the paper: 10, so 60 / 80 / 70 per task).
    experiences : int, optional
        Human-derived experiences per database (the paper: 100).
    rrtc_experiences : int, optional
        RRT-Connect experiences in ERTC-RRTC's database (the paper: 100).
    rrtc_time_limit : float, optional
        Seconds RRT-Connect gets per simplified problem while building that database.
    rrtc_budget : float, optional
        Seconds that build may take per task, a bound (`build_rrtc_database`): it stops with
        what it has, possibly nothing (then ERTC-RRTC's trials of that task fail, saying there
        is no database); None: until ``rrtc_experiences`` are found.
    ertc_radius : float, optional
        Tubular radius ``R`` of the ERTC planners (ERTC-HD, ERTC-line, ERTC-RRTC) in joint-space
        units;
        default 10, the authors' value (OMPL's default is 5).
    ertc_min_frac, ertc_max_frac : float, optional
        Micro-experience length bounds of the ERTC planners as fractions of the experience
        (default 0.05 and 0.10, the paper's 5 %–10 %); ``0 < min < max <= 1``.

    Raises
    ------
    ValueError
        On empty lists, duplicates, non-positive numbers, bad ERTC settings or a task without
        a time limit; the message names the field and the value.
    """

    name: str
    tasks: tuple[str, ...]
    conditions: tuple[str, ...]
    planners: tuple[str, ...]
    problems: Mapping[str, Mapping[str, int | None]] = field(default_factory=dict)
    repeats: int = 1
    time_limits: Mapping[str, float] = field(default_factory=lambda: dict(PAPER_TIME_LIMITS))
    time_limit_scale: float = 1.0
    chunk_size: int = 10
    trials_per_target: int = 10
    experiences: int = 100
    rrtc_experiences: int = 100
    rrtc_time_limit: float = 60.0
    rrtc_budget: float | None = None
    ertc_radius: float = ERTC_RADIUS
    ertc_min_frac: float = ERTC_MIN_FRAC
    ertc_max_frac: float = ERTC_MAX_FRAC

    def __post_init__(self) -> None:
        # Every field in turn, normalised to its plain type; the first bad one raises.
        set_, name = object.__setattr__, self.name
        for attr in ("tasks", "conditions", "planners"):
            set_(self, attr, check.name_list(name, attr, getattr(self, attr)))
        set_(self, "problems", check.problem_counts(name, self.problems, self.tasks, self.conditions))
        for attr in ("repeats", "chunk_size", "trials_per_target", "experiences", "rrtc_experiences"):
            set_(self, attr, check.positive_int(name, attr, getattr(self, attr)))
        set_(self, "rrtc_time_limit", check.rrtc_time_limit(name, self.rrtc_time_limit))
        set_(self, "rrtc_budget", check.rrtc_budget(name, self.rrtc_budget))
        for attr in ("ertc_radius", "ertc_min_frac", "ertc_max_frac"):
            set_(self, attr, check.positive(name, attr, getattr(self, attr)))
        check.ertc_radius(name, self.ertc_radius)
        check.ertc_fracs(name, self.ertc_min_frac, self.ertc_max_frac)
        set_(self, "time_limit_scale", check.time_limit_scale(name, self.time_limit_scale))
        set_(self, "time_limits", check.time_limits(name, self.time_limits, self.tasks))

    def __hash__(self) -> int:
        return hash(json.dumps(self.to_dict(), sort_keys=True))

    def n_problems(self, task: str, condition: str) -> int | None:
        """Problems to run for ``task`` under ``condition`` (None = all of the set)."""
        return self.problems.get(task, {}).get(condition)

    def time_limit(self, task: str) -> float:
        """Scaled time limit in seconds for ``task``."""
        try:
            return self.time_limits[task] * self.time_limit_scale
        except KeyError:
            raise KeyError(f"profile {self.name!r} has no time limit for task {task!r}") from None

    def only_tasks(self, tasks: Sequence[str]) -> Profile:
        """This profile on a subset of its tasks (``ertchd run --task``), each task's own
        settings kept.

        Raises
        ------
        ValueError
            A task the profile does not have, or no task at all.
        """
        tasks = tuple(dict.fromkeys(tasks))
        missing = [t for t in tasks if t not in self.tasks]
        if missing or not tasks:
            raise ValueError(f"profile {self.name!r} has the tasks {', '.join(self.tasks)}; "
                             f"{', '.join(missing) or 'none'} asked for")
        return dataclasses.replace(self, tasks=tasks,
                                   problems={t: v for t, v in self.problems.items() if t in tasks})

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (JSON-serialisable; ``None`` problem counts become ``"all"``)."""
        d = dataclasses.asdict(self)
        d["tasks"], d["conditions"], d["planners"] = (
            list(self.tasks),
            list(self.conditions),
            list(self.planners),
        )
        d["problems"] = {
            t: {c: ("all" if n is None else n) for c, n in pc.items()} for t, pc in self.problems.items()
        }
        d["time_limits"] = dict(self.time_limits)
        return d

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Profile:
        """Inverse of `to_dict`; unknown keys raise `ValueError`."""
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown profile field(s) {unknown}; known: {sorted(known)}")
        if "name" not in data:
            raise ValueError("a profile needs a 'name'")
        return cls(**dict(data))


def worst_case_seconds(
    profile: Profile, problem_counts: Mapping[tuple[str, str], int] | None = None, workers: int = 1
) -> float:
    """Wall-clock planning seconds if every trial ran into its time limit.

    Parameters
    ----------
    profile : Profile
    problem_counts : mapping of (task, condition) to int, optional
        Size of each problem set, needed where the profile says "all"; defaults to 100 for
        condition 1 and `CONDITION2_PROBLEMS` for condition 2.
    workers : int
        Trials running in parallel.

    Returns
    -------
    float
        ``sum(trials x time limit) / workers`` (set-up and re-check time not included).
    """
    total = 0.0
    for task in profile.tasks:
        for cond in profile.conditions:
            n = profile.n_problems(task, cond)
            if n is None:
                if problem_counts is not None and (task, cond) in problem_counts:
                    n = int(problem_counts[(task, cond)])
                else:
                    n = CONDITION2_PROBLEMS.get(task, 100) if cond == "condition2" else 100
            total += n * profile.repeats * len(profile.planners) * profile.time_limit(task)
    return total / max(int(workers), 1)


PROFILES: dict[str, Profile] = {
    "paper": Profile(
        name="paper",
        tasks=TASK_NAMES,
        conditions=CONDITIONS,
        planners=BENCHMARK_PLANNERS,
        problems={t: {"condition1": 100, "condition2": None} for t in TASK_NAMES},
        repeats=20,
        time_limits=PAPER_TIME_LIMITS,
        chunk_size=20,
    ),
    "standard": Profile(
        name="standard",
        tasks=TASK_NAMES,
        conditions=CONDITIONS,
        planners=BENCHMARK_PLANNERS,
        problems={
            "shelf_pick": {"condition1": 5, "condition2": None},
            "box_place": {"condition1": 10, "condition2": None},
            "hook_hang": {"condition1": 5, "condition2": None},
        },
        repeats=1,
        time_limits=PAPER_TIME_LIMITS,
        chunk_size=5,
        trials_per_target=2,
        experiences=100,
        rrtc_experiences=20,
        rrtc_time_limit=10.0,
        rrtc_budget=300.0,
    ),
    "quick": Profile(
        name="quick",
        tasks=TASK_NAMES,
        conditions=CONDITIONS,
        planners=BENCHMARK_PLANNERS,
        problems=2,
        repeats=1,
        time_limits={"shelf_pick": 10.0, "box_place": 5.0, "hook_hang": 10.0},
        chunk_size=5,
        trials_per_target=1,
        experiences=100,
        rrtc_experiences=10,
        rrtc_time_limit=10.0,
        rrtc_budget=30.0,
    ),
    "tiny": Profile(
        name="tiny",
        tasks=TASK_NAMES,
        conditions=CONDITIONS,
        planners=BENCHMARK_PLANNERS,
        problems=1,
        repeats=1,
        time_limits={t: 2.0 for t in TASK_NAMES},
        chunk_size=5,
        trials_per_target=1,
        experiences=20,
        rrtc_experiences=2,
        rrtc_time_limit=5.0,
        rrtc_budget=5.0,
    ),
}


def _ompl_planner_exists(name: str) -> bool:
    """True when ``ompl.geometric`` has a planner class ``name`` (False without OMPL)."""
    try:
        from ompl import geometric as og
    except ImportError:  # pragma: no cover - OMPL is a dependency
        return False
    return isinstance(getattr(og, name, None), type)


def check_profile_names(profile: Profile, source: str | None = None) -> Profile:
    """Check that a profile names only tasks, conditions and planners that exist.

    `Profile` itself accepts any names (the runner's tests use made-up planners); a profile
    that is to be *run* must name real ones, or the run ends in a traceback or, for an
    unknown planner, in a report of failed trials ("0 % / 2.00 s" cells).

    Parameters
    ----------
    profile : Profile
    source : str, optional
        Where the profile came from (a file), for the message.

    Returns
    -------
    Profile
        ``profile`` unchanged.

    Raises
    ------
    ValueError
        One line naming the first unknown name and listing the known ones.
    """
    where = f"profile file {source}" if source else f"profile {profile.name!r}"
    _check_names(where, profile.tasks, profile.conditions, profile.planners, profile.time_limits)
    return profile


def _names(value: Any) -> tuple[str, ...]:
    if isinstance(value, str):
        return (value,)
    if isinstance(value, Mapping):
        return tuple(str(v) for v in value)
    try:
        return tuple(str(v) for v in value)
    except TypeError:
        return ()


def _check_names(where: str, tasks: Any, conditions: Any, planners: Any, time_limits: Any) -> None:
    for what, names, known in (("task", tasks, TASK_NAMES), ("condition", conditions, CONDITIONS),
                               ("task in time_limits", time_limits, TASK_NAMES)):
        for n in _names(names):
            if n not in known:
                raise ValueError(f"{where}: unknown {what} {n!r}; known: {', '.join(known)}")
    for n in _names(planners):
        if n in PLANNERS or (n.startswith("OMPL-") and _ompl_planner_exists(n[5:])):
            continue
        raise ValueError(f"{where}: unknown planner {n!r}; known: {', '.join(PLANNERS)} "
                         "(or OMPL-<any ompl.geometric planner>)")


def load_profile(path: str | Path, _chain: tuple[Path, ...] = ()) -> Profile:
    """Read a profile from a ``.json`` or ``.toml`` file (the fields of `Profile`).

    A file may start from a built-in profile or another profile file with ``base = "quick"``
    (or ``base = "other.toml"``, a path relative to *this* file's folder) and override fields
    (a subset of the base's tasks or conditions keeps their problem counts and time limits).
    Problem counts may be ``"all"`` (TOML has no null).  Every task, condition and planner
    name is checked (`check_profile_names`), and so is the base chain (a file that is its own
    base, directly or through others, is refused).

    Raises
    ------
    ValueError
        Unreadable file, unknown field or name, a ``base`` that does not exist or a cycle of
        bases; one line naming the file and the value.
    """
    p = Path(path)
    chain = (*_chain, p.resolve())
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"profile file {p}: cannot read it ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise ValueError(f"profile file {p} is not UTF-8 text") from None
    try:
        if p.suffix.lower() == ".toml":
            data: dict[str, Any] = tomllib.loads(text)
        elif p.suffix.lower() == ".json":
            data = json.loads(text)
        else:
            raise ValueError(f"profile file {p} must end in .json or .toml")
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"profile file {p}: not valid {p.suffix[1:].upper()} ({exc})") from None
    if not isinstance(data, dict):
        raise ValueError(f"profile file {p} must hold a table/object of Profile fields")
    base = data.pop("base", None)
    if base is not None:
        if not isinstance(base, str):
            raise ValueError(f"profile file {p}: base must be a profile name or file, got {base!r}")
        if base in PROFILES:
            base_profile = PROFILES[base]
        else:
            bp = Path(base).expanduser()
            if not bp.is_absolute():
                bp = p.parent / bp  # relative to the file that names it, not the current folder
            if bp.suffix.lower() not in (".json", ".toml"):
                raise ValueError(f"profile file {p}: unknown base {base!r}; known profiles: "
                                 f"{', '.join(PROFILES)} (or a .json/.toml file)")
            if bp.resolve() in chain:
                cycle = " -> ".join(str(c) for c in (*chain, bp.resolve()))
                raise ValueError(f"profile file {p}: base cycle {cycle}")
            if not bp.is_file():
                raise ValueError(f"profile file {p}: base file {bp} does not exist")
            base_profile = load_profile(bp, chain)
        merged = base_profile.to_dict()
        merged.update(data)
        # Fewer tasks or conditions than the base: keep only their problem counts and limits.
        tasks, conds = merged["tasks"], merged["conditions"]
        if "problems" not in data and isinstance(merged.get("problems"), dict):
            merged["problems"] = {t: {c: n for c, n in pc.items() if c in conds}
                                  for t, pc in merged["problems"].items() if t in tasks}
        if "time_limits" not in data:
            merged["time_limits"] = {t: v for t, v in merged["time_limits"].items() if t in tasks}
        data = merged
    data.setdefault("name", p.stem)
    unknown = sorted(set(data) - {f.name for f in dataclasses.fields(Profile)})
    if unknown:
        raise ValueError(f"profile file {p}: unknown profile field(s) {unknown}; known: "
                         f"{sorted(f.name for f in dataclasses.fields(Profile))}")
    # Names first: an unknown task would otherwise surface as "no time limit for task(s)".
    _check_names(f"profile file {p}", data.get("tasks", ()), data.get("conditions", ()),
                 data.get("planners", ()), data.get("time_limits", ()))
    try:
        profile = Profile.from_dict(data)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"profile file {p}: {exc}") from exc
    return check_profile_names(profile, str(p))


def get_profile(name: str | Path | Profile | Mapping[str, Any]) -> Profile:
    """The built-in profile ``name``, the profile stored in file ``name`` (JSON/TOML), or a
    profile given as a `Profile.to_dict` mapping.

    Raises
    ------
    ValueError
        For an unknown name that is not an existing file; the message lists the known names.
    """
    if isinstance(name, Profile):
        return name
    if isinstance(name, Mapping):  # a profile recorded as data (a run folder's marker)
        return check_profile_names(Profile.from_dict(name))
    key = str(name)
    if key in PROFILES:
        return PROFILES[key]
    p = Path(key)
    if p.suffix.lower() in (".json", ".toml"):
        if not p.is_file():
            raise ValueError(f"profile file {p} does not exist")
        return load_profile(p)
    raise ValueError(
        f"unknown profile {key!r}; known profiles: {', '.join(PROFILES)} "
        "(or a path to a .json/.toml profile file)"
    )
