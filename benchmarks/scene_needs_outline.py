"""Do the scenes need the human's outline?  Straight lines through each task's tight phase (issue 22).

The paper's premise (Fig. 2): the human does not move the hand straight, to avoid the
obstacles.  A scene shows that only if moving straight fails where the task is tight — the
object between its neighbours under the shelf board (shelf: the start), the slot between
the separators (box: the goal), the ring on the rod (hooks: the goal).  Criteria in terms no
planner is tuned to, on every nominal problem and ``--problems`` fresh condition-1 problems
(``problems/validation`` stream):

* the straight **joint-space** line from start to goal (101 points) collides, and where: the
  valid waypoints from the start and from the goal (the tight end's count is what matters);
* the straight **Cartesian** line: TCP position linear, orientation slerped (101 points), IK
  at every point in the problems' family, the branch nearest the previous point's (a jump
  over 0.5 rad, or no IK, ends it as "unreachable"), then the same count.

OMPL RRT-Connect's success at the paper's limits is ``benchmarks/scene_difficulty.py``'s.

    python benchmarks/scene_needs_outline.py --problems 10
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from ertchd.planners import line_experience
from ertchd.robot import fk, ik, ik_family
from ertchd.tasks import PROBLEM_FAMILY, TASK_NAMES, VALIDATION_STREAM, problem_set
from ertchd.world import World

TIGHT_END = {"shelf_pick": "start", "box_place": "goal", "hook_hang": "goal"}
MAX_JUMP = 0.5  # rad between two waypoints of the Cartesian line: larger is a branch change


def cartesian_line(start: np.ndarray, goal: np.ndarray, n: int = 101) -> np.ndarray | None:
    """The joint path of the straight TCP line start → goal (module docstring), or None."""
    t0, t1 = fk(start), fk(goal)
    rots = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([t0[:3, :3], t1[:3, :3]])))
    s = np.linspace(0.0, 1.0, n)
    path = [np.asarray(start, dtype=float)]
    for k in range(1, n):
        T = np.eye(4)
        T[:3, :3] = rots(s[k]).as_matrix()
        T[:3, 3] = (1 - s[k]) * t0[:3, 3] + s[k] * t1[:3, 3]
        cands = np.asarray(ik(T), dtype=float).reshape(-1, 6)
        cands = cands[ik_family(cands) == PROBLEM_FAMILY] if len(cands) else cands
        if not len(cands):
            return None
        q = cands[np.argmin(np.linalg.norm(cands - path[-1], axis=1))]
        if np.max(np.abs(q - path[-1])) > MAX_JUMP:
            return None
        path.append(q)
    path[-1] = np.asarray(goal, dtype=float)
    return np.asarray(path)


def _ends(world: World, path: np.ndarray) -> tuple[int, int]:
    """Valid waypoints from the start and from the goal (len(path) when all are valid)."""
    head = world.valid_prefix(np.ascontiguousarray(path))
    if head == len(path) - 1:
        return len(path), len(path)
    tail = world.valid_prefix(np.ascontiguousarray(path[::-1]))
    return head, tail


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--problems", type=int, default=10, help="fresh condition-1 problems per task")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--tasks", default=",".join(TASK_NAMES))
    a = ap.parse_args()
    print("valid waypoints of 101 from the tight end (median, min-max); 'collides' = the line "
          "has an invalid motion anywhere")
    for task in a.tasks.split(","):
        sets = {"nominal": problem_set(task, "condition2").problems,
                "condition 1": problem_set(task, "condition1", seed=a.seed, n=a.problems,
                                           stream=VALIDATION_STREAM).problems}
        for label, probs in sets.items():
            rows = {"joint": [], "cartesian": []}
            unreachable = 0
            for p in probs:
                with World(p.scene) as w:
                    rows["joint"].append(_ends(w, line_experience(p.start, p.goal)))
                    cart = cartesian_line(p.start, p.goal)
                    if cart is None:
                        unreachable += 1
                    else:
                        rows["cartesian"].append(_ends(w, cart))
            end = TIGHT_END[task]
            parts = []
            for kind, ends in rows.items():
                if not ends:
                    parts.append(f"{kind}: none reachable")
                    continue
                tight = np.array([e[0] if end == "start" else e[1] for e in ends])
                collide = sum(e[0] < 101 for e in ends)
                parts.append(f"{kind} line collides {collide}/{len(ends)}, valid from the {end} "
                             f"{np.median(tight):.0f} ({tight.min()}–{tight.max()})")
            extra = f"; Cartesian line unreachable (IK/branch jump) {unreachable}/{len(probs)}"
            print(f"{task:10s} {label:11s} n={len(probs):2d}: " + "; ".join(parts) + extra)


if __name__ == "__main__":
    main()
