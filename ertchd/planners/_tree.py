"""Growable node buffer with exact nearest-neighbour search (internal)."""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ._kdtree import kd_build, kd_nearest, node_rows


# Signature-typed, so numba compiles (or loads from its cache) at import, never inside a
# timed solve.
@njit("int64(float64[:, ::1], int64, int64, float64[:], float64[::1])", cache=True, nogil=True)
def _nearest(cols: NDArray[np.float64], start: int, n: int, q: NDArray[np.float64],
             dist: NDArray[np.float64]) -> int:
    """Index of the column of ``cols[:, start:n]`` (dim, capacity) nearest to ``q`` (dim,);
    its squared distance is left in ``dist[index]``.

    Squared Euclidean distances accumulated joint by joint over the nodes (a loop LLVM
    vectorizes across nodes) into ``dist`` (capacity,), then the first minimum.
    """
    dim = cols.shape[0]
    q0 = q[0]
    for i in range(start, n):
        t = cols[0, i] - q0
        dist[i] = t * t
    for j in range(1, dim):
        qj = q[j]
        for i in range(start, n):
            t = cols[j, i] - qj
            dist[i] += t * t
    best = start
    low = dist[start]
    for i in range(start + 1, n):
        if dist[i] < low:
            low = dist[i]
            best = i
    return best


class NodeBuffer:
    """Tree nodes in preallocated numpy buffers that double when full.

    Nearest neighbour is exact (the first index on ties): a brute-force argmin of the
    squared Euclidean distance, compiled (numba) over a column-major mirror of the nodes so
    the loop runs across nodes (~6 µs per 1k nodes in 6-D), for trees of up to
    ``KD_MIN_TAIL`` nodes; above, a static k-d tree (`._kdtree`) over the first nodes plus
    the brute-force scan of the newer ones, the tree rebuilt once those exceed
    ``max(KD_MIN_TAIL, min(indexed / 16, KD_MAX_TAIL))``.  Both give the scan's answer on
    the same floating-point distances, so the index changes the speed, never a search
    (``benchmarks/nearest_neighbour.py``: 9–12 µs per query at 40k–100k nodes, 25–50× the
    scan).  Nodes are finite (planners add checked configurations only).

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

    # the newest nodes are scanned until there are more than max(KD_MIN_TAIL, min(indexed /
    # 16, KD_MAX_TAIL)); then the index is rebuilt (a scan of 2k nodes takes ~12 µs, a build
    # over 100k ~40 ms, so the cap balances the two at 5 queries per node)
    KD_MIN_TAIL = 512
    KD_MAX_TAIL = 2048

    def __init__(self, dim: int, capacity: int = 1024) -> None:
        cap = max(int(capacity), 4)
        self.dim = int(dim)
        self.states: NDArray[np.float64] = np.empty((cap, self.dim))
        self._cols: NDArray[np.float64] = np.empty((self.dim, cap))  # states, column-major
        self._dist: NDArray[np.float64] = np.empty(cap)  # nearest()'s scratch
        self.parent: NDArray[np.int64] = np.empty(cap, dtype=np.int64)
        self.size = 0
        self._indexed = 0  # nodes 0.._indexed-1 are in the k-d tree
        self._kd: tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.int64],
                        NDArray[np.float64]] | None = None
        self._kd_best = np.empty(1)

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
        n = self.size
        if n == 1:
            return 0
        if n - self._indexed > max(self.KD_MIN_TAIL, min(self._indexed >> 4, self.KD_MAX_TAIL)):
            self._index(n)
        if self._kd is None:
            return _nearest(self._cols, 0, n, q, self._dist)
        best = kd_nearest(*self._kd, q, self._kd_best)
        if best < 0:  # q holds a NaN
            return _nearest(self._cols, 0, n, q, self._dist)
        if self._indexed == n:
            return best
        tail = _nearest(self._cols, self._indexed, n, q, self._dist)
        # the tail's indices are larger: it wins only when strictly nearer
        return tail if self._dist[tail] < self._kd_best[0] else best

    def _index(self, n: int) -> None:
        """(Re)build the k-d tree over nodes 0..n-1."""
        rows = node_rows(n)
        pts, perm = np.empty((n, self.dim)), np.empty(n, dtype=np.int64)
        node_i, node_f = np.empty((rows, 4), dtype=np.int64), np.empty(rows)
        used = kd_build(self._cols, n, perm, pts, node_i, node_f)
        self._kd = (pts, perm, node_i[:used].copy(), node_f[:used].copy())
        self._indexed = n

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
