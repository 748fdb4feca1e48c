"""Memory: derived arrays are held once (views, not copies), with the same values."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from eqapp.core.edit.equalizer import Equalizer
from eqapp.core.motion.bvh import load_bvh

CLIP = Path(__file__).resolve().parents[1] / "data" / "cmu_01_01_playground_forward_jumps.bvh"


def _clip():
    return load_bvh(CLIP)


def test_global_matrices_are_a_view_of_the_frames_last_rotations():
    m = _clip()
    R = m.global_matrices()
    Rg = m.world_fl()[0]
    assert np.shares_memory(R, Rg)
    assert not R.flags.writeable
    assert R.shape == (m.n_frames, m.skeleton.n_joints, 3, 3)
    np.testing.assert_array_equal(R[5, 3], Rg[:, :, 3, 5])


def test_a_result_s_channels_hold_its_patches_and_later_moves_are_unchanged():
    m = _clip()
    eq = Equalizer(m)
    G = np.ones((len(eq.joint_names), len(eq.bands)))
    G[[2, 7], 0] = 1.4
    out = eq.apply_matrix(G)
    channels = out.channels
    patches = eq._state.patches
    assert patches and all(np.shares_memory(v, channels) for v in patches.values())
    for G_next in (G.copy(), G.copy()):
        G_next[7, 0], G_next[11, 2] = 1.0, 0.6  # one joint back to 1, another moved
        moved = eq.apply_matrix(G_next).channels
        np.testing.assert_array_equal(moved, Equalizer(m).apply_matrix(G_next).channels)
