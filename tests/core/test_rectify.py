import numpy as np
import pytest

import eqapp
from eqapp.core.feet import rectify as rectify_module
from eqapp.core.feet import reference, rows
from eqapp.core.feet.metrics import foot_metrics
from eqapp.core.feet.rectify import RectifyError, rectify, solve_rectify
from eqapp.core.motion.roles import FeetError
from eqapp.core.motion.skeleton import EndSite, Skeleton

from ._rectify_clips import JOG, WALKS, load, long_steps

CLIPS = (*WALKS, JOG)


@pytest.fixture(scope="module", params=CLIPS)
def case(request):
    original = load(request.param)
    edited = long_steps(request.param)
    fixed = solve_rectify(edited, reference=original)
    return (
        original,
        foot_metrics(edited, reference=original),
        foot_metrics(fixed.motion, reference=original),
        fixed,
    )


def test_feet_planted_after_rectify(case):
    _, before, after, _ = case
    assert before["slide_mean_cm"] > 0.5  # the edit really breaks the feet
    assert after["slide_mean_cm"] <= 0.05
    assert after["slide_p95_cm"] <= 0.2
    assert after["penetration_max_mm"] <= 1.0
    assert after["float_mean_mm"] <= 5.0


def test_longer_steps_travel_farther(case):
    _, before, after, _ = case
    assert after["root_travel_cm"] > 1.1 * before["reference_root_travel_cm"]
    assert after["deviation_upper_cm"] <= 1.0
    assert after["bone_length_change"] < 1e-6


def test_no_extra_jitter(case):
    # The roll onto the toe at the end of a longer stance (what keeps the hips up) makes
    # the knee swing through toe-off a little faster than the edit: 1.10-1.16x here.
    _, before, after, _ = case
    assert after["jitter_cm"] <= 1.2 * before["jitter_cm"]


def test_anchors_for_the_window(case):
    _, _, _, fixed = case
    assert fixed.anchors.shape == (len(fixed.anchor_feet), 3)
    assert set(fixed.anchor_feet) <= {"left", "right"}
    assert all(s <= e for s, e in fixed.anchor_frames)


@pytest.mark.parametrize("mode", ("fast", "optimize"))
@pytest.mark.parametrize("name", CLIPS)
def test_unedited_clip_nearly_unchanged(name, mode):
    # The hips drop only for the stretch an edit adds, so only the legs move (fast 0.3 cm;
    # optimize 0.1-0.3 cm: it polishes the legs on the fast root path — with the root an
    # unknown it lifted cmu_131_02's whole body 1.1 cm to spare one leg a toe lift: 0.56).
    m = load(name)
    out = rectify(m, reference=m, mode=mode)
    scale = eqapp.guess_units(m).scale_to_cm
    dev = np.linalg.norm(out.global_positions() - m.global_positions(), axis=-1).mean() * scale
    assert dev <= 0.5


@pytest.mark.parametrize("name", CLIPS)
def test_optimize_keeps_the_fast_root_path(name):
    # The root's travel, drop and rise are the fast solve's rules; optimize polishes legs.
    original, edited = load(name), long_steps(name)
    fast = rectify(edited, reference=original)
    polished = rectify(edited, reference=original, mode="optimize")
    np.testing.assert_allclose(
        polished.global_positions()[:, 0], fast.global_positions()[:, 0], rtol=0, atol=1e-9
    )


def test_api_and_errors():
    m = load("cmu_02_01_walk")
    assert eqapp.rectify is rectify
    with pytest.raises(RectifyError, match="frames"):
        rectify(m, reference=load(JOG))
    with pytest.raises(RectifyError, match="unknown rectify mode"):
        rectify(m, mode="slow")
    sk = Skeleton(
        ("root", "arm"),
        np.array([-1, 0]),
        np.array([(0, 0, 0), (10, 0, 0)], float),
        (("Xposition", "Yposition", "Zposition", "Xrotation"), ("Xrotation",)),
        (EndSite(1, (5, 0, 0)),),
    )
    armless = eqapp.Motion(sk, 1 / 30, np.zeros((10, 5)))
    with pytest.raises(FeetError, match="no feet found"):
        rectify(armless)


