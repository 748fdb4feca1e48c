"""Blend and texture over the joints two clips share: by name, else by skeleton role; the rest
of the body from the reference; one clear line when they share too little."""

import numpy as np
import pytest

from eqapp.core.edit.blend import blend
from eqapp.core.edit.matching import joint_matches, matched
from eqapp.core.edit.texture import texture
from eqapp.core.motion.motion import Motion
from eqapp.core.motion.skeleton import Skeleton

from ._clips import load_clip, waved

ALL = ("A", "D4", "D3", "D2", "D1")
JUMPS, CLIMB = "cmu_01_01_playground_forward_jumps", "cmu_01_14_playground_climb_jump_down"


@pytest.fixture(scope="module")
def cmu(clip_dir):
    return load_clip(clip_dir, JUMPS), load_clip(clip_dir, CLIMB)


def test_two_cmu_clips_with_other_finger_names_blend(cmu):
    jumps, climb = cmu
    assert set(jumps.skeleton.names) != set(climb.skeleton.names)  # LFingers vs LeftHandIndex1
    out = blend([jumps, climb], {b: [0.5, 0.5] for b in ALL})
    sk = jumps.skeleton
    leg = sk.rotation_columns[sk.index("LeftLeg")]
    assert np.abs(out.channels[:, leg] - jumps.channels[:, leg]).max() > 5.0  # blended
    # the joints the climb lacks keep the reference's motion, whatever the weights
    own = [n for n in sk.names if n not in climb.skeleton.names]
    assert own
    for name in own:
        cols = sk.rotation_columns[sk.index(name)]
        np.testing.assert_allclose(out.channels[:, cols], jumps.channels[:, cols], atol=1e-9)


def test_texture_from_a_clip_with_other_finger_names(cmu):
    jumps, climb = cmu
    out = texture(jumps, climb, ["LeftUpLeg", "LeftLeg"], {"D1": 1.0, "D2": 1.0}, warp=None)
    col = jumps.skeleton.rotation_columns[jumps.skeleton.index("LeftLeg")]
    assert np.abs(out.channels[:, col] - jumps.channels[:, col]).max() > 0.5


def _upper_body(motion: Motion) -> Motion:
    """``motion`` without its legs (the hips, spine, arms and head only)."""
    sk = motion.skeleton
    keep = [0] + [j for j in range(sk.n_joints) if _above(sk, j, sk.index("LowerBack"))]
    new = {j: i for i, j in enumerate(keep)}
    parents = [new.get(int(sk.parents[j]), -1) for j in keep]
    skeleton = Skeleton(
        tuple(sk.names[j] for j in keep), parents, sk.offsets[keep],
        tuple(sk.channels[j] for j in keep),
    )  # fmt: skip
    cols = np.concatenate(
        [np.arange(sk.channel_starts[j], sk.channel_starts[j] + len(sk.channels[j])) for j in keep]
    )
    return Motion(skeleton, motion.frame_time, motion.channels[:, cols], source="upper_body.bvh")


def _above(sk, j, top) -> bool:
    while j >= 0:
        if j == top:
            return True
        j = int(sk.parents[j])
    return False


def test_a_clip_without_legs_gives_one_line_naming_both(cmu):
    jumps, _ = cmu
    torso = _upper_body(jumps)
    with pytest.raises(
        ValueError, match=r"^blend: upper_body\.bvh shares too little with cmu_01_01"
    ) as err:
        blend([jumps, torso], {"A": [0.5, 0.5]})
    assert "LeftUpLeg" in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(
        ValueError, match=r"^texture: upper_body\.bvh has no joint matching LeftLeg"
    ):
        texture(jumps, torso, ["LeftLeg"], {"D1": 1.0}, warp=None)
    out = texture(jumps, torso, ["Spine"], {"D1": 1.0}, warp=None)  # what it has still mixes
    assert out.n_frames == jumps.n_frames


def test_matching_by_role_where_names_differ(cmu):
    jumps, _ = cmu
    sk = jumps.skeleton
    names = [n.replace("LeftUpLeg", "thigh_l").replace("LeftLeg", "calf_l") for n in sk.names]
    other = Motion(
        Skeleton(tuple(names), sk.parents, sk.offsets, sk.channels, sk.end_sites),
        jumps.frame_time, jumps.channels,
    )  # fmt: skip
    matches = joint_matches(jumps, other)
    assert matches[sk.index("LeftUpLeg")] == names.index("thigh_l")
    assert matches[sk.index("LeftLeg")] == names.index("calf_l")
    assert matched(jumps, other).skeleton.names == sk.names


