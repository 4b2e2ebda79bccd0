"""The built-in tasks in the paper's order, and the lookups every layer above uses."""

from __future__ import annotations

import numpy as np

from ertchd.tasks import box_place, hook_hang, shelf_pick
from ertchd.tasks._def import TaskDef
from ertchd.world import SceneSpec, SceneSpecError

TASKS: dict[str, TaskDef] = {m.TASK.name: m.TASK for m in (shelf_pick, box_place, hook_hang)}
"""The paper's three tasks by name (task 1, 2, 3)."""
TASK_NAMES: tuple[str, ...] = tuple(TASKS)
"""Task names in the paper's order; a task's position here keys its seed streams."""


def get_task(name: str | TaskDef) -> TaskDef:
    """The task called ``name``; a clear error lists the known ones.  A :class:`TaskDef`
    (e.g. a user's scene, :meth:`TaskDef.from_scene`) is returned as it is."""
    if isinstance(name, TaskDef):
        return name
    try:
        return TASKS[name]
    except (KeyError, TypeError):
        raise SceneSpecError(f"unknown task {name!r}; choose one of {', '.join(TASKS)}") from None


def build_scene(task: str | TaskDef, target: int, offset: np.ndarray | None = None,
                simplified: bool = False) -> SceneSpec:
    """The scene of ``task`` (a name or a :class:`TaskDef`, e.g. a user's scene) for
    ``target``, its furniture displaced by ``offset`` (3,) m, optionally the ERTC-RRTC
    simplified variant (without the shapes tagged ``simplified_tag``)."""
    tdef = get_task(task)
    spec = tdef.build(int(target) if isinstance(target, np.integer) else target)
    if simplified:
        tag = tdef.simplified_tag
        try:
            spec = spec.without(tag, "simplified")
        except SceneSpecError:
            if tdef.scene is None:
                raise
            raise SceneSpecError(f"scene {tdef.scene.name!r} has no shapes tagged {tag!r}, so "
                                 f"ERTC-RRTC's simplified {tdef.name} scene would be the full one; "
                                 f"add \"{tag}\" to the tags of the shapes it leaves out") from None
    if offset is not None:
        spec = spec.moved(np.asarray(offset, dtype=float))
    return spec
