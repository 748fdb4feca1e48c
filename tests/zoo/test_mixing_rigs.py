"""Blend and texture across exporters: a zoo rig (other joint names, another unit, the same
posed motion) mixed with its canonical clip is the canonical clip — the joints matched by role
and the translations converted, not mixed as they are written."""

import numpy as np
import pytest

from eqapp.core.edit.blend import blend
from eqapp.core.edit.matching import role_joints
from eqapp.core.edit.retarget import lacking, on_reference, one_convention
from eqapp.core.edit.texture import texture
from eqapp.core.motion.units import guess_units

from ..core._clips import waved
from .rigs import RECIPES, build_rig, canonical, zoo_rigs

CLIP = "cmu_02_01_walk"
ALL = ("A", "D4", "D3", "D2", "D1")


@pytest.fixture(scope="module")
def pair():
    rig = build_rig(CLIP, "makehuman_inch")  # lhip/lknee/lfoot, inches; canonical in CMU units
    return canonical(CLIP), rig.motion


def test_a_zoo_rig_blended_with_its_canonical_clip_is_the_clip(pair):
    walk, rig = pair
    assert "LeftUpLeg" not in rig.skeleton.names
    out = blend([walk, rig], {"A": [0.3, 0.7], "D1": [1.2, -0.2], "D2": [-0.4, 1.4]})
    height = np.ptp(walk.global_positions()[..., 1])
    err = np.abs(out.global_positions() - walk.global_positions()).max()
    assert err < 1e-6 * height


def test_a_zoo_rig_textures_its_canonical_clip_into_itself(pair):
    walk, rig = pair
    out = texture(walk, rig, ["Hips", "LeftUpLeg", "LeftLeg"], {"D1": 1.0, "A": 1.0}, warp=None)
    err = np.abs(out.global_positions() - walk.global_positions()).max()
    assert err < 1e-6 * np.ptp(walk.global_positions()[..., 1])


# -- rigs whose rotations mean other things: rest poses lying along X, bones along local +Y,
# Z-up worlds. The same posed motion, carried onto the reference's skeleton, is the reference's
# to the last digit the BVH text keeps, and mixed with it gives it back.

SAME_RATE = [r for r in RECIPES if RECIPES[r][3] is None]
#: references without joints in their legs' chains the others lack: carried, such a chain's
#: rotations are the other clip's about joints it has (the mixes rehang them on the twist
#: joints, retarget.rehung)
REFERENCES = ("canonical", "unreal_z_cm", "cc_y_cm", "optitrack_mm")
#: references with twist joints between thigh and knee that the others lack
IN_CHAIN = ("daz_cm", "makehuman165_m")


def _clip(name: str):
    if name == "canonical":
        return canonical(CLIP)
    return next(r.motion for r in zoo_rigs(CLIP) if r.name == f"{CLIP}/{name}")


def _rest_change(name: str) -> set[str]:
    """The zoo steps that change what a joint's zero rotation means."""
    steps = () if name == "canonical" else RECIPES[name][1]
    return {s for s in steps if s in ("along_x", "bones_y", "z_up") or s.startswith("root_z")}


