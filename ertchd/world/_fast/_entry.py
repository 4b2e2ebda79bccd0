"""Entry points: batches and single states, motions on a grid, chains of motions, and the
process's warm-up."""

from __future__ import annotations

import math
import time

import numpy as np
from numba import njit

from ertchd.robot import JOINT_LIMITS, urdf_text
from ertchd.world._fast._classify import _classify
from ertchd.world._fast._geometry import _pair_lo_along_joint, compile_geometry
from ertchd.world._fast._layout import (
    _C_EVAL,
    _C_N,
    _C_NUND,
    _C_OUT,
    _GJK,
    _P_CAP,
    _P_RADII,
    _P_REACH,
    _P_RES,
    _W_CAND,
    _W_COUNT,
    _W_MB,
    _W_MP,
    _W_POSE,
    _W_ZB,
    _W_ZP,
    BADSHAPE,
    COVERED,
    EPS_INVALID,
    FALLBACK,
    FAST,
    GRID_FULL,
    INVALID,
    MOTION_REACH,
    MOTIONS,
    NONFINITE,
    PENDING,
    STATES,
    TOL,
    UNDECIDED,
    VALID,
)
from ertchd.world._fast._pack import _unpack, _work_views, _work_width, pack, work_shape
from ertchd.world._spec import SceneSpec, Shape

_T_IMPORT = time.perf_counter()


@njit(cache=True)
def _limit_status(q, limits):
    """INVALID / NONFINITE for the first joint outside its limits (-1: inside), in the
    World's joint-by-joint order; ``limits``: (lo0, hi0, lo1, hi1, ...)."""
    for i in range(6):
        x = q[i]
        if not limits[2 * i] <= x <= limits[2 * i + 1]:
            if math.isnan(x) or math.isinf(x):
                return NONFINITE
            return INVALID
    return -1


@njit(cache=True)
def _rates(body_w, pair_w, abs_dq, body_rate, pair_rate):
    """body_rate = body_w @ |Δq|, pair_rate = pair_w @ |Δq|; returns the largest rate."""
    top = 0.0
    for b in range(body_w.shape[0]):
        acc = 0.0
        for k in range(6):
            acc += body_w[b, k] * abs_dq[k]
        body_rate[b] = acc
        top = max(top, acc)
    for p in range(pair_w.shape[0]):
        acc = 0.0
        for k in range(6):
            acc += pair_w[p, k] * abs_dq[k]
        pair_rate[p] = acc
        top = max(top, acc)
    return top


@njit(cache=True)
def classify_batch(qs, K, abs_dq):
    """Classify configurations qs (n, 6): returns (n, 2) rows (status, spare τ).

    Status: VALID, INVALID, UNDECIDED, or NONFINITE (limits first, joint by joint).  The
    rates of a motion with joint step ``abs_dq`` (6,) are ``body_w @ abs_dq`` and
    ``pair_w @ abs_dq`` (zeros: τ is just the cap).
    """
    (elem_f, elem_i, n_robot, chain_f, chain_i, pairs, params, limits, body_w, pair_w, tabs,
     boxes, group_f, group_i) = _unpack(K)
    n = qs.shape[0]
    nb = chain_f.shape[0]
    W = np.zeros((_W_POSE + nb + n_robot + 4,
                  _work_width(nb, pairs.shape[0], elem_f.shape[0] - n_robot, n_robot)))
    tmp, pose, wf, wc = _work_views(W, nb, n_robot)
    _rates(body_w, pair_w, abs_dq, W[_W_MB], W[_W_MP])
    out = np.empty((n, 2))
    for k in range(n):
        bad = _limit_status(qs[k], limits)
        if bad >= 0:
            out[k, 0] = bad
            out[k, 1] = 0.0
            continue
        _classify(qs[k], elem_f, elem_i, n_robot, chain_f, chain_i, pairs, params, W[_W_MB],
                  W[_W_MP], pose, wf, wc, tmp, out[k], tabs, boxes, W[_W_CAND], group_f,
                  group_i, pair_w)
    return out


