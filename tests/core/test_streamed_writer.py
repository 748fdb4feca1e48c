"""The streamed BVH writer: the same bytes as the whole channel matrix formatted at once,
whatever the block of frames, and a result that defers its channels is saved without keeping
them (they were 1x the channels held for the rest of the result's life after a save)."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from eqapp.core.edit import equalizer as equalizer_module
from eqapp.core.edit.equalizer import Equalizer
from eqapp.core.feet import rectify as rectify_module
from eqapp.core.feet.rectify import rectify
from eqapp.core.motion.bvh import format_bvh, iter_bvh, load_bvh, save_bvh
from eqapp.core.motion.motion import Motion


def _whole_matrix_text(motion: Motion) -> str:
    """The BVH text from the whole channel matrix, one line per frame (the writer before it
    streamed): the header as format_bvh writes it, then every frame's values."""
    held = Motion(motion.skeleton, motion.frame_time, motion.channels_copy())
    header = next(iter_bvh(held))
    row = " ".join(["%.9g"] * motion.skeleton.n_channels) + "\n"
    return header + "".join(row % tuple(frame) for frame in held.channels.tolist())


def _edit(motion: Motion):
    eq = Equalizer(motion)
    gains = np.ones((len(eq.joint_names), len(eq.bands)))
    gains[:, 0] = 1.3
    gains[min(2, len(gains) - 1), 1] = 0.7
    return eq.apply_matrix(gains)


def test_saved_bytes_equal_the_whole_matrix_text(clip_path, tmp_path):
    clip = load_bvh(clip_path)
    for motion in (clip, _edit(clip)):
        out = tmp_path / "out.bvh"
        save_bvh(motion, out)
        assert out.read_bytes() == _whole_matrix_text(motion).encode("utf-8")


@pytest.mark.parametrize("block", [1, 7, 343, 344, 10_000])
def test_text_is_the_same_at_any_block_of_frames(clip, block):
    # 344 frames: blocks of 343 leave one frame over, 344 is exactly one block, 1 is one
    # frame per block, 10,000 more than the clip
    motion = load_bvh(clip("cmu_02_01_walk"))
    motion = motion.with_channels(motion.channels[:344])
    assert "".join(iter_bvh(motion, block)) == format_bvh(motion)
    assert "".join(iter_bvh(motion, block)) == _whole_matrix_text(motion)


@pytest.mark.parametrize("compact", [False, True])
def test_a_rectified_result_is_saved_without_keeping_its_channels(
    clip, tmp_path, monkeypatch, compact
):
    # compact: the long-clip paths (rotation vectors, the compact rectified result) forced
    if compact:
        monkeypatch.setattr(equalizer_module, "DENSE_ROTATIONS_BYTES", 0)
        monkeypatch.setattr(rectify_module, "COMPACT_RESULT_BYTES", 0)
    reference = load_bvh(clip("cmu_02_01_walk"))
    fixed = rectify(_edit(reference), reference)
    out = tmp_path / "out.bvh"
    save_bvh(fixed, out)
    if compact:  # deferred: made for the writer, let go after it
        assert fixed.computed("channels") is None
    # the bytes are those of the channels the result gives when asked
    assert out.read_bytes() == _whole_matrix_text(fixed).encode("utf-8")


def test_saving_an_edit_leaves_it_holding_no_more(clip, tmp_path):
    # what the edit holds after its save is what it held before (its channels were kept)
    clip_ = load_bvh(clip("optitrack_arena_louise_long"))
    motion = _edit(clip_)
    out = tmp_path / "out.bvh"
    save_bvh(clip_, out)  # warm: the formats and the writer's imports
    tracemalloc.start()
    try:
        before, _ = tracemalloc.get_traced_memory()
        save_bvh(motion, out)
        after, _ = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert after - before < 0.1 * motion.channels_copy().nbytes
    assert motion.computed("channels") is None


@pytest.mark.parametrize("trim_bytes, calls", [(0, 1), (2**62, 0)])
def test_a_large_save_returns_the_heaps_free_pages_first(clip, monkeypatch, trim_bytes, calls):
    from eqapp.core.motion import bvh

    seen = []
    monkeypatch.setattr(bvh, "_TRIM_BYTES", trim_bytes)
    monkeypatch.setattr(bvh, "release_free_memory", lambda: seen.append(1) or True)
    motion = load_bvh(clip("cmu_02_01_walk"))
    text = format_bvh(motion)
    assert len(seen) == calls
    assert text == _whole_matrix_text(motion)
