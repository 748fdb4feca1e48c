"""Postures after rectify (issue #10): knees about the original's hinge, within its range."""

import numpy as np
import pytest

from eqapp.core.feet.posture import (
    LIMIT_MARGIN_DEG,
    HingeLimits,
    hinge_axis,
    knee_flexion,
    knee_past_range,
    knee_swing,
    limit_flexion,
    pelvis_drop,
    travel_direction,
)
from eqapp.core.feet.rectify import find_feet, rectify
from eqapp.core.motion.units import guess_units

from ._clips import load_clip
from ._rectify_clips import GAITS


@pytest.fixture(scope="module")
def walk(clip_dir):
    return load_clip(clip_dir, "cmu_02_01_walk")


def _knee_x(motion, gain_backwards: float):
    """The walk with each knee's X rotation (its flexion channel on CMU) turned the other
    way times ``gain_backwards``: knees that bend backwards, as a bad edit makes them."""
    ch = np.array(motion.channels)
    sk = motion.skeleton
    for name in ("LeftLeg", "RightLeg"):
        j = sk.index(name)
        col = sk.channel_starts[j] + sk.channels[j].index("Xrotation")
        ch[:, col] *= -gain_backwards
    return motion.with_channels(ch)


def test_flexion_is_signed_about_the_originals_hinge(walk):
    feet = find_feet(walk.skeleton)
    flex = knee_flexion(walk, feet)
    assert flex.shape == (walk.n_frames, 2)
    assert 40 < flex.max() < 90 and -3 < flex.min() < 15  # a walk: bent forwards
    backwards = knee_flexion(_knee_x(walk, 1.0), feet, reference=walk)
    assert backwards.min() < -40  # the same bends, the other way, read as negative


def test_a_hinge_that_flips_in_the_edit_is_taken_from_the_original(walk):
    # The edited clip's own hinge would point the other way (its knees bend backwards): the
    # repaired knees bend forwards, within the original's range, in both modes.
    feet = find_feet(walk.skeleton)
    edited = _knee_x(walk, 0.6)
    own = hinge_axis(edited, feet[0])
    assert own @ hinge_axis(walk, feet[0]) < 0  # the flip the old solver fell for
    for mode in ("fast", "optimize"):
        fixed = rectify(edited, walk, mode=mode)
        flex = knee_flexion(fixed, feet, reference=walk)
        assert flex.min() >= -LIMIT_MARGIN_DEG, mode
        assert knee_past_range(fixed, walk, feet).max() <= LIMIT_MARGIN_DEG, mode


def test_limits_off_lets_the_edit_past_the_range(walk):
    feet = find_feet(walk.skeleton)
    edited = _knee_x(walk, -1.6)  # 1.6x the flexion: far past the original's deepest bend
    assert knee_past_range(edited, walk, feet).max() > 20
    free = rectify(edited, walk, limits=False)
    held = rectify(edited, walk, limits=True)
    assert knee_past_range(free, walk, feet).max() > 10
    assert knee_past_range(held, walk, feet).max() <= LIMIT_MARGIN_DEG


def test_a_target_out_of_reach_straightens_the_knee_no_further_than_the_limit(walk):
    # The root lifted by half a leg: the planted feet cannot reach their anchors without
    # the hips coming down; the knees stop at their limit, the result stays finite.
    feet = find_feet(walk.skeleton)
    units = guess_units(walk)
    ch = np.array(walk.channels)
    ch[:, walk.skeleton.position_columns[0][units.up_index]] += 45.0 / units.scale_to_cm
    lifted = walk.with_channels(ch)
    fixed = rectify(lifted, walk)
    assert np.isfinite(fixed.channels).all()
    assert knee_past_range(fixed, walk, feet).max() <= LIMIT_MARGIN_DEG
    assert pelvis_drop(lifted, fixed) > 20  # the hips came down to reach