@njit("int64(float64[::1], float64[:, ::1], float64[:, ::1])", cache=True)
def classify_one(q, K, W):
    """Status of one configuration q (6,), as :func:`classify_batch`, or BADSHAPE; counted in
    ``W``'s counter row (states, covered, and fast or fallback), allocating nothing.

    ``W``: the World's work array (:func:`work_shape`).  The signature is fixed: any other
    argument type raises TypeError, which the World answers by converting the input.
    """
    if q.shape[0] != 6:
        return BADSHAPE
    (elem_f, elem_i, n_robot, chain_f, chain_i, pairs, params, limits, body_w, pair_w, tabs,
     boxes, group_f, group_i) = _unpack(K)
    c = W[_W_COUNT]
    c[STATES] += 1.0
    c[COVERED] += 1.0
    bad = _limit_status(q, limits)
    if bad >= 0:
        if bad == INVALID:
            c[FAST] += 1.0
        return bad
    tmp, pose, wf, wc = _work_views(W, chain_f.shape[0], n_robot)
    out = c[_C_OUT:_C_OUT + 2]
    _classify(q, elem_f, elem_i, n_robot, chain_f, chain_i, pairs, params, W[_W_ZB], W[_W_ZP],
              pose, wf, wc, tmp, out, tabs, boxes, W[_W_CAND], group_f,
              group_i, pair_w)
    st = int(out[0])
    if st == UNDECIDED:
        c[FALLBACK] += 1.0
    else:
        c[FAST] += 1.0
    return st


@njit(cache=True)
def check_motion_grid(q0, q1, n, K, W, grid):
    """Clearance-adaptive check of the grid ``q0 + (k / n)(q1 − q0)``, k = 1..n (see
    :meth:`ertchd.world.World.check_motion`).

    Returns ``(code, evaluated, n_undecided)``: code 0 = accepted, 1 = an evaluated state is
    invalid; with ``n_undecided`` > 0 the answer holds provided the grid states listed in
    ``grid[:n_undecided]`` (in evaluation order) are valid, which the caller asks PyBullet.
    Undecided states count as valid without spare, so the gaps next to them are refined to
    the grid.  Spares are sought up to a sweep of the parameter row's reach (m) only: larger
    clearances would cost exact bounds on many more pairs and save few states.  ``grid``:
    int64 scratch of at least 7 (n + 1); ``W``: work array (:func:`work_shape`).
    """
    (elem_f, elem_i, n_robot, chain_f, chain_i, pairs, params, limits, body_w, pair_w, tabs,
     boxes, group_f, group_i) = _unpack(K)
    nb = chain_f.shape[0]
    tmp, pose, wf, wc = _work_views(W, nb, n_robot)
    body_rate = W[_W_MB]
    pair_rate = W[_W_MP]
    dq = W[_W_COUNT, 10:16]
    for i in range(6):
        dq[i] = q1[i] - q0[i]
        tmp[_GJK + i] = abs(dq[i])  # |Δq| (the GJK slots are free between states)
    top = _rates(body_w, pair_w, tmp[_GJK:_GJK + 6], body_rate, pair_rate)
    # the row's parameters with the spare cap lowered to the reach
    prm = W[_W_COUNT, 16:21]
    for i in range(5):
        prm[i] = params[i]
    if top > 0.0:
        prm[_P_CAP] = min(prm[_P_CAP], params[_P_REACH] / top)
    m = n + 1
    undecided = grid[0:m]
    ga = grid[m:2 * m]
    gb = grid[2 * m:3 * m]
    na = grid[3 * m:4 * m]
    nbb = grid[4 * m:5 * m]
    todo = grid[5 * m:6 * m]
    spare = grid[6 * m:7 * m].view(np.float64)  # the spares, stored in the int scratch
    q = W[_W_COUNT, 22:28]
    out = W[_W_COUNT, _C_OUT:_C_OUT + 2]
    evaluated = 0
    n_und = 0
    # level 0: the end state, then q0 (for its spare only)
    todo[0] = n
    todo[1] = 0
    n_todo = 2
    ga[0] = 0
    gb[0] = n
    n_gaps = 1
    while True:
        for t in range(n_todo):
            k = todo[t]
            u = k / n
            for i in range(6):
                q[i] = q0[i] + u * dq[i]
            _classify(q, elem_f, elem_i, n_robot, chain_f, chain_i, pairs, prm, body_rate,
                      pair_rate, pose, wf, wc, tmp, out, tabs, boxes, W[_W_CAND], group_f,
                      group_i, pair_w)
            evaluated += 1
            st = int(out[0])
            if st == VALID:
                spare[k] = out[1]
            else:
                spare[k] = -1e300
                if k != 0:  # q0 is the caller's (assumed valid, not checked, as before)
                    if st == INVALID:
                        return 1, evaluated, n_und
                    undecided[n_und] = k
                    n_und += 1
        n_todo, n_gaps = _refine_gaps(spare, n, ga, gb, n_gaps, na, nbb, todo)
        if n_todo == 0:
            return 0, evaluated, n_und



