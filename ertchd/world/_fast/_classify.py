"""One configuration's decision: valid, invalid or undecided, and its spare τ."""

from __future__ import annotations

import math

from numba import njit

from ertchd.world._fast._distance import _pair_hi, _pair_lo, _point_dist
from ertchd.world._fast._kinematics import _body_poses, _xform, _xform_point
from ertchd.world._fast._layout import (
    _BHI,
    _BLO,
    _BODY,
    _EXACT,
    _KIND,
    _RND,
    _SC,
    _SR,
    _STATIC,
    _T_HI,
    _T_TAU,
    _T_UND,
    CURVED_SLACK,
    CYL,
    INVALID,
    NF,
    PRECISE,
    UNDECIDED,
    VALID,
)


@njit(cache=True)
def _pair_step(fa, ka, fb, kb, exact, lb, thr, ok, floor, inv_exact, inv_cover, rate, tmp):
    """Steps 3–5 of the module docstring for one pair (robot–scene or self), after the culls.

    ``lb``: a cheap lower bound already known; ``thr``: the distance below which the pair
    matters (it could lower the spare τ or make the state undecided); ``ok``: the pair's
    "valid" threshold (scene: margin + TOL, self: TOL), ``floor`` = ok − TOL (bounds are
    refined at least up to it), ``inv_exact`` / ``inv_cover``: below these the exact upper
    bound (``exact``: both elements are PyBullet's shapes) resp. the inner capsules' upper
    bound prove a contact PyBullet reports.  Updates the running decision in
    ``tmp[_T_UND]`` / ``tmp[_T_TAU]``; returns True when the pair proves the state invalid.
    """
    if ka == CYL or kb == CYL:  # PyBullet's distance to a cylinder may be CURVED_SLACK high
        inv_exact -= CURVED_SLACK
    low = inv_exact if exact else -1e300
    lo = max(_pair_lo(fa, ka, fb, kb, tmp, max(min(thr, ok + PRECISE), floor), low), lb)
    if exact and tmp[_T_HI] < inv_exact:
        return True
    if lo < ok:  # the inner capsules' distance is ≥ the distance ≥ lo: no proof above it
        hi = min(_pair_hi(fa, ka, fb, kb, tmp), _pair_hi(fb, kb, fa, ka, tmp))
        if hi < inv_cover:
            return True
    if lo < thr:
        if lo < ok:
            tmp[_T_UND] = 1.0
        else:
            tmp[_T_TAU] = (lo - ok) / rate
    return False


