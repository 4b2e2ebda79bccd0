"""Minimum-jerk timing of the demonstrator's motion between vias.

Every segment between two vias is a minimum-jerk quintic (:func:`min_jerk`). The hand passes
through interior vias with the mean of the adjacent segments' velocities, or comes to rest at
vias marked ``stop`` (``Via.stop``), so that the segment between two resting vias is a straight
line (rest-to-rest minimum jerk). A person's timing habits (``Person.phase_skew`` /
``phase_jitter``) re-time each segment without changing its path (``phase_warp``): at the
segment's half time its phase is that much ahead or behind, the peak speed early or late.
"""

from __future__ import annotations

import numpy as np

__all__ = ["PHASE_WARP_LIMIT", "min_jerk", "stop_mask"]

PHASE_WARP_LIMIT = 0.29
"""Largest ``|phase_warp|`` :func:`min_jerk` accepts: below 1 / max |d/ds 64 s³(1−s)³| ≈ 0.291
the warped time still runs forward."""


def stop_mask(stop_at_vias: bool | np.ndarray, k: int) -> np.ndarray:
    """Boolean rest mask, shape (k,), from a bool (all or no knots) or a per-knot mask (k,).

    Raises
    ------
    ValueError
        A mask whose length is not ``k``.
    """
    if np.ndim(stop_at_vias) == 0:
        return np.full(k, bool(stop_at_vias))
    m = np.asarray(stop_at_vias, bool).reshape(-1)
    if m.size != k:
        raise ValueError(f"stop mask has {m.size} entries for {k} vias")
    return m


def min_jerk(
    knot_times: np.ndarray,
    knots: np.ndarray,
    t: np.ndarray,
    *,
    stop_at_vias: bool | np.ndarray = False,
    phase_warp: np.ndarray | None = None,
) -> np.ndarray:
    """Piecewise minimum-jerk (quintic) interpolation through knots.

    Each segment is the minimum-jerk quintic for its boundary position, velocity and zero
    acceleration. End velocities are 0; interior velocities are the mean of the adjacent
    segments' mean velocities, or 0 at knots where ``stop_at_vias`` holds (rest-to-rest: a
    segment between two resting knots is a straight line in knot space, traversed with the
    minimum-jerk profile, without overshoot).

    ``phase_warp`` re-times each segment without changing its path: the segment's normalised
    time s is replaced by ``s + a · 64 s³ (1 − s)³``, which keeps s, ds and d²s at both ends
    (so positions, velocities and zero accelerations at the knots are kept) and puts the
    phase at half time ``a`` ahead (a > 0: the peak speed comes early; a < 0: late).

    Parameters
    ----------
    knot_times : numpy.ndarray, shape (K,)
        Strictly increasing.
    knots : numpy.ndarray, shape (K, D)
    t : numpy.ndarray, shape (N,)
        Query times; clamped to [knot_times[0], knot_times[-1]].
    stop_at_vias : bool or numpy.ndarray, shape (K,) of bool
        Rest at every interior knot (True), at none (False) or at the masked ones.
    phase_warp : numpy.ndarray, shape (K - 1,), optional
        Per-segment warp ``a``, each within ±:data:`PHASE_WARP_LIMIT` (time keeps running
        forward); default none.

    Returns
    -------
    numpy.ndarray, shape (N, D)
    """
    tk = np.asarray(knot_times, float)
    p = np.asarray(knots, float).reshape(tk.size, -1)
    seg_t = np.diff(tk)
    vel = np.zeros_like(p)
    stop = stop_mask(stop_at_vias, tk.size)
    if not stop.all() and tk.size > 2:
        mean_v = np.diff(p, axis=0) / seg_t[:, None]
        vel[1:-1] = 0.5 * (mean_v[:-1] + mean_v[1:])
        vel[stop] = 0.0
    t = np.clip(np.asarray(t, float).reshape(-1), tk[0], tk[-1])
    k = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, tk.size - 2)
    big_t = seg_t[k][:, None]
    s = ((t - tk[k])[:, None]) / big_t
    if phase_warp is not None:
        warp = np.asarray(phase_warp, float).reshape(-1)
        if warp.size != tk.size - 1 or not np.all(np.abs(warp) < PHASE_WARP_LIMIT):
            raise ValueError(f"phase_warp must be {tk.size - 1} values within ±{PHASE_WARP_LIMIT}, "
                             f"got {warp}")
        s = s + warp[k][:, None] * 64.0 * (s * (1.0 - s)) ** 3
    s3, s4, s5 = s**3, s**4, s**5
    h0 = 1 - 10 * s3 + 15 * s4 - 6 * s5
    h1 = s - 6 * s3 + 8 * s4 - 3 * s5
    h3 = 10 * s3 - 15 * s4 + 6 * s5
    h4 = -4 * s3 + 7 * s4 - 3 * s5
    return h0 * p[k] + h1 * big_t * vel[k] + h3 * p[k + 1] + h4 * big_t * vel[k + 1]
