"""Skeleton roles: names of every common exporter, the posed-motion fallback, groups."""

import numpy as np
import pytest

from eqapp.core.motion.bvh import load_bvh
from eqapp.core.motion.motion import Motion
from eqapp.core.motion.roles import (
    GROUP_NAMES,
    FeetError,
    find_feet,
    find_roles,
    joint_groups,
    joint_side,
    leg_joints,
    mirror_joint,
    mirror_name,
    parse_name,
)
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
        ("CC_Base_L_Foot", ("left", "foot")),  # a side in the middle
        ("CC_Base_R_ThighTwist01", ("right", "thightwist01")),
        ("thigh_twist_01_l", ("left", "thightwist01")),
        ("lThighBend", ("left", "thighbend")),
        ("DEF-thigh.L", ("left", "thigh")),
        ("toe1-1.L", ("left", "toe11")),
        ("RightUpperLeg", ("right", "upperleg")),
        ("LUArm", ("left", "uarm")),
        ("UpperLeg_R", ("right", "upperleg")),
        ("lowerback", (None, "lowerback")),
        ("RL_BoneRoot", (None, "rlboneroot")),  # root helpers are never a side
        ("Reference", (None, "reference")),
        ("L5", (None, "l5")),  # Xsens vertebrae
        ("T8", (None, "t8")),
    ],
)
def test_parse_name(name, expected):
    assert parse_name(name) == expected


def _names(motion, foot):
    n = motion.skeleton.names
    return n[foot.hip], n[foot.knee], n[foot.ankle], n[foot.toe_joint]


def test_cmu_feet_by_name():
    m = load("cmu_02_01_walk")
    left, right = find_feet(m)
    assert _names(m, left) == ("LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase")
    assert _names(m, right) == ("RightUpLeg", "RightLeg", "RightFoot", "RightToeBase")
    m = load("cmu_131_01_mj_start_walk_stop")
    assert _names(m, find_feet(m)[0]) == ("LeftHip", "LeftKnee", "LeftAnkle", "LeftToe")


def test_end_site_toes():
    m = load("optitrack_arena_louise_long")
    left, _right = find_feet(m)
    assert _names(m, left)[2] == "LeftAnkle" and left.toe_joint == left.ankle
    assert np.linalg.norm(left.toe_offset) > 10


def test_roles_of_the_free_clips():
    m = load("cmu_02_01_walk")
    r = find_roles(m)
    names = m.skeleton.names
    assert (names[r.pelvis], names[r.head], names[r.neck]) == ("Hips", "Head", "Neck")
    left_arm = r.arms[0]
    assert (left_arm.name, names[left_arm.collar]) == ("left", "LeftShoulder")
    assert [names[j] for j in (left_arm.shoulder, left_arm.elbow, left_arm.wrist)] == [
        "LeftArm",
        "LeftForeArm",
        "LeftHand",
    ]
    m = load("cmu_131_01_mj_start_walk_stop")  # LeftShoulder is the upper arm here
    a = find_roles(m).arms[1]
    names = m.skeleton.names
    assert [names[j] for j in (a.collar, a.shoulder, a.elbow, a.wrist)] == [
        "RightCollar",
        "RightShoulder",
        "RightElbow",
        "RightWrist",
    ]
    assert find_roles(m).summary(names)["left leg"][0] == "LeftHip"


def _anonymous_walk() -> Motion:
    """Root, two legs of hip/knee/ankle/toe with meaningless names, and a spine, walking:
    knees bend in turn. The rest pose lies along +X (the legs point along -X), so only the
    posed motion tells which way is down."""
    names = ("root", "a1", "a2", "a3", "a4", "b1", "b2", "b3", "b4", "s1")
    parents = (-1, 0, 1, 2, 3, 0, 5, 6, 7, 0)
    # X up and walking along +Z, the figure's left (up × forward) is -Y.
    up_legs = [(0, 0, 0), (0, -10, 0), (-40, 0, 0), (-40, 0, 0), (-5, 0, 12)]
    offsets = [*up_legs, (0, 10, 0), (-40, 0, 0), (-40, 0, 0), (-5, 0, 12), (20, 0, 0)]
    chans = (
        ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"),
        *[("Zrotation", "Xrotation", "Yrotation")] * 9,
    )
    sites = (EndSite(4, (0, 0, 5)), EndSite(8, (0, 0, 5)), EndSite(9, (10, 0, 0)))
    sk = Skeleton(names, np.array(parents), np.array(offsets, float), chans, sites)
    t = np.linspace(0, 4 * np.pi, 200)
    ch = np.zeros((200, sk.n_channels))
    ch[:, 0] = 85.0  # the root stands 85 above the ground along +X (X-up)
    ch[:, 2] = 20 * t  # walking along +Z
    col = sk.channel_starts
    for knee, phase in ((2, 0.0), (6, np.pi)):  # knees bend about Y (the leg's side axis)
        ch[:, col[knee] + 2] = 30 * (1 + np.sin(t + phase))
    return Motion(sk, 1 / 60, ch)


