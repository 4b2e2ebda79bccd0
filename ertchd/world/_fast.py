"""Compiled primitive geometry and conservative distance bounds (the World's fast path).

The robot (capsules, z-cylinders, gripper boxes and the held object's boxes/cylinders, read
from the same URDF text PyBullet loads) and the scene (the :class:`~ertchd.world.SceneSpec`'s
boxes and cylinders) are compiled into flat arrays once per :class:`~ertchd.world.World`.
A numba kernel then classifies a batch of configurations into *valid*, *invalid* or
*undecided*; only undecided states go to PyBullet, which stays the judge.

Geometry ("elements", all convex)
    ``CAP``  capsule: segment ``a–b`` and radius ``r`` (exact).
    ``BOX``  oriented box: centre, rotation (columns = box axes), half extents (exact).
    ``CYL``  solid cylinder: centre, axis (rotation column z), radius, half length (exact).
             PyBullet builds URDF cylinders as convex hulls grown by its 1 mm margin, so the
             robot's cylinders are compiled 1 mm larger all round (and are not exact).
    Every element also has an *inner* capsule ⊆ the element shrunk by ``DELTA`` (1 mm; PyBullet
    rounds box and cylinder edges with its 1 mm collision margin, so the inner capsule lies
    inside what PyBullet collides with) and a bounding sphere.

Per state, step by step
    1. FK: the link chain parsed from the URDF (fixed joints folded into the moving bodies)
       gives every body's pose; robot elements are moved to the world lazily.
    2. Robot vs scene, for every group (a body's moving elements) and scene element: cheap
       lower bounds (the gap between the axis-aligned boxes of the group's bounding sphere
       and of the element, branch-free over all elements, then the sphere centre's distance
       to the element minus the sphere radius); if they cannot change the answer the group
       is skipped, else the same per robot element, else the
       pair bounds ``lo ≤ distance ≤ hi`` of :func:`_pair_lo`: segment–segment (capsules),
       exact segment–box (piecewise-quadratic minimisation), segment–cylinder (golden-section
       search on the convex distance along the segment with a Lipschitz lower bound), and by
       GJK on the exact shapes (:func:`_gjk`: its support-function gap is the lower, its
       witness points' distance the upper bound) box–box after the separating-axis gap,
       box–cylinder and cylinder–cylinder after the cheap lower bound of the cylinder's
       capsule, when those do not suffice.  Parts that never move in the
       world (the base, the J1 column: a z-cylinder on J1's axis) have a constant distance,
       bounded once at construction.
    3. If ``lo`` is small, also ``hi_inner``: the distance of the inner capsule of one element
       to the other (its exact box, or its inner capsule), an upper bound of the distance
       between the shapes PyBullet uses (for pairs whose compiled shapes are not PyBullet's).
    4. The same for the self-collision pairs the World checks (every link pair except
       parent/child and the pairs that touch by construction), with threshold 0.  Steps 2–5
       of one pair are :func:`_pair_step`, for scene and self pairs alike.
    5. Decision: *invalid* if an exact pair has ``hi < margin − TOL`` (self: ``hi < −2 TOL``;
       pairs with a cylinder ``CURVED_SLACK`` lower still) or any pair ``hi_inner < margin −
       EPS_INVALID`` (self: ``hi_inner < −EPS_INVALID``); else *valid* if every scene pair has
       ``lo ≥ margin + TOL`` and every self pair ``lo ≥ TOL``; else *undecided*.
    6. For motion checks a valid state also returns its spare τ: the least, over all pairs,
       of ``(lo − threshold) / rate`` where ``rate`` bounds how fast the pair's distance can
       shrink per unit of the motion parameter (``body_w @ |Δq|`` for robot–scene,
       ``pair_w @ |Δq|`` for self pairs, see :func:`_sweep_weights`).  Pairs whose cheap bound
       cannot lower τ are skipped, so τ costs little more than the decision.

Why it is sound (conservative)
    Boxes and cylinders are compiled as PyBullet builds them: a core grown by its 1 mm
    collision margin (measured: a probe off a box corner reads the rounded distance to
    1e-12 m); capsules are exact; the robot's URDF cylinders (hulls grown by 1 mm) lie inside
    the compiled cylinders grown by 1 mm.  So PyBullet's distance is ≥ ``lo``: ``lo ≥ margin
    + TOL`` (TOL = 0.1 mm absorbs GJK error) implies getClosestPoints reports nothing closer
    than the margin, and ``lo ≥ TOL`` on a self pair that no penetration is reported.  For
    an exact pair (both elements PyBullet's shapes) ``hi`` bounds the distance from above,
    so ``hi < margin − TOL`` implies PyBullet reports a contact (``hi < −2 TOL`` a
    self-penetration), given its distances are within TOL; against a cylinder they can read
    high by more (:data:`CURVED_SLACK`), hence the extra slack there.  The inner capsules lie
    inside PyBullet's shapes, so ``hi_inner < margin − EPS_INVALID`` implies a contact for any
    pair.  Everything else goes to PyBullet.  The lower bounds never rely on an iterative
    method having converged: each is a valid bound after any number of steps (golden-section
    bracket, GJK support gap), so stopping early only costs decisions, never soundness.
"""

