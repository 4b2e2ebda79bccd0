"""Tracks table: Parquet round trip, validation errors, gaps, array conversion."""

import numpy as np
import polars as pl
import pytest

from ertchd.demo import (
    DemoDataError,
    demo_arrays,
    read_tracks,
    read_truth,
    split_demos,
    write_tracks,
    write_truth,
)
from ertchd.demo._track_arrays import tracks_from_arrays
from ertchd.demo._tracks import TRACK_SCHEMA, validate_tracks


def _demo(demo_id="d0", n=20, channel="rgb", seed=0, joints=("shoulder", "elbow", "wrist")):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 60.0
    pos = {j: rng.normal(size=(n, 3)) for j in joints}
    return tracks_from_arrays(demo_id, "shelf-pick", 3, channel, t, pos)


def test_round_trip(tmp_path):
    df = pl.concat([_demo("a"), _demo("b", seed=1), _demo("a", channel="mocap", seed=2)])
    p = write_tracks(df, tmp_path / "sub" / "tracks.parquet")
    assert [f.name for f in p.parent.iterdir()] == ["tracks.parquet"]  # no temp leftovers
    back, gaps = read_tracks(p)
    assert back.schema == pl.Schema(TRACK_SCHEMA)
    assert back.equals(df)
    assert gaps.total == 0


def test_gaps_counted_and_normalised(tmp_path):
    df = _demo(n=10)
    x = df["x"].to_numpy().copy()
    x[[3, 4]] = np.nan  # rows 3, 4 are shoulder rows
    y = df["y"].to_numpy().copy()
    y[15] = np.nan  # an elbow row: partial NaN -> whole row is a gap
    df = df.with_columns(
        pl.Series("x", x), pl.Series("y", y), pl.lit(0.8, dtype=pl.Float32).alias("confidence")
    )
    write_tracks(df, tmp_path / "t.parquet")
    back, gaps = read_tracks(tmp_path / "t.parquet")
    assert gaps.total == 3
    assert gaps.for_demo("d0") == {"shoulder": 2, "elbow": 1, "wrist": 0}
    row = back.row(15, named=True)
    assert np.isnan(row["x"]) and np.isnan(row["z"]) and row["confidence"] == 0.0
    assert back["confidence"][0] == pytest.approx(0.8)


def test_nulls_are_gaps():
    df = _demo(n=5).with_columns(
        pl.when(pl.int_range(pl.len()) == 6).then(None).otherwise(pl.col("z")).alias("z")
    )
    _, gaps = validate_tracks(df)
    assert gaps.total == 1


def test_missing_columns():
    with pytest.raises(DemoDataError, match=r"missing column\(s\) \['confidence'\]"):
        validate_tracks(_demo().drop("confidence"))


def test_wrong_types():
    df = _demo().with_columns(pl.col("x").cast(pl.String))
    with pytest.raises(DemoDataError, match="column 'x' must be Float64, got String"):
        validate_tracks(df)
    ok, _ = validate_tracks(
        _demo().with_columns(pl.col("target").cast(pl.Int32), pl.col("t").cast(pl.Float32))
    )
    assert ok.schema == pl.Schema(TRACK_SCHEMA)


def test_non_monotonic_time():
    df = _demo("demo-7")
    t = df["t"].to_numpy().copy()
    t[25] = t[23]  # inside the elbow block
    with pytest.raises(DemoDataError, match="demo_id='demo-7'.*joint='elbow'.*row 25"):
        validate_tracks(df.with_columns(pl.Series("t", t)))


def test_unknown_joint_and_channel():
    df = _demo().with_columns(pl.col("joint").replace({"shoulder": "knee"}))
    with pytest.raises(DemoDataError, match=r"unknown joint name\(s\) \['knee'\]"):
        validate_tracks(df)
    with pytest.raises(DemoDataError, match="unknown channel"):
        validate_tracks(_demo(channel="kinect"))


def test_missing_elbow_or_wrist():
    with pytest.raises(DemoDataError, match="'d9'.*no wrist"):
        validate_tracks(_demo("d9", joints=("shoulder", "elbow")))


def test_all_nan_demo_names_demo():
    ok = _demo("good")
    bad = _demo("broken").with_columns(pl.lit(float("nan")).alias("x"))
    with pytest.raises(DemoDataError, match="demo 'broken'.*no valid"):
        validate_tracks(pl.concat([ok, bad]))


def test_other_bad_values():
    with pytest.raises(DemoDataError, match=r"confidence must lie in \[0, 1\]"):
        validate_tracks(_demo().with_columns(pl.lit(1.5, dtype=pl.Float32).alias("confidence")))
    with pytest.raises(DemoDataError, match="more than one task"):
        validate_tracks(
            pl.concat([_demo(), _demo(channel="mocap").with_columns(pl.lit("other").alias("task"))])
        )
    with pytest.raises(DemoDataError, match="no rows"):
        validate_tracks(pl.DataFrame(schema=TRACK_SCHEMA))
    with pytest.raises(DemoDataError, match="'t' has 1 null"):
        validate_tracks(
            _demo().with_columns(
                pl.when(pl.int_range(pl.len()) == 0).then(None).otherwise(pl.col("t")).alias("t")
            )
        )


def test_write_refuses_invalid(tmp_path):
    with pytest.raises(DemoDataError):
        write_tracks(_demo().drop("joint"), tmp_path / "x.parquet")
    assert not list(tmp_path.iterdir())


def test_read_errors(tmp_path):
    with pytest.raises(FileNotFoundError):
        read_tracks(tmp_path / "nope.parquet")
    (tmp_path / "bad.parquet").write_bytes(b"this is not parquet")
    with pytest.raises(DemoDataError, match="not a readable Parquet"):
        read_tracks(tmp_path / "bad.parquet")


def test_demo_arrays_alignment():
    a = tracks_from_arrays(
        "d", "t", 0, "import", [0.0, 0.1, 0.2], {"elbow": np.ones((3, 3)), "wrist": 2 * np.ones((3, 3))}
    )
    b = tracks_from_arrays("d", "t", 0, "import", [0.05, 0.1], {"shoulder": np.zeros((2, 3))})
    d = demo_arrays(pl.concat([a, b]), "d")
    np.testing.assert_allclose(d.t, [0.0, 0.05, 0.1, 0.2])
    assert d.gaps("elbow").tolist() == [False, True, False, False]
    assert d.gaps("shoulder").tolist() == [True, False, False, True]
    np.testing.assert_allclose(d.wrist[0], 2.0)
    assert d.confidence["shoulder"].tolist() == [0, 1, 1, 0]
    two = pl.concat([_demo("x"), _demo("x", channel="mocap")])
    with pytest.raises(DemoDataError, match="pass channel="):
        demo_arrays(two, "x")
    assert demo_arrays(two, "x", channel="mocap").channel == "mocap"
    assert list(split_demos(pl.concat([_demo("b"), _demo("a")]))) == ["a", "b"]


def test_truth_round_trip(tmp_path):
    df = _demo("g").drop("channel", "confidence")
    write_truth(df, tmp_path / "truth.parquet")
    assert read_truth(tmp_path / "truth.parquet").equals(df)
    bad = df.with_columns(pl.lit(float("nan")).alias("x"))
    with pytest.raises(DemoDataError, match="must not contain NaN"):
        write_truth(bad, tmp_path / "t2.parquet")
