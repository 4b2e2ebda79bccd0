"""Collision-checking throughput of the World on one core.

For each task's nominal scene: configuration checks per second on free and on colliding
configurations (uniform random samples sorted by outcome), and motion-validation throughput
(random short segments from free configurations: motions/s and state checks/s inside them).
The baseline measured in the same run is the raw PyBullet cost of the same calls (joint reset,
closest points to the scene, self-collision pass) without the World's Python logic, to show
how close the World's check is to it.

    python benchmarks/collision_throughput.py

Target (issue 2): ≥ 40,000 configuration checks/s on free configurations.
"""

from __future__ import annotations

import time

import numpy as np
import pybullet as pb

from ertchd.robot import JOINT_LIMITS
from ertchd.tasks import TASK_NAMES, build_scene
from ertchd.world import World


def rate(fn, items) -> float:
    t0 = time.perf_counter()
    for it in items:
        fn(it)
    return len(items) / (time.perf_counter() - t0)


def main(n: int = 4000, seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    lo, hi = JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1]
    print(f"{'task':10s} {'free/s':>9s} {'coll/s':>9s} {'raw/s':>9s} {'free/raw':>8s} "
          f"{'motions/s':>10s} {'states/s in motions':>20s}")
    for task in TASK_NAMES:
        with World(build_scene(task, 0)) as w:
            qs = rng.uniform(lo, hi, (n, 6))
            ok = w.are_valid(qs)
            free, coll = qs[ok][:2000], qs[~ok][:2000]
            free_lists = [q.tolist() for q in free]
            r_free = rate(w.is_valid, free)
            r_coll = rate(w.is_valid, coll)

            joints, margin = list(range(6)), w.margin

            def raw(q, w=w, joints=joints, margin=margin):
                # The PyBullet calls of one check, without any of the World's Python logic.
                pb.resetJointStatesMultiDof(w.robot, joints, [[x] for x in q],
                                            physicsClientId=w.client)
                pb.getClosestPoints(w.robot, w.obstacles, margin, physicsClientId=w.client)
                pb.performCollisionDetection(physicsClientId=w.client)
                pb.getContactPoints(bodyA=w.robot, physicsClientId=w.client)

            r_raw = rate(raw, free_lists)
            segs = [(q, np.clip(q + rng.normal(0, 0.05, 6), lo, hi)) for q in free[:500]]
            w.counters.reset()
            t0 = time.perf_counter()
            for a, b in segs:
                w.check_motion(a, b)
            dt = time.perf_counter() - t0
            print(f"{task:10s} {r_free:9.0f} {r_coll:9.0f} {r_raw:9.0f} {r_free / r_raw:8.2f} "
                  f"{len(segs) / dt:10.0f} {w.counters.states / dt:20.0f}")


if __name__ == "__main__":
    main()
