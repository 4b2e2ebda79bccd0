"""Rerun 3D world: task scenes, the Elfin 5 along joint paths, experiences and search trees.

Everything is in the robot base frame (``world`` = ``base_link``, z up, metres); quaternions
are xyzw (:class:`ertchd.world.SceneSpec`, PyBullet and Rerun order).

The robot is drawn from its URDF with Rerun's built-in URDF loader: the model (with the
scene's held object as an extra link) is logged once as static data under
``{entity}/elfin5``; the loader names each link's transform frame after the link
(``base_link``, ``link1`` …), and the joints are animated by logging ``Transform3D`` with
``parent_frame``/``child_frame`` = the joint's links, computed by
:meth:`rerun.urdf.UrdfJoint.compute_transform_columns`. A static identity transform hangs
``base_link`` under the entity's implicit frame ``tf#/{entity}``, which places the robot in
the ``world`` hierarchy. The fallback (``mode="links"``) logs each link's visual primitives
under ``{entity}/links/{link}`` and moves them with per-link ``Transform3D`` from
:meth:`ertchd.world.World.link_poses`.
"""

from __future__ import annotations

import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
from scipy.spatial.transform import Rotation

from ertchd.record._rerun import _check, finite_runs, log_joint_scalars
from ertchd.robot import fk, urdf_text
from ertchd.world import World
from ertchd.world._world import robot_urdf_with_held_object

__all__ = ["log_experiences", "log_robot_path", "log_scene", "log_trees", "rgba8", "typical_experience",
           "urdf_visuals"]

ARM_JOINTS: tuple[str, ...] = tuple(f"joint{i}" for i in range(1, 7))
SELECTED_COLOR = (230, 40, 40, 255)
"""The robot's own path (TCP trace, TCP marker) and the experience it follows."""
GHOST_COLOR = (150, 170, 205, 90)
"""The rest of an experience database: pale (the viewer draws thin lines nearly opaque), so that
the scene and the followed path stay readable."""
EXPERIENCE_COLOR = (30, 160, 90, 255)
"""The experience a planner started from (plan recordings), distinct from the planned path's red."""
TREE_COLOR = (175, 175, 235, 110)
"""Search trees: hundreds of edges, so pale by default."""


def rgba8(rgba: Sequence[float]) -> tuple[int, int, int, int]:
    """RGBA in [0, 1] → 8-bit RGBA."""
    c = np.clip(np.asarray(rgba, dtype=float), 0.0, 1.0)
    return tuple(int(v) for v in np.round(c * 255))  # type: ignore[return-value]


def _world_coordinates(rec: rr.RecordingStream) -> None:
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)


def _shape_archetype(shape: Any) -> Any:
    """Rerun archetype of one :class:`ertchd.world.Shape` (box: Boxes3D with half sizes,
    cylinder: Cylinders3D along its local z), placed by its position and xyzw quaternion."""
    quat = [rr.Quaternion(xyzw=shape.quaternion_xyzw)]
    color = [rgba8(shape.rgba)]
    if shape.kind == "box":
        return rr.Boxes3D(half_sizes=[shape.half_extents()], centers=[shape.position], quaternions=quat,
                          colors=color, fill_mode="solid")
    return rr.Cylinders3D(lengths=[shape.size[1]], radii=[shape.size[0]], centers=[shape.position],
                          quaternions=quat, colors=color, fill_mode="solid")


def log_scene(rec: rr.RecordingStream, scene_spec: Any, *, entity: str = "world/scene") -> None:
    """Log a scene's static shapes once (static), one entity per shape: ``{entity}/{name}``.

    The held object is not part of the scene: it moves with the robot (:func:`log_robot_path`).
    """
    _world_coordinates(rec)
    for shape in scene_spec.shapes:
        rec.log(f"{entity}/{rr.escape_entity_path_part(shape.name)}", _shape_archetype(shape), static=True)


# ----------------------------------------------------------------------------- robot
def _robot_urdf(scene_spec: Any | None) -> str:
    """The robot URDF with the scene's held object (if any)."""
    if scene_spec is None or scene_spec.held_object is None:
        return urdf_text()

    return robot_urdf_with_held_object(scene_spec)


def _floats(text: str | None, n: int, default: float = 0.0) -> np.ndarray:
    return np.array([float(v) for v in text.split()] if text else [default] * n, dtype=float)


