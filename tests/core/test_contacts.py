import numpy as np
import pytest

from eqapp.core.feet.contacts import Contacts, detect_contacts

from ._rectify_clips import load

# Hand-checked on the low-passed heel/toe height and speed tables (120 fps frames): a foot
# is planted from heel strike (heel speed falls under ~20 cm/s) to toe-off (toe speed
# rises past ~20 cm/s). Tolerance: 6 frames (50 ms).
HAND = {
    "cmu_02_01_walk": {
        "left": [(12, 78), (148, 210), (280, 343)],
        "right": [(81, 146), (214, 277)],
    },
    "cmu_unidentified_jog": {"left": [(93, 143), (213, 265)], "right": [(30, 79), (150, 203)]},
}
TOL = 6


def _close(found, expected, tol):
    assert len(found) == len(expected), (found, expected)
    for (s, e), (hs, he) in zip(found, expected, strict=True):
        assert abs(s - hs) <= tol and abs(e - he) <= tol, (found, expected)


@pytest.mark.parametrize("name", sorted(HAND))
def test_contacts_match_hand_checked_frames(name):
    c = detect_contacts(load(name))
    for foot, expected in HAND[name].items():
        _close(c.intervals(foot), expected, TOL)
        # The heel lands first; the toe leaves last.
        for (hs, _), (s, _e) in zip(c.intervals(foot, "heel"), c.intervals(foot), strict=False):
            assert hs == s


@pytest.mark.parametrize("name", sorted(HAND))
@pytest.mark.parametrize("step", [2, 4, 5])  # 60, 30 and 24 fps
def test_frame_rate_independent(name, step):
    m = load(name)
    m = m.with_channels(m.channels[1:])  # without cgspeed's T-pose frame
    coarse = m.with_channels(m.channels[::step], frame_time=m.frame_time * step)
    c, c_coarse = detect_contacts(m), detect_contacts(coarse)
    for foot in c.feet:
        scaled = [(step * s, step * e) for s, e in c_coarse.intervals(foot)]
        _close(scaled, c.intervals(foot), step + 1)  # within one frame at the coarse rate


def test_ground_tilt_is_bounded_and_zero_in_place():
    from eqapp.core.feet.contacts import MAX_TILT_DEG

    for name in ("cmu_02_01_walk", "cmu_unidentified_jog", "cmu_131_03_mj_start_hop_stop"):
        c = detect_contacts(load(name))
        assert np.degrees(np.arctan(np.hypot(*c.ground[1:]))) <= MAX_TILT_DEG + 1e-9
    # A clip whose feet stay within a step of one place has a level ground.
    m = load("cmu_131_03_mj_start_hop_stop")
    c = detect_contacts(m.with_channels(m.channels[:120]))
    assert c.ground[1:] == (0.0, 0.0)


def test_the_tilted_ground_holds_over_the_floor_the_stances_covered_and_is_level_beyond():
    m = load("cmu_02_01_walk")  # its floor rises 1.6% along its walk (a calibration drift)
    c = detect_contacts(m)
    assert c.ground[2] > 0.01 and c.ground_extent is not None
    P = m.global_positions()
    planted = np.concatenate([P[c.mask(f), m.skeleton.index(n)] for f, n in
                              (("left", "LeftFoot"), ("right", "RightFoot"))])  # fmt: skip
    (lo1, hi1), (lo2, hi2) = c.ground_extent
    assert lo2 <= np.percentile(planted[:, 2], 5) and np.percentile(planted[:, 2], 95) <= hi2
    inside = np.array([[0.5 * (lo1 + hi1), 0.0, lo2 + 0.3 * (hi2 - lo2)]])
    assert c.ground_height(inside)[0] == pytest.approx(c.ground[0] + c.ground[2] * inside[0, 2])
    far = np.array([[0.0, 0.0, 10 * (hi2 - lo2)]])  # ten walks on, and as far back
    beyond = inside + far
    edge = c.ground_height(inside * [[1, 1, 0]] + [[0, 0, hi2]])
    np.testing.assert_array_equal(c.ground_height(beyond), edge)
    back = inside - far
    np.testing.assert_array_equal(
        c.ground_height(back), c.ground_height(inside * [[1, 1, 0]] + [[0, 0, lo2]])
    )
    edited = c.remove("left", c.intervals("left")[0][0])
    assert edited.ground_extent == c.ground_extent  # an edit of the contacts keeps the floor


