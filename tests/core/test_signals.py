import numpy as np
import pytest

from eqapp.core.edit.signals import SignalMap
from eqapp.core.motion.bvh import load_bvh, parse_bvh

from ._clips import load_clip

CLIPS = [
    "cmu_02_01_walk",
    "cmu_131_03_mj_start_hop_stop",
    "optitrack_arena_louise_long",
    "perception_neuron_milad_idle",
    "cmu_01_14_playground_climb_jump_down",
]


@pytest.mark.parametrize("rotations", ["rotvec", "euler"])
@pytest.mark.parametrize("name", CLIPS)
def test_signals_map_back_to_the_same_channels(clip_dir, name, rotations):
    m = load_bvh(clip_dir / f"{name}.bvh")  # T-pose frame, wraps and all
    smap = SignalMap(m, rotations)
    out = smap.to_motion(smap.signals)
    np.testing.assert_allclose(out.channels, m.channels, atol=1e-6)
    np.testing.assert_allclose(out.global_positions(), m.global_positions(), atol=1e-6)


def test_layout_labels_and_root_translation(clip_dir):
    m = load_clip(clip_dir, "cmu_02_01_walk")
    smap = SignalMap(m)
    assert smap.n_signals == 31 * 3 + 3
    assert smap.labels[0] == [
        "rotvec.x",
        "rotvec.y",
        "rotvec.z",
        "Xposition",
        "Yposition",
        "Zposition",
    ]
    assert SignalMap(m, "euler").labels[0][:3] == ["Zrotation", "Yrotation", "Xrotation"]
    # horizontal travel is detrended: the walk goes ~tens of units, the residual is small
    travel = m.channels[:, [0, 2]]
    residual = smap.signals[:, smap.joint_columns[0][[3, 5]]]
    assert np.ptp(travel, axis=0).max() > 5 * np.ptp(residual, axis=0).max()


def test_rotation_vectors_stay_continuous_through_a_turn_around():
    # A root turning 350° about Y (the channel passing ±180° on the way): no jump in v.
    n = 200
    yaw = np.linspace(-170, 180, n)
    rows = "\n".join(f"0 0 0 {a:.6f} 0 0" for a in yaw)
    text = (
        "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition "
        "Yrotation Xrotation Zrotation\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\n"
        f"MOTION\nFrames: {n}\nFrame Time: 0.01\n{rows}\n"
    )
    m = parse_bvh(text)
    smap = SignalMap(m)
    v = smap.signals[:, :3]
    assert np.abs(np.diff(v, axis=0)).max() < np.deg2rad(3)
    assert np.ptp(v[:, 1]) > np.deg2rad(340)
    out = smap.to_motion(smap.signals)
    np.testing.assert_allclose(out.channels, m.channels, atol=1e-6)