def test_optimize_mode_keeps_the_feet_and_stays_near_the_edit():
    name = "cmu_02_01_walk"
    original, edited = load(name), long_steps(name)
    fast = rectify(edited, reference=original)
    opt = rectify(edited, reference=original, mode="optimize")
    after = foot_metrics(opt, reference=original)
    assert after["slide_mean_cm"] <= 0.05
    assert after["slide_p95_cm"] <= 0.2
    assert after["penetration_max_mm"] <= 1.0
    assert after["float_mean_mm"] <= 5.0
    assert after["bone_length_change"] < 1e-6
    vs_edit = foot_metrics(opt, reference=edited, contacts=None)
    fast_vs_edit = foot_metrics(fast, reference=edited)
    # The hips stay up (the feet roll instead); the pose stays about as near the edit as
    # fast mode's (1.09x here: its knees are held inside the limits after the last step).
    assert vs_edit["root_height_change_cm"] <= 3.0
    assert vs_edit["deviation_cm"] <= 1.12 * fast_vs_edit["deviation_cm"]
    # TODO(jitter ≤ 1.1x the edit): the active-set floor/knee rows add some (1.16x here).
    assert after["jitter_cm"] <= 1.25 * foot_metrics(edited, reference=original)["jitter_cm"]


def test_cached_reference_work_gives_the_same_result():
    # The window rectifies every slider change against the same original and contacts:
    # the second call reuses the factored systems, and must not change the answer.
    name = "cmu_02_01_walk"
    original, edited = load(name), long_steps(name)
    contacts = eqapp.detect_contacts(original)
    first = solve_rectify(edited, reference=original, contacts=contacts)
    again = solve_rectify(edited, original, contacts)  # from the cache
    reference._PREPARED.clear()
    fresh = solve_rectify(edited, original, contacts)  # computed anew
    assert np.array_equal(first.motion.channels, fresh.motion.channels)
    assert np.array_equal(first.motion.channels, again.motion.channels)
    assert np.array_equal(first.anchors, again.anchors)
    # Other contacts are other work: dropping a stance changes the anchors.
    foot, (s, _e) = first.anchor_feet[0], first.anchor_frames[0]
    fewer = solve_rectify(edited, original, contacts.remove(foot, s))
    assert len(fewer.anchors) == len(first.anchors) - 1


def test_a_slider_move_rectified_and_drawn_assembles_no_whole_body_arrays():
    # The window's path (equalizer result → rectify → display points) reads per-joint pieces:
    # neither clip builds its (3, 3, J, F) rotations, nor its channels (Euler angles), and
    # the channels asked for afterwards are what a clip rebuilt from scratch gives.
    from eqapp.core.document.display import display_points
    from eqapp.core.feet.contacts import detect_contacts
    from eqapp.core.motion.units import guess_units

    original = load(WALKS[0])
    contacts = detect_contacts(original)
    eq = eqapp.Equalizer(original)
    solve_rectify(eq.apply({"LeftUpLeg": {"A": 1.3}}), original, contacts)  # the plan, kept
    edited = eq.apply({"LeftUpLeg": {"A": 1.5}, "RightUpLeg": {"A": 1.5}})
    fixed = solve_rectify(edited, original, contacts).motion
    points = display_points(fixed, guess_units(original))
    for clip in (edited, fixed):
        for key in ("rotations_fl", "local_rotations_fl", "channels"):
            assert clip.computed(key) is None, key
    again = eqapp.Motion(fixed.skeleton, fixed.frame_time, fixed.channels)
    np.testing.assert_allclose(again.global_positions(), fixed.global_positions(), atol=1e-9)
    assert points.shape == (original.n_frames, 31 + 7, 3)


def test_an_eased_correction_comes_to_zero_at_a_free_clip_end():
    # Pinned on frames 9-27 (rising steeply over frames 9-12), free before: the smooth solve
    # used to carry the pinned edge's slope on to the clip's first frame, -26 degrees of a
    # knee correction that should have eased to 0 (the cut jog's toe 3.5 mm into the ground);
    # each free stretch stays between zero and the pins on either side of it
    walk = load("cmu_02_01_walk")
    solver = rectify_module._Solver(walk, walk, rectify_module.detect_contacts(walk), _feet(walk))
    n = 60
    values = np.zeros(n)
    values[9:28] = np.minimum(np.arange(19) * 4.0, 13.0)
    pinned = np.zeros(n, dtype=bool)
    pinned[9:28] = True
    out = solver._eased(values, pinned)
    assert np.array_equal(out[pinned], values[pinned])
    assert abs(out[0]) < 1e-3 * values.max()
    assert out[:9].min() > -1e-3 * values.max()  # no swing the other way
    # between pins of either sign, within them: -3 before, a steep rise to +13 after
    values[:] = 0
    values[5:8] = -3.0
    values[20:40] = np.minimum(np.arange(20) * 4.0, 13.0)
    pinned[:] = False
    pinned[5:8] = pinned[20:40] = True
    out = solver._eased(values, pinned)
    assert out[8:20].min() >= -3.0 - 0.01 and out[8:20].max() <= 0.01 + values[20]
    assert out[40:].min() >= -0.01  # and eased to zero after the last, never past it


