"""Importers: shipped samples round-trip to the trial they were made from; bad inputs."""

import importlib.util
import json
from pathlib import Path

import numpy as np
import polars as pl
import pytest
from polars.testing import assert_frame_equal

from ertchd.demo import (
    TASK_FROM_IMAGE_AXES,
    DemoDataError,
    demo_arrays,
    read_mediapipe_csv,
    read_mediapipe_json,
    read_openpose_json,
    read_plain_csv,
    read_tracks,
    read_truth,
    write_tracks,
)
from ertchd.demo._tracks import validate_tracks

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "datasets" / "samples"


def _load_maker():
    spec = importlib.util.spec_from_file_location(
        "demo_make_samples", ROOT / "benchmarks" / "demo_make_samples.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


MAKER = _load_maker()


@pytest.fixture(scope="module")
def trial():
    return MAKER.sample_trial()


def _hip(trial):
    return trial.shoulder[0] + MAKER.HIP_FROM_SHOULDER


def _values_close(a, b, where):
    """Parsed sample contents equal, floats within 1e-9 (other CPUs differ in the last bits)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), where
        for k in a:
            _values_close(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _values_close(x, y, f"{where}[{i}]")
    elif isinstance(a, float) or isinstance(b, float):
        assert b == pytest.approx(a, rel=1e-9, abs=1e-9), where
    else:
        assert a == b, where


def test_samples_small_and_current(tmp_path):
    """The shipped samples are what the maker writes today, compared by value."""
    total = sum(p.stat().st_size for p in SAMPLES.rglob("*") if p.is_file())
    assert total < 200 * 1024
    MAKER.write_samples(tmp_path)
    for p in SAMPLES.rglob("*"):
        new = tmp_path / p.relative_to(SAMPLES)
        if p.suffix == ".json":
            _values_close(json.loads(p.read_text()), json.loads(new.read_text()), p.name)
        elif p.suffix == ".csv":
            assert_frame_equal(pl.read_csv(p), pl.read_csv(new), check_exact=False, rel_tol=1e-9,
                               abs_tol=1e-9)
    for name in ("tracks_sample.parquet", "truth_sample.parquet"):
        assert_frame_equal(pl.read_parquet(SAMPLES / name), pl.read_parquet(tmp_path / name),
                           check_exact=False, rel_tol=1e-9, abs_tol=1e-9)


def test_image_axes_mapping_is_a_rotation():
    r = TASK_FROM_IMAGE_AXES[:3, :3]
    np.testing.assert_allclose(r @ r.T, np.eye(3))
    assert np.linalg.det(r) == pytest.approx(1.0)
    # MediaPipe: y down -> task z up; z towards camera (negative) -> forward
    np.testing.assert_allclose(r @ [0, -1, 0], [0, 0, 1])
    np.testing.assert_allclose(r @ [0, 0, -1], [1, 0, 0])


@pytest.mark.parametrize(
    "reader, name, kwargs, tol, n_frames",
    [
        (read_mediapipe_csv, "mediapipe_world.csv", {}, 2e-6, None),
        (read_mediapipe_json, "mediapipe_world.json", {}, 2e-6, None),
        (read_openpose_json, "openpose_body25_3d", {"fps": 20.0}, 2e-5, 12),
    ],
)
def test_skeleton_samples_round_trip(trial, tmp_path, reader, name, kwargs, tol, n_frames):
    hip = _hip(trial)
    offset = np.eye(4)
    offset[:3, 3] = hip  # sources are hip-centred: put the origin back
    df = reader(
        SAMPLES / name,
        demo_id="s",
        task="shelf-pick",
        target=1,
        task_from_source=offset @ TASK_FROM_IMAGE_AXES,
        **kwargs,
    )
    d = demo_arrays(df, "s")
    n = n_frames or trial.t.size
    np.testing.assert_allclose(d.t, trial.t[:n], atol=1e-6)
    for j in ("shoulder", "elbow", "wrist"):
        ok = ~d.gaps(j)
        np.testing.assert_allclose(d.joints[j][ok], trial.joints[j][:n][ok], atol=tol)
    assert d.gaps("wrist").sum() == 2 and d.gaps("elbow").sum() == 1
    # gap frame: frame 5 (mediapipe) / frame 3 (openpose) has no person at all
    assert d.gaps("elbow")[5 if n_frames is None else 3]
    # the imported table survives the Parquet round trip unchanged
    write_tracks(df, tmp_path / "x.parquet")
    back, gaps = read_tracks(tmp_path / "x.parquet")
    assert back.equals(df) and gaps.total == 4


def test_plain_csv_sample(trial):
    df = read_plain_csv(SAMPLES / "plain_tracks.csv", demo_id="p", task="shelf-pick")
    d = demo_arrays(df, "p")
    ok = ~d.gaps("wrist")
    assert (~ok).sum() == 1 and d.t[~ok][0] == pytest.approx(0.45)
    np.testing.assert_allclose(d.wrist[ok], trial.wrist[ok], atol=1e-6)
    assert set(df["channel"].unique()) == {"import"}


def test_parquet_samples(trial):
    tracks, gaps = read_tracks(SAMPLES / "tracks_sample.parquet")
    truth = read_truth(SAMPLES / "truth_sample.parquet")
    assert gaps.total == 0 and set(tracks["channel"].unique()) == {"mocap"}
    np.testing.assert_allclose(demo_arrays(truth, "sample").wrist, trial.wrist)


def test_default_mapping_without_offset():
    df = read_mediapipe_csv(SAMPLES / "mediapipe_world.csv")
    sh = demo_arrays(df, "mediapipe_world").joints["shoulder"][0]
    np.testing.assert_allclose(sh, -MAKER.HIP_FROM_SHOULDER, atol=1e-6)  # hip origin


# ----------------------------------------------------------------------------------------
# bad inputs
# ----------------------------------------------------------------------------------------
def _mp_csv(tmp_path, rows, header="frame,t,landmark,x,y,z,visibility"):
    p = tmp_path / "mp.csv"
    p.write_text(header + "\n" + "\n".join(rows) + "\n")
    return p


def _rows(frames=(0, 1, 2), times=None, landmarks=(12, 14, 16)):
    times = times or [f / 30 for f in frames]
    return [f"{f},{t},{lm},0.1,0.2,0.3,0.9" for f, t in zip(frames, times, strict=True) for lm in landmarks]


def test_missing_files(tmp_path):
    for reader in (read_mediapipe_csv, read_mediapipe_json, read_plain_csv):
        with pytest.raises(FileNotFoundError):
            reader(tmp_path / "nope")
    with pytest.raises(FileNotFoundError):
        read_openpose_json(tmp_path / "nope", fps=30)


def test_mediapipe_csv_errors(tmp_path):
    with pytest.raises(DemoDataError, match="missing joint wrist .*landmark 16"):
        read_mediapipe_csv(_mp_csv(tmp_path, _rows(landmarks=(12, 14))))
    with pytest.raises(DemoDataError, match="not strictly increasing"):
        read_mediapipe_csv(_mp_csv(tmp_path, _rows(times=[0.0, 0.2, 0.1])))
    with pytest.raises(DemoDataError, match="not strictly increasing"):
        read_mediapipe_csv(_mp_csv(tmp_path, _rows(frames=(0, 2, 1))))
    with pytest.raises(DemoDataError, match=r"missing column\(s\) \['landmark'\]"):
        read_mediapipe_csv(_mp_csv(tmp_path, ["0,0,0.1,0.2,0.3,1"], "frame,t,x,y,z,visibility"))
    with pytest.raises(DemoDataError, match="non-numeric"):
        read_mediapipe_csv(_mp_csv(tmp_path, ["0,0,14,abc,0.2,0.3,1", "0,0,16,1,2,3,1"]))
    with pytest.raises(DemoDataError, match="pass fps"):
        read_mediapipe_csv(_mp_csv(tmp_path, ["0,14,1,2,3", "0,16,1,2,3"], "frame,landmark,x,y,z"))
    df = read_mediapipe_csv(
        _mp_csv(tmp_path, ["0,14,1,2,3", "0,16,1,2,3", "2,14,1,2,3"], "frame,landmark,x,y,z"), fps=10
    )
    _, gaps = validate_tracks(df)
    assert gaps.for_demo("mp") == {"elbow": 1, "wrist": 2}  # frame 1 missing, wrist of 2
    (tmp_path / "bin.csv").write_bytes(b"\x00\xff\x01garbage\n\xfe\xfa,,\n")
    with pytest.raises(DemoDataError, match="corrupt CSV|missing column|is not UTF-8"):
        read_mediapipe_csv(tmp_path / "bin.csv")
    (tmp_path / "empty.csv").write_text("")
    with pytest.raises(DemoDataError, match="empty"):
        read_mediapipe_csv(tmp_path / "empty.csv")


def test_all_nan_wrist_is_an_error(tmp_path):
    rows = [f"{f},{f / 30},{lm},{'' if lm == 16 else 0.1},0.2,0.3,0.9" for f in range(3) for lm in (14, 16)]
    with pytest.raises(DemoDataError, match="no valid wrist"):
        read_mediapipe_csv(_mp_csv(tmp_path, rows))


def test_mediapipe_json_errors(tmp_path):
    p = tmp_path / "mp.json"
    p.write_text('{"frames": [ {"frame": 0, ')
    with pytest.raises(DemoDataError, match="corrupt JSON"):
        read_mediapipe_json(p)
    p.write_text("[1, 2, 3]")
    with pytest.raises(DemoDataError, match="'frames' list"):
        read_mediapipe_json(p)
    p.write_text(json.dumps({"fps": 30, "frames": [{"frame": 0, "world_landmarks": [[0, 0, 0]]}]}))
    with pytest.raises(DemoDataError, match="need 33"):
        read_mediapipe_json(p)
    lms = [[0.0, 0.0, 0.0, 1.0]] * 33
    p.write_text(json.dumps({"frames": [{"frame": 0, "world_landmarks": lms}]}))
    with pytest.raises(DemoDataError, match="pass fps"):
        read_mediapipe_json(p)
    p.write_text(
        json.dumps(
            {
                "fps": 30,
                "frames": [{"frame": 1, "world_landmarks": lms}, {"frame": 0, "world_landmarks": lms}],
            }
        )
    )
    with pytest.raises(DemoDataError, match="frame numbers not strictly increasing"):
        read_mediapipe_json(p)


def _op_frame(folder, k, kp=None, people=True):
    doc = {"people": []}
    if people:
        doc["people"] = [{"pose_keypoints_3d": kp if kp is not None else [1.0] * 100}]
    (folder / f"x_{k:012d}_keypoints.json").write_text(json.dumps(doc))


def test_openpose_errors(tmp_path):
    folder = tmp_path / "op"
    folder.mkdir()
    with pytest.raises(DemoDataError, match="no JSON files"):
        read_openpose_json(folder, fps=30)
    _op_frame(folder, 0)
    (folder / "x_000000000001_keypoints.json").write_text("{not json")
    with pytest.raises(DemoDataError, match="corrupt JSON"):
        read_openpose_json(folder, fps=30)
    _op_frame(folder, 1, kp=[1.0] * 60)
    with pytest.raises(DemoDataError, match="has 15 keypoints"):
        read_openpose_json(folder, fps=30)
    (folder / "x_000000000001_keypoints.json").write_text(
        json.dumps({"people": [{"pose_keypoints_2d": [1] * 75}]})
    )
    with pytest.raises(DemoDataError, match="--3d"):
        read_openpose_json(folder, fps=30)
    _op_frame(folder, 1, people=False)
    _op_frame(folder, 3)
    df = read_openpose_json(folder, fps=30)
    _, gaps = validate_tracks(df)
    assert gaps.for_demo("op") == {"shoulder": 2, "elbow": 2, "wrist": 2}  # frames 1 and 2
    np.testing.assert_allclose(demo_arrays(df, "op").t, [0, 1 / 30, 2 / 30, 3 / 30])
    np.testing.assert_allclose(demo_arrays(df, "op").wrist[0], [-1e-3, 1e-3, -1e-3])
    with pytest.raises(DemoDataError, match="fps > 0"):
        read_openpose_json(folder, fps=0)


def test_plain_csv_errors(tmp_path):
    p = tmp_path / "p.csv"
    p.write_text("t,joint,x,y,z\n0.0,elbow,1,2,3\n0.0,wrist,1,2,3\n0.1,knee,1,2,3\n")
    with pytest.raises(DemoDataError, match="unknown joint"):
        read_plain_csv(p)
    p.write_text("t,joint,x,y,z\n0.1,elbow,1,2,3\n0.0,elbow,1,2,3\n0.0,wrist,1,2,3\n")
    with pytest.raises(DemoDataError, match="not strictly increasing.*elbow"):
        read_plain_csv(p)
    p.write_text("t,joint,x,y\n0.0,elbow,1,2\n")
    with pytest.raises(DemoDataError, match=r"missing column\(s\) \['z'\]"):
        read_plain_csv(p)
    p.write_text("t,joint,x,y,z\n0.0,elbow,1,2,3\n")
    with pytest.raises(DemoDataError, match="no wrist"):
        read_plain_csv(p)
    p.write_text("t,joint,x,y,z,confidence\n0.0,elbow,1,2,3,0.5\n0.0,wrist,,2,3,0.5\n0.1,wrist,1,2,3,1\n")
    df = read_plain_csv(p)
    assert validate_tracks(df)[1].total == 1
    assert df.filter(pl.col("joint") == "wrist")["confidence"].to_list() == [0.0, 1.0]
