"""Demo folders: render + record + track + ground truth, and loading them back."""

import numpy as np

from ertchd.demo import (
    RenderSettings,
    load_demo,
    sample_outline,
    side_camera,
    simulate_trials,
    tracking_error,
)
from ertchd.demo.synthetic._dataset import write_demo


def test_write_and_load_demo(tmp_path):
    cam = side_camera()
    tr = simulate_trials(sample_outline(), 1, seed=9, duration_range=(2.0, 2.0))[0]
    folder, res = write_demo(
        tmp_path,
        tr,
        cam,
        demo_id="d9",
        task="shelf-pick",
        target=4,
        settings=RenderSettings(n_subframes=2),
        seed=1,
    )
    assert {p.name for p in folder.iterdir()} == {"rgb.mp4", "camera.json", "tracks.parquet", "truth.parquet"}
    rec = load_demo(folder)
    assert rec.camera.to_dict() == cam.to_dict()
    assert set(rec.tracks["channel"].unique()) == {"rgb", "mocap"}
    assert rec.gaps.for_demo("d9", "rgb") == res.gaps
    err = tracking_error(rec.tracks, rec.truth, channel="rgb")
    assert 0.01 < err["y"] < 0.4
    mocap = tracking_error(rec.tracks, rec.truth, channel="mocap")
    assert mocap["y"] < 1e-3
    assert np.isclose(rec.marker_radius, 0.03)
