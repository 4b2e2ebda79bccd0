"""The demonstrating person: grasp offset, wrist posture, route choice and timing."""

from __future__ import annotations

import numpy as np
import pytest

from ertchd.demo import demo_arrays, mocap_tracks, sample_outline, simulate_trials, task_outline
from ertchd.demo.synthetic._arm import ArmDimensions, hand_frame, pitch_yaw
from ertchd.demo.synthetic._outline import Outline, Via
from ertchd.demo.synthetic._person import (
    GRASP_ALONG_RANGE,
    GRASP_LATERAL_MAX,
    MAX_GRASP_OFFSET,
    PHASE_JITTER,
    PHASE_SKEW_MAX,
    POSTURE_JITTER,
    REGRASP_JITTER,
    WRIST_BEND_RANGE,
    Grasp,
    Person,
    person_for_seed,
)
from ertchd.demo.synthetic._stage import ground_truth_clearance
from ertchd.demo.synthetic._tasks import (
    ROUTE_FRACTION,
    held_object_path_clearance,
    outline_gap,
    passage_clearances,
)
from ertchd.demo.synthetic._timing import PHASE_WARP_LIMIT, min_jerk
from ertchd.feature import average_feature
from ertchd.tasks import TASK_NAMES
from ertchd.tasks._frame import GRASP_FROM_WRIST

TIGHT = 1e-12
# Largest TCP-position gap the fixed mapping can make at a passage via (m): the grasp offsets
# with their jitter, the 8 cm lever turned by the largest bend (both angles at their maximum
# with jitter: 12.8° between the directions), the largest route offset (7.5 mm · 0.5) and 5 σ
# of the largest passage scatter (2 mm).
_BEND = np.hypot(*[WRIST_BEND_RANGE[1] + POSTURE_JITTER] * 2)
GAP_BOUND = (GRASP_ALONG_RANGE[1] + REGRASP_JITTER + np.sqrt(2) * (GRASP_LATERAL_MAX + REGRASP_JITTER)
             + GRASP_FROM_WRIST * 2 * np.sin(_BEND / 2) + ROUTE_FRACTION * 0.0075 + 5 * 0.002)


def _near(task: str, target: int) -> np.ndarray:
    via, seg = passage_clearances(task, target)
    near = via.copy()
    near[:-1] = np.minimum(near[:-1], seg)
    near[1:] = np.minimum(near[1:], seg)
    return near


# ----------------------------------------------------------------------------- the person
def test_drawn_people_are_within_their_bounds():
    people = [person_for_seed(s) for s in range(60)]
    for p in people:
        g = p.grasp
        assert GRASP_ALONG_RANGE[0] <= abs(g.along) <= GRASP_ALONG_RANGE[1]
        assert abs(g.left) <= GRASP_LATERAL_MAX and abs(g.up) <= GRASP_LATERAL_MAX
        for bend in (g.wrist_pitch, g.wrist_yaw):
            assert WRIST_BEND_RANGE[0] <= abs(bend) <= WRIST_BEND_RANGE[1]
        assert abs(p.phase_skew) <= PHASE_SKEW_MAX
        assert (p.regrasp_jitter, p.posture_jitter, p.phase_jitter) == (REGRASP_JITTER, POSTURE_JITTER,
                                                                        PHASE_JITTER)
    # both signs and the whole ranges are used, not a constant
    along = np.array([p.grasp.along for p in people])
    assert (along > 0).any() and (along < 0).any()
    assert np.ptp([p.grasp.left for p in people]) > GRASP_LATERAL_MAX
    assert np.ptp([abs(p.grasp.wrist_yaw) for p in people]) > 0.5 * np.ptp(WRIST_BEND_RANGE)


def test_one_person_per_seed():
    assert person_for_seed(7) == person_for_seed(7)
    assert person_for_seed(7) != person_for_seed(8)
    # the stage's per-demo seed sequences of one seed show the same person
    stage_ss = np.random.SeedSequence(7, spawn_key=(1, 3, 9)).spawn(3)[0]
    assert person_for_seed(stage_ss) == person_for_seed(7)
    trials = simulate_trials(task_outline("box_place", 2), 3, seed=7, rate_hz=50)
    assert all(tr.person == person_for_seed(7) for tr in trials)


