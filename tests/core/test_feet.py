import numpy as np
import pytest

from eqapp.core.motion.feet import FeetError, find_feet, leg_joints, parse_name
from eqapp.core.motion.skeleton import EndSite, Skeleton

from ._rectify_clips import load


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        ("LeftFoot", ("left", "foot")),
        ("RightToeBase", ("right", "toebase")),
        ("l_ankle", ("left", "ankle")),
        ("Foot_L", ("left", "foot")),
        ("LFoot", ("left", "foot")),
        ("foot.r", ("right", "foot")),
        ("lfoot", ("left", "foot")),
        ("mixamorig:LeftFoot", ("left", "foot")),
        ("lowerback", (None, "lowerback")),
    ],
)
def test_parse_name(name, expected):
    assert parse_name(name) == expected


def _names(motion, foot):
    n = motion.skeleton.names
    return n[foot.hip], n[foot.knee], n[foot.ankle], n[foot.toe_joint]


def test_cmu_feet_by_name():
    left, right = find_feet(load("cmu_02_01_walk").skeleton)
    m = load("cmu_02_01_walk")
    assert _names(m, left) == ("LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase")
    assert _names(m, right) == ("RightUpLeg", "RightLeg", "RightFoot", "RightToeBase")
    m = load("cmu_131_01_mj_start_walk_stop")
    assert _names(m, find_feet(m.skeleton)[0]) == ("LeftHip", "LeftKnee", "LeftAnkle", "LeftToe")


def test_end_site_toes():
    m = load("optitrack_arena_louise_long")
    left, _right = find_feet(m.skeleton)
    assert _names(m, left)[2] == "LeftAnkle" and left.toe_joint == left.ankle
    assert np.linalg.norm(left.toe_offset) > 10


def _anonymous_legs() -> Skeleton:
    # Root, two legs of hip/knee/ankle/toe with meaningless names, and a spine.
    names = ("root", "a1", "a2", "a3", "a4", "b1", "b2", "b3", "b4", "s1")
    parents = (-1, 0, 1, 2, 3, 0, 5, 6, 7, 0)
    offsets = [
        (0, 0, 0),
        (10, 0, 0),
        (0, -40, 0),
        (0, -40, 0),
        (0, -5, 12),
        (-10, 0, 0),
        (0, -40, 0),
        (0, -40, 0),
        (0, -5, 12),
        (0, 20, 0),
    ]
    chans = (
        ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"),
        *[("Zrotation", "Xrotation", "Yrotation")] * 9,
    )
    sites = (EndSite(4, (0, 0, 5)), EndSite(8, (0, 0, 5)), EndSite(9, (0, 10, 0)))
    return Skeleton(names, np.array(parents), np.array(offsets, float), chans, sites)


def test_feet_by_structure_and_side():
    sk = _anonymous_legs()
    left, right = find_feet(sk)
    # Facing +z with y up, the figure's left is +x.
    assert (left.hip, left.knee, left.ankle, left.toe_joint) == (1, 2, 3, 4)
    assert (right.hip, right.ankle) == (5, 7)
    assert leg_joints(sk, (left, right)).tolist() == [False] + [True] * 8 + [False]


def test_override_by_names():
    sk = _anonymous_legs()
    left, right = find_feet(sk, {"left": {"ankle": "b3", "toe": "b4"}, "right": "a3"})
    assert left.ankle == 7 and right.ankle == 3


def test_no_feet_is_a_clear_error():
    names = ("root", "arm", "hand")
    sk = Skeleton(
        names,
        np.array([-1, 0, 1]),
        np.array([(0, 0, 0), (10, 0, 0), (10, 0, 0)], float),
        (("Xrotation",),) * 3,
        (EndSite(2, (5, 0, 0)),),
    )
    with pytest.raises(FeetError, match="no feet found"):
        find_feet(sk)
    with pytest.raises(ValueError, match="no joint named 'Nope'"):
        find_feet(sk, {"left": "Nope", "right": "hand"})