from __future__ import annotations

import math
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from scipy.spatial.transform import Rotation

from ertchd.robot import JOINT_LIMITS, urdf_text
from ertchd.world._spec import SceneSpec, Shape

_T_IMPORT = time.perf_counter()

CAP, BOX, CYL = 0, 1, 2
DELTA = 1e-3
"""Inner covers lie this far (m) inside the exact shape: PyBullet's 1 mm collision margin."""
TOL = 1e-4
"""Safety (m) on the "valid" side: PyBullet's distances are trusted to this accuracy."""
PRECISE = 5e-3
"""Exact (costly) pair bounds are refined only up to this much above a pair's threshold: a
spare needs a lower bound, not the distance."""
MOTION_REACH = 0.05
"""Motion checks seek each state's spare up to this sweep (m), see :func:`check_motion_grid`."""
EPS_INVALID = 2e-3
"""Safety (m) on the "invalid" side: ≥ 2 × 0.73 mm (two rounded boxes) plus numerical error."""
CURVED_SLACK = 5e-4
"""Extra safety (m) on the "invalid" side for pairs with a cylinder.  PyBullet's GJK stops
when a new support point lies within 1 cm of its simplex (Bullet's equal-vertex threshold),
which on a curved surface leaves its distance above the true one: against the exact distance
of the same shapes it read up to 0.19 mm high (box–cylinder, 15,000 pairs 0–6 mm apart;
capsule–cylinder up to 0.075 mm), never low.  A "valid" is unaffected (PyBullet's distance is
≥ the true distance ≥ the bound); an "invalid" needs the bound this far below the threshold."""

VALID, INVALID, UNDECIDED, NONFINITE = 0, 1, 2, 3

# Float columns of an element row (robot elements in their body frame, scene in the world).
_A, _B, _RAD, _C, _ROT, _H, _IA, _IB, _IRAD, _SC, _SR = 0, 3, 6, 7, 10, 19, 22, 25, 28, 29, 32
_BLO, _BHI = 33, 36
"""Axis-aligned bounding box of a scene element (world frame), for the cheapest culling."""
_RND = 39
"""Rounding radius: PyBullet's box or cylinder is its core (``_H``, ``_RAD``) grown by this
(its 1 mm collision margin); 0 for capsules and for the robot's hull cylinders."""
NF = 40
# Int columns: kind, body, link (robot), static flag, exact flag (the element with its
# rounding is PyBullet's shape exactly: capsules, boxes, scene cylinders).
_KIND, _BODY, _LINK, _STATIC, _EXACT = 0, 1, 2, 3, 4
NI = 5
MARGIN = 1e-3
"""PyBullet's collision margin on boxes and cylinders: they are a core grown by this."""
# Chain rows (one per body): fixed transform from the parent body (rotation 9 row-major,
# translation 3), joint axis (3), bounding sphere centre (3) and radius (1).
_CF_R, _CF_T, _CF_AX, _CF_SC, _CF_SR = 0, 9, 12, 15, 18
NCF = 19
# Chain int columns: parent body (-1 for the base), q index (-1: none), element range.
_CI_PARENT, _CI_Q, _CI_E0, _CI_E1 = 0, 1, 2, 3
# Scratch slots of the kernels' work array ``tmp`` (no allocation inside the pair loops):
# 0–16 segment–box, 53–55 a body's sphere centre, then these.
_T_HI = 62
"""Upper bound of the last pair's distance (set by :func:`_pair_lo`; 1e300: none)."""
_T_UND, _T_TAU = 63, 64
"""Running decision of :func:`_classify`: undecided flag (0/1) and spare τ."""
_GJK = 65
"""GJK simplex: 4 × (a, b, w = a − b) points."""
_GJK_W = _GJK + 36
"""GJK barycentric weights (4)."""
_NSCRATCH = _GJK_W + 4


class UnsupportedGeometryError(ValueError):
    """The fast path has no bound for some shape; the World falls back to PyBullet."""


