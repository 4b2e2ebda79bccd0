"""Task 1 of the paper (§IV, Fig. 7): pick an object from a crowded shelf and put it on a desk.

A shelf (front edge x = 0.55 m) with a 3 cm lip; six 12 cm tall objects in the front row,
3.5 cm apart, a back row behind them, and a board 5.5 cm above the held object.  The robot
holds the target at its place; it must lift it over the lip, tilt it toward itself and pull
it out diagonally under the board above; the goal is 25 cm above the desk on its left.  The
ERTC-RRTC simplified scene drops the ``lined_up`` objects.  Frames and tool conventions:
:mod:`ertchd.tasks._def`.
"""

from __future__ import annotations

import numpy as np

from ertchd.tasks._def import (
    DARK_WOOD,
    HELD_COLOUR,
    OBJECT_COLOURS,
    WHITE,
    WOOD,
    TaskDef,
    Via,
    check_target,
    floor,
)
from ertchd.world import HeldObject, SceneSpec, Shape, box

SHELF_FRONT = 0.55
SHELF_DEPTH = 0.32
SHELF_HALF_WIDTH = 0.40
BOARD_TOP = 0.40
BOARD_T = 0.02
LIP_H = 0.03
OBJ_DEPTH, OBJ_WIDTH, OBJ_HEIGHT = 0.06, 0.05, 0.12
OBJ_GAP = 0.035
OBJ_FRONT = SHELF_FRONT + 0.03
LIFT_CLEARANCE = 0.003
HEADROOM = 0.055
GRASP_ABOVE_CENTRE = 0.025
"""The gripper holds the shelf object 2.5 cm above its middle: with the Elfin 5's flange disc
(r 4.3 cm) and J6 column (r 4.5 cm) only 7.5–23 cm behind the TCP, a grasp at the middle puts
the wrist 1 cm into the 3 cm lip; a person also takes a tall object above its middle."""
DESK_TOP = 0.30
DESK_CENTRE = (0.10, 0.65)


BACK_OBJECT_SHIFT = 0.0425
"""Lateral shift (m) of the back row from the front objects: half their pitch."""


def shelf_object_y(target: int, gap: float = OBJ_GAP) -> float:
    """Lateral position (m) of front object ``target`` with ``gap`` between objects."""
    return (target - 2.5) * (OBJ_WIDTH + gap)


