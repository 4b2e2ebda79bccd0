"""Forward kinematics of the compiled chain and moving element rows into the world."""

from __future__ import annotations

import math

from numba import njit

from ertchd.world._fast._layout import (
    _A,
    _B,
    _C,
    _CF_AX,
    _CF_R,
    _CF_T,
    _CI_PARENT,
    _CI_Q,
    _H,
    _IA,
    _IB,
    _IRAD,
    _RAD,
    _RND,
    _ROT,
    _SR,
    BOX,
    CAP,
)


@njit(cache=True)
def _body_poses(q, chain_f, chain_i, pose):
    """World pose of every body into ``pose`` (nb, ≥ 12): rotation row-major in columns 0–8,
    position in 9–11 (Rodrigues per joint).  Scalar code, no temporary views: FK runs once
    per state and is a sizeable share of it."""
    nb = chain_f.shape[0]
    for b in range(nb):
        par = chain_i[b, _CI_PARENT]
        cf = chain_f[b]
        if par < 0:
            for i in range(9):
                pose[b, i] = cf[_CF_R + i]
            for i in range(3):
                pose[b, 9 + i] = cf[_CF_T + i]
            continue
        ang = q[chain_i[b, _CI_Q]]
        c = math.cos(ang)
        s = math.sin(ang)
        x = cf[_CF_AX]
        y = cf[_CF_AX + 1]
        z = cf[_CF_AX + 2]
        v = 1.0 - c
        r00 = c + x * x * v
        r01 = x * y * v - z * s
        r02 = x * z * v + y * s
        r10 = y * x * v + z * s
        r11 = c + y * y * v
        r12 = y * z * v - x * s
        r20 = z * x * v - y * s
        r21 = z * y * v + x * s
        r22 = c + z * z * v
        # parent ∘ fixed ∘ joint rotation, row by row
        for i in range(3):
            p0 = pose[par, 3 * i]
            p1 = pose[par, 3 * i + 1]
            p2 = pose[par, 3 * i + 2]
            pose[b, 9 + i] = (pose[par, 9 + i] + p0 * cf[_CF_T] + p1 * cf[_CF_T + 1]
                              + p2 * cf[_CF_T + 2])
            m0 = p0 * cf[_CF_R] + p1 * cf[_CF_R + 3] + p2 * cf[_CF_R + 6]
            m1 = p0 * cf[_CF_R + 1] + p1 * cf[_CF_R + 4] + p2 * cf[_CF_R + 7]
            m2 = p0 * cf[_CF_R + 2] + p1 * cf[_CF_R + 5] + p2 * cf[_CF_R + 8]
            pose[b, 3 * i] = m0 * r00 + m1 * r10 + m2 * r20
            pose[b, 3 * i + 1] = m0 * r01 + m1 * r11 + m2 * r21
            pose[b, 3 * i + 2] = m0 * r02 + m1 * r12 + m2 * r22


@njit(cache=True)
def _xform_point(pose, b, src, o, dst, od):
    """dst[od:od+3] = body b's pose applied to the point src[o:o+3]."""
    x = src[o]
    y = src[o + 1]
    z = src[o + 2]
    for i in range(3):
        dst[od + i] = (pose[b, 3 * i] * x + pose[b, 3 * i + 1] * y + pose[b, 3 * i + 2] * z
                       + pose[b, 9 + i])


@njit(cache=True)
def _xform(pose, b, src, kind, dst):
    """Element row ``src`` (body frame of body b) into the world, written to ``dst``: only the
    columns the bounds read for its kind (capsule: segment; box: centre, axes, inner capsule;
    cylinder: all of them).  A capsule's inner capsule is itself."""
    _xform_point(pose, b, src, _A, dst, _A)
    if kind != BOX:
        _xform_point(pose, b, src, _B, dst, _B)
    if kind == CAP:
        for i in range(3):
            dst[_IA + i] = dst[_A + i]
            dst[_IB + i] = dst[_B + i]
    else:
        _xform_point(pose, b, src, _C, dst, _C)
        _xform_point(pose, b, src, _IA, dst, _IA)
        _xform_point(pose, b, src, _IB, dst, _IB)
        for i in range(3):
            for j in range(3):
                dst[_ROT + 3 * i + j] = (pose[b, 3 * i] * src[_ROT + j]
                                         + pose[b, 3 * i + 1] * src[_ROT + 3 + j]
                                         + pose[b, 3 * i + 2] * src[_ROT + 6 + j])
    dst[_RAD] = src[_RAD]
    dst[_RND] = src[_RND]
    dst[_IRAD] = src[_IRAD]
    dst[_SR] = src[_SR]
    for i in range(3):
        dst[_H + i] = src[_H + i]