def test_limit_flexion_keeps_the_originals_range_and_stops_within_the_margin():
    limits = HingeLimits(
        np.array([1.0, 0.0, 0.0]), np.radians(10.0), np.radians(70.0), np.radians(2)
    )
    inside = np.radians(np.linspace(10.0, 70.0, 61))
    np.testing.assert_allclose(limit_flexion(inside, limits), inside, atol=1e-12)
    wild = np.radians(np.linspace(-90.0, 170.0, 500))
    out = np.degrees(limit_flexion(wild, limits))
    assert out.min() > 8.0 - 1e-9 and out.max() < 72.0 + 1e-9
    assert np.all(np.diff(out) >= -1e-12)  # monotone: no fold-back


def test_knee_swing_and_pelvis_drop_measure_what_they_say(walk):
    feet = find_feet(walk.skeleton)
    units = guess_units(walk)
    direction = travel_direction(walk, units.up_index)
    assert abs(direction[units.up_index]) < 1e-12 and np.isclose(np.linalg.norm(direction), 1)
    swing = knee_swing(walk, feet, direction)
    assert 20 < swing < 80  # cm, a walking knee's fore-aft range about the pelvis
    assert pelvis_drop(walk, walk) == 0.0
    ch = np.array(walk.channels)
    ch[:, walk.skeleton.position_columns[0][units.up_index]] -= 3.0 / units.scale_to_cm
    assert pelvis_drop(walk, walk.with_channels(ch)) == pytest.approx(3.0)


@pytest.mark.parametrize("name", GAITS)
def test_the_large_step_edit_repaired_keeps_the_body(clip_dir, name):
    # Issue #10's targets for fast mode on every walk, run and jump clip.
    import eqapp
    from eqapp.core.feet.contacts import detect_contacts
    from eqapp.core.feet.metrics import foot_metrics

    from ._rectify_clips import gains_for

    original = load_clip(clip_dir, name)
    units = guess_units(original)
    feet = find_feet(original.skeleton)
    contacts = detect_contacts(original, feet, units)
    same = rectify(original, original, contacts, feet=feet)
    d = np.linalg.norm(same.global_positions() - original.global_positions(), axis=-1)
    d *= units.scale_to_cm
    assert d.mean() <= 0.5
    # (the hop's: 7.6 cm while its shuffling 2.8 s stance was one anchor; 3.2 split)
    assert np.percentile(d, 99) <= 5.0
    edited = eqapp.Equalizer(original).apply(gains_for(original))
    fixed = rectify(edited, original, contacts, feet=feet)
    m = foot_metrics(fixed, reference=original, contacts=contacts, feet=feet)
    assert m["slide_mean_cm"] <= 0.05 and m["penetration_max_mm"] <= 2.0
    assert m["root_travel_cm"] >= 1.15 * m["reference_root_travel_cm"]
    assert pelvis_drop(edited, fixed) <= 3.0
    assert knee_past_range(fixed, original, feet).max() <= LIMIT_MARGIN_DEG
    assert knee_past_range(edited, original, feet).max() > 10  # the edit did overbend them
    direction = travel_direction(original, units.up_index)
    # The swing the edit added survives in part (1.04-1.35x the original's; the edit's own
    # is 1.06-1.43x): issue #10 asks 1.3x, met on the walk cmu_02_01 only.
    assert knee_swing(fixed, feet, direction) > knee_swing(original, feet, direction)
    # Per stride (the target's meaning: the whole clip's is set by crouches and stops): the
    # knees 1.31-1.51x, the steps themselves (the ankles' fore-aft range) 1.37-1.91x.
    from eqapp.core.feet.posture import stride_swing_ratio

    assert stride_swing_ratio(fixed, original, feet, contacts) >= 1.3
    assert stride_swing_ratio(fixed, original, feet, contacts, part=2) >= 1.3


def _arm(elbow_degrees) -> "object":
    """A hand-made arm: shoulder (root) → elbow → wrist, 10 units each, hanging down (−Y),
    the elbow bending about its own Z by ``elbow_degrees`` (F,)."""
    import eqapp
    from eqapp.core.motion.skeleton import EndSite, Skeleton

    sk = Skeleton(
        ("shoulder", "elbow", "wrist"),
        np.array([-1, 0, 1]),
        np.array([(0, 0, 0), (0, -10, 0), (0, -10, 0)], float),
        (("Xposition", "Yposition", "Zposition", "Zrotation"), ("Zrotation",), ("Zrotation",)),
        (EndSite(2, (0, -5, 0)),),
    )
    ch = np.zeros((len(elbow_degrees), 6))
    ch[:, 4] = elbow_degrees
    return eqapp.Motion(sk, 1 / 30, ch)