# ----------------------------------------------------------------------------- elements
def _element(kind: int, rot: np.ndarray, pos: np.ndarray, dims: tuple[float, ...],
             rounding: float = 0.0) -> np.ndarray:
    """One element row (float columns) for a primitive placed at (rot, pos).

    ``dims``: capsule (length, radius), cylinder (length, radius), box (sx, sy, sz), all full
    lengths along the local axes (capsule/cylinder axis = local z).  With ``rounding`` the
    shape is the core (dims shrunk by it) grown by a ball of that radius, as PyBullet builds
    boxes and cylinders; geometry columns then describe the core.
    """
    if rounding > 0.0:
        row = _element(kind, rot, pos, tuple(max(d - 2 * rounding, 0.0) for d in dims)
                       if kind == BOX else (max(dims[0] - 2 * rounding, 0.0),
                                            max(dims[1] - rounding, 0.0)))
        inner = _element(kind, rot, pos, dims)  # inner capsule: DELTA inside the full shape
        row[_IA:_IRAD + 1] = inner[_IA:_IRAD + 1]
        row[_SR] += rounding
        row[_RND] = rounding
        return row
    row = np.zeros(NF)
    rot = np.asarray(rot, float)
    pos = np.asarray(pos, float)
    row[_C:_C + 3] = pos
    row[_ROT:_ROT + 9] = rot.reshape(-1)
    row[_SC:_SC + 3] = pos
    if kind in (CAP, CYL):
        length, r = float(dims[0]), float(dims[1])
        half = length / 2
        z = rot[:, 2]
        row[_A:_A + 3] = pos - half * z
        row[_B:_B + 3] = pos + half * z
        row[_RAD] = r
        if kind == CAP:
            row[_H:_H + 3] = (r, r, half + r)
            row[_IA:_IA + 3], row[_IB:_IB + 3], row[_IRAD] = row[_A:_A + 3], row[_B:_B + 3], r
            row[_SR] = half + r
        else:
            row[_H:_H + 3] = (r, r, half)
            rho = min(r, half) - DELTA
            inner_half = max(half - DELTA - rho, 0.0)
            row[_IA:_IA + 3] = pos - inner_half * z
            row[_IB:_IB + 3] = pos + inner_half * z
            row[_IRAD] = rho if rho > 0 else -1.0
            row[_SR] = math.hypot(half, r)
    else:
        h = np.asarray(dims, float) / 2
        row[_H:_H + 3] = h
        row[_A:_A + 3] = pos
        row[_B:_B + 3] = pos
        row[_RAD] = float(np.linalg.norm(h))
        k = int(np.argmax(h))
        others = [h[i] for i in range(3) if i != k]
        rho = min(others) - DELTA
        inner_half = max(h[k] - DELTA - rho, 0.0)
        axis = rot[:, k]
        row[_IA:_IA + 3] = pos - inner_half * axis
        row[_IB:_IB + 3] = pos + inner_half * axis
        row[_IRAD] = rho if rho > 0 else -1.0
        row[_SR] = float(np.linalg.norm(h))
    return row


def _origin(elem: ET.Element | None) -> tuple[np.ndarray, np.ndarray]:
    if elem is None:
        return np.eye(3), np.zeros(3)
    xyz = np.array([float(v) for v in elem.get("xyz", "0 0 0").split()])
    rpy = [float(v) for v in elem.get("rpy", "0 0 0").split()]
    # URDF rpy: fixed axes x, y, z (scipy's extrinsic "xyz").
    return Rotation.from_euler("xyz", rpy).as_matrix(), xyz


def _urdf_element(geom: ET.Element, rot: np.ndarray, pos: np.ndarray, where: str) -> np.ndarray:
    child = list(geom)[0]
    if child.tag == "capsule":
        return _element(CAP, rot, pos, (float(child.get("length")), float(child.get("radius"))))
    if child.tag == "cylinder":
        # PyBullet loads URDF cylinders as convex hulls (vertices on the rim) grown by its
        # 1 mm collision margin: the outer covers grow by that margin.
        length, r = float(child.get("length")), float(child.get("radius"))
        row = _element(CYL, rot, pos, (length + 2 * DELTA, r + DELTA))
        inner = _element(CYL, rot, pos, (length, r))
        row[_IA:_IRAD + 1] = inner[_IA:_IRAD + 1]
        return row
    if child.tag == "box":
        return _element(BOX, rot, pos, tuple(float(v) for v in child.get("size").split()), MARGIN)
    if child.tag == "sphere":
        return _element(CAP, rot, pos, (0.0, float(child.get("radius"))))
    raise UnsupportedGeometryError(f"{where}: no distance bound for URDF geometry {child.tag!r}")


@dataclass
class CompiledGeometry:
    """Arrays the kernel works on (see the module docstring for the columns)."""

    elem_f: np.ndarray
    """(n_robot + n_scene, NF) float rows: robot elements in body frames, then the scene."""
    elem_i: np.ndarray
    """(n_robot + n_scene, NI) int rows."""
    n_robot: int
    chain_f: np.ndarray
    """(n_bodies, NCF) body chain: fixed transform, joint axis, bounding sphere."""
    chain_i: np.ndarray
    """(n_bodies, 4): parent body, q index, first and end element index."""
    pairs: np.ndarray
    """(n_pairs, 2) robot element pairs checked for self-collision."""
    static_clearance: float
    """Lower bound of the distance of the never-moving parts (base, J1 column) to the scene."""
    body_w: np.ndarray
    """(n_bodies, 6) sweep weights: body b's points move ≤ body_w[b] @ |Δq| (m)."""
    pair_w: np.ndarray
    """(n_pairs, 6) sweep weights of the self pairs' relative motion."""
    link_names: list[str] = field(default_factory=list)
    never_close: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    """(n, 2) checked self pairs left out of ``pairs``: their distance depends on one joint
    at most and stays ≥ 2 TOL over its whole range (see :func:`_self_pair_tables`)."""
    pair_joint: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    """(n_pairs,) the one joint a self pair's distance depends on (-1: several)."""
    pair_tables: list = field(default_factory=list)
    """Per self pair: None, or its lower-bound table over ``pair_joint``'s range:
    ``[start, 1 / step, bound of interval 0, 1, ...]``."""
    group_f: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    """(n_groups, 4) scene-broadphase groups (a body's moving elements): bounding sphere
    centre in the body frame and radius."""
    group_i: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), dtype=np.int64))
    """(n_groups, 3) body, first and end element of each group."""