def test_a_blend_derived_for_an_edited_reference_equals_a_fresh_one(cmu):
    """BlendMix.rereferenced (an earlier operation's step) with a clip lacking some of the
    reference's joints: the edited joints include one it lacks and the body root (the heading
    turn moves), and the result equals the blend prepared afresh and rebuilt whole."""
    from eqapp.core.edit.blend import BlendMix, check_blend_weights

    jumps, climb = cmu
    mix = BlendMix([jumps, climb])
    W = check_blend_weights({"A": [0.4, 0.6], "D1": [1.2, -0.2]}, mix.bands, 2)
    mix.apply(W)  # the engine the derivation starts from
    sk = jumps.skeleton
    joints = [sk.index(n) for n in ("Hips", "LFingers", "LeftLeg")]
    edited = waved(jumps, joints)
    derived = mix.rereferenced(edited, joints)
    assert derived is not None
    expected = BlendMix([edited, climb]).rebuild(W)
    np.testing.assert_allclose(derived.apply(W).channels, expected.channels, rtol=0, atol=1e-9)
    assert not np.allclose(expected.channels, mix.apply(W).channels, atol=1e-3)


def _renamed(motion: Motion, renames: dict[str, str]) -> Motion:
    sk = motion.skeleton
    names = tuple(renames.get(n, n) for n in sk.names)
    skeleton = Skeleton(names, sk.parents, sk.offsets, sk.channels, sk.end_sites)
    return Motion(skeleton, motion.frame_time, motion.channels)


def test_a_name_is_no_match_where_the_roles_place_that_joint_elsewhere(cmu):
    """MakeHuman calls its pelvis "root"; Unreal a still helper above the pelvis. Matched by
    name, the body's path went to the helper (a blend left the figure at the origin)."""
    jumps, _ = cmu
    sk = jumps.skeleton
    pelvis_root = _renamed(jumps, {"Hips": "root"})
    helper_root = _renamed(jumps, {"Hips": "pelvis", "LowerBack": "root"})
    matches = joint_matches(pelvis_root, helper_root)
    assert matches[sk.index("Hips")] == sk.index("Hips")  # by role: the two pelvises
    assert matches.get(sk.index("LowerBack")) != sk.index("Hips")
    same = joint_matches(jumps, _renamed(jumps, {}))
    assert same == {j: j for j in range(sk.n_joints)}


def test_spine_names_counted_from_another_joint_match_by_place(cmu):
    """Perception Neuron counts its spine from 0: its Spine1 is CMU's Spine."""
    jumps, _ = cmu
    sk = jumps.skeleton
    neuron = _renamed(jumps, {"LowerBack": "Spine0", "Spine": "Spine1", "Spine1": "Spine2"})
    matches = joint_matches(jumps, neuron)
    for name in ("LowerBack", "Spine", "Spine1"):
        assert matches[sk.index(name)] == sk.index(name)


def test_clips_of_one_exporter_mix_their_rotations_as_written_others_are_carried(clip_dir):
    """Two CMU performers' rest poses differ by up to 13° (their calibrations); the CMU clips of
    subject 131 hang their arms down at rest, 90° from the others' T: their rotations mean other
    things, and a blend carries them onto the reference's skeleton, each matched bone pointing
    where the hop's does."""
    from eqapp.core.edit.matching import role_joints
    from eqapp.core.edit.retarget import on_reference, one_convention

    walk, jumps = load_clip(clip_dir, "cmu_02_01_walk"), load_clip(clip_dir, JUMPS)
    hop = load_clip(clip_dir, "cmu_131_03_mj_start_hop_stop")
    assert one_convention(walk, jumps)
    assert not one_convention(walk, hop)
    carried = on_reference(walk, hop)
    assert carried.skeleton is walk.skeleton and carried.n_frames == hop.n_frames
    ours, theirs = role_joints(walk), role_joints(hop)
    for a, b in (("left.shoulder", "left.elbow"), ("right.knee", "right.ankle")):
        bone = carried.global_positions()[:, ours[b]] - carried.global_positions()[:, ours[a]]
        want = hop.global_positions()[:, theirs[b]] - hop.global_positions()[:, theirs[a]]
        cos = np.einsum("fi,fi->f", bone, want) / np.linalg.norm(bone, axis=1)
        cos /= np.linalg.norm(want, axis=1)
        assert np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))).max() < 0.5
