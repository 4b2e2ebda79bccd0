"""Regenerate the pictures in docs/images from the library (deterministic, seed 0).

    python docs/make_pictures.py

* ``scene_<task>.png`` — each nominal scene with the robot at start (tinted) and goal.
* ``tracking_frame.png`` — an RGB demonstration frame with the detected markers and skeleton.
* ``tracks_vs_truth.png`` — the tracker's 3D wrist track against ground truth, per axis.
* ``feature.png`` — raw vs filtered vs averaged feature (x, y, z, pitch, yaw).
* ``dmp_rollouts.png`` — DMP rollouts of the feature for several goals.
* ``experiences_<task>.png`` — the TCP traces of the human-derived experiences in the scene.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import cv2
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ertchd.demo import (  # noqa: E402
    demo_arrays,
    detect_markers,
    load_demo,
    load_demonstrations,
    open_video,
    record_demonstrations,  # noqa: E402
)
from ertchd.experience import build_human_database, fit_feature_dmp  # noqa: E402
from ertchd.feature import FEATURE_COLUMNS, average_feature  # noqa: E402
from ertchd.robot import fk  # noqa: E402
from ertchd.tasks import TASK_NAMES, problem_set, task_frame  # noqa: E402
from ertchd.tasks._report import CAMERAS  # noqa: E402
from ertchd.world._render import render_scene  # noqa: E402

OUT = Path(__file__).parent / "images"


def scenes() -> None:
    for task in TASK_NAMES:
        p = problem_set(task, "condition2").problems[1]
        render_scene(p.scene, [p.start, p.goal], OUT / f"scene_{task}.png", width=800, height=600,
                     **CAMERAS[task])


def demos_and_feature(tmp: Path, task: str = "shelf_pick") -> None:
    folder = tmp / "demos"
    record_demonstrations(task, "rgb", folder, trials_per_target=1, seed=0)
    demos = load_demonstrations(folder)
    first = sorted(p for p in folder.iterdir() if p.is_dir() and not p.name.startswith("."))[0]
    demo = load_demo(first)
    frames = [f for f in open_video(demo.video).frames() if f is not None]
    frame = frames[len(frames) // 3].copy()
    dets = detect_markers(frame)
    pts = {k: (int(d.u), int(d.v)) for k, d in dets.items() if d is not None}
    for a, b in (("shoulder", "elbow"), ("elbow", "wrist")):
        if a in pts and b in pts:
            cv2.line(frame, pts[a], pts[b], (0, 255, 255), 3)
    for k, (u, v) in pts.items():
        cv2.circle(frame, (u, v), int(dets[k].radius) + 3, (255, 255, 255), 2)
        cv2.putText(frame, k, (u + 8, v - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1)
    cv2.imwrite(str(OUT / "tracking_frame.png"), frame)

    ids = demo.tracks["demo_id"].unique().to_list()
    tr = demo_arrays(demo.tracks, ids[0])
    truth = demo_arrays(demo.truth, ids[0]) if demo.truth is not None else None
    fig, axes = plt.subplots(3, 1, figsize=(8, 6), sharex=True)
    for k, ax in enumerate(axes):
        ax.plot(tr.t, tr.wrist[:, k], ".", ms=2, label="RGB tracker")
        if truth is not None:
            ax.plot(truth.t, truth.wrist[:, k], "-", lw=1.5, label="ground truth")
        ax.set_ylabel(f"wrist {'xyz'[k]} (m)")
    axes[0].legend(loc="best")
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(f"{task}: tracked wrist vs ground truth (y is the camera's depth axis)")
    fig.tight_layout()
    fig.savefig(OUT / "tracks_vs_truth.png", dpi=100)
    plt.close(fig)

    res = average_feature([(d.t, d.elbow, d.wrist) for d in demos])
    phase = np.linspace(0, 1, res.mean.shape[0])
    fig, axes = plt.subplots(5, 1, figsize=(8, 9), sharex=True)
    for k, ax in enumerate(axes):
        for i in range(len(res.raw)):
            ax.plot(phase, res.raw[i, :, k], color="0.75", lw=0.8)
            ax.plot(phase, res.per_demo[i, :, k], color="tab:blue", lw=0.8, alpha=0.6)
        ax.plot(phase, res.mean[:, k], color="tab:red", lw=2)
        ax.set_ylabel(FEATURE_COLUMNS[k])
    axes[0].set_title("feature: raw (grey), 1 Hz zero-phase filtered (blue), average (red)")
    axes[-1].set_xlabel("phase")
    fig.tight_layout()
    fig.savefig(OUT / "feature.png", dpi=100)
    plt.close(fig)

    dmp = fit_feature_dmp(res.mean)
    start, goal = task_frame(task).means()
    rng = np.random.default_rng(0)
    fig, axes = plt.subplots(5, 1, figsize=(8, 9), sharex=True)
    for _ in range(6):
        g = goal + rng.uniform(-1, 1, 5) * np.array([0.3, 0.3, 0.3, 0.1, 0.1])
        r = dmp.rollout(start, g)
        for k, ax in enumerate(axes):
            ax.plot(phase, r[:, k], lw=1)
    for k, ax in enumerate(axes):
        ax.plot(phase, res.mean[:, k], "k--", lw=2)
        ax.set_ylabel(FEATURE_COLUMNS[k])
    axes[0].set_title("DMP rollouts for random goals (dashed: the averaged feature)")
    axes[-1].set_xlabel("phase")
    fig.tight_layout()
    fig.savefig(OUT / "dmp_rollouts.png", dpi=100)
    plt.close(fig)

    db, _ = build_human_database(task, "rgb", res.mean, n=100, seed=0)
    p = problem_set(task, "condition2").problems[1]
    traces = fk(db.paths.reshape(-1, 6))[:, :3, 3].reshape(len(db.paths), -1, 3)
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    for tr3 in traces:
        ax.plot(*tr3.T, lw=0.6, alpha=0.6)
    for s in p.scene.shapes:
        if s.kind == "box" and s.name != "floor":
            ax.scatter(*s.position, s=4, c="k")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    ax.set_title(f"{task}: TCP traces of 100 human-derived experiences (dots: furniture centres)")
    fig.tight_layout()
    fig.savefig(OUT / f"experiences_{task}.png", dpi=100)
    plt.close(fig)


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    scenes()
    with tempfile.TemporaryDirectory() as tmp:
        demos_and_feature(Path(tmp))
    print(f"pictures in {OUT}")


if __name__ == "__main__":
    main()
