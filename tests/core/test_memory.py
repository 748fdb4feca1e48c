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


def test_a_stacked_result_holds_its_transforms_once_and_the_next_move_is_unchanged():
    m = _clip()
    eq = Equalizer(m)
    G = np.ones((len(eq.joint_names), len(eq.bands)))
    G[2, 0] = 1.4
    out = eq.apply_matrix(G)
    Rg, pg = out.world_fl()  # stacks the per-joint pieces
    R = out.local_rotations_fl()
    state = eq._state
    for j in range(m.skeleton.n_joints):
        assert np.shares_memory(state.Rg[j], Rg) and np.shares_memory(state.R[j], R)
        assert np.shares_memory(state.pg[j], pg)
    G[5, 1] = 0.7  # the next move starts from the views
    moved = eq.apply_matrix(G)
    fresh = Equalizer(m).apply_matrix(G)
    np.testing.assert_array_equal(moved.global_positions(), fresh.global_positions())
    np.testing.assert_array_equal(moved.channels, fresh.channels)
    np.testing.assert_array_equal(out.global_positions(), pg.transpose(2, 1, 0))
