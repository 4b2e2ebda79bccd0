"""Demonstrator kinematics and the motion-capture channel."""

import numpy as np
import pytest

from ertchd.demo import mocap_tracks, sample_outline, simulate_trials, split_demos, truth_table
from ertchd.demo._tracks import validate_truth
from ertchd.demo.synthetic._arm import ArmDimensions, pitch_yaw
from ertchd.demo.synthetic._mocap import MOCAP_NOISE_MAE
from ertchd.demo.synthetic._outline import Outline, Via
from ertchd.demo.synthetic._timing import min_jerk
from ertchd.robot import direction_from_pitch_yaw, pitch_yaw_from_direction


@pytest.fixture(scope="module")
def trials():
    return simulate_trials(sample_outline(), 6, seed=11, rate_hz=100.0)


def test_segment_lengths_constant(trials):
    dims = ArmDimensions()
    for tr in trials:
        np.testing.assert_allclose(np.linalg.norm(tr.elbow - tr.shoulder, axis=1), dims.upper_arm, atol=1e-9)
        np.testing.assert_allclose(np.linalg.norm(tr.wrist - tr.elbow, axis=1), dims.forearm, atol=1e-9)
        np.testing.assert_allclose(np.linalg.norm(tr.hand - tr.wrist, axis=1), dims.hand, atol=1e-9)


def test_hand_tip_on_elbow_wrist_line(trials):
    for tr in trials:
        fore = (tr.wrist - tr.elbow) / np.linalg.norm(tr.wrist - tr.elbow, axis=1)[:, None]
        hand = (tr.hand - tr.wrist) / np.linalg.norm(tr.hand - tr.wrist, axis=1)[:, None]
        np.testing.assert_allclose(hand, fore, atol=1e-9)  # same line, same direction
        p, y = pitch_yaw(tr.elbow, tr.wrist)
        p2, y2 = pitch_yaw(tr.wrist, tr.hand)
        np.testing.assert_allclose(p, p2, atol=1e-9)
        np.testing.assert_allclose(y, y2, atol=1e-9)


def test_shoulder_fixed_and_time_base(trials):
    for tr in trials:
        assert np.ptp(tr.shoulder, axis=0).max() == 0.0
        assert tr.t[0] == 0.0 and tr.t[-1] <= tr.duration + 1e-12
        np.testing.assert_allclose(np.diff(tr.t), 0.01)
        assert tr.shoulder.shape == tr.elbow.shape == tr.wrist.shape == tr.hand.shape


def test_durations_in_range():
    trials = simulate_trials(sample_outline(), 40, seed=3, rate_hz=20.0)
    d = np.array([tr.duration for tr in trials])
    assert d.min() >= 2.0 and d.max() <= 5.0
    assert np.ptp(d) > 1.5  # really drawn


def test_deterministic_and_prefix_stable():
    a = simulate_trials(sample_outline(), 3, seed=5)
    b = simulate_trials(sample_outline(), 5, seed=5)
    c = simulate_trials(sample_outline(), 3, seed=6)
    for x, y in zip(a, b[:3], strict=True):
        np.testing.assert_array_equal(x.wrist, y.wrist)
        np.testing.assert_array_equal(x.elbow, y.elbow)
    assert not np.allclose(a[0].wrist[: len(c[0].t)][:10], c[0].wrist[:10])


def test_scatter_is_small_but_present(trials):
    o = sample_outline()
    starts = np.stack([tr.wrist[0] for tr in trials])
    dev = np.linalg.norm(starts - o.positions[0], axis=1)
    assert 0.0 < dev.mean() < 0.08  # a few cm
    sh = np.stack([tr.shoulder[0] for tr in trials])
    assert np.linalg.norm(sh - o.shoulder, axis=1).max() < 0.05


def test_motion_smooth_and_starts_at_rest(trials):
    tr = trials[0]
    v = np.gradient(tr.wrist, tr.t, axis=0)
    speed = np.linalg.norm(v, axis=1)
    assert speed[0] < 1e-2 and speed[-1] < 1e-2
    assert speed.max() < 2.0  # human-like, no jumps
    acc = np.gradient(v, tr.t, axis=0)
    assert np.abs(np.diff(acc, axis=0)).max() < 3.0  # no velocity kinks (would be ~10)


def test_min_jerk_hits_knots_and_rests():
    tk = np.array([0.0, 1.0, 2.5])
    knots = np.array([[0.0], [1.0], [0.0]])
    q = min_jerk(tk, knots, tk)
    np.testing.assert_allclose(q, knots, atol=1e-12)
    t = np.linspace(0, 2.5, 501)
    q = min_jerk(tk, knots, t, stop_at_vias=True)[:, 0]
    assert q.max() <= 1.0 + 1e-12 and q.min() >= -1e-12  # rest-to-rest: no overshoot


def test_pitch_yaw_convention():
    d = direction_from_pitch_yaw(0.3, -1.2)
    assert d[2] < 0  # positive pitch points down
    p, y = pitch_yaw_from_direction(d)
    assert p == pytest.approx(0.3) and y == pytest.approx(-1.2)
    np.testing.assert_allclose(direction_from_pitch_yaw(0.0, np.pi / 2), [0, 1, 0], atol=1e-12)


def test_reachable_via_direction_is_realised():
    # a via whose direction is reachable must be met closely by the swivel IK
    o = sample_outline()
    tr = simulate_trials(o, 1, seed=0, via_scatter=0.0, pose_scatter=0.0, shoulder_scatter=0.0)[0]
    p0, y0 = pitch_yaw(tr.elbow[0], tr.wrist[0])
    assert abs(p0 - o.vias[0].pitch) < 0.1 and abs(y0 - o.vias[0].yaw) < 0.15


def test_bad_outlines():
    with pytest.raises(ValueError, match="at least two"):
        Outline((Via((0.3, 0, 1.2), 0, 0),), (0, -0.19, 1.4))
    with pytest.raises(ValueError, match="from the shoulder"):
        o = Outline((Via((0.3, -0.1, 1.2), 0, 0), Via((2.0, 0, 1.2), 0, 0)), (0, -0.19, 1.4))
        simulate_trials(o, 1, seed=0)
    with pytest.raises(ValueError, match="3 finite"):
        Via((np.nan, 0, 1), 0, 0)


def test_mocap_channel():
    tr = simulate_trials(sample_outline(), 1, seed=1)[0]
    df = mocap_tracks(tr, "d0", "shelf-pick", 2, seed=0)
    assert set(df["joint"].unique()) == {"shoulder", "elbow", "wrist", "hand"}
    d = split_demos(df)["d0"]
    np.testing.assert_allclose(np.diff(d.t), 0.01)
    truth = tr.motion.sample(d.t)
    err = np.concatenate([np.abs(d.joints[j] - truth[j]).ravel() for j in truth])
    assert err.mean() == pytest.approx(MOCAP_NOISE_MAE, rel=0.1)
    assert np.all(d.confidence["wrist"] == 1.0)


def test_truth_table_valid():
    tr = simulate_trials(sample_outline(), 1, seed=1, rate_hz=50)[0]
    df = validate_truth(truth_table(tr, "d0", "shelf-pick", 0))
    assert df.height == 4 * tr.t.size
