"""Task outlines: the via hand poses a demonstrator moves through, and the shoulder(s).

An :class:`Outline` is a sequence of at least two :class:`Via` poses in the task frame (wrist
position, hand pitch and yaw; see :mod:`ertchd.demo.synthetic._arm` for the direction convention) and
a right-shoulder model:

* **Fixed shoulder** (``Outline.shoulders`` is None): a via's pitch/yaw is a *target* the
  arm gets as close to as it can.
* **Per-via shoulders** (``Outline.shoulders`` (K, 3)): the person leans or steps between
  vias; each via's shoulder is placed to meet its pitch/yaw exactly
  (:func:`ertchd.demo.synthetic._arm.natural_shoulders`), and between vias the shoulder follows the
  same minimum-jerk timing as the wrist.

Per-via options: ``Via.scatter`` scales the trial-to-trial scatter of that via (e.g. 0.1 in a
narrow passage, where a person is careful), ``Via.stop`` makes the hand come to rest there, so
that the segment between two resting vias is a straight line (rest-to-rest minimum jerk), and
``Via.route`` gives the radius of the person's route choice through a passage.

``Outline.held_object`` marks outlines whose vias are poses of the held object in the task
mapping's feature form (the task outlines of :func:`ertchd.demo.task_outline`) rather than of
the wrist (:func:`sample_outline`); see :mod:`ertchd.demo.synthetic._person`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Outline", "Via", "sample_outline"]


@dataclass(frozen=True)
class Via:
    """A via hand pose.

    Attributes
    ----------
    position : numpy.ndarray, shape (3,)
        Wrist position in the task frame (m).
    pitch, yaw : float
        Target hand direction (rad), see :mod:`ertchd.demo.synthetic._arm`.
    scatter : float
        Scale (≥ 0) of the trial-to-trial scatter of this via's position and pose (1 = the
        ``simulate_trials`` defaults; e.g. 0.1 in a narrow passage).
    stop : bool
        The hand comes to rest at this via (rest-to-rest segments on both sides).
    route : float
        Radius (m, ≥ 0) of the person's route choice here: each trial shifts every run of
        consecutive vias with ``route > 0`` by one offset drawn uniformly in the ball of the
        run's smallest radius (one way through a passage, not a zig-zag). 0: no route choice.
    """

    position: np.ndarray
    pitch: float
    yaw: float
    scatter: float = 1.0
    stop: bool = False
    route: float = 0.0

    def __post_init__(self) -> None:
        pos = np.asarray(self.position, dtype=float).reshape(-1)
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            raise ValueError(f"via position must be 3 finite numbers, got {self.position!r}")
        if not (np.isfinite(self.pitch) and np.isfinite(self.yaw)):
            raise ValueError("via pitch and yaw must be finite")
        if not (np.isfinite(self.scatter) and self.scatter >= 0):
            raise ValueError(f"via scatter must be a finite number >= 0, got {self.scatter!r}")
        if not (np.isfinite(self.route) and self.route >= 0):
            raise ValueError(f"via route radius must be a finite number >= 0 m, got {self.route!r}")
        object.__setattr__(self, "route", float(self.route))
        object.__setattr__(self, "position", pos)
        object.__setattr__(self, "pitch", float(self.pitch))
        object.__setattr__(self, "yaw", float(self.yaw))
        object.__setattr__(self, "scatter", float(self.scatter))
        object.__setattr__(self, "stop", bool(self.stop))


@dataclass(frozen=True)
class Outline:
    """A task outline: via hand poses and the right-shoulder position(s).

    Attributes
    ----------
    vias : tuple[Via, ...]
        At least two via poses, visited in order.
    shoulder : numpy.ndarray, shape (3,)
        Right-shoulder position in the task frame (m); the body faces +x. With per-via
        ``shoulders`` it is only the body's reference position (where renderers draw the
        static torso).
    name : str
    shoulders : numpy.ndarray, shape (K, 3), optional
        Per-via shoulder positions (the person leans or steps between vias). Each gives the
        direction from the via's exact elbow (``wrist − forearm · d(pitch, yaw)``) to the
        shoulder; the trial's shoulder is placed one upper-arm length along it, so the via's
        pitch/yaw is met exactly. See :func:`ertchd.demo.synthetic._arm.natural_shoulders`.
    held_object : bool
        The vias are poses of the held object in the task mapping's feature form (the task
        outlines): :func:`ertchd.demo.simulate_trials`' default demonstrator is then a person drawn from
        the seed, whose own grasp and wrist posture the mapping does not know. False (plain
        wrist outlines): the default demonstrator is the nominal ``Person()``, whose forearm
        follows the vias.
    """

    vias: tuple[Via, ...]
    shoulder: np.ndarray
    name: str = ""
    shoulders: np.ndarray | None = None
    held_object: bool = False

    def __post_init__(self) -> None:
        vias = tuple(v if isinstance(v, Via) else Via(*v) for v in self.vias)
        if len(vias) < 2:
            raise ValueError("an outline needs at least two vias")
        sh = np.asarray(self.shoulder, dtype=float).reshape(-1)
        if sh.shape != (3,) or not np.all(np.isfinite(sh)):
            raise ValueError("shoulder must be 3 finite numbers")
        object.__setattr__(self, "vias", vias)
        object.__setattr__(self, "shoulder", sh)
        object.__setattr__(self, "held_object", bool(self.held_object))
        if self.shoulders is not None:
            shs = np.asarray(self.shoulders, dtype=float)
            if shs.shape != (len(vias), 3) or not np.all(np.isfinite(shs)):
                raise ValueError(f"shoulders must be a finite ({len(vias)}, 3) array, got shape {shs.shape}")
            shs = shs.copy()
            shs.setflags(write=False)
            object.__setattr__(self, "shoulders", shs)

    @classmethod
    def from_arrays(
        cls,
        positions: np.ndarray,
        pitch: Sequence[float],
        yaw: Sequence[float],
        shoulder: np.ndarray,
        name: str = "",
        *,
        shoulders: np.ndarray | None = None,
        scatter: Sequence[float] | None = None,
        stop: Sequence[bool] | None = None,
        route: Sequence[float] | None = None,
        held_object: bool = False,
    ) -> Outline:
        """Build from positions (K, 3), pitch (K,), yaw (K,), shoulder (3,) and optionally
        per-via shoulders (K, 3), scatter scales (K,), rest flags (K,) and route radii (K,)."""
        positions = np.asarray(positions, float)
        k = len(positions)
        sc = np.ones(k) if scatter is None else np.asarray(scatter, float)
        st = np.zeros(k, bool) if stop is None else np.asarray(stop, bool)
        rt = np.zeros(k) if route is None else np.asarray(route, float)
        vias = tuple(
            Via(p, a, b, float(c), bool(s), float(r))
            for p, a, b, c, s, r in zip(positions, pitch, yaw, sc, st, rt, strict=True)
        )
        return cls(vias, shoulder, name, shoulders, held_object)

    @property
    def positions(self) -> np.ndarray:
        """Via wrist positions, shape (K, 3)."""
        return np.stack([v.position for v in self.vias])

    @property
    def pitches(self) -> np.ndarray:
        """Via pitch targets, shape (K,)."""
        return np.array([v.pitch for v in self.vias])

    @property
    def yaws(self) -> np.ndarray:
        """Via yaw targets, shape (K,)."""
        return np.array([v.yaw for v in self.vias])

    @property
    def scatters(self) -> np.ndarray:
        """Per-via scatter scales, shape (K,)."""
        return np.array([v.scatter for v in self.vias])

    @property
    def stops(self) -> np.ndarray:
        """Per-via rest flags, shape (K,)."""
        return np.array([v.stop for v in self.vias], bool)

    @property
    def routes(self) -> np.ndarray:
        """Per-via route-choice radii (m), shape (K,)."""
        return np.array([v.route for v in self.vias])

    def route_runs(self) -> list[np.ndarray]:
        """Index arrays of the runs of consecutive vias with a route choice (``route > 0``).

        Each run shares one offset per trial (see :attr:`Via.route`).
        """
        on = self.routes > 0
        edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(int), [0]])))
        return [np.arange(a, b) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def sample_outline() -> Outline:
    """A shelf-pick-like outline (task 1 of the paper) for examples, tests and benchmarks.

    Reach forward to an object on a shelf at chest height, tilt it toward the body, lift it
    diagonally up and back, then move it down to the desk on the left-front.
    """
    return Outline(
        vias=(
            Via((0.50, -0.12, 1.20), 0.07, 0.15),
            Via((0.42, -0.12, 1.28), -0.35, 0.35),
            Via((0.30, -0.04, 1.42), -0.95, 0.60),
            Via((0.36, 0.10, 1.08), 0.55, 0.65),
        ),
        shoulder=(0.0, -0.19, 1.40),
        name="shelf-pick",
    )
