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

Modules (private; this package exports what the World, the benchmarks and the tests use)
    :mod:`._layout`      constants, element / chain / scratch / parameter / work-array columns.
    :mod:`._geometry`    URDF and scene → :class:`CompiledGeometry` (elements, chain, self-pair
                         tables, sweep weights, broadphase groups, static clearance).
    :mod:`._distance`    primitive distance kernels and the pair bounds (steps 2–3).
    :mod:`._gjk`         support function and GJK.
    :mod:`._kinematics`  FK and element rows into the world (step 1).
    :mod:`._classify`    one state's decision and spare (steps 2–6).
    :mod:`._pack`        the kernels' inputs as one array, the work array's layout.
    :mod:`._entry`       batch, single-state, motion and chain entry points; warm-up.
    :mod:`._cache`       numba's on-disk cache keyed by all of these sources.

numba's on-disk cache (``cache=True``) checks only the file that defines a kernel, so a
cached kernel would not be recompiled when something it calls or reads in another of these
modules (a function, a constant of :mod:`._layout`) changes.  The modules are therefore
imported with the cache pointed at a folder named after a digest of all of them
(:func:`._cache.kernel_cache`): after any edit every kernel compiles afresh, once.
"""

from ertchd.world._fast._cache import kernel_cache

with kernel_cache():  # before any kernel is defined: numba binds its cache folder then
    from ertchd.world._fast._entry import (
        check_chain_fast,
        check_motion_fast,
        check_motion_grid,
        classify_batch,
        classify_one,
        compile_seconds,
        grid_size,
        warm_up,
    )
    from ertchd.world._fast._geometry import (
        CompiledGeometry,
        UnsupportedGeometryError,
        compile_geometry,
        static_scene_clearance,
    )
    from ertchd.world._fast._layout import (
        BADSHAPE,
        BOX,
        CAP,
        COUNT_ROW,
        COVERED,
        CURVED_SLACK,
        CYL,
        DELTA,
        EPS_INVALID,
        FALLBACK,
        FAST,
        GRID_FULL,
        INVALID,
        MARGIN,
        MOTION_REACH,
        MOTIONS,
        NCF,
        NF,
        NI,
        NONFINITE,
        PENDING,
        PENDING_N,
        PRECISE,
        STATES,
        TOL,
        UNDECIDED,
        VALID,
    )
    from ertchd.world._fast._pack import pack, work_shape

__all__ = [
    "BADSHAPE", "BOX", "CAP", "COUNT_ROW", "COVERED", "CURVED_SLACK", "CYL", "DELTA",
    "EPS_INVALID", "FALLBACK", "FAST", "GRID_FULL", "INVALID", "MARGIN", "MOTIONS",
    "MOTION_REACH", "NCF", "NF", "NI", "NONFINITE", "PENDING", "PENDING_N", "PRECISE", "STATES",
    "TOL", "UNDECIDED", "VALID", "CompiledGeometry", "UnsupportedGeometryError",
    "check_chain_fast", "check_motion_fast", "check_motion_grid", "classify_batch",
    "classify_one", "compile_geometry", "compile_seconds", "grid_size", "pack",
    "static_scene_clearance", "warm_up", "work_shape",
]