def test_feet_by_structure_on_the_posed_motion():
    m = _anonymous_walk()
    with pytest.raises(FeetError, match="no feet found"):
        find_feet(m.skeleton)  # names alone give no legs
    left, right = find_feet(m)
    assert (left.hip, left.knee, left.ankle, left.toe_joint) == (1, 2, 3, 4)
    assert (right.hip, right.ankle) == (5, 7)
    assert find_roles(m).found_by == "motion"
    assert leg_joints(m.skeleton, (left, right)).tolist() == [False] + [True] * 8 + [False]


def test_override_by_names():
    sk = _anonymous_walk().skeleton
    left, right = find_feet(sk, {"left": {"ankle": "b3", "toe": "b4"}, "right": "a3"})
    assert left.ankle == 7 and right.ankle == 3 and right.toe_joint == 4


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
        find_feet(Motion(sk, 0.01, np.zeros((5, 3))))
    with pytest.raises(ValueError, match="no joint named 'Nope'"):
        find_feet(sk, {"left": "Nope", "right": "hand"})
    assert joint_groups(sk)["thighs"] == []


def _groups(clip_dir, name):
    sk = load_bvh(clip_dir / f"{name}.bvh").skeleton
    return sk, joint_groups(sk)


def test_cmu_groups(clip_dir):
    sk, g = _groups(clip_dir, "cmu_02_01_walk")
    assert tuple(g) == GROUP_NAMES
    assert g["left leg"] == ["LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase"]
    assert g["right arm"] == ["RightShoulder", "RightArm", "RightForeArm", "RightHand"]
    assert "RThumb" in g["fingers"] and "LThumb" in g["fingers"]  # fingers: not the arm
    assert g["spine"] == ["LowerBack", "Spine", "Spine1", "Neck", "Neck1", "Head"]
    assert g["legs"] == g["left leg"] + g["right leg"]
    assert (g["thighs"], g["knees"]) == (["LeftUpLeg", "RightUpLeg"], ["LeftLeg", "RightLeg"])
    assert len(g["all"]) == 31
    assert mirror_joint(sk, "LeftUpLeg") == "RightUpLeg"
    assert mirror_joint(sk, "RHipJoint") == "LHipJoint"
    assert mirror_joint(sk, "Head") is None
    with pytest.raises(KeyError):
        mirror_joint(sk, "Nope")


def test_cmu_131_names(clip_dir):
    sk, g = _groups(clip_dir, "cmu_131_01_mj_start_walk_stop")
    assert g["left arm"] == ["LeftCollar", "LeftShoulder", "LeftElbow", "LeftWrist", "lhand"]
    assert g["fingers"] == ["LFingers", "LThumb", "RFingers", "RThumb"]
    assert "lowerback" in g["spine"] and "lowerneck" in g["spine"]
    assert g["right leg"][-1] == "RightToe"
    assert mirror_joint(sk, "lhand") == "rhand"


def test_optitrack_and_perception_neuron(clip_dir):
    _, g = _groups(clip_dir, "optitrack_arena_louise_long")
    assert g["left leg"] == ["LeftHip", "LeftKnee", "LeftAnkle"]
    assert g["right arm"] == ["RightCollar", "RightShoulder", "RightElbow", "RightWrist"]
    assert g["spine"] == ["Chest", "Neck", "Head"]
    sk, g = _groups(clip_dir, "perception_neuron_milad_idle")
    assert g["right leg"] == ["RightUpLeg", "RightLeg", "RightFoot"]
    assert g["left arm"] == ["LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand"]
    assert len(g["fingers"]) == 38 and "LeftHandPinky3" in g["fingers"]
    assert g["spine"] == ["Spine", "Spine1", "Spine2", "Spine3", "Neck", "Head"]
    assert mirror_joint(sk, "RightInHandRing") == "LeftInHandRing"


def _skeleton(pairs) -> Skeleton:
    """A skeleton from (name, parent name) pairs, bones 10 long along -Y."""
    names = tuple(n for n, _ in pairs)
    parents = np.array([names.index(p) if p else -1 for _, p in pairs])
    offsets = np.tile([0.0, -10.0, 0.0], (len(names), 1))
    chans = (("Zrotation", "Xrotation", "Yrotation"),) * len(names)
    sites = tuple(EndSite(j, (0.0, 0.0, 5.0)) for j in range(len(names)) if j not in parents)
    return Skeleton(names, parents, offsets, chans, sites)


