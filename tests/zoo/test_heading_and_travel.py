"""Any rig, the body's heading and travel: a clip blended or textured with itself walking
another way (turned about the up axis at the body's root, started elsewhere) is the clip again,
and gains on the hips or the root travel act alike, on every zoo rig — static helper roots
(RL_BoneRoot, Reference, a Z-up armature root) included, where the body's heading and travel are
the pelvis's, not the skeleton root's."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from eqapp.core.edit.bands import band_names, default_levels
from eqapp.core.edit.blend import blend
from eqapp.core.edit.signals import body_root
from eqapp.core.edit.texture import texture
from eqapp.core.motion.motion import Motion, motion_from_local
from eqapp.core.motion.units import guess_units

from .rigs import RECIPES, zoo_rigs

CLIP = "cmu_02_01_walk"
#: twist joints between thigh and knee change what the equalizer sees of the legs
IN_CHAIN_TWIST = {"daz_cm", "makehuman165_m", "daz_cm_30", "makehuman165_m_60"}


def _rig(recipe):
    return next(r for r in zoo_rigs(CLIP) if r.name == f"{CLIP}/{recipe}")


def _walking_elsewhere(motion: Motion, degrees: float, shift_cm) -> Motion:
    """``motion`` turned ``degrees`` about the world up axis and moved, by its body's root
    joint (under whatever still parents it has): the same walk in another direction."""
    units = guess_units(motion)
    up = units.up_index
    Q = Rotation.from_rotvec(np.eye(3)[up] * np.radians(degrees)).as_matrix()
    j = body_root(motion)
    p = motion.skeleton.parents[j]
    Pr = np.eye(3) if p < 0 else motion.global_matrices()[0, p]
    Pp = np.zeros(3) if p < 0 else motion.global_positions()[0, p]
    L, T = np.array(motion.local_matrices()), np.array(motion.local_translations())
    L[:, j] = Pr.T @ Q @ Pr @ L[:, j]
    shift = np.asarray(shift_cm, dtype=float) / units.scale_to_cm
    shift[up] = 0.0
    T[:, j] = ((T[:, j] @ Pr.T + Pp) @ Q.T + shift - Pp) @ Pr
    return motion_from_local(motion, L, T)


def _travel_cm(motion: Motion) -> float:
    units = guess_units(motion)
    p = motion.global_positions()[:, body_root(motion)].copy()
    p[:, units.up_index] = 0.0
    return float(np.linalg.norm(p[-1] - p[0])) * units.scale_to_cm


@pytest.mark.parametrize("recipe", list(RECIPES))
def test_a_blend_with_itself_walking_elsewhere_is_the_walk(recipe):
    walk = _rig(recipe).motion
    other = _walking_elsewhere(walk, 120.0, (150.0, 0.0, -80.0))
    assert _travel_cm(other) == pytest.approx(_travel_cm(walk), rel=1e-6)
    bands = band_names(default_levels(walk.fps))
    out = blend([walk, other], {b: [0.5, 0.5] for b in bands})
    assert _travel_cm(out) >= 0.8 * _travel_cm(walk)  # issue #10's target, any direction
    scale = guess_units(walk).scale_to_cm
    error = np.abs(out.global_positions() - walk.global_positions()).max() * scale
    assert error < 0.1  # cm: it faces and travels the reference's way, from its start


@pytest.mark.parametrize("recipe", ["cc_y_cm", "game_inch_24", "cmu_zroot_mm_120"])
def test_a_texture_from_itself_walking_elsewhere_is_the_walk(recipe):
    walk = _rig(recipe).motion
    other = _walking_elsewhere(walk, -75.0, (-60.0, 0.0, 240.0))
    pelvis = walk.skeleton.names[body_root(walk)]
    out = texture(walk, other, [pelvis], {"A": 1.0, "D1": 1.0}, warp=None)
    scale = guess_units(walk).scale_to_cm
    error = np.abs(out.global_positions() - walk.global_positions()).max() * scale
    assert error < 0.1


# The equalizer's signals on those rigs: the body's travel is the pelvis's (kept aside as a
# line, as the canonical root's), so a gain on the hips' bands — or on the root travel — acts on
# the same motion whatever helper sits above the hips (a 1.3 gain on A stretched the walk by
# 1.3x on RL_BoneRoot, Reference and Z-up armature rigs).
SAME_RATE = [r for r in RECIPES if RECIPES[r][3] in (None, 120) and r not in IN_CHAIN_TWIST]


@pytest.mark.parametrize("recipe", SAME_RATE)
def test_hips_and_root_travel_gains_act_alike_on_every_rig(recipe):
    from eqapp.core.edit.equalizer import Equalizer

    from . import compare
    from .rigs import canonical

    rig = _rig(recipe)
    canon = canonical(CLIP)
    gains, root = {"A": 1.3, "D1": 0.5}, {"A": 1.2}
    theirs = Equalizer(canon).apply({"Hips": gains}, root)
    pelvis = rig.motion.skeleton.names[body_root(rig.motion)]
    mine = Equalizer(rig.motion).apply({pelvis: gains}, root)
    assert compare.position_error(rig, mine, theirs) < 1e-3