def test_plain_wrist_outlines_are_demonstrated_by_the_nominal_person():
    tr = simulate_trials(sample_outline(), 1, seed=3)[0]
    assert tr.person == Person() and tr.grasp == Grasp()
    assert not np.any(tr.route_offsets)


def test_grasp_round_trip_and_hand_frame():
    rng = np.random.default_rng(0)
    f = np.column_stack([rng.uniform(-1, 1, (20, 3)), rng.uniform(-1.4, 1.4, 20), rng.uniform(-3, 3, 20)])
    g = Grasp(0.02, -0.01, 0.015, 0.1, -0.12)
    np.testing.assert_allclose(g.object_from_arm(g.arm_from_object(f)), f, atol=TIGHT)
    np.testing.assert_allclose(g.arm_from_object(g.object_from_arm(f)), f, atol=TIGHT)
    d, left, up = hand_frame(f[:, 3], f[:, 4])
    frame = np.stack([d, left, up], axis=-1)
    gram = np.einsum("nji,njk->nik", frame, frame)
    np.testing.assert_allclose(gram, np.broadcast_to(np.eye(3), (20, 3, 3)), atol=TIGHT)
    np.testing.assert_allclose(np.linalg.det(frame), 1.0, atol=TIGHT)  # right-handed
    # the person's grasp point is the arm's wrist + (8 cm + along) along the bent hand + lateral
    arm = g.arm_from_object(f)
    dh, lh, uh = hand_frame(arm[:, 3] + g.wrist_pitch, arm[:, 4] + g.wrist_yaw)
    grasp_point = arm[:, :3] + (GRASP_FROM_WRIST + g.along) * dh + g.left * lh + g.up * uh
    np.testing.assert_allclose(grasp_point, f[:, :3] + GRASP_FROM_WRIST * d, atol=TIGHT)
    np.testing.assert_array_equal(Grasp().arm_from_object(f), f)


def test_bad_person_input():
    with pytest.raises(ValueError, match=r"grasp offset along must be within ±0.06 m"):
        Grasp(along=0.1)
    with pytest.raises(ValueError, match="finite"):
        Grasp(left=np.nan)
    with pytest.raises(ValueError, match="wrist_yaw must be within"):
        Grasp(wrist_yaw=0.5)
    with pytest.raises(ValueError, match=r"shape \(5,\) or \(N, 5\)"):
        Grasp(along=0.01).arm_from_object(np.zeros((3, 4)))
    with pytest.raises(ValueError, match="regrasp_jitter must be >= 0"):
        Person(regrasp_jitter=-0.001)
    with pytest.raises(ValueError, match="posture_jitter must be >= 0"):
        Person(posture_jitter=-0.01)
    with pytest.raises(ValueError, match="phase_skew"):
        Person(phase_skew=0.1, phase_jitter=0.1)
    with pytest.raises(ValueError, match="regrasp_jitter must stay within"):
        Person(Grasp(along=MAX_GRASP_OFFSET), regrasp_jitter=0.001)
    with pytest.raises(ValueError, match="route radius must be a finite number >= 0"):
        Via((0.3, 0.0, 1.0), 0.0, 0.0, route=-0.002)
    with pytest.raises(ValueError, match="person must be a Person"):
        simulate_trials(sample_outline(), 1, seed=0, person=Grasp())
    with pytest.raises(ValueError, match="phase_warp"):
        min_jerk(np.array([0.0, 1.0]), np.array([[0.0], [1.0]]), np.array([0.5]),
                 phase_warp=np.array([PHASE_WARP_LIMIT]))


# ----------------------------------------------------------------------------- trials
def test_trial_grasp_jitters_around_the_person():
    trials = simulate_trials(task_outline("hook_hang", 1), 8, seed=4, rate_hz=25)
    p = trials[0].person
    offsets = np.array([tr.grasp.offset for tr in trials])
    bends = np.array([tr.grasp.bend for tr in trials])
    assert np.all(np.abs(offsets - p.grasp.offset) <= p.regrasp_jitter + TIGHT)
    assert np.all(np.abs(bends - p.grasp.bend) <= p.posture_jitter + TIGHT)
    assert np.ptp(offsets, axis=0).min() > 0  # a new grasp every trial