def urdf_visuals(text: str) -> dict[str, list[dict[str, Any]]]:
    """The visual primitives of each link of a URDF.

    Returns
    -------
    dict
        link name → list of ``{"kind": "box"|"cylinder"|"sphere", "size" | "radius"/"length",
        "xyz" (3,), "quaternion_xyzw" (4,), "rgba" (4,) or None}`` in the link frame.
    """
    root = ET.fromstring(text)
    materials = {m.get("name"): m.find("color") for m in root.findall("material")}
    out: dict[str, list[dict[str, Any]]] = {}
    for link in root.findall("link"):
        items = []
        for vis in link.findall("visual"):
            origin = vis.find("origin")
            xyz = _floats(origin.get("xyz") if origin is not None else None, 3)
            rpy = _floats(origin.get("rpy") if origin is not None else None, 3)
            geom = vis.find("geometry")
            shape = next(iter(geom)) if geom is not None and len(geom) else None
            if shape is None:
                continue
            mat = vis.find("material")
            color = mat.find("color") if mat is not None else None
            if color is None and mat is not None:
                color = materials.get(mat.get("name"))
            item: dict[str, Any] = {
                "kind": shape.tag, "xyz": xyz,
                "quaternion_xyzw": Rotation.from_euler("xyz", rpy).as_quat(),
                "rgba": _floats(color.get("rgba"), 4) if color is not None else None,
            }
            if shape.tag == "box":
                item["size"] = _floats(shape.get("size"), 3)
            elif shape.tag in ("cylinder", "capsule"):
                item["kind"] = "cylinder"
                item["radius"], item["length"] = float(shape.get("radius")), float(shape.get("length"))
            elif shape.tag == "sphere":
                item["radius"] = float(shape.get("radius"))
            else:
                continue  # meshes: not used by this project's URDF
            items.append(item)
        out[link.get("name")] = items
    return out


def _visual_archetypes(items: list[dict[str, Any]]) -> list[Any]:
    out = []
    for it in items:
        color = [rgba8(it["rgba"]) if it["rgba"] is not None else (200, 200, 210, 255)]
        quat = [rr.Quaternion(xyzw=it["quaternion_xyzw"])]
        if it["kind"] == "box":
            out.append(rr.Boxes3D(half_sizes=[it["size"] / 2], centers=[it["xyz"]], quaternions=quat,
                                  colors=color, fill_mode="solid"))
        elif it["kind"] == "cylinder":
            out.append(rr.Cylinders3D(lengths=[it["length"]], radii=[it["radius"]], centers=[it["xyz"]],
                                      quaternions=quat, colors=color, fill_mode="solid"))
        else:
            out.append(rr.Ellipsoids3D(half_sizes=[[it["radius"]] * 3], centers=[it["xyz"]], colors=color,
                                       fill_mode="solid"))
    return out


def _log_urdf_robot(rec: rr.RecordingStream, text: str, q: np.ndarray, entity: str, timeline: str,
                    seq: np.ndarray) -> None:
    with tempfile.TemporaryDirectory(prefix="ertchd-rr-urdf-") as tmp:
        urdf = Path(tmp) / "elfin5.urdf"
        urdf.write_text(text)
        rec.log_file_from_path(urdf, entity_path_prefix=entity, static=True)
        rec.flush()
        tree = rr.urdf.UrdfTree.from_file_path(urdf)
    root = tree.root_link().name
    rec.log(f"{entity}/mount", rr.Transform3D(parent_frame=f"tf#/{entity.strip('/')}", child_frame=root),
            static=True)
    for j, name in enumerate(ARM_JOINTS):
        joint = tree.get_joint_by_name(name)
        if joint is None:
            raise ValueError(f"the robot URDF has no joint {name!r}")
        rec.send_columns(f"{entity}/joints/{name}", indexes=[rr.TimeColumn(timeline, sequence=seq)],
                         columns=joint.compute_transform_columns(q[:, j], clamp=False))


