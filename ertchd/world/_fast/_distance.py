"""Primitive distance kernels: segment–segment, segment–box, separating axes, point distance,
segment–cylinder, and the pair bounds built on them (:func:`_pair_lo`, :func:`_core_lo`,
:func:`_pair_hi`)."""

from __future__ import annotations

import math

from numba import njit

from ertchd.world._fast._gjk import _gjk
from ertchd.world._fast._layout import (
    _A,
    _B,
    _C,
    _H,
    _IA,
    _IB,
    _IRAD,
    _RAD,
    _RND,
    _ROT,
    _T_HI,
    BOX,
    CAP,
    CYL,
)


@njit(cache=True)
def _dot3(a, ia, b, ib):
    return a[ia] * b[ib] + a[ia + 1] * b[ib + 1] + a[ia + 2] * b[ib + 2]


@njit(cache=True)
def _seg_seg(p1x, p1y, p1z, q1x, q1y, q1z, p2x, p2y, p2z, q2x, q2y, q2z):
    """Distance between segments p1–q1 and p2–q2 (Ericson, Real-Time Collision Detection 5.1.9)."""
    d1x, d1y, d1z = q1x - p1x, q1y - p1y, q1z - p1z
    d2x, d2y, d2z = q2x - p2x, q2y - p2y, q2z - p2z
    rx, ry, rz = p1x - p2x, p1y - p2y, p1z - p2z
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    eps = 1e-18
    if a <= eps and e <= eps:
        s = 0.0
        t = 0.0
    elif a <= eps:
        s = 0.0
        t = min(max(f / e, 0.0), 1.0)
    else:
        c = d1x * rx + d1y * ry + d1z * rz
        if e <= eps:
            t = 0.0
            s = min(max(-c / a, 0.0), 1.0)
        else:
            b = d1x * d2x + d1y * d2y + d1z * d2z
            denom = a * e - b * b
            if denom > 1e-14 * a * e:
                s = min(max((b * f - c * e) / denom, 0.0), 1.0)
            else:
                s = 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t = 1.0
                s = min(max((b - c) / a, 0.0), 1.0)
    dx = rx + d1x * s - d2x * t
    dy = ry + d1y * s - d2y * t
    dz = rz + d1z * s - d2z * t
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True)
def _seg_box_s(ea, ia, ib, bf, ic, irot, ih, tmp):
    """Exact distance from segment ``ea[ia:ia+3]–ea[ib:ib+3]`` to the box (centre ``bf[ic:]``,
    rotation ``bf[irot:]``, half extents ``bf[ih:]``); ``tmp``: scratch (its first 17 slots).

    In the box frame the squared distance f(t) = Σ_i max(0, |p_i + t u_i| − h_i)² is convex
    and piecewise quadratic with breakpoints where p_i + t u_i = ±h_i; on every piece the
    minimum of its quadratic is found in closed form and f is evaluated there directly.
    """
    p = tmp[0:3]
    u = tmp[3:6]
    h = tmp[6:9]
    ts = tmp[9:17]
    dax = ea[ia] - bf[ic]
    day = ea[ia + 1] - bf[ic + 1]
    daz = ea[ia + 2] - bf[ic + 2]
    dbx = ea[ib] - bf[ic]
    dby = ea[ib + 1] - bf[ic + 1]
    dbz = ea[ib + 2] - bf[ic + 2]
    for k in range(3):
        # column k of the rotation = box axis k
        cx, cy, cz = bf[irot + k], bf[irot + 3 + k], bf[irot + 6 + k]
        pa = dax * cx + day * cy + daz * cz
        pb = dbx * cx + dby * cy + dbz * cz
        p[k] = pa
        u[k] = pb - pa
        h[k] = bf[ih + k]
    n = 0
    ts[n] = 0.0
    n += 1
    ts[n] = 1.0
    n += 1
    for k in range(3):
        if u[k] != 0.0:
            for sgn in (-1.0, 1.0):
                t = (sgn * h[k] - p[k]) / u[k]
                if 0.0 < t < 1.0:
                    ts[n] = t
                    n += 1
    # insertion sort
    for i in range(1, n):
        v = ts[i]
        j = i - 1
        while j >= 0 and ts[j] > v:
            ts[j + 1] = ts[j]
            j -= 1
        ts[j + 1] = v
    best = 1e300
    for i in range(n - 1):
        t0 = ts[i]
        t1 = ts[i + 1]
        tm = 0.5 * (t0 + t1)
        qa = 0.0
        qb = 0.0
        for k in range(3):
            x = p[k] + tm * u[k]
            if x > h[k]:
                d0 = p[k] - h[k]
            elif x < -h[k]:
                d0 = p[k] + h[k]
            else:
                continue
            qa += u[k] * u[k]
            qb += 2.0 * d0 * u[k]
        if qa > 0.0:
            ts_ = min(max(-qb / (2.0 * qa), t0), t1)
        else:
            ts_ = t0
        val = 0.0
        for k in range(3):
            x = abs(p[k] + ts_ * u[k]) - h[k]
            if x > 0.0:
                val += x * x
        if val < best:
            best = val
        if best == 0.0:
            break
    return math.sqrt(best)