def test_the_arm_holds_the_object_at_the_shifted_vias_and_the_hand_is_bent():
    o = task_outline("shelf_pick", 3)
    for tr in simulate_trials(o, 2, seed=5, via_scatter=0.0, pose_scatter=0.0):
        m = tr.motion
        j = m.sample(m.knot_times)
        p, y = pitch_yaw(j["elbow"], j["wrist"])
        arm = np.column_stack([j["wrist"], p, y])
        held = tr.grasp.object_from_arm(arm)
        want = np.column_stack([o.positions + tr.route_offsets, o.pitches, o.yaws])
        np.testing.assert_allclose(held, want, atol=1e-9)
        # ... while the arm itself is not on the outline: the bent wrist and the grasp offset
        np.testing.assert_allclose(p, o.pitches - tr.grasp.wrist_pitch, atol=1e-9)
        assert np.linalg.norm(j["wrist"] - o.positions, axis=1).min() > 0.005
        # the hand tip points along the bent hand, not along the forearm
        hp, hy = pitch_yaw(tr.wrist, tr.hand)
        fp, fy = pitch_yaw(tr.elbow, tr.wrist)
        np.testing.assert_allclose(hp - fp, tr.grasp.wrist_pitch, atol=1e-9)
        np.testing.assert_allclose(np.angle(np.exp(1j * (hy - fy - tr.grasp.wrist_yaw))), 0.0, atol=1e-9)
        hand = np.linalg.norm(tr.hand - tr.wrist, axis=1)
        np.testing.assert_allclose(hand, ArmDimensions().hand, atol=1e-9)


@pytest.mark.parametrize("task", TASK_NAMES)
def test_route_offsets_respect_the_clearance(task):
    o = task_outline(task, 1)
    near = _near(task, 1)
    routes = o.routes
    assert routes[0] == routes[-1] == 0.0  # pick-up and put-down are not a way through
    assert np.all(routes <= ROUTE_FRACTION * near + TIGHT) and np.all(routes[o.stops][1:-1] > 0)
    assert np.all(routes[~o.stops] == 0.0)
    runs = o.route_runs()
    assert runs and all(np.all(np.diff(r) == 1) for r in runs)
    trials = simulate_trials(o, 12, seed=2, rate_hz=20)
    for tr in trials:
        size = np.linalg.norm(tr.route_offsets, axis=1)
        assert np.all(size <= routes + TIGHT)
        assert np.all(size[routes == 0] == 0.0)
        for run in runs:  # one way through the passage, not a zig-zag
            np.testing.assert_array_equal(tr.route_offsets[run], np.broadcast_to(tr.route_offsets[run[0]],
                                                                                 (run.size, 3)))
            assert np.linalg.norm(tr.route_offsets[run[0]]) <= routes[run].min() + TIGHT
    first = np.array([tr.route_offsets[runs[0][0]] for tr in trials])
    assert np.linalg.norm(first, axis=1).max() > 0.5 * routes[runs[0]].min()  # the ball is used
    assert np.ptp(first, axis=0).min() > 0  # routes differ between trials


