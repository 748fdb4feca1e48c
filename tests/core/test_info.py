"""What `eqapp info` warns about."""

from __future__ import annotations

import numpy as np

from eqapp import load_bvh
from eqapp.core.motion.info import clip_info, format_info, pose_warnings
from tests.conftest import CLIP_DIR


def test_cgspeed_tpose_first_frame_is_reported():
    walk = load_bvh(CLIP_DIR / "cmu_02_01_walk.bvh")
    warnings = pose_warnings(walk)
    assert len(warnings) == 1 and "T-pose" in warnings[0]
    assert any("T-pose" in w for w in clip_info(walk)["warnings"])


def test_no_tpose_warning_once_trimmed_or_on_other_exporters():
    walk = load_bvh(CLIP_DIR / "cmu_02_01_walk.bvh")
    trimmed = walk.with_channels(walk.channels[1:])
    assert pose_warnings(trimmed) == []
    assert pose_warnings(load_bvh(CLIP_DIR / "optitrack_arena_louise_long.bvh")) == []
    still = walk.with_channels(np.repeat(walk.channels[:1], 5, axis=0))
    assert pose_warnings(still) == []  # a clip that never moves has no jump to flag


def test_info_reports_the_roles_found():
    info = clip_info(load_bvh(CLIP_DIR / "cmu_131_01_mj_start_walk_stop.bvh"))
    roles = info["roles"]
    assert roles["found_by"] == "names"
    assert roles["left leg"] == ["LeftHip", "LeftKnee", "LeftAnkle", "LeftToe"]
    assert roles["right arm"] == ["RightShoulder", "RightElbow", "RightWrist"]
    assert (roles["pelvis"], roles["head"]) == ("Hips", "Head")
    text = format_info(info)
    assert "left leg:  LeftHip > LeftKnee > LeftAnkle > LeftToe" in text