def compile_geometry(urdf: str, scene: SceneSpec, self_pairs: set[frozenset[str]],
                     limits: np.ndarray | None = None) -> CompiledGeometry:
    """Compile robot (from ``urdf``) and ``scene`` into kernel arrays.

    Parameters
    ----------
    urdf : str
        The URDF text PyBullet loads (with the held object as a link).
    scene : SceneSpec
        Static shapes (boxes, cylinders; quaternions xyzw).
    self_pairs : set of frozenset of str
        Link-name pairs checked for self-collision.
    limits : array, shape (6, 2), optional
        Joint limits (default: the robot's): self pairs that cannot come close within them
        are left out of the kernel's loop.

    Raises
    ------
    UnsupportedGeometryError
        A shape the fast path cannot bound (the caller falls back to PyBullet).
    """
    if limits is None:
        limits = JOINT_LIMITS
    limits = np.asarray(limits, dtype=np.float64)
    root = ET.fromstring(urdf)
    links = [ln.get("name") for ln in root.findall("link")]
    joints = root.findall("joint")
    parent_of: dict[str, tuple[str, ET.Element]] = {}
    for j in joints:
        parent_of[j.find("child").get("link")] = (j.find("parent").get("link"), j)
    base = [ln for ln in links if ln not in parent_of]
    if len(base) != 1:
        raise UnsupportedGeometryError(f"URDF must have one root link, got {base}")
    # Bodies: the base and every revolute joint's child; fixed joints fold into their parent.
    body_of: dict[str, int] = {base[0]: 0}
    body_from_link: dict[str, tuple[np.ndarray, np.ndarray]] = {base[0]: (np.eye(3), np.zeros(3))}
    chain = [(-1, -1, np.eye(3), np.zeros(3), np.zeros(3))]
    q_index = 0
    pending = [ln for ln in links if ln != base[0]]
    while pending:
        progressed = False
        for ln in list(pending):
            parent, j = parent_of[ln]
            if parent not in body_of:
                continue
            rot, pos = _origin(j.find("origin"))
            pr, pp = body_from_link[parent]
            # parent body ← parent link ← joint origin
            r_bo, t_bo = pr @ rot, pr @ pos + pp
            jtype = j.get("type")
            if jtype == "fixed":
                body_of[ln] = body_of[parent]
                body_from_link[ln] = (r_bo, t_bo)
            elif jtype in ("revolute", "continuous"):
                axis = np.array([float(v) for v in j.find("axis").get("xyz").split()])
                axis = axis / np.linalg.norm(axis)
                chain.append((body_of[parent], q_index, r_bo, t_bo, axis))
                q_index += 1
                body_of[ln] = len(chain) - 1
                body_from_link[ln] = (np.eye(3), np.zeros(3))
            else:
                raise UnsupportedGeometryError(f"joint {j.get('name')!r}: type {jtype!r}")
            pending.remove(ln)
            progressed = True
        if not progressed:
            raise UnsupportedGeometryError("URDF link tree is not connected")
    if q_index != 6:
        raise UnsupportedGeometryError(f"expected 6 revolute joints, got {q_index}")

    # Robot elements, grouped by body.
    rows, irows = [], []
    for ln_el in root.findall("link"):
        name = ln_el.get("name")
        br, bt = body_from_link[name]
        for col in ln_el.findall("collision"):
            rot, pos = _origin(col.find("origin"))
            row = _urdf_element(col.find("geometry"), br @ rot, br @ pos + bt, f"link {name!r}")
            rows.append(row)
            kind = _kind_of(col.find("geometry"))
            irows.append([kind, body_of[name], links.index(name), 0, int(kind != CYL)])
    order = sorted(range(len(rows)), key=lambda i: (irows[i][1], irows[i][2]))  # body, link
    rows = [rows[i] for i in order]
    irows = [irows[i] for i in order]
    n_bodies = len(chain)
    chain_f = np.zeros((n_bodies, NCF))
    chain_i = np.zeros((n_bodies, 4), dtype=np.int64)
    for b, (parent, qi, rot, pos, axis) in enumerate(chain):
        chain_f[b, _CF_R:_CF_R + 9] = rot.reshape(-1)
        chain_f[b, _CF_T:_CF_T + 3] = pos
        chain_f[b, _CF_AX:_CF_AX + 3] = axis
        chain_i[b, _CI_PARENT], chain_i[b, _CI_Q] = parent, qi
        members = [i for i in range(len(rows)) if irows[i][1] == b]
        chain_i[b, _CI_E0] = members[0] if members else 0
        chain_i[b, _CI_E1] = members[-1] + 1 if members else 0
        if members:
            centres = np.array([rows[i][_SC:_SC + 3] for i in members])
            c = centres.mean(axis=0)
            chain_f[b, _CF_SC:_CF_SC + 3] = c
            chain_f[b, _CF_SR] = max(np.linalg.norm(rows[i][_SC:_SC + 3] - c) + rows[i][_SR]
                                     for i in members)
    # Static elements: those whose effective body is the base (on the base, or a
    # capsule/cylinder on J1's axis, rotation-invariant about it).
    effective = [_effective_body(row, kind_body[0], kind_body[1], chain_f, chain_i)
                 for row, kind_body in zip(rows, irows, strict=True)]
    for i, eff in enumerate(effective):
        if eff == 0:
            irows[i][3] = 1
    n_robot = len(rows)

    # Scene elements in the world (= base) frame.
    for s in scene.shapes:
        rot = Rotation.from_quat(s.quaternion_xyzw).as_matrix()  # xyzw, like PyBullet
        if s.kind == "box":
            rows.append(_element(BOX, rot, s.position, s.size, MARGIN))
            irows.append([BOX, -1, -1, 0, 1])
        elif s.kind == "cylinder":
            rows.append(_element(CYL, rot, s.position, (s.size[1], s.size[0]), MARGIN))
            irows.append([CYL, -1, -1, 0, 1])
        else:
            raise UnsupportedGeometryError(f"scene shape {s.name!r}: no distance bound for "
                                           f"kind {s.kind!r}")
    for row in rows[n_robot:]:
        # the element's box (its cover for a cylinder) bounds it: |R| h around the centre
        reach = np.abs(row[_ROT:_ROT + 9].reshape(3, 3)) @ row[_H:_H + 3] + row[_RND]
        row[_BLO:_BLO + 3] = row[_C:_C + 3] - reach
        row[_BHI:_BHI + 3] = row[_C:_C + 3] + reach
    elem_f = np.ascontiguousarray(np.array(rows, dtype=np.float64))
    elem_i = np.ascontiguousarray(np.array(irows, dtype=np.int64))

    pairs = []
    for i in range(n_robot):
        for j in range(i + 1, n_robot):
            a, b = links[elem_i[i, _LINK]], links[elem_i[j, _LINK]]
            if frozenset((a, b)) in self_pairs:
                pairs.append((i, j))
    pairs_arr = np.array(pairs, dtype=np.int64).reshape(-1, 2)
    # Groups for the scene broadphase: each body's moving elements, with a bounding sphere in
    # its frame.  (One group per link instead, e.g. the gripper apart from the held object,
    # measured slower: more broadphase scans than pairs saved.)
    group_f, group_i = [], []
    for i in range(n_robot):
        if elem_i[i, _STATIC]:
            continue
        if group_i and group_i[-1][2] == i and elem_i[i - 1, _BODY] == elem_i[i, _BODY]:
            group_i[-1][2] = i + 1
        else:
            group_i.append([int(elem_i[i, _BODY]), i, i + 1])
    for _b, e0, e1 in group_i:
        members = [e for e in range(e0, e1) if not elem_i[e, _STATIC]]
        c = np.mean([elem_f[e, _SC:_SC + 3] for e in members], axis=0)
        group_f.append([*c, max(np.linalg.norm(elem_f[e, _SC:_SC + 3] - c) + elem_f[e, _SR]
                                for e in members)])
    static = static_scene_clearance(elem_f, elem_i, n_robot, chain_f, chain_i)
    body_w, pair_w = _sweep_weights(elem_f, elem_i, n_robot, chain_f, chain_i, pairs_arr)
    keep, joint, tables = _self_pair_tables(elem_f, elem_i, chain_f, chain_i, pairs_arr, pair_w,
                                            effective, limits)
    return CompiledGeometry(elem_f, elem_i, n_robot, chain_f, chain_i, pairs_arr[keep], static,
                            body_w, pair_w[keep], links, pairs_arr[~keep], joint[keep],
                            [t for t, k in zip(tables, keep, strict=True) if k],
                            np.array(group_f).reshape(-1, 4),
                            np.array(group_i, dtype=np.int64).reshape(-1, 3))


