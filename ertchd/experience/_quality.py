"""How clean an experience database is in joint space (issue 22: experiences as an output).

ERTC maps an experience onto a query by a translation plus a linear ramp and grows its trees
along it, so what matters is the experience's *shape in joint space*: a path that travels
far more than the straight line between its own endpoints, or turns the wrist's first and
last joints against each other, hands ERTC micro-experiences that take big joint steps.  Per
experience (paths of shape (m, N, 6), the Elfin 5's joints q1..q6):

* ``length`` — joint-space length ``sum_k |q[k+1] - q[k]|`` (rad);
* ``straight`` — ``|q[N-1] - q[0]|``, the straight line between the path's own endpoints;
* ``length_ratio`` — ``length / straight`` (1 for a straight line; inf for a closed path);
* ``travel`` (m, 6) — ``sum_k |dq_j|`` per joint;
* ``min_abs_q5`` — the closest approach to the spherical wrist's singularity (q5 = 0: axes 4
  and 6 align, and a small change of the tool's direction can turn q4 and q6 by radians);
* ``counter_rotation`` — ``sum_k min(|dq4|, |dq6|)`` over the steps where q4 and q6 turn in
  opposite directions (rad): the wrist turning against itself, the signature of passing near
  that singularity with the roll held fixed;
* ``head_step`` — joint-space length of the first ``HEAD`` steps: what a micro-experience
  leaving the start moves (the problems' starts are the tight ones).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["HEAD", "experience_quality", "quality_summary"]

HEAD = 10
"""Steps from the start that `head_step` covers: ERTC's longest micro-experience (10 % of 100)."""


def experience_quality(paths: ArrayLike) -> dict[str, NDArray[np.float64]]:
    """Per-experience joint-space measures (module docstring).

    Parameters
    ----------
    paths : array_like, shape (m, N, 6)

    Returns
    -------
    dict
        ``length``, ``straight``, ``length_ratio``, ``min_abs_q5``, ``counter_rotation``,
        ``head_step``: shape (m,); ``travel``: shape (m, 6).
    """
    p = np.asarray(paths, dtype=float)
    if p.ndim != 3 or p.shape[1] < 2 or p.shape[2] != 6:
        raise ValueError(f"paths must have shape (m, N >= 2, 6), got {p.shape}")
    d = np.diff(p, axis=1)
    steps = np.linalg.norm(d, axis=2)
    length = steps.sum(axis=1)
    straight = np.linalg.norm(p[:, -1] - p[:, 0], axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(straight > 0, length / np.where(straight > 0, straight, 1.0),
                         np.where(length > 0, np.inf, 1.0))
    dq4, dq6 = d[:, :, 3], d[:, :, 5]
    opposite = np.sign(dq4) * np.sign(dq6) < 0
    counter = np.where(opposite, np.minimum(np.abs(dq4), np.abs(dq6)), 0.0).sum(axis=1)
    return {
        "length": length,
        "straight": straight,
        "length_ratio": ratio,
        "travel": np.abs(d).sum(axis=1),
        "min_abs_q5": np.abs(p[:, :, 4]).min(axis=1),
        "counter_rotation": counter,
        "head_step": steps[:, :HEAD].sum(axis=1),
    }


def quality_summary(paths: ArrayLike) -> dict[str, Any]:
    """Medians of `experience_quality` over a database, as plain JSON-able numbers.

    Returns
    -------
    dict
        ``experiences``, ``median_length``, ``median_straight``, ``median_length_ratio``,
        ``median_travel`` (6 values, q1..q6), ``median_min_abs_q5``,
        ``median_counter_rotation``, ``median_head_step`` (rad; ``HEAD`` steps) and
        ``length_ratio_p90``.
    """
    q = experience_quality(paths)
    med = {k: float(np.median(v)) for k, v in q.items() if v.ndim == 1}
    return {
        "experiences": int(len(q["length"])),
        **{f"median_{k}": round(v, 4) for k, v in med.items()},
        "median_travel": [round(float(x), 4) for x in np.median(q["travel"], axis=0)],
        "length_ratio_p90": round(float(np.percentile(q["length_ratio"], 90)), 4),
        "head_steps": HEAD,
    }
