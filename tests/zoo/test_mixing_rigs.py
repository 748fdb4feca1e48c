"""Blend and texture across exporters: a zoo rig (other joint names, another unit, the same
posed motion) mixed with its canonical clip is the canonical clip — the joints matched by role
and the translations converted, not mixed as they are written."""

import numpy as np
import pytest

from eqapp.core.edit.blend import blend
from eqapp.core.edit.texture import texture

from .rigs import build_rig, canonical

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