def _on_axis(row: np.ndarray, kind: int, point: np.ndarray, axis: np.ndarray) -> bool:
    """True when element ``row`` (a capsule or cylinder, coordinates in some frame) is
    invariant under rotation about the line through ``point`` along ``axis``."""
    if kind == BOX:
        return False
    return all(np.linalg.norm(np.cross(row[o:o + 3] - point, axis)) < 1e-12 for o in (_A, _B))


def _to_parent(row: np.ndarray, b: int, chain_f: np.ndarray) -> np.ndarray:
    """The segment columns of ``row`` (body b's frame) in its parent's frame at q_b = 0."""
    rot = chain_f[b, _CF_R:_CF_R + 9].reshape(3, 3)
    pos = chain_f[b, _CF_T:_CF_T + 3]
    out = row.copy()
    for o in (_A, _B):
        out[o:o + 3] = rot @ row[o:o + 3] + pos
    return out


def _effective_body(row: np.ndarray, kind: int, body: int, chain_f: np.ndarray,
                    chain_i: np.ndarray) -> int:
    """The lowest body whose pose fixes element ``row``'s place in the world: climbs from its
    body while the element lies on the body's joint axis (a rotation about it leaves the
    capsule or cylinder in place); 0 means it never moves."""
    b = body
    while b >= 1 and _on_axis(row, kind, np.zeros(3), chain_f[b, _CF_AX:_CF_AX + 3]):
        row = _to_parent(row, b, chain_f)
        b = int(chain_i[b, _CI_PARENT])
    return b


