"""Exact nearest neighbour over a static k-d tree (internal; `NodeBuffer`'s index).

A tree node covers a run ``perm[start:end]`` of node indices; an inner node splits its run
at the median of the dimension of largest spread (left: coordinates ≤ the split value,
right: ≥), a leaf holds at most ``_LEAF`` nodes.  The nodes are stored in preorder (the
left child follows its parent; the right child's index is kept), and the points are copied
in ``perm`` order so a leaf's points are contiguous.

The query returns exactly what the brute-force scan (`_tree._nearest`) returns: squared
distances are summed joint by joint in the same order (the same floating-point values), a
subtree is skipped only when its bound (the largest ``(q[d] - split)²`` of the splits it
lies beyond) is *greater* than the best distance so far (rounding is monotone, so that bound
never exceeds the computed distance of a point beyond the split), and ties go to the
smaller node index.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["kd_build", "kd_nearest", "node_rows"]

_LEAF = 12  # points per leaf at most
_STACK = 128  # query stack: ≥ 2 × depth for any tree that fits in memory


@njit("void(float64[:, ::1], int64, int64[::1], int64, int64, int64)", cache=True, nogil=True)
def _select(cols: NDArray[np.float64], j: int, perm: NDArray[np.int64], s: int, e: int,
            m: int) -> None:
    """Reorder ``perm[s:e]`` so that ``cols[j, perm[m]]`` is the value a sort would put at
    ``m``, with no larger value before it and no smaller one after (quickselect, Hoare
    partition with the median of three as pivot)."""
    lo, hi = s, e - 1
    while hi > lo:
        a, b, c = cols[j, perm[lo]], cols[j, perm[(lo + hi) // 2]], cols[j, perm[hi]]
        pivot = max(min(a, b), min(max(a, b), c))
        i, k = lo, hi
        while i <= k:
            while cols[j, perm[i]] < pivot:
                i += 1
            while cols[j, perm[k]] > pivot:
                k -= 1
            if i <= k:
                perm[i], perm[k] = perm[k], perm[i]
                i += 1
                k -= 1
        # now perm[lo:k+1] ≤ pivot ≤ perm[i:hi+1], and k < i
        if m <= k:
            hi = k
        elif m >= i:
            lo = i
        else:
            return


def node_rows(n: int) -> int:
    """Rows the node arrays of a tree over ``n`` points need: a split leaves runs of at
    least ``_LEAF // 2`` points, so at most ``n // (_LEAF // 2) + 1`` leaves."""
    return 2 * (n // (_LEAF // 2) + 1)


# Signature-typed, so numba compiles (or loads from its cache) at import, never inside a
# timed solve.
@njit("int64(float64[:, ::1], int64, int64[::1], float64[:, ::1], int64[:, ::1], float64[::1])",
      cache=True, nogil=True)
def kd_build(cols: NDArray[np.float64], n: int, perm: NDArray[np.int64], pts: NDArray[np.float64],
             node_i: NDArray[np.int64], node_f: NDArray[np.float64]) -> int:
    """Build the tree over nodes ``0..n-1`` of ``cols`` (dim, capacity), column-major.

    Fills ``perm`` (n,), ``pts`` (n, dim: the points in ``perm`` order), ``node_i`` (rows:
    start, end, split dimension or -1 for a leaf, right child) and ``node_f`` (split
    values); both node arrays need `node_rows` (n) rows.  Returns the number of
    tree nodes.
    """
    dim = cols.shape[0]
    for k in range(n):
        perm[k] = k
    stack = np.empty((_STACK, 3), dtype=np.int64)  # start, end, parent to link as its right
    stack[0, 0], stack[0, 1], stack[0, 2] = 0, n, -1
    top = 1
    count = 0
    while top > 0:
        top -= 1
        s, e, parent = stack[top, 0], stack[top, 1], stack[top, 2]
        me = count
        count += 1
        if parent >= 0:
            node_i[parent, 3] = me
        node_i[me, 0], node_i[me, 1], node_i[me, 2], node_i[me, 3] = s, e, -1, -1
        if e - s <= _LEAF:
            continue
        best_dim, best_spread = 0, -1.0
        for j in range(dim):
            lo = hi = cols[j, perm[s]]
            for k in range(s + 1, e):
                v = cols[j, perm[k]]
                lo = min(lo, v)
                hi = max(hi, v)
            if hi - lo > best_spread:
                best_dim, best_spread = j, hi - lo
        m = (s + e) // 2
        _select(cols, best_dim, perm, s, e, m)
        node_i[me, 2] = best_dim
        node_f[me] = cols[best_dim, perm[m]]
        # the right run is linked when popped; the left one is popped first (preorder)
        stack[top, 0], stack[top, 1], stack[top, 2] = m, e, me
        stack[top + 1, 0], stack[top + 1, 1], stack[top + 1, 2] = s, m, -1
        top += 2
    for k in range(n):
        i = perm[k]
        for j in range(dim):
            pts[k, j] = cols[j, i]
    return count


@njit("int64(float64[:, ::1], int64[::1], int64[:, ::1], float64[::1], float64[:], float64[::1])",
      cache=True, nogil=True)
def kd_nearest(pts: NDArray[np.float64], perm: NDArray[np.int64], node_i: NDArray[np.int64],
               node_f: NDArray[np.float64], q: NDArray[np.float64],
               best_out: NDArray[np.float64]) -> int:
    """Index of the tree's node nearest to ``q`` (first on ties); its squared distance goes
    to ``best_out[0]``.  -2 when ``q`` holds a NaN (the caller scans instead: the scan's
    answer then is its first node)."""
    dim = pts.shape[1]
    for j in range(dim):
        if math.isnan(q[j]):
            return -2
    stack_node = np.empty(_STACK, dtype=np.int64)
    stack_lb = np.empty(_STACK)
    stack_node[0] = 0
    stack_lb[0] = 0.0
    top = 1
    best_i = -1
    best_d = np.inf
    while top > 0:
        top -= 1
        lb = stack_lb[top]
        if lb > best_d:
            continue
        nd = stack_node[top]
        split = node_i[nd, 2]
        if split < 0:
            for k in range(node_i[nd, 0], node_i[nd, 1]):
                t = pts[k, 0] - q[0]
                d = t * t
                for j in range(1, dim):
                    t = pts[k, j] - q[j]
                    d += t * t
                # the first point is taken whatever its distance (all may overflow to inf)
                if best_i < 0 or d < best_d or (d == best_d and perm[k] < best_i):
                    best_d = d
                    best_i = perm[k]
            continue
        diff = q[split] - node_f[nd]
        near, far = (nd + 1, node_i[nd, 3]) if diff < 0.0 else (node_i[nd, 3], nd + 1)
        # each bound holds for every point below: the ancestors' for both, the split's for far
        stack_node[top] = far
        stack_lb[top] = max(lb, diff * diff)
        stack_node[top + 1] = near
        stack_lb[top + 1] = lb
        top += 2
    best_out[0] = best_d
    return best_i