def test_limited_hinges_by_hand():
    # Own range 30..90 degrees about +Z, margin 2: backwards (-20) and overbent (150) come
    # back to the soft bounds 28 and 92; inside the range nothing turns.
    from eqapp.core.feet.posture import limited_hinges

    reference = _arm(np.linspace(30.0, 90.0, 7))
    edited = _arm(np.array([-20.0, 29.0, 30.0, 60.0, 90.0, 91.0, 150.0]))
    assert np.allclose(hinge_axis(reference, (0, 1, 2)), [0, 0, 1])
    out = limited_hinges(edited, reference, [(0, 1, 2)])
    R = out[1]
    got = np.degrees(np.arctan2(R[:, 1, 0], R[:, 0, 0]))
    want = np.degrees(
        limit_flexion(
            np.radians(edited.channels[:, 4]), HingeLimits(np.eye(3)[2], *np.radians([30, 90, 2]))
        )
    )
    assert np.allclose(got, want, atol=1e-9)
    assert got[0] == pytest.approx(28.0, abs=1e-6) and got[-1] == pytest.approx(92.0, abs=1e-6)
    assert np.allclose(got[2:5], [30.0, 60.0, 90.0], atol=1e-12)
    # the soft shoulders, 2 degrees wide: 30 - 2 (1 - exp(-(30 - 29) / 2)), and above
    assert got[1] == pytest.approx(30 - 2 * (1 - np.exp(-0.5)), abs=1e-9)
    assert got[5] == pytest.approx(90 + 2 * (1 - np.exp(-0.5)), abs=1e-9)
    assert limited_hinges(reference, reference, [(0, 1, 2)]) == {}  # nothing to turn


def test_limited_hinges_skips_chains_that_bend_as_the_reference(monkeypatch):
    # An unedited arm (the same channels below the shoulder) is not measured at all: a
    # legs-only edit pays next to nothing for the elbow pass. A changed shoulder alone
    # does not move the flexion either, so it is skipped too; a changed elbow is measured.
    from eqapp.core.feet import posture

    reference = _arm(np.linspace(30.0, 90.0, 7))
    calls = []
    real = posture.hinge_limits
    monkeypatch.setattr(posture, "hinge_limits", lambda *a, **k: calls.append(a) or real(*a, **k))
    shoulder = reference.with_channels(reference.channels + np.eye(6)[3] * 40.0)
    assert posture.limited_hinges(shoulder, reference, [(0, 1, 2)]) == {}
    assert calls == []
    bent = reference.with_channels(reference.channels + np.eye(6)[4] * 1.0)
    assert 1 in posture.limited_hinges(bent, reference, [(0, 1, 2)])
    assert len(calls) == 1


@pytest.mark.parametrize("name", GAITS)
def test_rectify_keeps_edited_elbows_in_range(clip_dir, name):
    # "Livelier arms" (A x 1.6 on the arms) bends elbows 10-190 degrees past the clip's
    # own range; with limits on rectify brings them back, off it leaves them.
    from eqapp.core.motion.roles import find_roles
    from tests.zoo.compare import long_steps

    original = load_clip(clip_dir, name)
    arms = [(a.shoulder, a.elbow, a.wrist) for a in find_roles(original).arms]
    assert len(arms) == 2  # both CMU arms found
    edited = long_steps(original, "Livelier arms")
    assert knee_past_range(edited, original, arms).max() > 10.0
    fixed = rectify(edited, reference=original)
    assert knee_past_range(fixed, original, arms).max() <= LIMIT_MARGIN_DEG + 1e-6
    loose = rectify(edited, reference=original, limits=False)
    assert np.allclose(
        loose.global_positions()[:, arms[0][2]], edited.global_positions()[:, arms[0][2]]
    )
    same = rectify(original, reference=original)
    wrists = [a[2] for a in arms]
    assert np.allclose(same.global_positions()[:, wrists], original.global_positions()[:, wrists])


