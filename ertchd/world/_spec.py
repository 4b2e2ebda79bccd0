"""Declarative, serialisable scene descriptions.

A :class:`SceneSpec` is plain data: primitive shapes (boxes, cylinders) placed in the robot's
base frame, an optional :class:`HeldObject` rigidly attached to the TCP, and the offset that
moves the task's furniture in condition 1.  It round-trips through JSON
(:meth:`SceneSpec.to_json` / :meth:`SceneSpec.from_json`) and is what the
:class:`~ertchd.world.World` builds in PyBullet.  Quaternions are xyzw (PyBullet's and
Rerun's order).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from ertchd.world._scene_schema import check_scene_dict

SPEC_VERSION = 1


class SceneSpecError(ValueError):
    """A scene description is malformed (the message names the field)."""


def spec_vector(value: Any, n: int, what: str) -> tuple[float, ...]:
    """``n`` finite numbers of a scene description, e.g. a position or a quaternion.

    Parameters
    ----------
    value : array_like, shape (n,)
        Anything numpy reads as ``n`` floats (a list from JSON, a tuple, an array).
    n : int
        How many numbers are expected.
    what : str
        The field, for the message (e.g. ``"shape 'desk' size"``).

    Returns
    -------
    tuple of float, length n

    Raises
    ------
    SceneSpecError
        Not numbers, the wrong count, NaN or infinity; the message names ``what``.
    """
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise SceneSpecError(f"{what}: expected {n} numbers, got {value!r}") from exc
    if arr.shape != (n,):
        raise SceneSpecError(f"{what}: expected {n} numbers, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise SceneSpecError(f"{what}: contains NaN or infinite values")
    return tuple(float(x) for x in arr)


@dataclass(frozen=True)
class Shape:
    """One primitive: ``kind`` "box" (``size`` = full extents x, y, z) or "cylinder"
    (``size`` = radius, length along its local z, unused)."""

    name: str
    kind: str
    size: tuple[float, float, float]
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quaternion_xyzw: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    rgba: tuple[float, float, float, float] = (0.7, 0.6, 0.5, 1.0)
    movable: bool = True
    """Part of the task's furniture that condition 1 displaces (False: floor, desk)."""
    tags: tuple[str, ...] = ()
    """Labels used by scene variants, e.g. "lined_up" or "hook_tip"."""

    def __post_init__(self) -> None:
        if self.kind not in ("box", "cylinder"):
            raise SceneSpecError(f"shape {self.name!r}: unknown kind {self.kind!r} "
                                 "(use 'box' or 'cylinder')")
        object.__setattr__(self, "size", spec_vector(self.size, 3, f"shape {self.name!r} size"))
        object.__setattr__(self, "position", spec_vector(self.position, 3, f"shape {self.name!r} position"))
        q = np.asarray(spec_vector(self.quaternion_xyzw, 4, f"shape {self.name!r} quaternion_xyzw"))
        if abs(np.linalg.norm(q) - 1.0) > 1e-6:
            raise SceneSpecError(f"shape {self.name!r}: quaternion_xyzw is not unit length")
        object.__setattr__(self, "quaternion_xyzw", tuple(float(x) for x in q))
        object.__setattr__(self, "rgba", spec_vector(self.rgba, 4, f"shape {self.name!r} rgba"))
        if isinstance(self.tags, str):  # tuple("lined_up") would be its letters
            raise SceneSpecError(f"shape {self.name!r}: tags must be a list of strings, got "
                                 f"{self.tags!r}")
        object.__setattr__(self, "tags", tuple(self.tags))
        dims = self.size[:3] if self.kind == "box" else self.size[:2]
        if min(dims) <= 0:
            raise SceneSpecError(f"shape {self.name!r}: sizes must be positive, got {self.size}")

    def half_extents(self) -> tuple[float, float, float]:
        if self.kind != "box":
            raise SceneSpecError(f"shape {self.name!r} is not a box")
        return (self.size[0] / 2, self.size[1] / 2, self.size[2] / 2)

    def moved(self, offset: np.ndarray) -> Shape:
        return replace(self, position=tuple(np.asarray(self.position) + offset))


def box(name: str, size: tuple[float, float, float], centre: tuple[float, float, float],
        rgba: tuple[float, float, float, float] = (0.7, 0.6, 0.5, 1.0), movable: bool = True,
        tags: tuple[str, ...] = ()) -> Shape:
    """An axis-aligned box of full extents ``size`` centred at ``centre``."""
    return Shape(name, "box", size, centre, rgba=rgba, movable=movable, tags=tags)


