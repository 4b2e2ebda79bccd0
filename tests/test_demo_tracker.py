"""Rendering, marker tracking on rendered frames, video robustness, tracking error."""

import numpy as np
import polars as pl
import pytest

from ertchd.demo import (
    DemoDataError,
    RenderSettings,
    demo_arrays,
    detect_markers,
    open_video,
    render_frames,
    sample_outline,
    side_camera,
    simulate_trials,
    track_frames,
    track_video,
    tracking_error,
    truth_table,
    write_video,
)
from ertchd.demo.synthetic._render import marker_pixels, render_frame

CAM = side_camera()


@pytest.fixture(scope="module")
def trial():
    return simulate_trials(sample_outline(), 1, seed=4)[0]


@pytest.fixture(scope="module")
def blurred(trial):
    """First 45 frames rendered with the default (blurred, noisy) settings."""
    t = np.arange(45) / CAM.fps
    return t, list(render_frames(trial, CAM, RenderSettings(), seed=1, times=t))


def _joints(trial, k):
    return {j: v[k] for j, v in trial.joints.items()}


def _occluded_pose(trial):
    """Right elbow and wrist behind the torso as seen from the side camera."""
    s = trial.shoulder[0]
    e = s + np.array([0.05, 0.20, -0.20])
    w = s + np.array([-0.02, 0.38, -0.25])
    h = w + 0.09 * (w - e) / np.linalg.norm(w - e)
    return {"shoulder": s, "elbow": e, "wrist": w, "hand": h}


def test_camera_geometry():
    axis = CAM.optical_axis
    assert abs(axis[1]) > 0.9  # looks along task y
    assert 0.2 < abs(axis[0]) < 0.35 and 0.1 < abs(axis[2]) < 0.2
    p = np.array([[0.3, -0.1, 1.2], [0.5, 0.0, 1.0]])
    uv, z = CAM.project(p)
    np.testing.assert_allclose(CAM.backproject(uv, z), p, atol=1e-12)


def test_clean_frame_centres_subpixel(trial):
    for k in (0, 120, len(trial.t) - 1):
        j = _joints(trial, k)
        det = detect_markers(render_frame(CAM, j))
        ideal = marker_pixels(CAM, j)
        for name, d in det.items():
            assert d is not None, name
            err = np.hypot(d.u - ideal[name][0][0], d.v - ideal[name][0][1])
            assert err < 1.0, (name, err)
            # matte shading makes the photometric radius ~6 % smaller than the geometric one
            assert 0.88 < d.radius / ideal[name][1] < 1.0
            assert 0.8 < d.confidence <= 1.0


def test_clean_frame_3d_close(trial):
    j = _joints(trial, 60)
    res = track_frames([render_frame(CAM, j)], CAM)
    d = demo_arrays(res.tracks, "demo")
    for name in ("shoulder", "elbow", "wrist"):
        err = np.abs(d.joints[name][0] - j[name])
        assert np.all(np.isfinite(err)) and err.max() < 0.25


def test_blurred_frames_error_order(trial, blurred):
    t, frames = blurred
    res = track_frames(frames, CAM)
    assert res.n_frames == len(frames) and res.n_unreadable == 0
    err = tracking_error(res.tracks, trial)
    assert err["n"] > 0.9 * len(frames)
    for axis in ("x", "y", "z"):
        assert np.isfinite(err[axis]) and err[axis] < 0.4
    assert err["y"] > err["x"] > err["z"]  # the depth axis (task y) is the unreliable one
    assert 0.03 < err["y"] < 0.3  # centimetres to decimetres, like the paper's 15.4 cm
    assert np.isfinite(err["pitch"]) and np.isfinite(err["yaw"])


def test_rendering_deterministic(trial):
    t = np.arange(3) / CAM.fps
    a = list(render_frames(trial, CAM, seed=3, times=t))
    b = list(render_frames(trial, CAM, seed=3, times=t))
    c = list(render_frames(trial, CAM, seed=4, times=t))
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0], c[0])


def test_motion_blur_smears(trial):
    k = int(np.argmax(np.linalg.norm(np.gradient(trial.wrist, axis=0), axis=1)))
    t = trial.t[k : k + 1]
    sharp = next(render_frames(trial, CAM, RenderSettings.clean(), times=t))
    blur = next(render_frames(trial, CAM, RenderSettings.clean(n_subframes=8, exposure=1 / 30), times=t))
    assert not np.array_equal(sharp, blur)


