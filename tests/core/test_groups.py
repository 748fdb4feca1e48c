import pytest

from eqapp.core.motion.bvh import load_bvh
from eqapp.core.motion.groups import (
    GROUP_NAMES,
    joint_groups,
    joint_side,
    mirror_joint,
    mirror_name,
)


def _groups(clip_dir, name):
    sk = load_bvh(clip_dir / f"{name}.bvh").skeleton
    return sk, joint_groups(sk)


def test_cmu_groups(clip_dir):
    sk, g = _groups(clip_dir, "cmu_02_01_walk")
    assert tuple(g) == GROUP_NAMES
    assert g["left leg"] == ["LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase"]
    assert g["right arm"][:4] == ["RightShoulder", "RightArm", "RightForeArm", "RightHand"]
    assert "RThumb" in g["right arm"] and "LThumb" in g["left arm"]
    assert g["spine"] == ["LowerBack", "Spine", "Spine1", "Neck", "Neck1", "Head"]
    assert g["legs"] == g["left leg"] + g["right leg"]
    assert len(g["all"]) == 31
    assert mirror_joint(sk, "LeftUpLeg") == "RightUpLeg"
    assert mirror_joint(sk, "RHipJoint") == "LHipJoint"
    assert mirror_joint(sk, "Head") is None
    with pytest.raises(KeyError):
        mirror_joint(sk, "Nope")


def test_cmu_131_names(clip_dir):
    sk, g = _groups(clip_dir, "cmu_131_01_mj_start_walk_stop")
    assert g["left arm"] == [
        "LeftCollar",
        "LeftShoulder",
        "LeftElbow",
        "LeftWrist",
        "lhand",
        "LFingers",
        "LThumb",
    ]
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
    assert len(g["left arm"]) == 23 and "LeftHandPinky3" in g["left arm"]
    assert g["spine"] == ["Spine", "Spine1", "Spine2", "Spine3", "Neck", "Head"]
    assert mirror_joint(sk, "RightInHandRing") == "LeftInHandRing"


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
        ("lowerback", None, None),
        ("Ring1", None, None),
        ("Chest", None, None),
    ],
)
def test_side_names(name, side, mirror):
    assert joint_side(name) == side
    assert mirror_name(name) == mirror
