"""The kernels' inputs packed into one array (:func:`pack`, :func:`_unpack`) and the work
array's shape and views."""

from __future__ import annotations

import numpy as np
from numba import njit

from ertchd.world._fast._geometry import CompiledGeometry
from ertchd.world._fast._layout import (
    _BLO,
    _NSCRATCH,
    _SR,
    _W_POSE,
    _W_TMP,
    NCF,
    NF,
    NI,
)


def pack(geom: CompiledGeometry, limits: np.ndarray, params: np.ndarray) -> np.ndarray:
    """All kernel inputs as one float64 2-D array K of width NF: a header row (K[0, 0]: the
    first row of the int block), the float rows, then the int rows as int64 bits (the
    kernels view them as int64), so an entry point takes one array for the geometry.

    ``params``: the parameter row's values in order (margin, TOL, EPS_INVALID, spare cap,
    static clearance, and for motion checks resolution, reach, sweep radii (6)); missing
    trailing values are 0.
    """
    n_elem, nb, npairs = len(geom.elem_f), len(geom.chain_f), len(geom.pairs)
    ng = len(geom.group_i)
    tables = [t for t in geom.pair_tables if t is not None] if geom.pair_tables else []
    flat = np.concatenate(tables) if tables else np.zeros(0)
    tab_rows = -(-len(flat) // NF)
    n_scene = n_elem - geom.n_robot
    box_rows = 6 * -(-n_scene // NF)
    rows = n_elem + nb + ng + nb + npairs + 2 + box_rows + tab_rows
    G = np.zeros((rows, NF))
    G[:n_elem] = geom.elem_f
    o = n_elem
    G[o:o + nb, :NCF] = geom.chain_f
    o += nb
    G[o:o + ng, :4] = geom.group_f
    o += ng
    G[o:o + nb, :6] = geom.body_w
    o += nb
    G[o:o + npairs, :6] = geom.pair_w
    sr = geom.elem_f[:, _SR]
    G[o:o + npairs, 6] = sr[geom.pairs[:, 0]] + sr[geom.pairs[:, 1]] if npairs else 0.0
    o += npairs
    params = np.asarray(params, dtype=np.float64)
    G[o, :len(params)] = params
    G[o + 1, :12] = np.asarray(limits, dtype=np.float64).reshape(-1)  # lo0, hi0, lo1, ...
    o += 2
    scene = geom.elem_f[geom.n_robot:]
    for s in range(n_scene):  # the scene's boxes, column by column in chunks of NF
        for c in range(6):
            G[o + 6 * (s // NF) + c, s % NF] = scene[s, _BLO + c]
    o += box_rows
    G[o:].reshape(-1)[:len(flat)] = flat
    GI = np.zeros((1 + n_elem + nb + npairs + ng, NI), dtype=np.int64)
    GI[0] = (n_elem, geom.n_robot, nb, npairs, ng)
    GI[1:1 + n_elem] = geom.elem_i
    GI[1 + n_elem:1 + n_elem + nb, :4] = geom.chain_i
    GI[1 + n_elem + nb + npairs:, :3] = geom.group_i
    pr = GI[1 + n_elem + nb:1 + n_elem + nb + npairs]
    pr[:, :2] = geom.pairs
    pr[:, 2] = -1
    offset = 0
    for p, table in enumerate(geom.pair_tables or [None] * npairs):
        if table is not None:  # joint, offset into the table rows, number of intervals
            pr[p, 2:5] = (geom.pair_joint[p], offset, len(table) - 2)
            offset += len(table)
    ints = np.zeros((len(GI), NF), dtype=np.int64)
    ints[:, :NI] = GI
    head = np.zeros((1, NF))
    head[0, 0] = 1 + len(G)
    return np.ascontiguousarray(np.vstack([head, G, ints.view(np.float64)]))


@njit(cache=True)
def _unpack(K):
    g0 = int(K[0, 0])
    G = K[1:g0]
    GI = K[g0:].view(np.int64)
    n_elem = GI[0, 0]
    n_robot = GI[0, 1]
    nb = GI[0, 2]
    npairs = GI[0, 3]
    ng = GI[0, 4]
    elem_i = GI[1:1 + n_elem]
    chain_i = GI[1 + n_elem:1 + n_elem + nb]
    pairs = GI[1 + n_elem + nb:1 + n_elem + nb + npairs]
    group_i = GI[1 + n_elem + nb + npairs:1 + n_elem + nb + npairs + ng]
    elem_f = G[0:n_elem]
    o = n_elem
    chain_f = G[o:o + nb]
    o += nb
    group_f = G[o:o + ng]
    o += ng
    body_w = G[o:o + nb]
    o += nb
    pair_w = G[o:o + npairs]
    o += npairs
    box_rows = 6 * ((n_elem - n_robot + NF - 1) // NF)
    return (elem_f, elem_i, n_robot, chain_f, chain_i, pairs, G[o], G[o + 1], body_w, pair_w,
            G[o + 2 + box_rows:], G[o + 2:o + 2 + box_rows], group_f, group_i)


def work_shape(geom: CompiledGeometry) -> tuple[int, int]:
    """Shape of the work array of :func:`classify_one` / :func:`check_motion_fast` (one per
    World, zero-initialised: its counter row holds the World's counts)."""
    nb, nr, npairs = len(geom.chain_f), geom.n_robot, len(geom.pairs)
    return _W_POSE + nb + nr + 4, _work_width(nb, npairs, len(geom.elem_f) - nr, nr)


@njit(cache=True)
def _work_width(nb, npairs, nscene, n_robot):
    return max(NF, _NSCRATCH, npairs, nb, nscene, n_robot, 16)


@njit(cache=True)
def _work_views(W, nb, n_robot):
    o = _W_POSE
    return W[_W_TMP], W[o:o + nb], W[o + nb:o + nb + n_robot], W[o + nb + n_robot:o + nb + n_robot + 4]