def test_occluded_markers_are_counted_gaps(trial):
    visible = render_frame(CAM, _joints(trial, 0))
    hidden = render_frame(CAM, _occluded_pose(trial))
    det = detect_markers(hidden)
    assert det["wrist"] is None and det["elbow"] is None and det["shoulder"] is not None
    res = track_frames([visible, hidden, visible], CAM)
    assert res.gaps == {"shoulder": 0, "elbow": 1, "wrist": 1}
    d = demo_arrays(res.tracks, "demo")
    assert np.all(np.isnan(d.wrist[1])) and d.confidence["wrist"][1] == 0.0
    assert np.all(np.isfinite(d.wrist[[0, 2]]))  # neighbours untouched, nothing invented
    assert np.isnan(res.centres[1, 2]).all()


def test_out_of_view_and_unreadable(trial):
    away = side_camera(target=(0.35, -3.0, 1.2), azimuth_deg=90.0)
    frame = render_frame(away, _joints(trial, 0))
    res = track_frames([frame, None], away)
    assert res.gaps == {"shoulder": 2, "elbow": 2, "wrist": 2}
    assert res.n_unreadable == 1
    assert res.tracks.height == 6


def test_video_round_trip(tmp_path, trial, blurred):
    t, frames = blurred
    path = tmp_path / "demo.mp4"
    assert write_video(frames[:20], path, CAM.fps) == 20
    res = track_video(path, CAM, demo_id="v1", task="shelf-pick", target=2)
    assert res.n_frames == 20 and res.n_unreadable == 0
    d = demo_arrays(res.tracks, "v1")
    np.testing.assert_allclose(d.t, t[:20])
    err = tracking_error(res.tracks, trial)
    assert err["y"] < 0.4 and err["n"] >= 18