@njit(cache=True)
def _classify(q, elem_f, elem_i, n_robot, chain_f, chain_i, pairs, params, body_rate, pair_rate,
              pose, wf, wc, tmp, out, tabs, boxes, cand, group_f, group_i, pair_w):
    """Classify one configuration; writes (status, spare τ) to ``out``.

    params: margin, tol, eps_invalid, τ cap, static clearance.  ``body_rate[b]`` bounds how
    fast (m per unit of the motion parameter) points of body b move in the world,
    ``pair_rate[p]`` how fast the two elements of self pair p move relative to each other
    (zeros for a single state).  τ = min over pairs of (lo − threshold) / rate, capped: the
    motion parameter range around q over which no pair can fall below its threshold.
    Once undecided, a pair matters only if it can prove a collision (``thr`` = its exact
    invalid threshold, the larger of the two).  ``wc[:, e]``: element e's sphere centre
    (rows 0–2, by column so the loops read few cache lines) and whether ``wf[e]`` holds it
    in the world for this state (row 3).
    ``tabs``: the self pairs' one-joint tables (row blocks of width NF, see :func:`pack`);
    ``boxes``: the scene elements' axis-aligned boxes by column; ``cand``: scratch for a
    group's candidate scene elements; ``group_f`` / ``group_i``: the broadphase groups.

    Notes
    -----
    One function of ~120 lines on purpose: this is the per-state hot path.  Split into its
    three loops (sphere centres, robot vs scene, self pairs; the running decision already
    lives in ``tmp[_T_UND]`` / ``tmp[_T_TAU]``) it gave the same answers but was 5–10 % slower
    per state (numba passes each of the dozen array arguments per call and does not inline
    the loops), and about 3 % slower with ``inline="always"``, within noise but not better.
    """
    margin = params[0]
    tol = params[1]
    eps_inv = params[2]
    # robot–scene and self thresholds (see _pair_step)
    s_ok, s_floor, s_exact, s_cover = margin + tol, margin, margin - tol, margin - eps_inv
    p_ok, p_floor, p_exact, p_cover = tol, 0.0, -2.0 * tol, -eps_inv
    tmp[_T_TAU] = params[3]
    tmp[_T_UND] = 1.0 if params[4] < s_ok else 0.0
    _body_poses(q, chain_f, chain_i, pose)
    for e in range(n_robot):
        wc[3, e] = 0.0
        bo = elem_i[e, _BODY]
        x = elem_f[e, _SC]
        y = elem_f[e, _SC + 1]
        z = elem_f[e, _SC + 2]
        for i in range(3):
            wc[i, e] = (pose[bo, 3 * i] * x + pose[bo, 3 * i + 1] * y + pose[bo, 3 * i + 2] * z
                        + pose[bo, 9 + i])
    ns = elem_f.shape[0]
    bc = tmp[53:56]
    # ---- robot vs scene (static elements: bounded once, params[4]), group by group
    for gi in range(group_i.shape[0]):
        b = group_i[gi, 0]
        e0 = group_i[gi, 1]
        e1 = group_i[gi, 2]
        rate = body_rate[b]
        _xform_point(pose, b, group_f[gi], 0, bc, 0)
        rb = group_f[gi, 3]
        # cheapest first: the gap between the group sphere's and each element's axis-aligned
        # boxes (≤ their distance), branch-free over the scene's boxes by column, with the
        # group's largest threshold (τ only shrinks below)
        reach = rb + (s_exact if tmp[_T_UND] != 0.0 else s_ok + tmp[_T_TAU] * rate)
        x, y, z = bc[0], bc[1], bc[2]
        n_cand = 0
        for c0 in range(0, ns - n_robot, NF):
            r = 6 * (c0 // NF)
            for jj in range(min(NF, ns - n_robot - c0)):
                hit = ((boxes[r, jj] - x < reach) & (x - boxes[r + 3, jj] < reach)
                       & (boxes[r + 1, jj] - y < reach) & (y - boxes[r + 4, jj] < reach)
                       & (boxes[r + 2, jj] - z < reach) & (z - boxes[r + 5, jj] < reach))
                cand[n_cand] = c0 + jj
                n_cand += hit
        for ci in range(n_cand):
            s = n_robot + int(cand[ci])
            # a pair matters only if its bound can lower τ (or prove a collision)
            thr = s_exact if tmp[_T_UND] != 0.0 else s_ok + tmp[_T_TAU] * rate
            fs = elem_f[s]
            ks = elem_i[s, _KIND]
            gd = _point_dist(bc[0], bc[1], bc[2], fs, ks) - rb - fs[_RND]
            if gd >= thr:
                continue
            for e in range(e0, e1):
                if elem_i[e, _STATIC] != 0:
                    continue
                thr = s_exact if tmp[_T_UND] != 0.0 else s_ok + tmp[_T_TAU] * rate
                if e1 - e0 == 1:  # the group is this element (same sphere): its bound is gd
                    lb = gd
                else:
                    reach = elem_f[e, _SR] + thr
                    if (fs[_BLO] - wc[0, e] >= reach or wc[0, e] - fs[_BHI] >= reach
                            or fs[_BLO + 1] - wc[1, e] >= reach or wc[1, e] - fs[_BHI + 1] >= reach
                            or fs[_BLO + 2] - wc[2, e] >= reach or wc[2, e] - fs[_BHI + 2] >= reach):
                        continue
                    lb = (_point_dist(wc[0, e], wc[1, e], wc[2, e], fs, ks) - elem_f[e, _SR]
                          - fs[_RND])
                if lb >= thr:
                    continue
                ke = elem_i[e, _KIND]
                if wc[3, e] == 0.0:
                    _xform(pose, b, elem_f[e], ke, wf[e])
                    wc[3, e] = 1.0
                exact = elem_i[e, _EXACT] == 1 and elem_i[s, _EXACT] == 1
                if _pair_step(wf[e], ke, fs, ks, exact, lb, thr, s_ok, s_floor, s_exact, s_cover,
                              rate, tmp):
                    out[0] = INVALID
                    out[1] = 0.0
                    return
    # ---- self-collision: first the pairs whose spheres come within their threshold (at
    # this point's τ, which only shrinks below), branch-free, then those pairs in turn
    undecided = tmp[_T_UND] != 0.0
    tau = tmp[_T_TAU]
    n_cand = 0
    for p in range(pairs.shape[0]):
        i = pairs[p, 0]
        j = pairs[p, 1]
        dx = wc[0, i] - wc[0, j]
        dy = wc[1, i] - wc[1, j]
        dz = wc[2, i] - wc[2, j]
        reach = (p_exact if undecided else p_ok + tau * pair_rate[p]) + pair_w[p, 6]
        hit = (reach > 0.0) & (dx * dx + dy * dy + dz * dz < reach * reach)
        cand[n_cand] = p
        n_cand += hit
    for ci in range(n_cand):
        p = int(cand[ci])
        rate = pair_rate[p]
        thr = p_exact if tmp[_T_UND] != 0.0 else p_ok + tmp[_T_TAU] * rate
        i = pairs[p, 0]
        j = pairs[p, 1]
        dx = wc[0, i] - wc[0, j]
        dy = wc[1, i] - wc[1, j]
        dz = wc[2, i] - wc[2, j]
        lb = math.sqrt(dx * dx + dy * dy + dz * dz) - pair_w[p, 6]
        if lb >= thr:
            continue
        k = pairs[p, 2]
        if k >= 0:  # a one-joint pair: its table's interval bound
            o = pairs[p, 3]
            m = int((q[k] - tabs[o // NF, o % NF]) * tabs[(o + 1) // NF, (o + 1) % NF])
            m = min(max(m, 0), pairs[p, 4] - 1) + o + 2
            lt = tabs[m // NF, m % NF]
            if lt >= thr:
                continue
            lb = max(lb, lt)
        ki = elem_i[i, _KIND]
        kj = elem_i[j, _KIND]
        if wc[3, i] == 0.0:
            _xform(pose, elem_i[i, _BODY], elem_f[i], ki, wf[i])
            wc[3, i] = 1.0
        if wc[3, j] == 0.0:
            _xform(pose, elem_i[j, _BODY], elem_f[j], kj, wf[j])
            wc[3, j] = 1.0
        exact = elem_i[i, _EXACT] == 1 and elem_i[j, _EXACT] == 1
        if _pair_step(wf[i], ki, wf[j], kj, exact, lb, thr, p_ok, p_floor, p_exact, p_cover,
                      rate, tmp):
            out[0] = INVALID
            out[1] = 0.0
            return
    out[0] = UNDECIDED if tmp[_T_UND] != 0.0 else VALID
    out[1] = tmp[_T_TAU]