@njit(cache=True)
def _refine_gaps(spare, n, ga, gb, n_gaps, na, nbb, todo):
    """One level of :func:`check_motion_grid`'s refinement: each gap (ga[g], gb[g]) between
    evaluated grid states is accepted when it is one grid step or its ends' spares cover it
    (width ≤ (spare_a + spare_b) n), else split at points spaced by the expected spare (every
    grid state when the ends have none).  The cuts to evaluate go to ``todo``, the new gaps to
    ``ga`` / ``gb`` (``na`` / ``nbb``: scratch); returns (number of cuts, number of gaps)."""
    n_todo = 0
    n_new = 0
    for g in range(n_gaps):
        a = ga[g]
        b = gb[g]
        width = b - a
        if width <= 1:
            continue
        room = spare[a] + spare[b]
        if width <= room * n:
            continue
        pieces = max(2, int(math.ceil(width / max(room * n, 1.0))))
        if pieces > width:
            pieces = width
        prev = a
        for i in range(1, pieces + 1):
            cut = b if i == pieces else a + int(round(i * width / pieces))
            if cut <= prev:
                continue
            if cut != b:
                todo[n_todo] = cut
                n_todo += 1
            na[n_new] = prev
            nbb[n_new] = cut
            n_new += 1
            prev = cut
    if n_todo == 0:
        return 0, n_new
    for g in range(n_new):
        ga[g] = na[g]
        gb[g] = nbb[g]
    return n_todo, n_new


def grid_size(geom_limits: np.ndarray, radii: np.ndarray, resolution: float) -> int:
    """Length of the int64 grid scratch :func:`check_motion_fast` needs for the longest motion
    inside the joint limits (7 arrays of n + 1)."""
    span = float(np.abs(geom_limits[:, 1] - geom_limits[:, 0]) @ radii)
    return 7 * (math.ceil(span / resolution) + 2)


@njit(cache=True)
def _motion_checked(q0, q1, K, W, grid):
    """One motion of finite 6-vectors, counted: the codes of :func:`check_motion_fast` from 0
    (accepted) to 6 (GRID_FULL), without the input checks."""
    (elem_f, elem_i, n_robot, chain_f, chain_i, pairs, params, limits, body_w, pair_w, tabs,
     boxes, group_f, group_i) = _unpack(K)
    c = W[_W_COUNT]
    bound = 0.0
    for i in range(6):
        bound += abs(q1[i] - q0[i]) * params[_P_RADII + i]
    n = max(1, int(math.ceil(bound / params[_P_RES])))
    if 7 * (n + 1) > grid.shape[0]:
        return GRID_FULL
    c[MOTIONS] += 1.0
    for i in range(6):
        lo = limits[2 * i]
        hi = limits[2 * i + 1]
        if not (lo <= q0[i] <= hi and lo <= q1[i] <= hi):
            return 2
    code, evaluated, n_und = check_motion_grid(q0, q1, n, K, W, grid)
    c[STATES] += evaluated
    c[FAST] += evaluated - n_und
    c[FALLBACK] += n_und
    if code != 0:
        c[COVERED] += evaluated
        return 1
    if n_und == 0:
        c[COVERED] += n
        return 0
    c[_C_NUND] = n_und
    c[_C_N] = n
    c[_C_EVAL] = evaluated
    return PENDING