@njit(cache=True)
def _sat_gap(f1, f2, tmp):
    """Largest separating-axis gap of the boxes in rows f1, f2 (≤ their distance)."""
    return _sat_gap_r(f1, _ROT, f2, _ROT, tmp)


@njit(cache=True)
def _sat_gap_r(f1, r1, f2, r2, tmp):
    """Separating-axis gap of the boxes (centre, rotation at column offset r1/r2, half): the
    largest, over the 15 axes (3 + 3 face normals, 9 edge cross products), of the centres'
    distance along the axis minus both boxes' half widths along it (≤ their distance)."""
    tx = f2[_C] - f1[_C]
    ty = f2[_C + 1] - f1[_C + 1]
    tz = f2[_C + 2] - f1[_C + 2]
    best = -1e300
    # axis k of a box: column k of its rotation, (f[r + k], f[r + 3 + k], f[r + 6 + k])
    for idx in range(15):
        if idx < 6:
            f = f1 if idx < 3 else f2
            r = r1 if idx < 3 else r2
            k = idx % 3
            lx, ly, lz = f[r + k], f[r + 3 + k], f[r + 6 + k]
        else:
            i = (idx - 6) // 3
            j = (idx - 6) % 3
            ax, ay, az = f1[r1 + i], f1[r1 + 3 + i], f1[r1 + 6 + i]
            bx, by, bz = f2[r2 + j], f2[r2 + 3 + j], f2[r2 + 6 + j]
            lx = ay * bz - az * by
            ly = az * bx - ax * bz
            lz = ax * by - ay * bx
            nrm = math.sqrt(lx * lx + ly * ly + lz * lz)
            if nrm < 1e-6:
                continue  # parallel edges: the face axes cover this direction
            lx /= nrm
            ly /= nrm
            lz /= nrm
        ra = 0.0
        rb = 0.0
        for k in range(3):
            ra += f1[_H + k] * abs(f1[r1 + k] * lx + f1[r1 + 3 + k] * ly + f1[r1 + 6 + k] * lz)
            rb += f2[_H + k] * abs(f2[r2 + k] * lx + f2[r2 + 3 + k] * ly + f2[r2 + 6 + k] * lz)
        gap = abs(tx * lx + ty * ly + tz * lz) - ra - rb
        if gap > best:
            best = gap
    return best


@njit(cache=True)
def _point_dist(px, py, pz, f, kind):
    """Distance of a point to the element in row f (exact for BOX, CYL, CAP)."""
    dx = px - f[_C]
    dy = py - f[_C + 1]
    dz = pz - f[_C + 2]
    if kind == CAP:
        return _seg_seg(px, py, pz, px, py, pz, f[_A], f[_A + 1], f[_A + 2],
                        f[_B], f[_B + 1], f[_B + 2]) - f[_RAD]
    lx = dx * f[_ROT] + dy * f[_ROT + 3] + dz * f[_ROT + 6]
    ly = dx * f[_ROT + 1] + dy * f[_ROT + 4] + dz * f[_ROT + 7]
    lz = dx * f[_ROT + 2] + dy * f[_ROT + 5] + dz * f[_ROT + 8]
    if kind == BOX:
        ex = max(abs(lx) - f[_H], 0.0)
        ey = max(abs(ly) - f[_H + 1], 0.0)
        ez = max(abs(lz) - f[_H + 2], 0.0)
        return math.sqrt(ex * ex + ey * ey + ez * ez)
    er = max(math.sqrt(lx * lx + ly * ly) - f[_RAD], 0.0)
    ez = max(abs(lz) - f[_H + 2], 0.0)
    return math.sqrt(er * er + ez * ez)


