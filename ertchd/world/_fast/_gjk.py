"""GJK on the cores of two convex elements: the support function and the simplex reduction."""

from __future__ import annotations

import math

from numba import njit

from ertchd.world._fast._layout import (
    _A,
    _B,
    _C,
    _GJK,
    _GJK_W,
    _H,
    _RAD,
    _ROT,
    BOX,
    CYL,
)


@njit(cache=True)
def _support(f, k, dx, dy, dz, out, o):
    """Support of the core of element f (kind k) in direction d: writes the core's point
    farthest along d to ``out[o:o+3]`` and returns h(d) = max over the core of d·x, from the
    closed form (box: d·c + Σ h_i |d·e_i|; cylinder: d·c + h_z |d·z| + r |d − (d·z) z|;
    capsule core: the farther end of its segment)."""
    if k == BOX:
        px = f[_C]
        py = f[_C + 1]
        pz = f[_C + 2]
        val = dx * px + dy * py + dz * pz
        for a in range(3):
            ex = f[_ROT + a]
            ey = f[_ROT + 3 + a]
            ez = f[_ROT + 6 + a]
            h = f[_H + a]
            de = dx * ex + dy * ey + dz * ez
            if de < 0.0:
                h = -h
            val += h * de
            px += h * ex
            py += h * ey
            pz += h * ez
    elif k == CYL:
        zx = f[_ROT + 2]
        zy = f[_ROT + 5]
        zz = f[_ROT + 8]
        dzz = dx * zx + dy * zy + dz * zz
        hz = f[_H + 2] if dzz >= 0.0 else -f[_H + 2]
        rx = dx - dzz * zx
        ry = dy - dzz * zy
        rz = dz - dzz * zz
        rn = math.sqrt(rx * rx + ry * ry + rz * rz)
        px = f[_C] + hz * zx
        py = f[_C + 1] + hz * zy
        pz = f[_C + 2] + hz * zz
        val = dx * f[_C] + dy * f[_C + 1] + dz * f[_C + 2] + hz * dzz + f[_RAD] * rn
        if rn > 0.0:
            s = f[_RAD] / rn
            px += s * rx
            py += s * ry
            pz += s * rz
    else:
        ux = f[_B] - f[_A]
        uy = f[_B + 1] - f[_A + 1]
        uz = f[_B + 2] - f[_A + 2]
        e = _B if dx * ux + dy * uy + dz * uz >= 0.0 else _A
        px = f[e]
        py = f[e + 1]
        pz = f[e + 2]
        val = dx * px + dy * py + dz * pz
    out[o] = px
    out[o + 1] = py
    out[o + 2] = pz
    return val


@njit(cache=True)
def _gjk_keep(tmp, n, keep0, keep1, keep2, m, w0, w1, w2):
    """Reduce the simplex in ``tmp`` to the points keep0 < keep1 < keep2 (the first m of
    them) with barycentric weights w0, w1, w2."""
    for slot in range(m):
        src = keep0 if slot == 0 else (keep1 if slot == 1 else keep2)
        if src != slot:
            for c in range(9):
                tmp[_GJK + 9 * slot + c] = tmp[_GJK + 9 * src + c]
        tmp[_GJK_W + slot] = w0 if slot == 0 else (w1 if slot == 1 else w2)
    return m


@njit(cache=True)
def _gjk_tri(tmp, i, j, k):
    """Closest point to the origin on triangle (w_i, w_j, w_k) of the simplex (Ericson,
    Real-Time Collision Detection 5.1.5, for the point 0).  Returns (squared distance, number
    of supporting points m, their indices and weights)."""
    g = _GJK
    ax, ay, az = tmp[g + 9 * i + 6], tmp[g + 9 * i + 7], tmp[g + 9 * i + 8]
    bx, by, bz = tmp[g + 9 * j + 6], tmp[g + 9 * j + 7], tmp[g + 9 * j + 8]
    cx, cy, cz = tmp[g + 9 * k + 6], tmp[g + 9 * k + 7], tmp[g + 9 * k + 8]
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    d1 = -(abx * ax + aby * ay + abz * az)
    d2 = -(acx * ax + acy * ay + acz * az)
    if d1 <= 0.0 and d2 <= 0.0:
        return ax * ax + ay * ay + az * az, 1, i, j, k, 1.0, 0.0, 0.0
    d3 = -(abx * bx + aby * by + abz * bz)
    d4 = -(acx * bx + acy * by + acz * bz)
    if d3 >= 0.0 and d4 <= d3:
        return bx * bx + by * by + bz * bz, 1, j, i, k, 1.0, 0.0, 0.0
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        t = d1 / (d1 - d3)
        px, py, pz = ax + t * abx, ay + t * aby, az + t * abz
        return px * px + py * py + pz * pz, 2, i, j, k, 1.0 - t, t, 0.0
    d5 = -(abx * cx + aby * cy + abz * cz)
    d6 = -(acx * cx + acy * cy + acz * cz)
    if d6 >= 0.0 and d5 <= d6:
        return cx * cx + cy * cy + cz * cz, 1, k, i, j, 1.0, 0.0, 0.0
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        t = d2 / (d2 - d6)
        px, py, pz = ax + t * acx, ay + t * acy, az + t * acz
        return px * px + py * py + pz * pz, 2, i, k, j, 1.0 - t, t, 0.0
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and d4 - d3 >= 0.0 and d5 - d6 >= 0.0:
        t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        px, py, pz = bx + t * (cx - bx), by + t * (cy - by), bz + t * (cz - bz)
        return px * px + py * py + pz * pz, 2, j, k, i, 1.0 - t, t, 0.0
    denom = 1.0 / (va + vb + vc)
    v = vb * denom
    w = vc * denom
    px, py, pz = ax + abx * v + acx * w, ay + aby * v + acy * w, az + abz * v + acz * w
    return px * px + py * py + pz * pz, 3, i, j, k, 1.0 - v - w, v, w


