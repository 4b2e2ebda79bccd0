"""GMR-RRT: goal-biased RRT whose samples come half from a GMR model (Wang et al., IEEE T-IV 2022).

The ERTC-HD paper's baseline: GMR-RRT* without the RRT* rewiring (first solution only). See
`GMRRRT` for the sampling rule, the tree growth and what the reference does differently.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ._base import Outcome, Planner, stop_message
from ._gmr import GaussianMixtureRegression, _psd_factor
from ._problem import PlanStatus, Problem
from ._protocols import CountingChecker
from ._rrtconnect import check_range, default_range
from ._tree import NodeBuffer

__all__ = ["GMRRRT", "GMRSampler", "SAMPLING_RULES"]

Sampling = Literal["mixture", "moment_matched", "beta_squared"]
SAMPLING_RULES: tuple[str, ...] = ("mixture", "moment_matched", "beta_squared")
"""The GMR sampling rules `GMRRRT` knows (see its docstring)."""

_GOAL, _GMR, _UNIFORM = 0, 1, 2
_SOURCES = ("goal", "gmr", "uniform")


@dataclass(frozen=True)
class GMRSampler:
    """Precomputed per-phase tables for drawing GMR samples in vectorized batches.

    A sample is: grid phase ``g`` uniform in ``0 … G-1`` (phase ``g / (G - 1)``), component
    ``k`` with probability ``cdf[g]`` (one component for the single-Gaussian rules),
    ``q = means[g, k] + factors[g or 0, k] @ z`` with ``z ~ N(0, I)``.

    Attributes
    ----------
    rule : str
        One of `SAMPLING_RULES`.
    phases : ndarray, shape (G,)
    cdf : ndarray, shape (G, K)
        Cumulative responsibilities; the last column is exactly 1.
    means : ndarray, shape (G, K, n)
    factors : ndarray, shape (G, K, n, n) or (1, K, n, n)
        ``L`` with ``L Lᵀ = Σ``; one set for all phases when the covariances do not depend on
        the phase (the mixture's components).
    max_redraws : int
        Rounds of redrawing ``z`` for samples outside the joint limits before clipping them.
    """

    rule: str
    phases: NDArray[np.float64]
    cdf: NDArray[np.float64]
    means: NDArray[np.float64]
    factors: NDArray[np.float64]
    max_redraws: int = 16

    @classmethod
    def from_gmr(cls, gmr: GaussianMixtureRegression, rule: str = "mixture", grid: int = 1001) -> GMRSampler:
        """Tables of ``gmr`` on ``grid`` evenly spaced phases in [0, 1] for one sampling rule.

        Parameters
        ----------
        gmr : GaussianMixtureRegression
            Fitted model.
        rule : str, optional
            ``"mixture"``, ``"moment_matched"`` or ``"beta_squared"`` (see `GMRRRT`).
        grid : int, optional
            Number of phases ``G`` (>= 2).

        Returns
        -------
        GMRSampler
        """
        if rule not in SAMPLING_RULES:
            raise ValueError(f"unknown sampling rule {rule!r}; known: {', '.join(SAMPLING_RULES)}")
        phases = np.linspace(0.0, 1.0, int(grid))
        mix = gmr.conditional(phases)
        if rule == "mixture":
            cdf = np.cumsum(mix.weights, axis=1)
            means = mix.means
            factors = _psd_factor(mix.covariances)[None]
        else:
            mean, cov = mix.moments()
            if rule == "beta_squared":
                cov = np.einsum("tk,kij->tij", mix.weights**2, mix.covariances)
            cdf = np.ones((phases.shape[0], 1))
            means = mean[:, None, :]
            factors = _psd_factor(cov)[:, None]
        cdf[:, -1] = 1.0  # rounding: the last component takes whatever the others leave
        return cls(rule, phases, cdf, means, factors)

    def draw(
        self,
        rng: np.random.Generator,
        count: int,
        lower: NDArray[np.float64],
        upper: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], int, int]:
        """``count`` samples within ``[lower, upper]``.

        Parameters
        ----------
        rng : numpy.random.Generator
        count : int
        lower, upper : ndarray, shape (n,)
            Joint limits.

        Returns
        -------
        samples : ndarray, shape (count, n)
        redraws : int
            Gaussian draws rejected for leaving the joint limits (each redrawn with the same
            phase and component).
        clipped : int
            Samples still outside after `max_redraws` rounds, clipped to the limits.
        """
        g = rng.integers(self.phases.shape[0], size=count)
        u = rng.random(count)
        comp = (self.cdf[g] < u[:, None]).sum(axis=1)  # u < 1 = cdf[:, -1], so comp < K
        mu = self.means[g, comp]
        fac = self.factors[g if self.factors.shape[0] > 1 else 0, comp]
        q = mu + np.einsum("bij,bj->bi", fac, rng.standard_normal(mu.shape))
        outside = np.any((q < lower) | (q > upper), axis=1)
        redraws = 0
        for _ in range(self.max_redraws):
            idx = np.flatnonzero(outside)
            if idx.size == 0:
                break
            redraws += int(idx.size)
            q[idx] = mu[idx] + np.einsum("bij,bj->bi", fac[idx], rng.standard_normal((idx.size, q.shape[1])))
            outside[idx] = np.any((q[idx] < lower) | (q[idx] > upper), axis=1)
        clipped = int(np.count_nonzero(outside))
        if clipped:
            np.clip(q, lower, upper, out=q)
        return q, redraws, clipped


class GMRRRT(Planner):
    """Single-tree, goal-biased RRT with samples drawn from a GMR model or uniformly.

    Only the search for the first solution (no RRT* rewiring), as the ERTC-HD paper uses it
    ("GMR-RRT"). The model is a `GaussianMixtureRegression` of the configuration ``q`` (n,) on
    the phase ``t`` ∈ [0, 1] of the experiences it was fitted to (waypoint ``i`` of ``N`` has
    phase ``i / (N - 1)``).

    Sampling. Each iteration draws one target:

    1. with probability ``goal_bias`` (0.05, OMPL ``RRT``'s default) the goal configuration;
    2. otherwise, with probability ``bias`` (0.5: GMR : uniform = 1 : 1 among the non-goal
       samples, the paper's ratio taken from ref. [20]) a **GMR sample**:

       a. phase ``t`` uniform over ``grid`` evenly spaced phases of [0, 1] (default 1001,
          spacing 0.001, i.e. ``t ~ U[0, 1]`` up to that resolution). The phase is free, not
          tied to the tree: the sample is a point of the demonstrated motion at a random
          moment, not the moment the tree has reached;
       b. with ``sampling="mixture"`` (default): component ``k`` with probability
          ``h_k(t) ∝ π_k N(t; μ_t,k, σ²_t,k)``, then ``q ~ N(μ_k(t), Σ_k)`` with the conditional
          component mean and covariance (`GaussianMixtureRegression.conditional`); that is an
          exact draw from ``p(q | t)``, which keeps separate modes (e.g. two IK families at the
          same phase) separate;
       c. a draw outside the joint limits is **rejected** and redrawn (same ``t`` and ``k``,
          new Gaussian noise), at most 16 times, then clipped (``info["gmr_clipped"]``), so the
          sample follows the component truncated to the limits rather than piling up on them;
    3. otherwise a configuration uniform in the joint limits.

    The GMR tables (responsibility CDFs (G, K), component means (G, K, n), Cholesky factors
    (K, n, n)) are computed once per model, and GMR samples are drawn in vectorized batches of
    64 (`GMRSampler`), so a sample costs about as much as a uniform one.

    Tree growth (OMPL's ``RRT``; one step is `_extend`): from the nearest node (Euclidean,
    exact, brute force), one step of at most ``range_`` toward the target, kept when
    ``check_motion(near, new)`` passes. Solved when the goal itself is added (goal target
    within ``range_`` of its nearest node, motion valid), as OMPL's ``RRT`` with an exact goal
    state does. Differences from OMPL's ``RRT``: a target that already is a node is not added
    again (no zero-length motion check); no approximate solution on timeout (the distance
    left is in ``info["goal_distance"]``).

    Reference (ref. [20], Wang et al., "GMR-RRT*", IEEE T-IV 2022, DOI 10.1109/TIV.2022.3150748).
    Its text was not available to us; only a public re-implementation (github.com/huiyeyue2/
    gmr-rrt-car-nav, ``gmr_lib/gmr.py`` and ``rrt_star.py``, a 2-D mobile robot) that quotes its
    equations (1)–(6) and Algorithms 1–2. According to it, ref. [20]: fits a K = 8 GMM to
    ``(t, x, y)`` with the raw time index ``t = 1 … N`` as input; samples uniformly with
    probability 0.5, else picks a random time index and draws from ONE Gaussian
    ``N(μ̂(t), Σ̂(t))`` with ``μ̂ = Σ_k β_k μ̂_k`` and ``Σ̂ = Σ_k β_k² Σ̂_k`` (Calinon's GMR
    covariance, narrower than the mixture); grows an RRT* (step 6, rewiring radius 35) with no
    goal bias and ends in a goal region (radius 14). Deliberate differences here:

    * the default draws from the conditional mixture (the issue's choice: it is the model's
      actual ``p(q | t)``); ``sampling="beta_squared"`` is ref. [20]'s rule as quoted above and
      ``sampling="moment_matched"`` the earlier rule of this package (one Gaussian with the
      mixture's mean and total covariance), both for comparison;
    * the phase is normalized to [0, 1] (same as a random time index up to scaling: with
      ``grid = N`` the phases are exactly the N waypoint times);
    * no rewiring (the ERTC-HD paper's GMR-RRT); the goal is an exact configuration reached
      through the 5 % goal bias (OMPL ``RRT``), not a region;
    * rejection at the joint limits (joint-space planning; ref. [20] samples a 2-D map).

    Parameters
    ----------
    gmr : GaussianMixtureRegression
        Fitted model whose output dimension equals the problem's.
    range_ : float, optional
        Maximum extension step; default ``0.2 * space.extent`` (OMPL's default).
    bias : float, optional
        Probability of a GMR sample among the non-goal samples.
    goal_bias : float, optional
        Probability of sampling the goal.
    grid : int, optional
        Number of precomputed phases ``G``.
    sampling : {"mixture", "moment_matched", "beta_squared"}, optional
        How a GMR sample is drawn at phase ``t`` (see above).
    name : str, optional

    Notes
    -----
    ``PlanResult.info`` holds ``range``, ``sampling``, ``gmr_samples`` (GMR targets drawn),
    ``samples`` and ``added`` (targets drawn and nodes added, per source ``"goal"``,
    ``"gmr"``, ``"uniform"``), ``gmr_redraws`` and ``gmr_clipped`` (see 2c) and
    ``goal_distance`` (distance from the goal to its nearest tree node at the end) and
    ``trees`` (``((nodes, parents), (empty, empty))``, RRT-Connect's layout with no goal tree).
    """

    _BATCH = 64

    def __init__(
        self,
        gmr: GaussianMixtureRegression,
        range_: float | None = None,
        bias: float = 0.5,
        goal_bias: float = 0.05,
        grid: int = 1001,
        sampling: Sampling = "mixture",
        name: str = "GMR-RRT",
    ) -> None:
        for label, v in (("bias", bias), ("goal_bias", goal_bias)):
            if not 0.0 <= float(v) <= 1.0:
                raise ValueError(f"{label} must lie in [0, 1], got {v!r}")
        if int(grid) < 2:
            raise ValueError(f"grid must be >= 2, got {grid!r}")
        if sampling not in SAMPLING_RULES:
            raise ValueError(f"unknown sampling rule {sampling!r}; known: {', '.join(SAMPLING_RULES)}")
        self.gmr = gmr
        self.range_ = check_range(range_)
        self.bias = float(bias)
        self.goal_bias = float(goal_bias)
        self.grid = int(grid)
        self.sampling: str = sampling
        self.name = name
        self._cache: tuple[int, GMRSampler] | None = None

    def __repr__(self) -> str:
        return (f"GMRRRT(range_={self.range_!r}, bias={self.bias}, goal_bias={self.goal_bias}, "
                f"sampling={self.sampling!r})")

    def sampler(self) -> GMRSampler:
        """The GMR sampling tables of the current model (cached while the model is unchanged)."""
        key = id(self.gmr.means_)
        if self._cache is None or self._cache[0] != key:
            self._cache = (key, GMRSampler.from_gmr(self.gmr, self.sampling, self.grid))
        return self._cache[1]

    @staticmethod
    def _extend(tree: NodeBuffer, target: NDArray[np.float64], step: float,
                checker: CountingChecker) -> tuple[int, bool, bool]:
        """One RRT step toward ``target``: ``(node, reached the target, node is new)``; node -1
        when the motion is invalid."""
        i = tree.nearest(target)
        near = tree.states[i]
        diff = target - near
        d = math.sqrt(float(np.dot(diff, diff)))
        if d == 0.0:  # the target is already a node: only useful when it is the goal
            return i, True, False
        reached = d <= step
        new = target if reached else near + (step / d) * diff
        if not checker.check_motion(near, new):
            return -1, False, False
        return tree.add(new, i), reached, True

    counts_iterations = True

    def _solve(self, problem: Problem, checker: CountingChecker, rng: np.random.Generator,
               deadline: float, max_iterations: float = math.inf) -> Outcome:
        space = problem.space
        n = space.dim
        if not self.gmr.fitted:
            return Outcome(PlanStatus.INVALID_INPUT, message="the GMR model is not fitted")
        if self.gmr.dim != n:
            return Outcome(
                PlanStatus.INVALID_INPUT,
                message=f"the GMR model has {self.gmr.dim} outputs, the space has {n} joints",
            )
        sampler = self.sampler()
        step = self.range_ if self.range_ is not None else default_range(space.extent)
        tree = NodeBuffer(n)
        tree.add(problem.start, -1)
        goal = problem.goal
        lower, upper, span = space.lower, space.upper, space.span
        extend = self._extend
        clock = time.perf_counter
        goal_bias, bias, batch = self.goal_bias, self.bias, self._BATCH
        samples = [0, 0, 0]
        added = [0, 0, 0]
        redraws = clipped = 0
        buffer = np.empty((0, n))
        used = 0
        iterations = 0
        solved_at = -1
        while clock() < deadline and iterations < max_iterations:
            iterations += 1
            if rng.random() < goal_bias:
                source, target = _GOAL, goal
            elif rng.random() < bias:
                if used == buffer.shape[0]:
                    buffer, r, c = sampler.draw(rng, batch, lower, upper)
                    redraws += r
                    clipped += c
                    used = 0
                source, target = _GMR, buffer[used]
                used += 1
            else:
                source, target = _UNIFORM, lower + span * rng.random(n)
            samples[source] += 1
            j, reached, is_new = extend(tree, target, step, checker)
            if j < 0:
                continue
            added[source] += is_new
            if reached and source == _GOAL:
                solved_at = j
                break
        info = {
            "range": step,
            "sampling": self.sampling,
            "gmr_samples": samples[_GMR],
            "samples": dict(zip(_SOURCES, samples, strict=True)),
            "added": dict(zip(_SOURCES, added, strict=True)),
            "gmr_redraws": redraws,
            "gmr_clipped": clipped,
            # (start tree, goal tree) as RRT-Connect reports them; the goal tree is empty.
            "trees": (tree.snapshot(), (np.empty((0, n)), np.empty(0, dtype=np.int64))),
        }
        if solved_at >= 0:
            info["goal_distance"] = 0.0
            return Outcome(
                PlanStatus.EXACT,
                path=tree.states[tree.branch(solved_at)].copy(),
                tree_sizes=(tree.size, 0),
                iterations=iterations,
                message="solution found",
                info=info,
            )
        nearest_to_goal = tree.states[tree.nearest(goal)]
        info["goal_distance"] = float(np.linalg.norm(nearest_to_goal - goal))
        return Outcome(
            PlanStatus.TIMEOUT,
            tree_sizes=(tree.size, 0),
            iterations=iterations,
            message=stop_message(iterations, max_iterations, "without reaching the goal"),
            info=info,
        )