def _turn_degrees(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(...,) the angle between rotations a and b (..., 3, 3)."""
    cos = (np.einsum("...ij,...ij->...", a, b) - 1.0) / 2.0
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


@pytest.mark.parametrize("reference", REFERENCES)
@pytest.mark.parametrize("other", [*SAME_RATE, "canonical"])
def test_another_convention_carried_onto_the_reference_is_the_reference(reference, other):
    if other == reference:
        return  # the same rig: not a pair of conventions
    ref, oth = _clip(reference), _clip(other)
    if _rest_change(reference) != _rest_change(other):
        assert not one_convention(ref, oth)
    out = on_reference(ref, oth)
    assert out.n_frames == oth.n_frames
    shared = [j for j in range(ref.skeleton.n_joints) if j not in lacking(ref, oth)]
    theirs = [out.skeleton.index(ref.skeleton.names[j]) for j in shared]
    turn = _turn_degrees(out.local_matrices()[:, theirs], ref.local_matrices()[:, shared])
    assert turn.max() < 1e-4  # degrees: the BVH text's digits
    scale = guess_units(ref).scale_to_cm
    error = np.abs(out.global_positions()[:, theirs] - ref.global_positions()[:, shared]).max()
    assert error * scale < 1e-3


@pytest.mark.parametrize("reference", [*REFERENCES, *IN_CHAIN])
@pytest.mark.parametrize("other", ["makehuman165_m", "cc_y_cm", "unreal_z_cm", "canonical"])
def test_a_blend_and_a_texture_across_conventions_give_the_reference_back(reference, other):
    if other == reference:
        return
    ref, oth = _clip(reference), _clip(other)
    scale = guess_units(ref).scale_to_cm
    out = blend([ref, oth], {"A": [0.3, 0.7], "D1": [1.2, -0.2], "D2": [-0.4, 1.4]})
    assert np.abs(out.global_positions() - ref.global_positions()).max() * scale < 0.01
    legs = [ref.skeleton.names[j] for j in role_joints(ref).values()][:6]
    out = texture(ref, oth, legs, {"A": 1.0, "D1": 1.0}, warp=None)
    assert np.abs(out.global_positions() - ref.global_positions()).max() * scale < 0.01


def test_a_z_up_clip_blended_with_a_lying_rig_at_another_rate_stands_up():
    """Found in the window: an Unreal clip (Z-up) blended with a 24 fps game rig in inches whose
    rest pose lies along X came out lying on the ground (its rotations mixed as written)."""
    ref = build_rig(CLIP, "unreal_z_cm").motion
    hop = build_rig("cmu_131_03_mj_start_hop_stop", "game_inch_24").motion
    out = blend([ref, hop], {"A": [-0.1, 1.1], "D4": [0.0, 1.0]})
    units = guess_units(out)
    assert units.up_axis == "z"
    stature = np.ptp(out.global_positions()[..., 2], axis=1) * units.scale_to_cm
    hop_units = guess_units(hop)
    hop_stature = np.ptp(hop.global_positions()[..., 1], axis=1) * hop_units.scale_to_cm
    assert np.median(stature) == pytest.approx(np.median(hop_stature), rel=0.15)


def test_a_blend_with_another_rig_derives_for_an_edited_reference():
    """The window's blend after an equalize: another rig's clip carried by the unedited clip's
    motion stays as it is while the edit before the blend changes (a twist joint it lacks
    included: what hangs below is rehung on the edited one), so the blend is derived
    (BlendMix.rereferenced) and equals the one prepared afresh; carried by the edited clip's
    own motion, it is prepared afresh."""
    from eqapp.core.edit.blend import BlendMix, check_blend_weights

    ref, oth = _clip("daz_cm"), _clip("cc_y_cm")
    mix = BlendMix([ref, oth], carried_from=ref)
    W = check_blend_weights({"A": [0.4, 0.6], "D1": [1.2, -0.2]}, mix.bands, 2)
    mix.apply(W)
    sk = ref.skeleton
    roles = role_joints(ref)
    thigh, knee = roles["left.thigh"], roles["left.knee"]
    twist = int(sk.parents[knee])  # between the thigh and the knee: the other clip lacks it
    assert twist != thigh and twist in lacking(ref, oth)
    joints = [roles["pelvis"], thigh, twist]
    edited = waved(ref, joints)
    derived = mix.rereferenced(edited, joints)
    assert derived is not None
    expected = BlendMix([edited, oth], carried_from=ref).rebuild(W)
    np.testing.assert_allclose(derived.apply(W).channels, expected.channels, rtol=0, atol=1e-9)
    assert not np.allclose(expected.channels, mix.apply(W).channels, atol=1e-3)
    assert BlendMix([ref, oth]).rereferenced(edited, joints) is None  # no engine yet either way
    own = BlendMix([ref, oth])
    own.apply(W)
    assert own.rereferenced(edited, joints) is None