def _log_link_robot(rec: rr.RecordingStream, text: str, scene_spec: Any, q: np.ndarray, entity: str,
                    timeline: str, seq: np.ndarray) -> None:
    visuals = urdf_visuals(text)
    for link, items in visuals.items():
        for k, arch in enumerate(_visual_archetypes(items)):
            rec.log(f"{entity}/links/{link}/visual_{k}", arch, static=True)
    with World(scene_spec) as world:
        poses = [world.link_poses(qi) for qi in q]
    for link in visuals:
        if link not in poses[0]:
            continue
        T = np.stack([p[link] for p in poses])
        xyzw = Rotation.from_matrix(T[:, :3, :3]).as_quat()
        rec.send_columns(f"{entity}/links/{link}", indexes=[rr.TimeColumn(timeline, sequence=seq)],
                         columns=rr.Transform3D.columns(translation=T[:, :3, 3], quaternion=xyzw))


def log_robot_path(rec: rr.RecordingStream, scene_spec: Any | None, path: np.ndarray,
                   entity: str = "world/robot", *, timeline: str = "waypoint", start: int = 0,
                   mode: str = "urdf", tcp_trace: bool = True, joint_scalars: str | None = "joints") -> None:
    """Log the Elfin 5 animated along a joint path on the timeline ``timeline``.

    Parameters
    ----------
    rec : rerun.RecordingStream
    scene_spec : SceneSpec or None
        Scene whose held object the robot carries (None or no held object: bare robot).
        The scene's shapes are not logged here (see :func:`log_scene`).
    path : ndarray, shape (k, 6)
        Joint angles in rad; waypoint i is at sequence ``start + i``.
    entity : str
        Root entity of the robot.
    mode : {"urdf", "links"}
        "urdf": Rerun's URDF loader + joint transforms (see the module docstring);
        "links": primitives per link moved with :meth:`World.link_poses` (needs ``scene_spec``).
    tcp_trace : bool
        Also log the TCP path as a static line strip ``{entity}/tcp_path`` (from :func:`ertchd.robot.fk`).
    joint_scalars : str or None
        Also log the joint angles as time series under this entity (see :func:`log_joint_scalars`).

    Notes
    -----
    With mode "urdf" a recording holds one robot model (its frame names are the URDF's link names).
    """
    q = _check(path, (None, 6), "path")
    if len(q) == 0 or not np.all(np.isfinite(q)):
        raise ValueError("path must be non-empty and finite")
    entity = entity.strip("/")
    seq = start + np.arange(len(q))
    text = _robot_urdf(scene_spec)
    _world_coordinates(rec)
    if mode == "urdf":
        _log_urdf_robot(rec, text, q, entity, timeline, seq)
    elif mode == "links":
        if scene_spec is None:
            raise ValueError('mode="links" needs the scene_spec (it builds a World)')
        _log_link_robot(rec, text, scene_spec, q, entity, timeline, seq)
    else:
        raise ValueError(f'mode must be "urdf" or "links", got {mode!r}')
    if tcp_trace:
        tcp = np.asarray(fk(q))[..., :3, 3].reshape(-1, 3)
        rec.log(f"{entity}/tcp_path", rr.LineStrips3D([tcp], colors=[SELECTED_COLOR], radii=0.003),
                static=True)
        # The marker's style is static; only its position changes along the timeline.
        rec.log(f"{entity}/tcp", rr.Points3D.from_fields(colors=[SELECTED_COLOR], radii=0.012), static=True)
        rec.send_columns(f"{entity}/tcp", indexes=[rr.TimeColumn(timeline, sequence=seq)],
                         columns=rr.Points3D.columns(positions=tcp).partition(np.ones(len(tcp), dtype=int)))
    if joint_scalars:
        log_joint_scalars(rec, q, entity=joint_scalars, timeline=timeline, start=start)