def test_timing_varies_across_trials():
    o = task_outline("box_place", 0)
    trials = simulate_trials(o, 6, seed=11, rate_hz=50)
    p = trials[0].person
    warps = np.array([tr.motion.phase_warp for tr in trials])
    assert warps.shape == (6, len(o.vias) - 1)
    assert np.all(np.abs(warps - p.phase_skew) <= p.phase_jitter + TIGHT)
    assert np.ptp(warps, axis=0).min() > 0.01 and np.ptp([tr.duration for tr in trials]) > 0.1
    # the warp re-times a segment: vias still reached on time, the phase at half time moved
    m = trials[0].motion
    tk = m.knot_times
    q_warp = min_jerk(tk, m.knot_wrist, tk, stop_at_vias=True, phase_warp=m.phase_warp)
    np.testing.assert_allclose(q_warp, m.knot_wrist, atol=TIGHT)
    mid = 0.5 * (tk[:-1] + tk[1:])
    q = min_jerk(tk, m.knot_wrist, mid, stop_at_vias=True, phase_warp=m.phase_warp)
    seg = np.diff(m.knot_wrist, axis=0)
    moving = np.linalg.norm(seg, axis=1) > 0.01
    share = np.sum((q - m.knot_wrist[:-1]) * seg, axis=1)[moving] / np.sum(seg * seg, axis=1)[moving]
    s = 0.5 + m.phase_warp[moving]  # rest-to-rest minimum jerk covers 10 s³ − 15 s⁴ + 6 s⁵ at phase s
    np.testing.assert_allclose(share, 10 * s**3 - 15 * s**4 + 6 * s**5, atol=1e-9)
    assert np.all(np.abs(share - 0.5) > 0.0)


def test_deterministic_and_prefix_stable():
    o = task_outline("hook_hang", 4)
    a = simulate_trials(o, 2, seed=9, rate_hz=20)
    b = simulate_trials(o, 3, seed=9, rate_hz=20)
    for x, y in zip(a, b, strict=False):
        np.testing.assert_array_equal(x.wrist, y.wrist)
        np.testing.assert_array_equal(x.route_offsets, y.route_offsets)
        assert x.grasp == y.grasp
    assert simulate_trials(o, 1, seed=10, rate_hz=20)[0].grasp != a[0].grasp


# ----------------------------------------------------------------------------- person vs robot
@pytest.mark.parametrize("task", TASK_NAMES)
def test_the_mapping_back_is_no_longer_exact_but_bounded(task):
    target = 2
    o = task_outline(task, target)
    trials = simulate_trials(o, 3, seed=1, rate_hz=100)
    for tr in trials:
        pos, ang = outline_gap(task, target, tr.arm_feature)
        assert np.all(pos[o.stops] > 0.003), pos  # more than a few mm at every passage via
        assert np.all(ang[o.stops] > np.deg2rad(1.0)), ang
        assert np.all(pos[o.stops] < GAP_BOUND) and np.all(ang[o.stops] < _BEND + np.deg2rad(1.0))
        # the person's own reading of the same arm is the outline (up to the tiny passage scatter)
        own_pos, own_ang = outline_gap(task, target, tr.object_feature)
        assert np.all(own_pos[o.stops] < 0.01) and np.all(own_ang[o.stops] < np.deg2rad(1.0))
    # the averaged mocap feature keeps the person's offset: it does not average out
    demos = [demo_arrays(mocap_tracks(tr, f"d{i}", task, target, seed=i), f"d{i}")
             for i, tr in enumerate(trials)]
    pos, ang = outline_gap(task, target, average_feature(demos).mean)
    rms = np.sqrt(np.mean(pos[o.stops] ** 2))
    assert 0.005 < rms < GAP_BOUND and np.deg2rad(1.0) < np.sqrt(np.mean(ang[o.stops] ** 2)) < _BEND + 0.05


@pytest.mark.parametrize("task", TASK_NAMES)
def test_the_persons_held_object_path_is_collision_free(task):
    target = 4
    o = task_outline(task, target)
    fixed_worst = np.inf
    for tr in simulate_trials(o, 3, seed=6, rate_hz=100):
        assert held_object_path_clearance(task, target, tr).min() >= 0.0
        fixed_worst = min(fixed_worst, ground_truth_clearance(task, target, tr).min())
    assert fixed_worst < 0.0  # the robot replaying the person's arm through the fixed mapping collides


def test_the_route_check_has_teeth():
    # a person taking routes far wider than the passage's clearance hits the shelf
    o = task_outline("shelf_pick", 0)
    wide = Outline(tuple(Via(v.position, v.pitch, v.yaw, v.scatter, v.stop, 8 * v.route) for v in o.vias),
                   o.shoulder, o.name, o.shoulders, held_object=True)
    worst = min(held_object_path_clearance("shelf_pick", 0, tr).min()
                for tr in simulate_trials(wide, 4, seed=0, rate_hz=100))
    assert worst < 0.0
