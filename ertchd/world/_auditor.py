"""The independent dense re-check of paths (:class:`PathAuditor`)."""

from __future__ import annotations

import numpy as np

from ertchd.robot import JOINT_LIMITS
from ertchd.world._pb import pb
from ertchd.world._pybullet_scene import _HELD_IGNORES, _IGNORED_SELF_PAIRS, HELD_OBJECT_LINK
from ertchd.world._spec import SceneSpec
from ertchd.world._world import ConfigurationError, World


class PathAuditor:
    """Independent dense re-check of a path, in a PyBullet client of its own.

    It does not share state or code path with :class:`World`'s fast checker: it queries
    ``getClosestPoints`` link by link (robot links × scene, and every enabled self pair) at
    a finer resolution (2 mm by default).  A path counts only when this auditor accepts it.

    A context manager: ``with PathAuditor(scene) as auditor:`` closes its client on the way
    out (or call :meth:`close`).
    """

    def __init__(self, scene: SceneSpec, resolution: float = 0.002) -> None:
        self._world = World(scene, resolution=resolution, margin=0.0, fast=False)
        w = self._world
        self._links = sorted(i for i in w.link_index.values() if i >= 0)
        ignored = {frozenset((w.link_index[a], w.link_index[b])) for a, b in _IGNORED_SELF_PAIRS}
        if scene.held_object is not None:
            ignored |= {frozenset((HELD_OBJECT_LINK, w.link_index[o])) for o in _HELD_IGNORES}
        parent = {i: i - 1 for i in self._links}
        pairs = []
        for a in [-1, *self._links]:
            for b in self._links:
                if b <= a or parent.get(b) == a or frozenset((a, b)) in ignored:
                    continue
                pairs.append((a, b))
        self._self_pairs = pairs

    def close(self) -> None:
        """Disconnect the auditor's PyBullet client (idempotent)."""
        self._world.close()

    def __enter__(self) -> PathAuditor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _state_ok(self, q: np.ndarray) -> bool:
        w = self._world
        if np.any(q < JOINT_LIMITS[:, 0] - 1e-12) or np.any(q > JOINT_LIMITS[:, 1] + 1e-12):
            return False
        w._set(q)
        cid = w.client
        for i in self._links:
            for p in pb.getClosestPoints(w.robot, w.obstacles, 0.0, linkIndexA=i,
                                         physicsClientId=cid):
                if p[8] < 0.0:
                    return False
        for a, b in self._self_pairs:
            for p in pb.getClosestPoints(w.robot, w.robot, 0.0, linkIndexA=a, linkIndexB=b,
                                         physicsClientId=cid):
                if p[8] < 0.0:
                    return False
        return True

    def is_valid(self, q: np.ndarray) -> bool:
        """Re-check one configuration (the planners' validity protocol)."""
        return self._state_ok(self._world._validate_q(q))

    def check_motion(self, q0: np.ndarray, q1: np.ndarray) -> bool:
        """Re-check the segment q0 → q1 at this auditor's resolution (q0 excluded)."""
        a, b = self._world._validate_q(q0), self._world._validate_q(q1)
        n = self._world.motion_steps(a, b)
        return all(self._state_ok(a + (b - a) * (k / n)) for k in range(1, n + 1))

    def audit(self, path: np.ndarray) -> tuple[bool, int]:
        """Re-check ``path`` (k, 6); returns (valid, index of the first bad segment or -1)."""
        path = np.asarray(path, dtype=float)
        if path.ndim != 2 or path.shape[1] != 6 or not np.all(np.isfinite(path)):
            raise ConfigurationError(f"path must be a finite (k, 6) array, got {path.shape}")
        if not self._state_ok(path[0]):
            return False, 0
        for i, (a, b) in enumerate(zip(path[:-1], path[1:], strict=True)):
            if not self.check_motion(a, b):
                return False, i
        return True, -1
