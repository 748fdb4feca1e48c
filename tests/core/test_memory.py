"""Memory: derived arrays are held once (views, not copies), with the same values."""

from __future__ import annotations

from pathlib import Path

import numpy as np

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