def test_root_helpers_face_and_twists_stay_out_of_limbs():
    pairs = [("RL_BoneRoot", None), ("CC_Base_Hip", "RL_BoneRoot")]
    pairs += [("CC_Base_Pelvis", "CC_Base_Hip")]
    for s in "LR":
        pairs += [
            (f"CC_Base_{s}_Thigh", "CC_Base_Pelvis"),
            (f"CC_Base_{s}_Calf", f"CC_Base_{s}_Thigh"),
            (f"CC_Base_{s}_ThighTwist01", f"CC_Base_{s}_Thigh"),
            (f"CC_Base_{s}_Foot", f"CC_Base_{s}_Calf"),
            (f"CC_Base_{s}_ToeBase", f"CC_Base_{s}_Foot"),
        ]
    pairs += [("CC_Base_Waist", "CC_Base_Hip"), ("CC_Base_Head", "CC_Base_Waist")]
    pairs += [("eye.L", "CC_Base_Head"), ("eye.R", "CC_Base_Head"), ("tongue", "CC_Base_Head")]
    sk = _skeleton(pairs)
    g = joint_groups(sk)
    assert g["thighs"] == ["CC_Base_L_Thigh", "CC_Base_R_Thigh"]
    assert g["knees"] == ["CC_Base_L_Calf", "CC_Base_R_Calf"]
    assert "CC_Base_L_ThighTwist01" in g["left leg"]
    assert g["left arm"] == g["right arm"] == []
    assert g["face"] == ["eye.L", "eye.R", "tongue"]
    roles = find_roles(sk)
    assert roles.sides[0] is None and sk.names[roles.pelvis] == "CC_Base_Pelvis"


@pytest.mark.parametrize(
    ("name", "side", "mirror"),
    [
        ("l_hip", "left", "r_hip"),
        ("Foot_L", "left", "Foot_R"),
        ("hand.R", "right", "hand.L"),
        ("mixamorig:LeftArm", "left", "mixamorig:RightArm"),
        ("LHipJoint", "left", "RHipJoint"),
        ("rfoot", "right", "lfoot"),
        ("R_Knee", "right", "L_Knee"),
        ("CC_Base_L_Thigh", "left", "CC_Base_R_Thigh"),
        ("thigh_twist_01_l", "left", "thigh_twist_01_r"),
        ("lThighBend", "left", "rThighBend"),
        ("lowerback", None, None),
        ("Ring1", None, None),
        ("Chest", None, None),
        ("RL_BoneRoot", None, None),
    ],
)
def test_side_names(name, side, mirror):
    assert joint_side(name) == side
    assert mirror_name(name) == mirror


def _chain(names):
    """(name, parent) pairs for one chain."""
    return [(n, names[i - 1] if i else None) for i, n in enumerate(names)]


@pytest.mark.parametrize(
    ("chains", "thigh", "knee", "ankle", "toe"),
    [
        (  # 3ds Max biped: spaces, Toe0 is a toe digit, Nub ends are helpers
            [["Bip01", "Bip01 Pelvis"], ["Bip01 Pelvis", "Bip01 {S} Thigh", "Bip01 {S} Calf",
             "Bip01 {S} Foot", "Bip01 {S} Toe0", "Bip01 {S} Toe0Nub"]],
            "Bip01 {S} Thigh", "Bip01 {S} Calf", "Bip01 {S} Foot", None,
        ),
        (  # Unreal with IK helper bones that also say "foot"
            [["root", "pelvis", "thigh_{s}", "calf_{s}", "foot_{s}", "ball_{s}"],
             ["root", "ik_foot_root", "ik_foot_{s}"]],
            "thigh_{s}", "calf_{s}", "foot_{s}", "ball_{s}",
        ),
        (  # Daz: an in-chain twist joint and metatarsals between foot and toe
            [["hip", "pelvis", "{s}ThighBend", "{s}ThighTwist", "{s}Shin", "{s}Foot",
              "{s}Metatarsals", "{s}Toe"]],
            "{s}ThighBend", "{s}Shin", "{s}Foot", "{s}Toe",
        ),
        (  # MakeHuman 165: numbered segments, five toes without End Sites
            [["root", "pelvis.{S}", "upperleg01.{S}", "upperleg02.{S}", "lowerleg01.{S}",
              "lowerleg02.{S}", "foot.{S}", "toe1-1.{S}"], ["foot.{S}", "toe2-1.{S}"]],
            "upperleg01.{S}", "lowerleg01.{S}", "foot.{S}", None,
        ),
        (  # Xsens
            [["Pelvis", "L5", "L3"], ["Pelvis", "{Side}UpperLeg", "{Side}LowerLeg",
             "{Side}Foot", "{Side}Toe"]],
            "{Side}UpperLeg", "{Side}LowerLeg", "{Side}Foot", "{Side}Toe",
        ),
    ],
)  # fmt: skip
def test_leg_chains_of_other_exporters(chains, thigh, knee, ankle, toe):
    pairs, seen = [], set()
    for side in ("left", "right"):
        tokens = {"S": side[0].upper(), "s": side[0], "Side": side.capitalize()}
        for chain in chains:
            for name, parent in _chain([n.format(**tokens) for n in chain]):
                if name not in seen:
                    seen.add(name)
                    pairs.append((name, parent))
    sk = _skeleton(pairs)
    feet = find_feet(sk)
    for f in feet:
        tokens = {"S": f.name[0].upper(), "s": f.name[0], "Side": f.name.capitalize()}
        names = sk.names
        assert (names[f.hip], names[f.knee], names[f.ankle]) == tuple(
            n.format(**tokens) for n in (thigh, knee, ankle)
        )
        if toe is None:
            assert f.toe_joint == f.ankle  # toe digits: the point is their mean
        else:
            assert names[f.toe_joint] == toe.format(**tokens)