def test_stride_swing_sees_the_steps_not_a_crouch(clip_dir):
    # cmu_131_01 starts crouched: the whole-clip knee range is that crouch's, which the edit
    # folds deeper and repair (feet on the ground) unfolds: 1.18 -> 1.05. Per stride the
    # edit widens the steps 1.34x and repair keeps them (1.42).
    import eqapp
    from eqapp.core.feet.contacts import detect_contacts
    from eqapp.core.feet.posture import stride_swing_ratio

    from ._rectify_clips import gains_for

    original = load_clip(clip_dir, "cmu_131_01_mj_start_walk_stop")
    feet = find_feet(original)
    contacts = detect_contacts(original, feet)
    assert stride_swing_ratio(original, original, feet, contacts) == 1.0
    edited = eqapp.Equalizer(original).apply(gains_for(original))
    fixed = rectify(edited, original, contacts, feet=feet)
    assert stride_swing_ratio(edited, original, feet, contacts) > 1.3
    assert stride_swing_ratio(fixed, original, feet, contacts) > 1.3
    direction = travel_direction(original, guess_units(original).up_index)
    whole = knee_swing(fixed, feet, direction) / knee_swing(original, feet, direction)
    assert whole < 1.15
    standing = original.with_channels(np.repeat(original.channels[:1], original.n_frames, 0))
    c_still = detect_contacts(standing, feet)
    assert np.isnan(stride_swing_ratio(standing, standing, feet, c_still))  # no stride


def test_a_shuffle_while_turning_is_no_stride(clip_dir):
    # The OptiTrack clip turns on the spot: between two strikes of the right foot its pelvis
    # moves 22 cm (a quarter leg) while the foot itself moves 5; that read as the clip's one
    # stride, and its swing ratio as 5.8x. Every stride of a walk moves the foot a step.
    from eqapp.core.feet.contacts import detect_contacts
    from eqapp.core.feet.posture import strides

    turning = load_clip(clip_dir, "optitrack_arena_louise_long")
    feet = find_feet(turning)
    assert strides(turning, feet, detect_contacts(turning, feet)) == [[], []]
    walk = load_clip(clip_dir, "cmu_02_01_walk")
    feet = find_feet(walk)
    assert [len(s) for s in strides(walk, feet, detect_contacts(walk, feet))] == [2, 2]


def test_reach_offsets_by_hand():
    # Hips 20 apart, 100 up. The left foot 15 out to the side is 101.1 away (may be 100 at
    # most), the right one under its hip 95 away (must be 96 at least, its knee at the
    # limit): lowering the body helps one and hurts the other; shifting it toward the left
    # foot satisfies both. A frame with both inside is left alone; so is a leg not planted.
    from eqapp.core.feet.posture import reach_offsets

    hips = np.array([[[-10.0, 100.0, 0.0]] * 3, [[10.0, 100.0, 0.0]] * 3])  # (L=2, F=3, 3)
    targets = np.array(
        [
            [[-25.0, 0.0, 0.0], [-10.0, 2.0, 0.0], [-25.0, 0.0, 0.0]],
            [[10.0, 5.0, 0.0], [10.0, 2.0, 0.0], [10.0, 5.0, 0.0]],
        ]
    )
    shortest = np.full((2, 3), 96.0)
    shortest[0] = 0.0
    longest = np.full((2, 3), 100.0)
    active = np.ones((2, 3))
    active[:, 2] = [1.0, 0.0]  # frame 2: only the left foot planted
    move = reach_offsets(hips, targets, shortest, longest, active, np.ones(3, bool))
    dist = np.linalg.norm(targets - (hips + move), axis=-1)
    assert dist[0, 0] <= 100.0 + 1e-4 and dist[1, 0] >= 96.0 - 1e-4
    assert move[0, 0] < -1.0 and abs(move[0, 2]) < 1e-12  # toward the left foot
    assert np.all(move[1] == 0.0)  # both legs inside their shells
    assert dist[0, 2] == pytest.approx(100.0, abs=1e-4)  # pulled toward the left foot only
    flat = reach_offsets(hips, targets, shortest, longest, active, np.array([False, True, True]))
    assert np.all(flat[:, 0] == 0.0)  # a root that cannot move along x does not