@njit(cache=True)
def _gjk_reduce(tmp, n):
    """Closest point to the origin of the simplex's hull (n = 1..4 points w = a − b in
    ``tmp``): keeps its supporting points with their weights; returns their number, 0 when the
    origin lies inside a (non-degenerate) tetrahedron, i.e. the cores intersect."""
    g = _GJK
    if n == 1:
        tmp[_GJK_W] = 1.0
        return 1
    if n == 2:
        ax, ay, az = tmp[g + 6], tmp[g + 7], tmp[g + 8]
        ux, uy, uz = tmp[g + 15] - ax, tmp[g + 16] - ay, tmp[g + 17] - az
        uu = ux * ux + uy * uy + uz * uz
        t = -(ax * ux + ay * uy + az * uz) / uu if uu > 0.0 else 0.0
        if t <= 0.0:
            return _gjk_keep(tmp, n, 0, 1, 2, 1, 1.0, 0.0, 0.0)
        if t >= 1.0:
            return _gjk_keep(tmp, n, 1, 0, 2, 1, 1.0, 0.0, 0.0)
        return _gjk_keep(tmp, n, 0, 1, 2, 2, 1.0 - t, t, 0.0)
    if n == 3:
        _, m, i0, i1, i2, w0, w1, w2 = _gjk_tri(tmp, 0, 1, 2)
        return _gjk_keep_sorted(tmp, n, m, i0, i1, i2, w0, w1, w2)
    # tetrahedron (Ericson 5.1.6): faces with the origin outside (or a flat tetrahedron)
    best = 1e300
    bm, b0, b1, b2, bw0, bw1, bw2 = 0, 0, 0, 0, 0.0, 0.0, 0.0
    for face in range(4):
        i, j, k, o = (0, 1, 2, 3) if face == 0 else ((0, 2, 3, 1) if face == 1 else
                                                      ((0, 3, 1, 2) if face == 2 else (1, 3, 2, 0)))
        ax, ay, az = tmp[g + 9 * i + 6], tmp[g + 9 * i + 7], tmp[g + 9 * i + 8]
        abx, aby, abz = tmp[g + 9 * j + 6] - ax, tmp[g + 9 * j + 7] - ay, tmp[g + 9 * j + 8] - az
        acx, acy, acz = tmp[g + 9 * k + 6] - ax, tmp[g + 9 * k + 7] - ay, tmp[g + 9 * k + 8] - az
        nx = aby * acz - abz * acy
        ny = abz * acx - abx * acz
        nz = abx * acy - aby * acx
        sp = -(ax * nx + ay * ny + az * nz)
        odx, ody, odz = tmp[g + 9 * o + 6] - ax, tmp[g + 9 * o + 7] - ay, tmp[g + 9 * o + 8] - az
        sd = odx * nx + ody * ny + odz * nz
        scale = (math.sqrt(nx * nx + ny * ny + nz * nz)
                 * math.sqrt(odx * odx + ody * ody + odz * odz))
        if sp * sd > 0.0 and abs(sd) > 1e-9 * scale:
            continue  # origin on the inner side of this face
        d2, m, i0, i1, i2, w0, w1, w2 = _gjk_tri(tmp, i, j, k)
        if d2 < best:
            best = d2
            bm, b0, b1, b2, bw0, bw1, bw2 = m, i0, i1, i2, w0, w1, w2
    if bm == 0:
        return 0
    return _gjk_keep_sorted(tmp, n, bm, b0, b1, b2, bw0, bw1, bw2)