# ----------------------------------------------------------------------------- experiences and trees
def log_experiences(rec: rr.RecordingStream, tcp_traces: np.ndarray, *, entity: str = "world/experiences",
                    selected: int | Sequence[int] | None = None, labels: Sequence[str] | None = None,
                    color: Sequence[int] = GHOST_COLOR, radius: float = 0.0012) -> None:
    """Log the TCP traces of an experience database as static line strips in the scene.

    Parameters
    ----------
    tcp_traces : ndarray, shape (m, n, 3)
        TCP positions (m) of m experiences (paper: m = 100, n = 101).
    entity : str
        ``{entity}/all`` holds every trace, thin and in ``color`` (faint "ghost" curves by
        default); ``{entity}/selected`` the selected ones, thicker in red and labelled.
    selected : int or sequence of int, optional
        Indices of the experiences chosen for a problem (or the one the robot follows).
    labels : sequence of str, optional
        One label per experience (default ``experience {i}``); only the selected ones show it.
    color : sequence of 4 int
        8-bit RGBA of the unselected traces.
    radius : float
        Their line radius in m.
    """
    traces = _check(tcp_traces, (None, None, 3), "tcp_traces")
    labels = list(labels) if labels is not None else [f"experience {i}" for i in range(len(traces))]
    if len(labels) != len(traces):
        raise ValueError(f"{len(labels)} labels for {len(traces)} experiences")
    if selected is None:
        chosen = []
    else:
        chosen = [int(selected)] if np.ndim(selected) == 0 else [int(i) for i in selected]
    bad = [i for i in chosen if not 0 <= i < len(traces)]
    if bad:
        raise ValueError(f"selected={bad} are not experience indices (0..{len(traces) - 1})")
    _world_coordinates(rec)
    strips, strip_labels = [], []
    for i, tr in enumerate(traces):
        runs = finite_runs(tr)
        strips += runs
        strip_labels += [labels[i]] * len(runs)
    # Labels of 100 overlapping curves would hide the scene: kept for hovering, not drawn.
    rec.log(f"{entity}/all", rr.LineStrips3D(strips, colors=[tuple(int(c) for c in color)], radii=radius,
                                             labels=strip_labels, show_labels=False), static=True)
    if chosen:
        sel, sel_labels = [], []
        for i in chosen:
            runs = finite_runs(traces[i])
            sel += runs
            sel_labels += [labels[i]] * len(runs)
        rec.log(f"{entity}/selected", rr.LineStrips3D(sel, colors=[SELECTED_COLOR], radii=0.004,
                                                      labels=sel_labels, show_labels=len(chosen) <= 3),
                static=True)


def typical_experience(tcp_traces: np.ndarray) -> int:
    """Index of the most typical experience: the medoid of the TCP traces.

    1. distance of experiences a, b = mean over the n waypoints of ``‖tcp_a[k] − tcp_b[k]‖``
       (the traces are sampled at the same phases, so waypoint k of each corresponds);
    2. the medoid is the experience with the smallest summed distance to all others
       (ties: the lowest index).

    Parameters
    ----------
    tcp_traces : ndarray, shape (m, n, 3)
        Finite TCP positions of m experiences.

    Returns
    -------
    int
    """
    traces = _check(tcp_traces, (None, None, 3), "tcp_traces")
    if len(traces) == 0 or not np.all(np.isfinite(traces)):
        raise ValueError("tcp_traces must be non-empty and finite")
    # One row at a time: O(m n) memory, also for databases of thousands of experiences.
    total = np.array([np.linalg.norm(traces - tr, axis=-1).mean(axis=-1).sum() for tr in traces])
    return int(np.argmin(total))


def log_trees(rec: rr.RecordingStream, nodes: np.ndarray, edges: np.ndarray, *, entity: str = "world/tree",
              name: str = "tree", color: Sequence[int] = TREE_COLOR) -> None:
    """Log a search tree (e.g. RRT-Connect's) as static points and edge segments.

    Parameters
    ----------
    nodes : ndarray, shape (n, 3)
        Node positions in m (e.g. the TCP of each tree configuration).
    edges : ndarray of int, shape (e, 2)
        Pairs of node indices (parent, child).
    name : str
        Sub-entity, so that several trees (start tree, goal tree) sit side by side:
        ``{entity}/{name}/nodes`` and ``{entity}/{name}/edges``.
    """
    pts = _check(nodes, (None, 3), "nodes")
    e = np.asarray(edges)
    if e.size == 0:
        e = np.zeros((0, 2), dtype=int)
    if e.ndim != 2 or e.shape[1] != 2 or not np.issubdtype(e.dtype, np.integer):
        raise ValueError(f"edges must be integers of shape (e, 2), got {e.dtype} {e.shape}")
    if e.size and (e.min() < 0 or e.max() >= len(pts)):
        raise ValueError("edges refer to nodes that do not exist")
    _world_coordinates(rec)
    c = [tuple(int(v) for v in color)]
    rec.log(f"{entity}/{name}/nodes", rr.Points3D(pts, colors=c, radii=0.0015), static=True)
    rec.log(f"{entity}/{name}/edges", rr.LineStrips3D(pts[e], colors=c, radii=0.0006), static=True)
