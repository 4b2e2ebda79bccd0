"""Growable node buffer with brute-force nearest-neighbour search (internal)."""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray


# Signature-typed, so numba compiles (or loads from its cache) at import, never inside a
# timed solve.
@njit("int64(float64[:, ::1], int64, float64[:], float64[::1])", cache=True, nogil=True)
def _nearest(cols: NDArray[np.float64], n: int, q: NDArray[np.float64],
             dist: NDArray[np.float64]) -> int:
    """Index of the column of ``cols[:, :n]`` (dim, capacity) nearest to ``q`` (dim,).

    Squared Euclidean distances accumulated joint by joint over all nodes (a loop LLVM
    vectorizes across nodes) into ``dist`` (capacity,), then the first minimum.
    """
    dim = cols.shape[0]
    q0 = q[0]
    for i in range(n):
        t = cols[0, i] - q0
        dist[i] = t * t
    for j in range(1, dim):
        qj = q[j]
        for i in range(n):
            t = cols[j, i] - qj
            dist[i] += t * t
    best = 0
    low = dist[0]
    for i in range(1, n):
        if dist[i] < low:
            low = dist[i]
            best = i
    return best


class NodeBuffer:
    """Tree nodes in preallocated numpy buffers that double when full.

    Nearest neighbour is a brute-force argmin of the squared Euclidean distance, compiled
    (numba) over a column-major mirror of the nodes so the loop runs across nodes: ~2 µs per
    1k nodes in 6-D (the former ``|x|^2 - 2 x.q`` BLAS mat-vec took ~5 µs per 1k). Exact
    distances, first index on ties; the former formula's rounding (~1e-15) could only order
    two nodes differently when their distances to the query agree to about that.

    Parameters
    ----------
    dim : int
        Configuration dimension ``n``.
    capacity : int, optional
        Initial number of rows.

    Attributes
    ----------
    states : ndarray, shape (capacity, n)
        Node configurations; rows ``[:size]`` are in use.
    parent : ndarray of int, shape (capacity,)
        Index of each node's parent, -1 for a root.
    size : int
    """

    def __init__(self, dim: int, capacity: int = 1024) -> None:
        cap = max(int(capacity), 4)
        self.dim = int(dim)
        self.states: NDArray[np.float64] = np.empty((cap, self.dim))
        self._cols: NDArray[np.float64] = np.empty((self.dim, cap))  # states, column-major
        self._dist: NDArray[np.float64] = np.empty(cap)  # nearest()'s scratch
        self.parent: NDArray[np.int64] = np.empty(cap, dtype=np.int64)
        self.size = 0

    @property
    def capacity(self) -> int:
        return int(self.states.shape[0])

    def _grow(self, new_cap: int) -> None:
        states = np.empty((new_cap, self.dim))
        states[: self.size] = self.states[: self.size]
        self.states = states
        cols = np.empty((self.dim, new_cap))
        cols[:, : self.size] = self._cols[:, : self.size]
        self._cols = cols
        self._dist = np.empty(new_cap)
        par = np.empty(new_cap, dtype=np.int64)
        par[: self.size] = self.parent[: self.size]
        self.parent = par

    def add(self, q: NDArray[np.float64], parent: int) -> int:
        """Append a node (configuration ``q`` of shape (n,)) and return its index."""
        i = self.size
        if i == self.states.shape[0]:
            self._grow(2 * i)
        self.states[i] = q
        self._cols[:, i] = q
        self.parent[i] = parent
        self.size = i + 1
        return i

    def nearest(self, q: NDArray[np.float64]) -> int:
        """Index of the node nearest to ``q`` (Euclidean; first one on ties)."""
        if self.size == 1:
            return 0
        return _nearest(self._cols, self.size, q, self._dist)

    def snapshot(self) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """Copies of the used nodes (size, n) and their parent indices (size,), for inspection."""
        return self.states[: self.size].copy(), self.parent[: self.size].copy()

    def branch(self, i: int) -> list[int]:
        """Node indices from the root down to node ``i``."""
        out = []
        parent = self.parent
        while i >= 0:
            out.append(i)
            i = int(parent[i])
        out.reverse()
        return out
