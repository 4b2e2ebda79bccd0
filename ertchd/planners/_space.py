"""Joint (configuration) space: a box of joint limits with the Euclidean metric."""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

__all__ = ["JointSpace"]


@njit("boolean(float64[:, :], float64[::1], float64[::1])", cache=True, nogil=True)
def _within(a: NDArray[np.float64], lower: NDArray[np.float64], upper: NDArray[np.float64]) -> bool:
    """Every row of ``a`` (m, n) within ``[lower, upper]``; NaN fails both comparisons."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            x = a[i, j]
            if not (lower[j] <= x <= upper[j]):
                return False
    return True


class JointSpace:
    """Axis-aligned box of joint limits with the Euclidean metric in joint space.

    Parameters
    ----------
    lower : array_like, shape (n,)
        Lower joint limits.
    upper : array_like, shape (n,)
        Upper joint limits, strictly greater than ``lower``.

    Attributes
    ----------
    lower, upper : ndarray, shape (n,)
        Read-only copies of the limits.
    extent : float
        Length of the box diagonal, ``||upper - lower||`` (OMPL's "maximum extent" of a
        ``RealVectorStateSpace``).

    Raises
    ------
    ValueError
        If the limits are not finite 1-D arrays of equal length with ``lower < upper``.
    """

    def __init__(self, lower: ArrayLike, upper: ArrayLike) -> None:
        lo = np.array(lower, dtype=float)
        hi = np.array(upper, dtype=float)
        if lo.ndim != 1 or hi.shape != lo.shape or lo.size == 0:
            raise ValueError(
                f"lower and upper must be non-empty 1-D arrays of equal length, got shapes "
                f"{lo.shape} and {hi.shape}"
            )
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise ValueError("joint limits must be finite")
        if np.any(hi <= lo):
            raise ValueError("every upper limit must be strictly greater than the lower limit")
        self._bounds = (lo.copy(), hi.copy())  # writable copies for the compiled check
        lo.flags.writeable = False
        hi.flags.writeable = False
        self.lower: NDArray[np.float64] = lo
        self.upper: NDArray[np.float64] = hi
        self._span = hi - lo
        self._span.flags.writeable = False
        self.extent: float = float(np.linalg.norm(self._span))

    @property
    def dim(self) -> int:
        """Number of joints ``n``."""
        return int(self.lower.shape[0])

    @property
    def span(self) -> NDArray[np.float64]:
        """``upper - lower``, shape (n,)."""
        return self._span

    def __repr__(self) -> str:
        return f"JointSpace(dim={self.dim}, extent={self.extent:.4g})"

    def contains(self, q: ArrayLike, tol: float = 0.0) -> bool:
        """Whether ``q`` is a finite configuration of the right size within the limits.

        Parameters
        ----------
        q : array_like, shape (n,)
            Configuration.
        tol : float, optional
            Allowed violation of each limit.

        Returns
        -------
        bool
            False for a wrong shape, NaN/inf entries, or a limit violated by more than ``tol``.
        """
        a = np.asarray(q, dtype=float)
        if a.shape != self.lower.shape or not np.all(np.isfinite(a)):
            return False
        return bool(np.all(a >= self.lower - tol) and np.all(a <= self.upper + tol))

    def contains_all(self, qs: ArrayLike, tol: float = 0.0) -> bool:
        """Whether every row of ``qs`` (shape (m, n)) is within the limits (see `contains`)."""
        a = np.asarray(qs, dtype=float)
        if a.ndim != 2 or a.shape[1] != self.dim:
            return False
        if tol == 0.0:
            # On planners' hot path (every ERTC segment), compiled: NaN fails both
            # comparisons and an inf one of them (the limits are finite).
            return bool(_within(a, *self._bounds))
        if not np.isfinite(a).all():
            return False
        return bool((a >= self.lower - tol).all() and (a <= self.upper + tol).all())

    def distance(self, a: ArrayLike, b: ArrayLike) -> float | NDArray[np.float64]:
        """Euclidean joint-space distance.

        Parameters
        ----------
        a, b : array_like, shape (n,) or (m, n)
            Configurations; broadcast against each other.

        Returns
        -------
        float or ndarray, shape (m,)
            A float when both inputs are single configurations.
        """
        d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
        if d.ndim == 1:
            return math.sqrt(float(np.dot(d, d)))
        return np.sqrt(np.einsum("...i,...i->...", d, d))

    def interpolate(self, a: ArrayLike, b: ArrayLike, t: float | ArrayLike) -> NDArray[np.float64]:
        """Straight-line interpolation ``a + t (b - a)``.

        Parameters
        ----------
        a, b : array_like, shape (n,)
            End configurations.
        t : float or array_like, shape (k,)
            Interpolation parameter(s), 0 at ``a`` and 1 at ``b``.

        Returns
        -------
        ndarray, shape (n,) or (k, n)
        """
        qa = np.asarray(a, dtype=float)
        qb = np.asarray(b, dtype=float)
        tt = np.asarray(t, dtype=float)
        if tt.ndim == 0:
            return qa + float(tt) * (qb - qa)
        return qa[None, :] + tt[:, None] * (qb - qa)[None, :]

    def sample_uniform(self, rng: np.random.Generator, size: int | None = None) -> NDArray[np.float64]:
        """Uniform sample(s) in the box.

        Parameters
        ----------
        rng : numpy.random.Generator
            Source of randomness.
        size : int, optional
            Number of samples; ``None`` for a single one.

        Returns
        -------
        ndarray, shape (n,) or (size, n)
        """
        if size is None:
            return self.lower + self._span * rng.random(self.dim)
        return self.lower + self._span * rng.random((size, self.dim))

    def sample_uniform_near(
        self, rng: np.random.Generator, center: ArrayLike, radius: float
    ) -> NDArray[np.float64]:
        """Uniform sample in the box ``center ± radius`` (per joint), clipped to the limits.

        This is what OMPL's ``RealVectorStateSampler::sampleUniformNear`` does.

        Parameters
        ----------
        rng : numpy.random.Generator
        center : array_like, shape (n,)
        radius : float
            Half-width of the sampling box in every joint.

        Returns
        -------
        ndarray, shape (n,)
        """
        c = np.asarray(center, dtype=float)
        q = c + radius * (2.0 * rng.random(self.dim) - 1.0)
        return self.clip(q)

    def clip(self, q: ArrayLike) -> NDArray[np.float64]:
        """Clip configuration(s) of shape (n,) or (m, n) to the limits (returns a new array)."""
        # maximum then minimum: np.clip's values (NaN kept) without its wrapper's overhead
        out = np.maximum(np.asarray(q, dtype=float), self.lower)
        return np.minimum(out, self.upper, out=out)
