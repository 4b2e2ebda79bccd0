"""Constants and array layouts of the fast path: element, chain, scratch, parameter, work-array
and counter columns, status codes."""

from __future__ import annotations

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
