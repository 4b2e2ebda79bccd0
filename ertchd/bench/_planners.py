"""One planner factory: every planner of the benchmark built from its name (:func:`make_planner`).

The trial executor (:class:`~ertchd.bench.TrialExecutor`), a single planning query
(:func:`~ertchd.bench.plan_query`) and the benchmark scripts all build their planners here.
Each caller loads and checks the inputs in its own way, with its own messages (a trial
reads the run's files and names the stage that writes them, a query reads the user's and names
the option), and :data:`PLANNER_INPUTS` tells it which inputs each planner takes.  The factory
only puts a planner together, so every caller gets the same planner for the same inputs.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ertchd.bench._profiles import ERTC_MAX_FRAC, ERTC_MIN_FRAC, ERTC_RADIUS, PLANNERS
from ertchd.experience import QueryExperiences
from ertchd.planners import ERTC, GMRRRT, OMPLPlanner, RRTConnect

__all__ = ["OMPL_PREFIX", "PLANNER_INPUTS", "PlannerInputs", "default_ertc_settings", "experience_source",
           "make_planner", "planner_inputs"]

OMPL_PREFIX = "OMPL-"
"""``OMPL-<name>`` is OMPL's planner ``<name>`` (e.g. ``OMPL-RRTConnect``)."""


@dataclass(frozen=True)
class PlannerInputs:
    """What one planner is built from, besides its name.

    Attributes
    ----------
    database : str or None
        The experience source its database must hold (``ExperienceDatabase.sources``):
        ``"human"`` or ``"rrtc"``; None: it takes no database.
    gmr : str or None
        What its GMR model must be fitted from (``gmr_provenance``'s ``source``):
        ``"experiences"`` or ``"demonstrations"``; None: it takes no model.
    query : bool
        The database's DMPs are rolled out for each query's own start and goal
        (:class:`~ertchd.experience.QueryExperiences`) instead of its experiences being used.
    """

    database: str | None = None
    gmr: str | None = None
    query: bool = False


PLANNER_INPUTS: dict[str, PlannerInputs] = {
    "ERTC-HD": PlannerInputs(database="human"),
    "ERTC-HD-query": PlannerInputs(database="human", query=True),
    "ERTC-line": PlannerInputs(),
    "ERTC-RRTC": PlannerInputs(database="rrtc"),
    "GMR-RRT": PlannerInputs(gmr="experiences"),
    "GMR-RRT-demos": PlannerInputs(gmr="demonstrations"),
    "RRT-Connect": PlannerInputs(),
}
"""The inputs of every planner other than OMPL's (which take none: :func:`planner_inputs`)."""


def planner_inputs(name: str) -> PlannerInputs:
    """What planner ``name`` is built from (:class:`PlannerInputs`).

    Raises
    ------
    ValueError
        ``name`` is neither in :data:`PLANNER_INPUTS` nor ``OMPL-<planner>``.
    """
    if name in PLANNER_INPUTS:
        return PLANNER_INPUTS[name]
    if name.startswith(OMPL_PREFIX):
        return PlannerInputs()
    raise ValueError(f"unknown planner {name!r}; known: {', '.join(PLANNERS)}")


def default_ertc_settings() -> dict[str, float]:
    """Keyword arguments of :class:`~ertchd.planners.ERTC` for the benchmark's ERTC planners:
    the authors' tube radius and micro-experience bounds (``Profile`` may change them)."""
    return {"radius": float(ERTC_RADIUS), "min_frac": float(ERTC_MIN_FRAC),
            "max_frac": float(ERTC_MAX_FRAC)}


def experience_source(name: str, database: Any, task: Any = None) -> Any:
    """The experiences ERTC planner ``name`` plans with: ``database`` itself, or for a planner
    with :attr:`PlannerInputs.query` the :class:`~ertchd.experience.QueryExperiences` of
    ``database`` in ``task`` (a str or TaskDef).  Building that fits the database's DMPs, so a
    caller planning many queries builds it once and passes it to :func:`make_planner`.

    Raises
    ------
    ValueError
        From :class:`~ertchd.experience.QueryExperiences`: a database without the averaged
        feature, or of another task.
    """
    if planner_inputs(name).query and not isinstance(database, QueryExperiences):
        return QueryExperiences(database, task)
    return database


def make_planner(name: str, *, database: Any = None, gmr: Any = None, task: Any = None,
                 ertc: Mapping[str, float] | None = None) -> Any:
    """The planner called ``name``, built from inputs already loaded and checked.

    Parameters
    ----------
    name : str
        A key of :data:`PLANNER_INPUTS` or ``OMPL-<planner>``.
    database : ExperienceDatabase or QueryExperiences, optional
        Given exactly for the planners whose :attr:`PlannerInputs.database` is set; for
        ERTC-HD-query the database whose DMPs are rolled out (:func:`experience_source`), or
        the QueryExperiences built from it.
    gmr : GaussianMixtureRegression, optional
        Given exactly for the planners whose :attr:`PlannerInputs.gmr` is set.
    task : str or TaskDef, optional
        ERTC-HD-query's task (the frame its queries are rolled out in), when ``database`` is
        a database.
    ertc : mapping, optional
        :class:`~ertchd.planners.ERTC`'s ``radius``, ``min_frac`` and ``max_frac`` for the ERTC
        planners (default :func:`default_ertc_settings`).

    Returns
    -------
    ertchd.planners.Planner
        Named ``name``.

    Raises
    ------
    ValueError
        An unknown planner, an input it needs missing, or an input it does not take (a caller
        that accepts extra inputs drops them itself, saying so).
    ImportError
        ``OMPL-*`` without OMPL's Python bindings.
    """
    need = planner_inputs(name)
    for given, wanted, what in ((database, need.database, "database"), (gmr, need.gmr, "GMR model")):
        if wanted is not None and given is None:
            raise ValueError(f"{name} needs a {what}")
        if wanted is None and given is not None:
            raise ValueError(f"{name} takes no {what}")
    if name.startswith("ERTC-"):
        settings = default_ertc_settings() if ertc is None else dict(ertc)
        source = None if database is None else experience_source(name, database, task)
        return ERTC(source, name=name, **settings)
    if need.gmr is not None:
        return GMRRRT(gmr, name=name)
    if name == "RRT-Connect":
        return RRTConnect(name=name)
    return OMPLPlanner(name[len(OMPL_PREFIX):], name=name)
