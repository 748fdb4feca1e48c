"""Rectify's per-frame work in blocks of frames (rectify.IK_BLOCK): a clip longer than one
block is repaired to the same bits as in one block, on a plain rig and on one with twist
joints between hip, knee and ankle (the knees and ankles carried down through them)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from eqapp.core.edit.equalizer import Equalizer
from eqapp.core.feet import rectify as rect
from eqapp.core.motion.bvh import load_bvh
from tests.zoo.rigs import build_rig

DATA = Path(__file__).resolve().parents[1] / "data"


def _outputs(result) -> dict[str, np.ndarray]:
    return {
        "channels": result.channels,
        "positions": result.global_positions(),
        "world rotations": result.world_fl()[0],
        "local rotations": result.local_rotations_fl(),
    }


def _clip(name: str):
    if name.startswith("zoo "):
        clip, recipe = name.split()[1:]
        return build_rig(clip, recipe).motion
    return load_bvh(DATA / f"{name}.bvh")


def _repaired(m, monkeypatch, block: int, compact: bool, mode: str, limits: bool):
    monkeypatch.setattr(rect, "IK_BLOCK", block)
    monkeypatch.setattr(rect, "COMPACT_RESULT_BYTES", 0 if compact else 2**62)
    eq = Equalizer(m)
    G = np.ones((len(eq.joint_names), len(eq.bands)))
    G[:, 0] = 1.3
    G[:, 1] = 1.6  # the knees and elbows reach their limits on some frames
    try:
        return _outputs(rect.rectify(eq.apply_matrix(G), m, mode=mode, limits=limits))
    finally:
        monkeypatch.undo()


@pytest.mark.parametrize(
    ("name", "compact", "mode", "limits"),
    [
        ("cmu_02_01_walk", False, "fast", True),
        ("cmu_02_01_walk", True, "fast", True),
        ("cmu_02_01_walk", False, "fast", False),
        ("cmu_131_03_mj_start_hop_stop", False, "optimize", True),
        ("zoo cmu_02_01_walk daz_cm", True, "fast", True),
        ("zoo cmu_02_01_walk makehuman165_m", False, "fast", True),
    ],
)
def test_blocks_give_the_one_block_result_s_bits(monkeypatch, name, compact, mode, limits):
    """Blocks of 97 frames (several, the last one short) against the whole clip in one."""
    m = _clip(name)
    assert m.n_frames > 3 * 97
    whole = _repaired(m, monkeypatch, m.n_frames, compact, mode, limits)
    blocked = _repaired(m, monkeypatch, 97, compact, mode, limits)
    for key, value in blocked.items():
        np.testing.assert_array_equal(value, whole[key], err_msg=key)


def test_frame_blocks_cover_the_clip_once(monkeypatch):
    monkeypatch.setattr(rect, "IK_BLOCK", 4)
    for n in (0, 1, 4, 5, 9):
        frames = [i for at in rect._frame_blocks(n) for i in range(n)[at]]
        assert frames == list(range(n))
        assert all(at.stop - at.start <= 4 for at in rect._frame_blocks(n))
    monkeypatch.setattr(rect, "IK_BLOCK", 8192)
    assert len(rect._frame_blocks(8192)) == 1 and len(rect._frame_blocks(8193)) == 2
