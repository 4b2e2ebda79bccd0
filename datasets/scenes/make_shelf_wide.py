"""Write ``shelf_wide.json``: the shelf task's scene with a shelf 20 cm wider.

The built-in shelf builder (:func:`ertchd.tasks.shelf_pick.shelf_scene`) with the inner width
0.80 → 1.00 m; the six front objects keep their size and are spread over the wider board
(their pitch scaled by the same 1.25, so the gaps between them grow from 3.5 to 5.6 cm), the
back row shifts with them by half a pitch.  Target ``t`` holds object ``t``: it is ``absent``
from that target's scene, and its start/goal poses are the built-in outline's for the new
object positions (start attached to the shelf, goal above the fixed desk).  The desk, the
held object and the tags (``lined_up`` for ERTC-RRTC's simplified scene) are the built-in's.

Run from the repository root::

    python datasets/scenes/make_shelf_wide.py   # writes ertchd/tasks/scenes/shelf_wide.json

It then loads the file back with :func:`ertchd.tasks.load_scene_file`, which checks every
target in PyBullet (reachable, collision-free, furniture clear of the robot's base).
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

from ertchd.tasks import UserTarget, load_scene_file, scene_with_targets
from ertchd.tasks.shelf_pick import OBJ_GAP, OBJ_WIDTH, SHELF_HALF_WIDTH, shelf_outline, shelf_scene

WIDER = 0.20
"""Extra inner width of the shelf (m)."""


def make(out: Path) -> Path:
    half = SHELF_HALF_WIDTH + WIDER / 2
    pitch = (OBJ_WIDTH + OBJ_GAP) * half / SHELF_HALF_WIDTH
    gap = pitch - OBJ_WIDTH
    scene = shelf_scene(None, half_width=half, gap=gap, back_shift=pitch / 2)
    targets = []
    for t in range(6):
        outline = shelf_outline(t, gap=gap)
        targets.append(UserTarget(outline[0], outline[-1], absent=(f"object_{t}",)))
    spec = replace(scene, name="shelf_wide", meta={
        "description": f"shelf_pick with a shelf {WIDER * 100:.0f} cm wider (inner width "
                       f"{2 * half:.2f} m) and its objects {gap * 100:.1f} cm apart; written "
                       "by datasets/scenes/make_shelf_wide.py"})
    spec = scene_with_targets(spec, targets)
    tmp = out.with_name(f".{out.name}.tmp")
    tmp.write_text(spec.to_json() + "\n")
    tmp.replace(out)
    return out


if __name__ == "__main__":
    # the scene ships with the package (ertchd/tasks/scenes/); datasets/scenes/shelf_wide.json links to it
    shipped = Path(__file__).resolve().parents[2] / "ertchd" / "tasks" / "scenes" / "shelf_wide.json"
    path = make(Path(sys.argv[1]) if len(sys.argv) > 1 else shipped)
    tdef = load_scene_file(path)
    print(f"{path}: {len(tdef.scene.shapes)} shapes, {tdef.n_targets} targets of task {tdef.name}, "
          "all reachable and collision-free")