@njit("int64(float64[::1], float64[::1], float64[:, ::1], float64[:, ::1], int64[::1])", cache=True)
def check_motion_fast(q0, q1, K, W, grid):
    """Entry point of the World's motion check; counts into ``W``'s counter row.

    Returns 0 (accepted) or 1 (rejected) when decided; 2: q0 or q1 outside the joint limits
    (rejected, nothing checked); 3: not finite and 4 (BADSHAPE): not 6 values (nothing
    counted: the caller raises); 5 (PENDING): accepted provided the ``W[0, 5]`` grid states
    listed in ``grid`` are valid (grid size ``W[0, 6]``, evaluated states ``W[0, 7]``: the
    caller asks PyBullet and counts ``covered``); 6 (GRID_FULL): ``grid`` is too short
    (nothing counted).  The grid is that of :meth:`ertchd.world.World.motion_steps` (same
    formula: Σ|Δq_i| r_i / resolution, the radii and resolution from the parameter row), and
    :func:`check_motion_grid` checks it.  The signature is fixed: other argument types raise
    TypeError, which the World answers by converting the inputs.
    """
    if q0.shape[0] != 6 or q1.shape[0] != 6:
        return BADSHAPE
    for i in range(6):
        if not (math.isfinite(q0[i]) and math.isfinite(q1[i])):
            return NONFINITE
    return _motion_checked(q0, q1, K, W, grid)


@njit("int64(float64[:, ::1], int64, float64[:, ::1], float64[:, ::1], int64[::1])", cache=True)
def check_chain_fast(path, start, K, W, grid):
    """Entry point of the World's chain check: the motions ``path[m] → path[m + 1]`` for
    ``m = start, start + 1, …`` in turn, each exactly as :func:`check_motion_fast` checks and
    counts it, stopping at the first that is not accepted outright.

    Returns ``(m << 3) | code``: code 0 with ``m = len(path) − 1`` when every motion from
    ``start`` on is accepted; otherwise ``m`` is the motion that stopped the chain and code
    that motion's answer (1 rejected, 2 outside the joint limits, 5 PENDING, 6 GRID_FULL;
    see :func:`check_motion_fast`; the caller resolves 5 and 6 and goes on from ``m + 1``).
    3 (NONFINITE, ``m`` = 0) or 4 (BADSHAPE) when the rows from ``start`` on are not finite
    or the path is not (k, 6): nothing is counted then (a resumed call's earlier rows were
    scanned by the first).  One call replaces a Python call per motion.
    """
    if path.shape[1] != 6:
        return BADSHAPE
    for r in range(start, path.shape[0]):
        for i in range(6):
            if not math.isfinite(path[r, i]):
                return NONFINITE
    last = path.shape[0] - 1
    for m in range(start, last):
        code = _motion_checked(path[m], path[m + 1], K, W, grid)
        if code != 0:
            return (m << 3) | code
    return last << 3


_COMPILE_SECONDS: float | None = None


def warm_up() -> float:
    """Compile (or load from numba's cache) the kernels once per process; returns the seconds
    it took the first time, the signature-typed entry points compiled at import included
    (0 afterwards)."""
    global _COMPILE_SECONDS
    if _COMPILE_SECONDS is not None:
        return 0.0
    t0 = time.perf_counter()
    scene = SceneSpec("warm-up", "none", (Shape("b", "box", (0.1, 0.1, 0.1), (1.0, 0.0, 0.0)),
                                          Shape("c", "cylinder", (0.1, 0.1, 0.0), (0.0, 1.0, 0.0))))
    geom = compile_geometry(urdf_text(), scene, set())
    radii = np.ones(6)
    K = pack(geom, JOINT_LIMITS, np.array([0.0025, TOL, EPS_INVALID, 1.0, 1.0, 0.005,
                                               MOTION_REACH, *radii]))
    classify_batch(np.zeros((1, 6)), K, np.ones(6))
    _pair_lo_along_joint(np.zeros(2), 0, 0, 1, geom.elem_f, geom.elem_i, geom.chain_f,
                         geom.chain_i)
    W = np.zeros(work_shape(geom))
    classify_one(np.zeros(6), K, W)
    check_motion_fast(np.zeros(6), np.full(6, 0.01), K, W,
                      np.zeros(grid_size(JOINT_LIMITS, radii, 0.005), dtype=np.int64))
    _COMPILE_SECONDS = time.perf_counter() - t0 + _IMPORT_COMPILE_SECONDS
    return _COMPILE_SECONDS


def compile_seconds() -> float | None:
    """Seconds the first :func:`warm_up` took in this process (None before it ran)."""
    return _COMPILE_SECONDS


_IMPORT_COMPILE_SECONDS = time.perf_counter() - _T_IMPORT
"""Seconds from this module's first line to here: mostly compiling (or loading) the
signature-typed entry points, which numba does when they are defined."""