def test_longer_strides_repeated_stay_on_the_floor_the_walk_was_captured_on():
    # The walk repeated as the capture volume would record it again and again (back to its
    # start each time); "longer steps" carries the repaired feet a little farther each
    # repeat. Extrapolated, the tilt raised every foot and the hips with them: 17 cm at
    # 10,000 frames of a rig in Unreal's convention, 10 cm here at 4,116.
    from eqapp.core.edit.equalizer import Equalizer
    from eqapp.core.feet.rectify import rectify

    m = load("cmu_02_01_walk")
    m = m.with_channels(np.tile(m.channels[1:], (12, 1)))  # 4,116 frames
    eq = Equalizer(m)
    gains = np.ones((len(eq.joint_names), len(eq.bands)))
    for leg in ("LeftUpLeg", "RightUpLeg", "LeftLeg", "RightLeg"):
        gains[eq.joint_names.index(leg), 0] = 1.5
    c = detect_contacts(m)
    fixed = rectify(eq.apply_matrix(gains), m, c)
    hips = m.skeleton.index("Hips")
    rise = fixed.global_positions()[:, hips, 1] - m.global_positions()[:, hips, 1]
    last = slice(-343, None)  # the last repeat, farthest along
    assert abs(rise[last].mean()) * c.scale_to_cm < 3.0
    # the planted toes stand no higher than the captured floor ever was, at its far edge
    toe = m.skeleton.index("LeftToeBase")
    planted = c.mask("left", "toe")[last]
    ours = np.median(fixed.global_positions()[last, toe, 1][planted])
    (lo1, hi1), (lo2, hi2) = c.ground_extent
    corners = np.array([[x, 0.0, z] for x in (lo1, hi1) for z in (lo2, hi2)])
    floor = c.ground_height(corners) + c.heights[("left", "toe")]
    assert floor.min() - 0.1 / c.scale_to_cm <= ours <= floor.max() + 0.5 / c.scale_to_cm


def test_ground_and_heights():
    c = detect_contacts(load("cmu_02_01_walk"))
    assert c.n_frames == 344 and c.feet == ("left", "right")
    # The ankle sits a few cm above the floor when planted; the toe joint near it.
    heel_cm = c.heights[("left", "heel")] * c.scale_to_cm
    assert 2 < heel_cm < 8
    assert c.heights[("left", "toe")] * c.scale_to_cm < 2


def test_list_round_trip_and_editing():
    m = load("cmu_02_01_walk")
    c = detect_contacts(m)
    items = c.to_list()
    assert items[0] == {
        "foot": "left",
        "start": c.intervals("left")[0][0],
        "end": c.intervals("left")[0][1],
    }
    back = Contacts.from_list(m, items, like=c)
    assert back.to_list() == items
    added = c.add("right", 0, 5)
    assert added.intervals("right")[0] == (0, 5) and c.intervals("right")[0] != (0, 5)
    removed = added.remove("right", 3)
    assert removed.to_list() == c.to_list()
    assert not c.mask("left", "heel").flags.writeable


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ({"foot": "middle", "start": 0, "end": 1}, "contact 1: unknown foot 'middle'"),
        ({"foot": "left", "start": 9, "end": 2}, "contact 1: start 9 is after end 2"),
        ({"foot": "left", "start": 0, "end": 9999}, "contact 1: frames 0..9999 are outside"),
        ({"foot": "left"}, "contact 1: expected"),
    ],
)
def test_from_list_validates(item, message):
    m = load("cmu_02_01_walk")
    good = {"foot": "left", "start": 0, "end": 3}
    with pytest.raises(ValueError, match=message):
        Contacts.from_list(m, [good, item])


def test_masks_are_boolean_per_part():
    c = detect_contacts(load("cmu_02_01_walk"))
    heel, toe, any_ = c.mask("left", "heel"), c.mask("left", "toe"), c.mask("left")
    assert heel.dtype == bool and np.array_equal(any_, heel | toe)
    with pytest.raises(ValueError, match="unknown contact part"):
        c.mask("left", "knee")


def test_sprint_stances_of_three_frames_at_24_fps():
    """The jog played 3x faster (0.14 s stances, the body at ~9 m/s), resampled to 24 fps:
    every stance is found, 3 frames long, where the clip's own rate puts it."""
    from tests.zoo.rigs import Build, canonical, resampled

    jog = canonical("cmu_unidentified_jog")
    sprint = jog.with_channels(jog.channels, frame_time=jog.frame_time / 3)
    b = Build.of(sprint)
    resampled(b, 24.0)
    c24, native = detect_contacts(b.motion()), detect_contacts(sprint)
    for foot in c24.feet:
        found, truth = c24.intervals(foot), native.intervals(foot)
        assert len(found) == len(truth) == 2
        for (s, e), (ts, te) in zip(found, truth, strict=True):
            assert e - s + 1 == 3
            assert abs(s - ts * 24 / sprint.fps) <= 1 and abs(e - te * 24 / sprint.fps) <= 1