def cylinder(name: str, radius: float, length: float, centre: tuple[float, float, float],
             axis: str = "z", rgba: tuple[float, float, float, float] = (0.6, 0.6, 0.65, 1.0),
             movable: bool = True, tags: tuple[str, ...] = ()) -> Shape:
    """A cylinder along the base frame's ``axis`` ("x", "y" or "z")."""
    s = np.sqrt(0.5)
    quats = {"z": (0.0, 0.0, 0.0, 1.0), "x": (0.0, s, 0.0, s), "y": (-s, 0.0, 0.0, s)}
    if axis not in quats:
        raise SceneSpecError(f"cylinder {name!r}: axis must be x, y or z, got {axis!r}")
    return Shape(name, "cylinder", (radius, length, 0.0), centre, quats[axis], rgba, movable, tags)


@dataclass(frozen=True)
class HeldObject:
    """A grasped object: shapes given in the TCP frame (they move with the TCP)."""

    name: str
    shapes: tuple[Shape, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "shapes", tuple(self.shapes))
        if not self.shapes:
            raise SceneSpecError(f"held object {self.name!r} has no shapes")

    def extent(self) -> float:
        """Upper bound of the distance of any point of the object from the TCP (m)."""
        r = 0.0
        for s in self.shapes:
            p = np.linalg.norm(s.position)
            if s.kind == "box":
                r = max(r, p + np.linalg.norm(s.size) / 2)
            else:
                r = max(r, p + np.hypot(s.size[0], s.size[1] / 2))
        return float(r)


@dataclass(frozen=True)
class SceneSpec:
    """A task scene: static shapes in the base frame plus the held object."""

    name: str
    task: str
    shapes: tuple[Shape, ...]
    held_object: HeldObject | None = None
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Displacement already applied to the movable shapes (condition 1), for the record."""
    variant: str = "full"
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "shapes", tuple(self.shapes))
        names = [s.name for s in self.shapes]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise SceneSpecError(f"scene {self.name!r}: duplicate shape names {sorted(dup)}")
        if not self.shapes:
            raise SceneSpecError(f"scene {self.name!r} has no shapes")

    def moved(self, offset: np.ndarray) -> SceneSpec:
        """The scene with every movable shape displaced by ``offset`` (3,) in m."""
        offset = np.asarray(spec_vector(offset, 3, "offset"))
        return replace(self, shapes=tuple(s.moved(offset) if s.movable else s for s in self.shapes),
                       offset=tuple(np.asarray(self.offset) + offset))

    def without(self, tag: str, variant: str) -> SceneSpec:
        """The scene without the shapes tagged ``tag`` (for simplified scenes)."""
        kept = tuple(s for s in self.shapes if tag not in s.tags)
        if len(kept) == len(self.shapes):
            raise SceneSpecError(f"scene {self.name!r} has no shapes tagged {tag!r}")
        return replace(self, shapes=kept, variant=variant)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["spec_version"] = SPEC_VERSION
        return d

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1)

    @staticmethod
    def from_dict(d: dict[str, Any]) -> SceneSpec:
        """The scene of a scene file's JSON object, checked against the schema
        (:mod:`ertchd.world._scene_schema`: strict types, bounded sizes and positions).

        Raises
        ------
        SceneSpecError
            One line naming the first bad field's path and the fix.
        """
        if not isinstance(d, dict):
            raise SceneSpecError("scene spec must be a JSON object")
        if d.get("spec_version") != SPEC_VERSION:
            raise SceneSpecError(f"scene spec_version {d.get('spec_version')!r} is not "
                                 f"{SPEC_VERSION}; regenerate the scene with this ertchd")
        try:
            m = check_scene_dict(d)
        except ValueError as exc:
            raise SceneSpecError(str(exc)) from None
        shapes = tuple(Shape(**s.model_dump()) for s in m.shapes)
        held = m.held_object
        held_obj = (HeldObject(held.name, tuple(Shape(**s.model_dump()) for s in held.shapes))
                    if held else None)
        return SceneSpec(m.name, m.task, shapes, held_obj, m.offset, m.variant, dict(m.meta))

    @staticmethod
    def from_json(text: str) -> SceneSpec:
        try:
            d = json.loads(text)
        except json.JSONDecodeError as exc:
            raise SceneSpecError(f"scene spec is not valid JSON: {exc}") from exc
        except RecursionError:
            raise SceneSpecError("scene spec is nested too deeply to read (lists or objects "
                                 "inside each other hundreds of levels deep); a scene file is "
                                 "a few levels deep: write it with SceneSpec.to_json") from None
        return SceneSpec.from_dict(d)