def _chain_path(b: int, chain_i: np.ndarray) -> list[int]:
    """Body b, its parent, ..., the base."""
    out = [b]
    while chain_i[out[-1], _CI_PARENT] >= 0:
        out.append(int(chain_i[out[-1], _CI_PARENT]))
    return out


def _self_pair_tables(elem_f: np.ndarray, elem_i: np.ndarray, chain_f: np.ndarray,
                      chain_i: np.ndarray, pairs: np.ndarray, pair_w: np.ndarray,
                      effective: list[int], limits: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, list[np.ndarray | None]]:
    """Which self pairs the kernel must check, and lower-bound tables for those whose
    distance depends on one joint only: (keep mask, joint or -1, table or None) per pair.

    Step by step, per pair: (1) the joints its relative pose depends on are those between
    the two elements' effective bodies (:func:`_effective_body`), less the first joint
    above the lower one when the lower element lies on that joint's axis (then that
    rotation moves nothing that matters); (2) with none or one such joint k, the distance is
    bounded on a grid over k's range (all other joints at 0, which changes nothing), every
    interval [a, b] by min(lo(a), lo(b)) − pair_w[k] (b − a) / 2 − 1 nm, since the distance
    changes at most pair_w[k] per radian of q_k (:func:`_sweep_weights`); the steps keep the
    Lipschitz term ≤ 0.5 mm; (3) the pair is left out when every interval's bound is ≥ 2
    TOL: no configuration inside the limits brings it below the self threshold TOL, so it
    can neither collide nor limit a motion's spare; (4) otherwise the table culls it in the
    kernel wherever its interval's bound clears the pair's threshold.
    """
    keep = np.ones(len(pairs), dtype=bool)
    joint = np.full(len(pairs), -1, dtype=np.int64)
    tables: list[np.ndarray | None] = [None] * len(pairs)
    for p, (i, j) in enumerate(pairs):
        lo_e, hi_e = (i, j) if effective[i] <= effective[j] else (j, i)
        path_lo = _chain_path(effective[lo_e], chain_i)
        path_hi = _chain_path(effective[hi_e], chain_i)
        common = next(a for a in path_hi if a in path_lo)
        below = path_hi[:path_hi.index(common)] + path_lo[:path_lo.index(common)]
        joints = {int(chain_i[a, _CI_Q]) for a in below}
        if common == effective[lo_e] and below:
            # the first joint above the lower element: the child of `common` on hi's path
            first = path_hi[path_hi.index(common) - 1]
            rot = chain_f[first, _CF_R:_CF_R + 9].reshape(3, 3)
            local = elem_f[lo_e]  # the lower element, moved into its effective body's frame
            for b in _chain_path(int(elem_i[lo_e, _BODY]), chain_i):
                if b == effective[lo_e]:
                    break
                local = _to_parent(local, b, chain_f)
            if _on_axis(local, int(elem_i[lo_e, _KIND]), chain_f[first, _CF_T:_CF_T + 3],
                        rot @ chain_f[first, _CF_AX:_CF_AX + 3]):
                joints.discard(int(chain_i[first, _CI_Q]))
        if len(joints) > 1:
            continue
        k = joints.pop() if joints else 0
        lip = float(pair_w[p, k])
        step = 1e-3 / max(lip, 1e-3)  # ≤ 0.5 mm of Lipschitz slack per interval
        n = max(1, math.ceil((limits[k, 1] - limits[k, 0]) / step))
        step = (limits[k, 1] - limits[k, 0]) / n
        grid = limits[k, 0] + step * np.arange(n + 1)
        grid[-1] = limits[k, 1]
        lo = _pair_lo_along_joint(grid, k, i, j, elem_f, elem_i, chain_f, chain_i)
        bound = np.minimum(lo[:-1], lo[1:]) - lip * np.diff(grid) / 2 - 1e-9
        if bound.min() >= 2 * TOL:
            keep[p] = False
        else:
            joint[p] = k
            tables[p] = np.concatenate([[limits[k, 0], 1.0 / step], bound])
    return keep, joint, tables