def test_truncated_video_counts_unreadable(tmp_path, blurred):
    _, frames = blurred
    path = tmp_path / "demo.avi"
    write_video(frames[:20], path, CAM.fps)
    data = path.read_bytes()
    cut = tmp_path / "cut.avi"
    cut.write_bytes(data[: len(data) // 2])
    res = track_video(cut, CAM)
    assert res.n_frames == 20
    assert 5 <= res.n_unreadable < 20
    assert res.gaps["wrist"] >= res.n_unreadable


def test_png_sequence_with_corrupt_frame(tmp_path, blurred):
    _, frames = blurred
    folder = tmp_path / "frames"
    write_video(frames[:4], folder, CAM.fps)
    (folder / "frame_000002.png").write_bytes(b"\x89PNG broken")
    res = track_video(folder, CAM)
    assert res.n_frames == 4 and res.n_unreadable == 1
    d = demo_arrays(res.tracks, "demo")
    assert np.isnan(d.wrist[2]).all() and np.isfinite(d.wrist[3]).all()


def test_bad_videos(tmp_path):
    with pytest.raises(FileNotFoundError):
        track_video(tmp_path / "missing.mp4", CAM)
    (tmp_path / "empty.mp4").write_bytes(b"")
    with pytest.raises(DemoDataError, match="empty"):
        track_video(tmp_path / "empty.mp4", CAM)
    (tmp_path / "junk.mp4").write_bytes(np.random.default_rng(0).bytes(4000))
    with pytest.raises(DemoDataError, match="cannot open video|no decodable"):
        track_video(tmp_path / "junk.mp4", CAM)
    (tmp_path / "nopng").mkdir()
    with pytest.raises(DemoDataError, match="no numbered PNG"):
        open_video(tmp_path / "nopng", fps=60)
    small = tmp_path / "small.avi"
    write_video([np.zeros((120, 160, 3), np.uint8)] * 3, small, 60)
    with pytest.raises(DemoDataError, match="camera calibration"):
        track_video(small, CAM)
    with pytest.raises(ValueError, match="no frames"):
        write_video([], tmp_path / "none.mp4", 60)


def test_tracking_error_exact_and_wrapping(trial):
    truth = truth_table(trial, "g", "shelf-pick", 0)
    tracked = truth.with_columns(
        pl.lit("rgb").alias("channel"), pl.lit(1.0, dtype=pl.Float32).alias("confidence")
    )
    err = tracking_error(tracked, truth)
    assert max(err[k] for k in ("x", "y", "z", "pitch", "yaw")) < 1e-12
    shifted = tracked.with_columns(pl.col("y") + 0.1)
    err = tracking_error(shifted, truth)
    assert err["y"] == pytest.approx(0.1) and err["x"] < 1e-12
    with pytest.raises(ValueError, match="no ground truth"):
        tracking_error(tracked.with_columns(pl.lit("other").alias("demo_id")), truth)


def test_tracking_error_takes_any_joint_series_as_one_demos_truth(trial):
    """The real-data path names no source of truth: a simulated Trial and any object with
    ``t`` and ``joints`` (a JointSeries) stand for the one tracked demo, whatever its id."""
    from types import SimpleNamespace

    from ertchd.demo import JointSeries

    shifted = truth_table(trial, "take07", "shelf-pick", 0).with_columns(
        pl.lit("rgb").alias("channel"), pl.lit(1.0, dtype=pl.Float32).alias("confidence"),
        pl.col("z") - 0.05)
    plain = SimpleNamespace(t=trial.t, joints=trial.joints)
    assert isinstance(trial, JointSeries) and isinstance(plain, JointSeries)
    err = tracking_error(shifted, plain)
    assert err == tracking_error(shifted, trial)
    assert err["z"] == pytest.approx(0.05) and err["x"] < 1e-12
    two = pl.concat([shifted, shifted.with_columns(pl.lit("take08").alias("demo_id"))])
    with pytest.raises(ValueError, match="needs exactly one tracked demo"):
        tracking_error(two, plain)
    with pytest.raises(TypeError, match="unsupported input"):
        tracking_error(shifted, SimpleNamespace(t=trial.t))


def _hide_part_of(frame, cam, joints, name, share=0.35):
    """Paint shirt over the right ``share`` of a marker's disc, as a limb in front would."""
    (u, v), r = marker_pixels(cam, joints)[name]
    out = frame.copy()
    x0 = int(round(u + r * (1.0 - 2.0 * share)))
    out[int(v - 3 * r) : int(v + 3 * r) + 1, x0 : int(u + 3 * r) + 1] = (118, 104, 96)
    return out


def test_a_partly_hidden_marker_is_cut_and_keeps_its_forearm_length(trial):
    """A disc cut by an edge in front of it loses area (so its depth from size is too far) but
    not its enclosing circle: the tracker flags it and puts it back at the forearm's length."""
    from ertchd.demo import TrackerSettings

    ks = np.linspace(20, len(trial.t) - 20, 12).astype(int)
    poses = [_joints(trial, k) for k in ks]
    frames = [render_frame(CAM, j) for j in poses]
    hidden = {3, 7, 8}
    frames = [_hide_part_of(f, CAM, j, "wrist") if i in hidden else f
              for i, (f, j) in enumerate(zip(frames, poses, strict=True))]

    whole, cut = detect_markers(frames[2])["wrist"], detect_markers(frames[3])["wrist"]
    ideal_whole, ideal_cut = marker_pixels(CAM, poses[2])["wrist"], marker_pixels(CAM, poses[3])["wrist"]
    assert cut.radius / ideal_cut[1] < 0.92 * whole.radius / ideal_whole[1]  # area lost
    np.testing.assert_allclose(cut.outer_radius / ideal_cut[1],
                               whole.outer_radius / ideal_whole[1], rtol=0.05)  # circle kept

    truth = np.array([j["wrist"] for j in poses])
    errors = {}
    for on in (True, False):
        res = track_frames(frames, CAM, fps=1.0, settings=TrackerSettings(segment_depth=on))
        assert res.cut["wrist"] == len(hidden) and res.cut["elbow"] == 0
        errors[on] = np.linalg.norm(demo_arrays(res.tracks, "demo").wrist - truth, axis=1)
    rows = sorted(hidden)
    assert np.all(errors[False][rows] > 0.15)  # depth from size alone: decimetres too far
    assert np.all(errors[True][rows] < 0.5 * errors[False][rows])
    others = [i for i in range(len(frames)) if i not in hidden]
    np.testing.assert_allclose(errors[True][others], errors[False][others], atol=1e-12)