@njit(cache=True)
def _box_box(f1, f2, tmp, enough, low):
    """Bounds of the distance between boxes f1 and f2: the separating-axis gap (a lower
    bound, and often the distance), and when that is below ``enough`` :func:`_gjk`, which
    on two polytopes ends on the exact closest points (upper bound ``tmp[_T_HI]``; 1e300
    when the gap sufficed)."""
    gap = _sat_gap(f1, f2, tmp)
    tmp[_T_HI] = 1e300
    if gap >= enough:
        return gap
    lo, hi = _gjk(f1, BOX, f2, BOX, tmp, enough, low)
    tmp[_T_HI] = hi
    return max(gap, lo)


@njit(cache=True)
def _cyl_point(fc, x, y, z):
    """Distance of the point (x, y, z) to the solid cylinder fc (axis: its rotation's z)."""
    dx = x - fc[_C]
    dy = y - fc[_C + 1]
    dz = z - fc[_C + 2]
    lx = dx * fc[_ROT] + dy * fc[_ROT + 3] + dz * fc[_ROT + 6]
    ly = dx * fc[_ROT + 1] + dy * fc[_ROT + 4] + dz * fc[_ROT + 7]
    lz = dx * fc[_ROT + 2] + dy * fc[_ROT + 5] + dz * fc[_ROT + 8]
    er = max(math.sqrt(lx * lx + ly * ly) - fc[_RAD], 0.0)
    ez = max(abs(lz) - fc[_H + 2], 0.0)
    return math.sqrt(er * er + ez * ez)


@njit(cache=True)
def _seg_cyl(fs, fc, enough, tmp):
    """Lower bound of the distance from segment fs[_A]–fs[_B] to the solid cylinder fc.

    f(t) = dist(a + t (b − a), cylinder) is convex (distance to a convex set along a line)
    and |b − a|-Lipschitz: golden-section search keeps the minimiser in a shrinking bracket
    [lo, hi], and min(f(c), f(d)) − |b − a| (hi − lo) over its two inner points bounds the
    minimum from below; min(f(c), f(d)), the distance of a point of the segment, bounds it
    from above (``tmp[_T_HI]``).  Stops once the bound reaches ``enough`` (the caller needs
    no more) or the bound is within 0.1 µm of the minimum, at the latest after 40 steps.
    """
    ax, ay, az = fs[_A], fs[_A + 1], fs[_A + 2]
    ux, uy, uz = fs[_B] - ax, fs[_B + 1] - ay, fs[_B + 2] - az
    length = math.sqrt(ux * ux + uy * uy + uz * uz)
    if length == 0.0:
        d = _cyl_point(fc, ax, ay, az)
        tmp[_T_HI] = d
        return d
    g = 0.6180339887498949
    lo = 0.0
    hi = 1.0
    c = hi - g * (hi - lo)
    d = lo + g * (hi - lo)
    fcv = _cyl_point(fc, ax + c * ux, ay + c * uy, az + c * uz)
    fdv = _cyl_point(fc, ax + d * ux, ay + d * uy, az + d * uz)
    bound = 0.0
    for _ in range(40):
        if fcv <= fdv:
            hi = d
            d = c
            fdv = fcv
            c = hi - g * (hi - lo)
            fcv = _cyl_point(fc, ax + c * ux, ay + c * uy, az + c * uz)
        else:
            lo = c
            c = d
            fcv = fdv
            d = lo + g * (hi - lo)
            fdv = _cyl_point(fc, ax + d * ux, ay + d * uy, az + d * uz)
        inner = min(fcv, fdv)
        bound = max(inner - length * (hi - lo), 0.0)
        if bound >= enough or length * (hi - lo) < 1e-7:
            break
    tmp[_T_HI] = min(fcv, fdv)
    return bound