def _sweep_weights(elem_f: np.ndarray, elem_i: np.ndarray, n_robot: int, chain_f: np.ndarray,
                   chain_i: np.ndarray, pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-body and per-self-pair sweep weights (m/rad), shapes (n_bodies, 6) and (n_pairs, 6).

    A point p of body b moves with velocity Σ_k dq_k ω_k × (p − o_k) along a straight joint
    motion (o_k on joint k's axis: body k's origin), so it travels at most
    ``Σ_k |Δq_k| W[b, k]`` with W[b, k] ≥ |p − o_k|: the chain's translations from body k to
    b (triangle inequality) plus b's extent around its origin.  Relative to body a, body b's
    points move only through the joints between them: a pair's weights are those joints'.
    """
    nb = chain_f.shape[0]
    extent = np.zeros(nb)
    for e in range(n_robot):
        b = elem_i[e, _BODY]
        extent[b] = max(extent[b], np.linalg.norm(elem_f[e, _SC:_SC + 3]) + elem_f[e, _SR])
    step = np.linalg.norm(chain_f[:, _CF_T:_CF_T + 3], axis=1)

    def path(b: int) -> list[int]:  # b, its parent, ..., the base
        out = [b]
        while chain_i[out[-1], _CI_PARENT] >= 0:
            out.append(int(chain_i[out[-1], _CI_PARENT]))
        return out

    def weights(b: int, stop: int) -> np.ndarray:
        """Joints on the path from body ``stop`` (exclusive) down to b, weighted for b."""
        w = np.zeros(6)
        reach = extent[b]
        for a in path(b):
            if a == stop:
                break
            w[chain_i[a, _CI_Q]] = reach
            reach += step[a]
        return w

    body_w = np.array([weights(b, 0) if b > 0 else np.zeros(6) for b in range(nb)])
    pair_w = np.zeros((len(pairs), 6))
    for p, (i, j) in enumerate(pairs):
        bi, bj = int(elem_i[i, _BODY]), int(elem_i[j, _BODY])
        common = next(a for a in path(bi) if a in path(bj))
        pair_w[p] = weights(bi, common) + weights(bj, common)
    return np.ascontiguousarray(body_w), np.ascontiguousarray(pair_w)


def _kind_of(geom: ET.Element) -> int:
    tag = list(geom)[0].tag
    return {"capsule": CAP, "sphere": CAP, "cylinder": CYL, "box": BOX}[tag]


def static_scene_clearance(elem_f: np.ndarray, elem_i: np.ndarray, n_robot: int,
                           chain_f: np.ndarray, chain_i: np.ndarray) -> float:
    """Lower bound of the scene distance of the static robot elements (at q = 0, valid for all
    q since they are rotation-invariant about J1)."""
    q = np.zeros(6)
    return float(_static_clearance(q, elem_f, elem_i, n_robot, chain_f, chain_i))


# ----------------------------------------------------------------------------- kernels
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
def _core_lo(f1, k1, f2, k2, tmp, enough, low):
    """:func:`_pair_lo` of the cores (roundings left out).

    Capsule–capsule: segment–segment minus the radii; capsule–box: exact segment–box;
    box–box: :func:`_box_box` (GJK); capsule–cylinder: :func:`_seg_cyl`; box–cylinder and
    cylinder–cylinder: the cylinder's capsule (axis segment, radius r) first, a superset and
    so a cheap lower bound, then :func:`_gjk` when that is below ``enough``.
    """
    if k1 == BOX and k2 == BOX:
        return _box_box(f1, f2, tmp, enough, low)
    if k1 == CAP and k2 == CAP:
        v = _seg_seg(f1[_A], f1[_A + 1], f1[_A + 2], f1[_B], f1[_B + 1], f1[_B + 2], f2[_A],
                     f2[_A + 1], f2[_A + 2], f2[_B], f2[_B + 1], f2[_B + 2]) - f1[_RAD] - f2[_RAD]
        tmp[_T_HI] = v
        return v
    if k1 == CAP or k2 == CAP:
        fc, kc, fo, ko = (f1, k1, f2, k2) if k1 == CAP else (f2, k2, f1, k1)
        if ko == BOX:
            v = _seg_box_s(fc, _A, _B, fo, _C, _ROT, _H, tmp) - fc[_RAD]
            tmp[_T_HI] = v
            return v
        v = _seg_cyl(fc, fo, enough + fc[_RAD], tmp) - fc[_RAD]
        tmp[_T_HI] -= fc[_RAD]
        return v
    # box–cylinder or cylinder–cylinder: capsule cover of the (first) cylinder
    fc, fo, ko = (f1, f2, k2) if k1 == CYL else (f2, f1, k1)
    if ko == BOX:
        v = _seg_box_s(fc, _A, _B, fo, _C, _ROT, _H, tmp) - fc[_RAD]
    else:
        v = _seg_seg(f1[_A], f1[_A + 1], f1[_A + 2], f1[_B], f1[_B + 1], f1[_B + 2], f2[_A],
                     f2[_A + 1], f2[_A + 2], f2[_B], f2[_B + 1], f2[_B + 2]) - f1[_RAD] - f2[_RAD]
    tmp[_T_HI] = 1e300
    if v >= enough:
        return v
    lo, hi = _gjk(f1, k1, f2, k2, tmp, enough, low)
    tmp[_T_HI] = hi
    return max(v, lo)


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


@njit(cache=True)
def _pair_lo_along_joint(grid, k, i, j, elem_f, elem_i, chain_f, chain_i):
    """Lower bounds of the distance of robot elements i and j at q = grid[m] e_k (m ≥ 0)."""
    nb = chain_f.shape[0]
    pose = np.empty((nb, 12))
    tmp = np.empty(_NSCRATCH)
    a = np.empty(NF)
    b = np.empty(NF)
    q = np.zeros(6)
    out = np.empty(grid.shape[0])
    for m in range(grid.shape[0]):
        q[k] = grid[m]
        _body_poses(q, chain_f, chain_i, pose)
        _xform(pose, elem_i[i, _BODY], elem_f[i], elem_i[i, _KIND], a)
        _xform(pose, elem_i[j, _BODY], elem_f[j], elem_i[j, _KIND], b)
        out[m] = _pair_lo(a, elem_i[i, _KIND], b, elem_i[j, _KIND], tmp, 1.0, -1e300)
    return out


@njit(cache=True)
def _static_clearance(q, elem_f, elem_i, n_robot, chain_f, chain_i):
    nb = chain_f.shape[0]
    pose = np.empty((nb, 12))
    tmp = np.empty(_NSCRATCH)
    _body_poses(q, chain_f, chain_i, pose)
    w = np.empty(NF)
    best = 1e300
    for e in range(n_robot):
        if elem_i[e, _STATIC] == 0:
            continue
        _xform(pose, elem_i[e, _BODY], elem_f[e], elem_i[e, _KIND], w)
        for s in range(n_robot, elem_f.shape[0]):
            v = _pair_lo(w, elem_i[e, _KIND], elem_f[s], elem_i[s, _KIND], tmp, 1.0, -1e300)
            if v < best:
                best = v
    return best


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


# ----------------------------------------------------------------------------- entry points
# Kernel inputs are one 2-D array (numba's call overhead grows with the number of array
# arguments, and 2-D row blocks are views without a reshape: a single state check is a few
# µs), built by :func:`pack` from float and int row blocks:
# Float rows (width NF): elements, chain, groups (4 columns), body sweep weights (6), self-pair
# sweep weights (6) with the pair's sphere radii summed (column 6), one row of parameters, one
# of joint limits, the scene elements' axis-aligned boxes by column (rows lo x, y, z, hi x,
# y, z per NF elements), then the self pairs' one-joint tables end to end.  Int rows (width
# NI): header [n_elem, n_robot, n_bodies, n_pairs, n_groups], elements, chain (4 columns),
# pairs (elements i, j, and for a tabled pair its joint, table offset and number of
# intervals; joint -1 otherwise), groups (body, first and end element).
_P_MARGIN, _P_TOL, _P_EPS, _P_CAP, _P_STATIC, _P_RES, _P_REACH, _P_RADII = 0, 1, 2, 3, 4, 5, 6, 7
"""Parameter row: margin, TOL, EPS_INVALID, spare cap (motion parameter), static clearance,
motion resolution (m), spare reach (m), sweep radii (6, :meth:`World.sweep_radii`)."""
# Work array rows (width ≥ NF, _NSCRATCH, n_pairs, n_scene): counters, scratch, zero rates
# (bodies, pairs), motion rates (bodies, pairs), candidate scene elements of a group, then
# body poses, world elements, element centres (4 rows: x, y, z, in-world flag).
_W_COUNT, _W_TMP, _W_ZB, _W_ZP, _W_MB, _W_MP, _W_CAND, _W_POSE = 0, 1, 2, 3, 4, 5, 6, 7
STATES, MOTIONS, FAST, FALLBACK, COVERED = 0, 1, 2, 3, 4
"""Columns of the counter row (see :class:`ertchd.planners.CheckCounts`)."""
_C_NUND, _C_N, _C_EVAL, _C_OUT = 5, 6, 7, 8
"""More of the counter row: a motion's pending undecided states, its grid size, evaluated
states, and :func:`_classify`'s output (2)."""
COUNT_ROW, PENDING_N = _W_COUNT, _C_NUND
"""For the World: the work array's counter row, and where a PENDING motion's three numbers
(undecided states, grid size, evaluated states) start in it."""
BADSHAPE, PENDING, GRID_FULL = 4, 5, 6
"""Extra codes of the single-call entry points (see :func:`classify_one`,
:func:`check_motion_fast`)."""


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
            return 0, evaluated, n_und
        for g in range(n_new):
            ga[g] = na[g]
            gb[g] = nbb[g]
        n_gaps = n_new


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
    3 (NONFINITE, ``m`` = 0) or 4 (BADSHAPE) when the path is not finite or not (k, 6):
    nothing is counted then.  One call replaces a Python call per motion.
    """
    if path.shape[1] != 6:
        return BADSHAPE
    for r in range(path.shape[0]):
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