@njit(cache=True)
def _gjk_keep_sorted(tmp, n, m, i0, i1, i2, w0, w1, w2):
    """:func:`_gjk_keep` for the first m of (i0, i1, i2) given in any order."""
    if m == 1:
        return _gjk_keep(tmp, n, i0, 0, 0, 1, w0, 0.0, 0.0)
    if m == 2:
        if i0 > i1:
            i0, i1, w0, w1 = i1, i0, w1, w0
        return _gjk_keep(tmp, n, i0, i1, 0, 2, w0, w1, 0.0)
    if i0 > i1:
        i0, i1, w0, w1 = i1, i0, w1, w0
    if i1 > i2:
        i1, i2, w1, w2 = i2, i1, w2, w1
    if i0 > i1:
        i0, i1, w0, w1 = i1, i0, w1, w0
    return _gjk_keep(tmp, n, i0, i1, i2, 3, w0, w1, w2)


@njit(cache=True)
def _gjk(f1, k1, f2, k2, tmp, enough, low):
    """Bounds (lo, hi) on the distance of the cores of elements f1 and f2 (GJK, Gilbert,
    Johnson & Keerthi 1988, on the Minkowski difference D = core1 − core2).

    Step by step: start from v = c1 − c2; each iteration takes the support point
    w = s1(−v) − s2(v) of D, whose value gives the lower bound −(h1(−v) + h2(v)) / |v| (the
    two cores' gap along v: a separating-axis bound, valid for any v); w joins the simplex,
    whose closest point to the origin becomes the next v.  ``hi`` is |a − b| for the simplex's
    witness points a = Σ λ_i a_i ∈ core1, b = Σ λ_i b_i ∈ core2 (convex combinations of
    support points), so ``lo ≤ distance ≤ hi`` whatever the iteration count; hi = 0 when the
    origin lies inside a tetrahedron of support points (the cores intersect).  Stops when
    ``lo ≥ enough`` or ``hi < low`` (the caller decides either way), when hi − lo < 0.1 µm,
    when w adds nothing, or after 48 iterations.  The bounds come from the support function's
    closed form, never from the simplex geometry, so rounding in the latter only costs speed.
    """
    g = _GJK
    vx = f1[_C] - f2[_C]
    vy = f1[_C + 1] - f2[_C + 1]
    vz = f1[_C + 2] - f2[_C + 2]
    if vx * vx + vy * vy + vz * vz < 1e-24:
        vx, vy, vz = 1.0, 0.0, 0.0
    lo = -1e300
    hi = 1e300
    n = 0
    for _ in range(48):
        base = g + 9 * n
        h1 = _support(f1, k1, -vx, -vy, -vz, tmp, base)
        h2 = _support(f2, k2, vx, vy, vz, tmp, base + 3)
        vn = math.sqrt(vx * vx + vy * vy + vz * vz)
        bound = -(h1 + h2) / vn
        if bound > lo:
            lo = bound
        if lo >= enough or hi < low or hi - lo < 1e-7:
            break
        wx = tmp[base] - tmp[base + 3]
        wy = tmp[base + 1] - tmp[base + 4]
        wz = tmp[base + 2] - tmp[base + 5]
        new = True
        for i in range(n):
            ex = tmp[g + 9 * i + 6] - wx
            ey = tmp[g + 9 * i + 7] - wy
            ez = tmp[g + 9 * i + 8] - wz
            if ex * ex + ey * ey + ez * ez < 1e-24:
                new = False
        if not new:
            break
        tmp[base + 6] = wx
        tmp[base + 7] = wy
        tmp[base + 8] = wz
        n = _gjk_reduce(tmp, n + 1)
        if n == 0:
            hi = 0.0
            break
        ax = ay = az = bx = by = bz = 0.0
        for i in range(n):
            lam = tmp[_GJK_W + i]
            ax += lam * tmp[g + 9 * i]
            ay += lam * tmp[g + 9 * i + 1]
            az += lam * tmp[g + 9 * i + 2]
            bx += lam * tmp[g + 9 * i + 3]
            by += lam * tmp[g + 9 * i + 4]
            bz += lam * tmp[g + 9 * i + 5]
        vx = ax - bx
        vy = ay - by
        vz = az - bz
        d = math.sqrt(vx * vx + vy * vy + vz * vz)
        if d < hi:
            hi = d
        if d < 1e-12:
            break  # touching to rounding: lo ≤ 0 already holds for the bound
    return max(lo, 0.0), hi