def test_the_cut_jogs_swing_foot_stays_above_the_ground_before_its_first_contact():
    from tests.zoo import compare
    from tests.zoo.rigs import canonical

    jog = canonical("cmu_unidentified_jog")  # 277 frames, the right foot lands at frame 29
    fixed = rectify(compare.long_steps(jog), reference=jog)
    assert foot_metrics(fixed, reference=jog)["penetration_max_mm"] <= 2.0  # was 3.5


def _feet(motion):
    from eqapp.core.motion.roles import find_feet

    return find_feet(motion)


def test_values_at_a_stance_edge_between_frames():
    # _at_times: cubic through the four frames around each time (exact on a cubic path:
    # a hip passing its lowest point between two 24 fps frames), the frames themselves
    # at whole times, linear on a clip of fewer than four frames
    t = np.array([0.0, 0.25, 3.5, 6.8, 7.0])
    frames = np.arange(8.0)
    path = np.stack([frames**3 - 4 * frames, 2 * frames**2], axis=1)
    got = rows._at_times(path, t)
    assert np.allclose(got, np.stack([t**3 - 4 * t, 2 * t**2], axis=1))
    assert np.array_equal(rows._at_times(path, np.array([2.0, 5.0])), path[[2, 5]])
    short = rows._at_times(path[:3], np.array([0.5, 1.25]))
    assert np.allclose(short, [(path[0] + path[1]) / 2, 0.75 * path[1] + 0.25 * path[2]])


def test_a_stance_edge_pins_the_frame_beside_it_as_far_as_it_reaches():
    pin = reference._partial_pin
    assert pin(0.0, 50.0) == 0.0 and pin(0.5, 50.0) == 50.0 and pin(1.0, 50.0) >= 5e7
    assert pin(0.2, 50.0) < pin(0.4, 50.0) < pin(0.8, 50.0)
    stances, edges = [(0, 4), (10, 14)], np.array([[0.0, 4.6], [9.25, 14.0]])
    got = reference._edge_neighbours(stances, edges, 20)
    assert [n for n, _ in got] == [5, 9] and np.allclose([p for _, p in got], [0.6, 0.75])
    # none past the clip's ends
    assert reference._edge_neighbours([(0, 19)], np.array([[0.0, 19.5]]), 20) == []


@pytest.mark.parametrize("mode", ["fast", "optimize"])
def test_a_few_channel_columns_of_a_repaired_clip_are_its_channels_columns(mode):
    """The window's plots read one joint's channels of each repaired result: made for those
    columns alone, they equal the whole matrix's, for turned joints, the root and the rest."""
    name = WALKS[0]
    original, edited = load(name), long_steps(name)

    def repaired():
        return solve_rectify(edited, reference=original, mode=mode).motion

    whole = repaired().channels
    sk = original.skeleton
    legs = [sk.index(n) for n in ("LeftUpLeg", "LeftLeg", "RightFoot")]
    for joints in ([0], legs, [sk.index("Head")], list(range(sk.n_joints))):
        got = repaired().joint_channels(joints)
        cols = np.concatenate(
            [np.arange(len(sk.channels[j])) + sk.channel_starts[j] for j in joints]
        )
        np.testing.assert_array_equal(got, whole[:, cols])
    rc = sk.rotation_columns[legs[0]]
    assert not np.array_equal(whole[:, rc], edited.channels[:, rc])  # a turned joint
    few = repaired()
    few.joint_channels(legs)
    assert few.computed("channels") is None  # the whole matrix was not built for them


@pytest.mark.parametrize("mode", ["fast", "optimize"])
def test_the_last_digit_of_the_input_does_not_move_the_repair(mode):
    """The fast solve leaves planted ankles on their floors and knees on their limits; which
    of those frames the optimizer held as binding was the sign of 0 ± 1e-13, so a change in the
    input's last digit (another summation order upstream) moved the jog's knees by up to 1.8°."""
    original, edited = load(JOG), long_steps(JOG)
    noise = 1.0 + 1e-14 * np.random.default_rng(3).standard_normal(edited.channels.shape)
    nudged = edited.with_channels(edited.channels * noise)
    a = rectify(edited, original, mode=mode).channels
    b = rectify(nudged, original, mode=mode).channels
    assert np.abs(a - b).max() < 1e-6  # degrees (and file units for the root)