@njit(cache=True)
def _pair_lo(f1, k1, f2, k2, tmp, enough, low):
    """Lower bound ``lo`` of the distance between elements f1 (kind k1) and f2 (kind k2),
    their roundings included; precision above ``enough`` is not needed (the caller's
    threshold), nor below ``low`` (where the caller calls the pair colliding).  Also sets an
    upper bound ``tmp[_T_HI]`` (1e300 when none was needed).  Both hold for the shapes as
    compiled, which are PyBullet's for two exact elements; ``lo`` is 0.1 µm close to the
    distance wherever it lies between ``low`` and ``enough``, and once the cores meet
    ``−(rounding sum)`` bounds the signed distance (the penetration depth) from above."""
    rnd = f1[_RND] + f2[_RND]
    lo = _core_lo(f1, k1, f2, k2, tmp, enough + rnd, low + rnd) - rnd
    tmp[_T_HI] -= rnd
    return lo


@njit(cache=True)
def _axis_gap(f1, f2):
    """Distance between the axis segments ``_A``–``_B`` of f1 and f2 minus both radii: the
    distance of two capsules, and a lower bound for a cylinder (its capsule contains it)."""
    return _seg_seg(f1[_A], f1[_A + 1], f1[_A + 2], f1[_B], f1[_B + 1], f1[_B + 2], f2[_A],
                    f2[_A + 1], f2[_A + 2], f2[_B], f2[_B + 1], f2[_B + 2]) - f1[_RAD] - f2[_RAD]


@njit(cache=True)
def _core_lo(f1, k1, f2, k2, tmp, enough, low):
    """:func:`_pair_lo` of the cores (roundings left out).

    Capsule–capsule: segment–segment minus the radii; capsule–box: exact segment–box;
    box–box: :func:`_box_box` (GJK); capsule–cylinder, box–cylinder and cylinder–cylinder:
    the cylinder's capsule (axis segment, radius r) first, a superset and so a cheap lower
    bound, then :func:`_seg_cyl` resp. :func:`_gjk` when that is below ``enough``.
    """
    if k1 == BOX and k2 == BOX:
        return _box_box(f1, f2, tmp, enough, low)
    if k1 == CAP and k2 == CAP:
        v = _axis_gap(f1, f2)
        tmp[_T_HI] = v
        return v
    if k1 == CAP or k2 == CAP:
        fc, kc, fo, ko = (f1, k1, f2, k2) if k1 == CAP else (f2, k2, f1, k1)
        if ko == BOX:
            v = _seg_box_s(fc, _A, _B, fo, _C, _ROT, _H, tmp) - fc[_RAD]
            tmp[_T_HI] = v
            return v
        # the cylinder's capsule (axis segment, radius r) contains it: a cheap lower bound
        # that often spares the search
        v = _axis_gap(fc, fo)
        if v >= enough:
            tmp[_T_HI] = 1e300
            return v
        v = max(_seg_cyl(fc, fo, enough + fc[_RAD], tmp) - fc[_RAD], v)
        tmp[_T_HI] -= fc[_RAD]
        return v
    # box–cylinder or cylinder–cylinder: capsule cover of the (first) cylinder
    fc, fo, ko = (f1, f2, k2) if k1 == CYL else (f2, f1, k1)
    if ko == BOX:
        v = _seg_box_s(fc, _A, _B, fo, _C, _ROT, _H, tmp) - fc[_RAD]
    else:
        v = _axis_gap(f1, f2)
    tmp[_T_HI] = 1e300
    if v >= enough:
        return v
    lo, hi = _gjk(f1, k1, f2, k2, tmp, enough, low)
    tmp[_T_HI] = hi
    return max(v, lo)


@njit(cache=True)
def _pair_hi(f1, k1, f2, k2, tmp):
    """Upper bound of the distance between the shapes PyBullet builds for f1 and f2: the inner
    capsule of f1 against f2's exact box or its inner capsule (large when f1 has none)."""
    if f1[_IRAD] < 0.0:
        return 1e300
    if k2 == BOX:
        return _seg_box_s(f1, _IA, _IB, f2, _C, _ROT, _H, tmp) - f1[_IRAD]
    if f2[_IRAD] < 0.0:
        return 1e300
    return _seg_seg(f1[_IA], f1[_IA + 1], f1[_IA + 2], f1[_IB], f1[_IB + 1], f1[_IB + 2],
                    f2[_IA], f2[_IA + 1], f2[_IA + 2], f2[_IB], f2[_IB + 1], f2[_IB + 2]) \
        - f1[_IRAD] - f2[_IRAD]