def test_a_landing_held_above_the_ground_comes_down_along_the_legs_swing(clip_dir):
    # cmu_131_02: the edit lands the right foot 7-9 cm above the ground, its knee still bent
    # 88 degrees (the original's 75). Put straight down, the knee straightened and the thigh
    # went back to the original's angle: 1.27x the original's stride swing. Along the leg's
    # swing, the body carried over the farther anchor to the toe-off, the swing survives.
    import eqapp
    from eqapp.core.feet import rectify as module
    from eqapp.core.feet.contacts import detect_contacts
    from eqapp.core.feet.metrics import foot_metrics
    from eqapp.core.feet.posture import stride_swing_ratio
    from eqapp.core.motion.roles import find_roles

    from ._rectify_clips import gains_for

    original = load_clip(clip_dir, "cmu_131_02_mj_start_walk_stop")
    units = guess_units(original)
    feet = find_feet(original.skeleton)
    contacts = detect_contacts(original, feet, units)
    edited = eqapp.Equalizer(original).apply(gains_for(original))
    solver = module._Solver(edited, original, contacts, feet)
    foot_R = solver._foot_orientations()
    toe_vec = {f.name: solver._toe_vec_fl(f, foot_R[f.name]).T for f in feet}
    delta = solver._root_offset() * solver.movable[solver.horiz]
    moves, carry = solver._landings(toe_vec, delta)
    path = original.global_positions()[:, find_roles(original).pelvis]
    legs = solver.prep.leg_size
    for f in feet:
        plan = solver.prep.foot[f.name]
        starts = np.array([s for s, _ in plan.stances])
        ends = np.array([e for _, e in plan.stances])
        move = moves[f.name]
        assert np.all(move[:, units.up_index] == 0)  # along the ground (then on its plane)
        assert np.linalg.norm(move, axis=-1).max() <= module.LANDING_REACH * legs + 1e-9
        assert np.all(move[starts == 0] == 0)  # a stance the clip opens with is no landing
        # forward: along the way the original's pelvis travels over the stance
        travel = path[ends] - path[starts]
        travel[:, units.up_index] = 0
        along = np.einsum("sa,sa->s", move, travel) / np.linalg.norm(travel, axis=-1)
        assert np.allclose(along, np.linalg.norm(move, axis=-1))
        assert (along > 0.01 * legs).sum() >= 4  # the landings the edit holds up
    assert np.abs(carry).max() > 0  # the body travels over the farther anchors
    for mode, before in (("fast", 1.27), ("optimize", 1.39)):
        fixed = rectify(edited, original, contacts, mode=mode, feet=feet)
        assert stride_swing_ratio(fixed, original, feet, contacts) >= 1.45 > before
        m = foot_metrics(fixed, reference=original, contacts=contacts, feet=feet)
        assert m["slide_mean_cm"] <= 0.05 and m["penetration_max_mm"] <= 2.0
        assert knee_past_range(fixed, original, feet).max() <= LIMIT_MARGIN_DEG


def test_the_jog_as_loaded_is_the_zoos_and_keeps_its_knee_swing_re_expressed(clip_dir):
    """The jog opens on a T-pose frame whose jump is only 8.4x a typical frame's: kept, its
    low-pass ringing hid the clip's first left stance, and the canonical jog measured 1.34x
    stride swing where every zoo rig of it (cut after that frame) measured 1.30. The same
    motion in another convention (names, Z up, a static root, cm) gives the same repair."""
    from eqapp.core.feet.metrics import posture_metrics
    from tests.zoo import compare
    from tests.zoo.rigs import build_rig, canonical

    jog = load_clip(clip_dir, "cmu_unidentified_jog")
    cut = canonical("cmu_unidentified_jog")
    assert np.array_equal(jog.channels, cut.channels)
    rig = build_rig("cmu_unidentified_jog", "unreal_z_cm").motion
    mine = posture_metrics(compare.repaired(rig), rig)
    theirs = posture_metrics(compare.repaired(jog), jog)
    for key in ("knee_swing_ratio", "stride_swing_ratio", "stride_step_ratio"):
        assert mine[key] == pytest.approx(theirs[key], abs=0.005)
    assert mine["pelvis_drop_cm"] == pytest.approx(theirs["pelvis_drop_cm"], abs=0.05)
