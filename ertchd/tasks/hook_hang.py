"""Task 3 of the paper (§IV, Fig. 7): hang a frame with a hole on one of seven wall hooks.

A wall with seven hooks (Ø 16 mm rods, 15 cm long, with a 4.5 cm vertical tip).  The robot
holds a frame with a 36 × 75 mm hole on a handle; threading it over the tip leaves 10 mm
laterally and 7–15 mm vertically.  The ERTC-RRTC simplified scene drops the ``hook_tip``
cylinders.  Frames: :mod:`ertchd.tasks._def`.
"""

from __future__ import annotations

from ertchd.tasks._def import HELD_COLOUR, METAL, WHITE, TaskDef, Via, check_target, floor
from ertchd.world import HeldObject, SceneSpec, Shape, box, cylinder

WALL_X = 0.82
HOOK_Z = 0.45
HOOK_PITCH = 0.12
ROD_R = 0.008
ROD_LEN = 0.15
TIP_LEN = 0.045
HOLE_W, HOLE_H, BAR = 0.036, 0.075, 0.012
HOLE_BOTTOM_ABOVE_TCP = 0.102


def hook_y(target: int) -> float:
    return (target - 3) * HOOK_PITCH


def _hook(target: int) -> SceneSpec:
    check_target("hook_hang", target, 7)
    shapes = [floor(), box("wall", (0.02, 1.40, 1.30), (WALL_X + 0.01, 0.0, 0.65), WHITE)]
    tip_x = WALL_X - ROD_LEN + ROD_R
    for j in range(7):
        y = hook_y(j)
        shapes.append(cylinder(f"hook_{j}_rod", ROD_R, ROD_LEN, (WALL_X - ROD_LEN / 2, y, HOOK_Z),
                               axis="x", rgba=METAL))
        shapes.append(cylinder(f"hook_{j}_tip", ROD_R, TIP_LEN,
                               (tip_x, y, HOOK_Z + TIP_LEN / 2), axis="z", rgba=METAL,
                               tags=("hook_tip",)))
    # Frame with a hole on a handle; TCP frame: x = down at the start pose, z = approach.
    up = -1.0
    zc = -0.005
    hole_mid = HOLE_BOTTOM_ABOVE_TCP + HOLE_H / 2
    ring = (
        Shape("handle", "box", (0.115, 0.05, 0.05), (up * 0.0325, 0.0, zc), rgba=HELD_COLOUR),
        Shape("bar_bottom", "box", (BAR, HOLE_W + 2 * BAR, BAR),
              (up * (HOLE_BOTTOM_ABOVE_TCP - BAR / 2), 0.0, zc), rgba=HELD_COLOUR),
        Shape("bar_top", "box", (BAR, HOLE_W + 2 * BAR, BAR),
              (up * (HOLE_BOTTOM_ABOVE_TCP + HOLE_H + BAR / 2), 0.0, zc), rgba=HELD_COLOUR),
        Shape("bar_left", "box", (HOLE_H, BAR, BAR), (up * hole_mid, HOLE_W / 2 + BAR / 2, zc),
              rgba=HELD_COLOUR),
        Shape("bar_right", "box", (HOLE_H, BAR, BAR), (up * hole_mid, -HOLE_W / 2 - BAR / 2, zc),
              rgba=HELD_COLOUR),
    )
    return SceneSpec(f"hook_hang/{target}", "hook_hang", tuple(shapes),
                     HeldObject("ring", ring), meta={"target": target})


def _hook_outline(target: int) -> list[Via]:
    y = hook_y(target)
    tip_x = WALL_X - ROD_LEN + ROD_R
    z_thread = HOOK_Z - 0.121     # tip and rod inside the hole with 7–15 mm to spare
    z_hang = HOOK_Z + ROD_R + 0.007 - (HOLE_BOTTOM_ABOVE_TCP + HOLE_H)
    x_goal = WALL_X - 0.055
    return [
        Via((tip_x - 0.10, 0.0, HOOK_Z - 0.10), 0.0, 0.0),
        Via((tip_x - 0.08, y, z_thread), 0.0, 0.0),      # in front of the hook, aligned
        Via((tip_x - 0.02, y, z_thread), 0.0, 0.0),
        Via((tip_x + 0.03, y, z_thread), 0.0, 0.0),      # threaded over the tip
        Via((x_goal, y, z_thread), 0.0, 0.0),
        Via((x_goal, y, z_hang), 0.0, 0.0),              # hung on the rod
    ]


TASK = TaskDef("hook_hang", n_targets=7, time_limit=60.0, build=_hook, outline=_hook_outline,
               simplified_tag="hook_tip", pitch_offset=0.0, demo_trials=10,
               demo_durations=(3.0, 5.0))
"""Level forearm and level tool (pitch offset 0); 7 targets × 10 demonstrations of 3–5 s."""