@pytest.mark.parametrize("name", ["cmu_131_03_mj_start_hop_stop", "cmu_02_01_walk"])
def test_a_stance_never_wanders_farther_than_drift(name):
    # The hop's left foot shuffles 13 cm through one 2.8 s stance (frames 419-758): anchored
    # as one, rectify dragged an unedited ankle 9 cm. Split where it moves, each stance's
    # planted points (heel and toe apart) stay within DRIFT legs of their middle.
    from eqapp.core.feet.contacts import DRIFT, foot_points
    from eqapp.core.motion.roles import find_feet, leg_length

    m = load(name)
    feet = find_feet(m)
    c = detect_contacts(m, feet)
    legs = leg_length(m, feet)
    horiz = [a for a in range(3) if a != c.up_index]
    points = foot_points(m, feet)
    n = 0
    for f in feet:
        for s, e in c.intervals(f.name):
            for part in ("heel", "toe"):
                on = s + np.flatnonzero(c.mask(f.name, part)[s : e + 1])
                q = points[(f.name, part)][on][:, horiz]
                if len(q):
                    n += 1
                    assert np.abs(q - np.median(q, axis=0)).max() <= 1.2 * DRIFT * legs
    assert n >= 10


def test_stance_edges_lie_between_frames_only_below_the_detection_rate():
    # Detection runs on a 120 Hz grid: at 120 fps a stance starts and ends on its frames;
    # at 24 fps its first and last frames fall up to a frame inside where it truly starts
    # and ends, and the edges say where (the 120 fps stance's times, to a grid sample).
    m = load("cmu_unidentified_jog")
    m = m.with_channels(m.channels[1:])  # without cgspeed's T-pose frame
    c = detect_contacts(m)
    coarse = m.with_channels(m.channels[::5], frame_time=m.frame_time * 5)
    c24 = detect_contacts(coarse)
    inside = 0.0
    for foot in c.feet:
        assert c.stance_edges(foot) == [(float(s), float(e)) for s, e in c.intervals(foot)]
        for (a, b), (s, e), (s0, e0) in zip(
            c24.stance_edges(foot), c24.intervals(foot), c.intervals(foot), strict=True
        ):
            assert s - 1 < a <= s and e <= b < e + 1
            assert abs(5 * a - s0) <= 1.01 and abs(5 * b - e0) <= 1.01  # in 120 fps frames
            inside = max(inside, s - a, b - e)
    assert inside > 0.5  # some stance's frames do fall well inside its edges


def test_stance_edges_follow_the_stances_they_belong_to():
    m = load("cmu_02_01_walk")
    coarse = m.with_channels(m.channels[::5], frame_time=m.frame_time * 5)
    c = detect_contacts(coarse)
    first = c.intervals("left")[0]
    assert c.stance_edges("left")[0] != (float(first[0]), float(first[1]))  # between frames
    # an edited stance starts and ends on its frames; the others keep their edges
    moved = c.remove("left", first[0]).add("left", first[0] + 1, first[1])
    assert moved.stance_edges("left")[0] == (float(first[0] + 1), float(first[1]))
    assert moved.stance_edges("left")[1:] == c.stance_edges("left")[1:]
    assert moved.stance_edges("right") == c.stance_edges("right")
    # a saved list read back against the clip's own detection keeps them (a session)
    back = Contacts.from_list(coarse, c.to_list())
    assert back.stance_edges("left") == c.stance_edges("left")


@pytest.mark.parametrize("recipe", ["unreal_z_cm", "mixamo_x_cm_30"])
def test_concatenated_takes_give_each_take_its_own_contacts(recipe):
    """A library's takes one after another: the body jumps back to the first take's start at
    each seam. Each take keeps the contacts it has alone (a stance planted over a seam is
    two: the take after it starts free), on a Z-up rig in cm and a 30 fps one along X."""
    from tests.core.test_cuts import library

    take, together = library(recipe, 4)
    n, alone = take.n_frames, detect_contacts(take)
    together = detect_contacts(together)
    for foot in alone.feet:
        own = alone.intervals(foot)
        expected = [(k * n + max(s, k > 0), k * n + e) for k in range(4) for s, e in own]
        assert together.intervals(foot) == expected