def shelf_scene(target: int | None, half_width: float = SHELF_HALF_WIDTH, gap: float = OBJ_GAP,
                back_shift: float = BACK_OBJECT_SHIFT) -> SceneSpec:
    """The shelf scene with ``target``'s object in the hand (None: every object on the shelf).

    ``half_width`` (m) is half the shelf's inner width, ``gap`` (m) the space between the
    front objects and ``back_shift`` (m) the back row's offset from them; the defaults are
    the built-in task's (``datasets/scenes/make_shelf_wide.py`` builds a wider shelf).
    """
    if target is not None:
        check_target("shelf_pick", target, 6)
    x0, x1 = SHELF_FRONT, SHELF_FRONT + SHELF_DEPTH
    xc = (x0 + x1) / 2
    upper_bottom = BOARD_TOP + LIFT_CLEARANCE + OBJ_HEIGHT + HEADROOM
    shapes = [floor()]
    for side in (-1, 1):
        shapes.append(box(f"shelf_side_{'l' if side > 0 else 'r'}", (SHELF_DEPTH, 0.02, 1.10),
                          (xc, side * (half_width + 0.01), 0.55), WOOD))
    shapes.append(box("shelf_back", (0.02, 2 * half_width, 1.10), (x1 + 0.01, 0.0, 0.55),
                      DARK_WOOD))
    for name, top in (("board_bottom", 0.10), ("board_target", BOARD_TOP),
                      ("board_above", upper_bottom + BOARD_T), ("board_top", 1.10)):
        shapes.append(box(f"shelf_{name}", (SHELF_DEPTH, 2 * half_width, BOARD_T),
                          (xc, 0.0, top - BOARD_T / 2), WOOD))
    shapes.append(box("shelf_lip", (0.02, 2 * half_width, LIP_H),
                      (x0 + 0.01, 0.0, BOARD_TOP + LIP_H / 2), DARK_WOOD))
    for i in range(6):
        if i == target:
            continue
        shapes.append(box(f"object_{i}", (OBJ_DEPTH, OBJ_WIDTH, OBJ_HEIGHT),
                          (OBJ_FRONT + OBJ_DEPTH / 2, shelf_object_y(i, gap), BOARD_TOP + OBJ_HEIGHT / 2),
                          OBJECT_COLOURS[i], tags=("lined_up",)))
    back_h = upper_bottom - BOARD_TOP - 0.02
    for i in range(5):
        shapes.append(box(f"back_object_{i}", (0.07, 0.06, back_h),
                          (OBJ_FRONT + OBJ_DEPTH + 0.05 + 0.035, shelf_object_y(i, gap) + back_shift,
                           BOARD_TOP + back_h / 2), (0.5, 0.5, 0.55, 1.0), tags=("lined_up",)))
    # Desk on the robot's left (does not move in condition 1): top plate and four legs.
    dx, dy = DESK_CENTRE
    shapes.append(box("desk_top", (0.50, 0.45, 0.03), (dx, dy, DESK_TOP - 0.015), WHITE,
                      movable=False))
    for sx in (-1, 1):
        for sy in (-1, 1):
            shapes.append(box(f"desk_leg_{sx:+d}{sy:+d}", (0.04, 0.04, DESK_TOP - 0.03),
                              (dx + sx * 0.22, dy + sy * 0.19, (DESK_TOP - 0.03) / 2), WHITE,
                              movable=False))
    held = HeldObject("shelf_object", (
        # Tool x points down at pitch 0: the object's middle lies GRASP_ABOVE_CENTRE along +x.
        Shape("body", "box", (OBJ_HEIGHT, OBJ_WIDTH, OBJ_DEPTH), (GRASP_ABOVE_CENTRE, 0.0, 0.0),
              rgba=HELD_COLOUR, movable=False),))
    return SceneSpec(f"shelf_pick/{target}", "shelf_pick", tuple(shapes), held,
                     meta={"target": target})


def _shelf(target: int) -> SceneSpec:
    check_target("shelf_pick", target, 6)
    return shelf_scene(target)


def shelf_outline(target: int, gap: float = OBJ_GAP) -> list[Via]:
    """The shelf task's via poses for ``target`` with ``gap`` between the front objects."""
    y = shelf_object_y(target, gap)
    x = OBJ_FRONT + OBJ_DEPTH / 2
    z = BOARD_TOP + LIFT_CLEARANCE + OBJ_HEIGHT / 2 + GRASP_ABOVE_CENTRE
    dx, dy = DESK_CENTRE
    return [
        Via((x, y, z), 0.0, 0.0),
        Via((x, y, z + 0.040), -0.10, 0.0),          # lift off, tilt the top toward the body
        Via((x - 0.06, y, z + 0.045), -0.10, 0.0),   # over the lip, 7 mm under the board above
        Via((x - 0.13, y, z + 0.045), -0.10, 0.0),   # out of the shelf
        Via((x - 0.22, y, z + 0.10), 0.0, 0.0),      # and up, clear of the shelf
        Via((0.30, 0.35, 0.60), 0.0, 0.9, attached=False),               # toward the desk
        Via((dx, dy, DESK_TOP + 0.25), 0.0, np.pi / 2, attached=False),  # above its centre
    ]


TASK = TaskDef("shelf_pick", n_targets=6, time_limit=60.0, build=_shelf, outline=shelf_outline,
               simplified_tag="lined_up", pitch_offset=0.0, demo_trials=10,
               demo_durations=(3.0, 5.0))
"""Level forearm and level tool (pitch offset 0); 6 targets × 10 demonstrations of 3–5 s."""
