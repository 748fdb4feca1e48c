"""A long rectified result saved a block of frames at a time: the same bytes and arrays as
its whole channel matrix gives, without that matrix (1x the channels) or every frame's hips'
and ankles' local rotations (0.4x) made at the save's peak; the elbows' limits let one
arm's arrays go before the next arm's are made."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from eqapp.core.edit import equalizer as equalizer_module
from eqapp.core.edit.equalizer import Equalizer
from eqapp.core.feet import posture
from eqapp.core.feet import rectify as rectify_module
from eqapp.core.feet.rectify import rectify
from eqapp.core.motion import motion as motion_module
from eqapp.core.motion.bvh import iter_bvh, load_bvh, save_bvh
from eqapp.core.motion.motion import Motion, frame_blocks


def _long_paths(monkeypatch) -> None:
    """The paths a long clip takes, forced on a short one: the equalizer's rotation vectors,
    world rotations per joint, the compact rectified result."""
    monkeypatch.setattr(equalizer_module, "DENSE_ROTATIONS_BYTES", 0)
    monkeypatch.setattr(motion_module, "WORLD_WHOLE_BYTES", 0)
    monkeypatch.setattr(rectify_module, "COMPACT_RESULT_BYTES", 0)


def _tiled(motion: Motion, n: int) -> Motion:
    """``motion`` repeated to ``n`` frames (a long clip of real poses; the root jumps back at
    each tile, which the feet code takes as it comes)."""
    reps = -(-n // motion.n_frames)
    return motion.with_channels(np.tile(motion.channels, (reps, 1))[:n])


def _fixed(reference: Motion) -> Motion:
    eq = Equalizer(reference)
    gains = np.ones((len(eq.joint_names), len(eq.bands)))
    gains[:, 0] = 1.3
    gains[:, 1] = 1.6  # large enough for the elbows' limits to turn the arms too
    return rectify(eq.apply_matrix(gains), reference)


def _whole_text(motion: Motion) -> str:
    """The BVH text from the whole channel matrix (the writer before it took blocks)."""
    header = next(iter_bvh(motion))
    row = " ".join(["%.9g"] * motion.skeleton.n_channels) + "\n"
    return header + "".join(row % tuple(frame) for frame in motion.channels_copy().tolist())


@pytest.mark.parametrize("long_paths", [False, True])
def test_blocks_are_the_whole_channels_and_the_saved_bytes_theirs(
    clip, tmp_path, monkeypatch, long_paths
):
    if long_paths:
        _long_paths(monkeypatch)
    reference = load_bvh(clip("cmu_02_01_walk"))
    fixed = _fixed(reference)
    edit_and_result = (fixed, *([] if long_paths else [reference]))
    for motion in edit_and_result:
        whole = motion.channels_copy()
        # 343 and 7 leave one frame over (joined to the block before), 1 is 2 frames a block
        for block in (1, 7, 100, 343, motion.n_frames, motion.n_frames + 5):
            parts = list(motion.channel_blocks(block))
            assert [len(p) for p in parts] == [
                at.stop - at.start for at in frame_blocks(motion.n_frames, block)
            ]
            np.testing.assert_array_equal(np.concatenate(parts), whole)
            assert "".join(iter_bvh(motion, block)) == _whole_text(motion)
    out = tmp_path / "out.bvh"
    save_bvh(fixed, out)
    assert out.read_bytes() == _whole_text(fixed).encode("utf-8")
    if long_paths:  # nothing of the whole matrix kept by the save
        assert fixed.computed("channels") is None


@pytest.mark.parametrize(
    ("n", "block", "lengths"),
    [(10, 3, [3, 3, 4]), (9, 3, [3, 3, 3]), (1, 4, [1]), (5, 1, [2, 3]), (0, 4, [])],
)
def test_frame_blocks_never_leave_one_frame_alone(n, block, lengths):
    # a one-frame array goes through other numpy paths (its values differed in the last bit)
    slices = frame_blocks(n, block)
    assert [s.stop - s.start for s in slices] == lengths
    assert [s.start for s in slices] == [sum(lengths[:k]) for k in range(len(lengths))]


def test_an_edit_s_blocks_are_its_channels(clip, monkeypatch):
    """The equalizer's edit, rotation vectors and Euler channels made when read, by block:
    every column of every block as its whole channels (and as its channels_copy)."""
    _long_paths(monkeypatch)
    reference = load_bvh(clip("cmu_02_01_walk"))
    eq = Equalizer(reference)
    gains = np.ones((len(eq.joint_names), len(eq.bands)))
    gains[:, 0], gains[2, 1] = 1.3, 0.6
    edit = eq.apply_matrix(gains)
    blocks = np.concatenate(list(edit.channel_blocks(50)))
    assert edit.computed("channels") is None
    np.testing.assert_array_equal(blocks, edit.channels_copy())
    np.testing.assert_array_equal(blocks, edit.channels)


def _save_peak(motion: Motion, block: int) -> int:
    """Bytes: the peak traced while the BVH text of ``motion`` is made, block by block, over
    what was traced before (the text itself let go chunk by chunk, as the file writer does)."""
    next(iter_bvh(motion, block))  # warm: the formats, the header
    tracemalloc.start()
    try:
        before, _ = tracemalloc.get_traced_memory()
        for _chunk in iter_bvh(motion, block):
            pass
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return peak - before


def test_a_long_result_is_saved_without_its_whole_channels(clip, monkeypatch):
    # 12,000 frames in blocks of 256: a block's values and text are a few hundredths of the
    # channels; what stays is the hips' and knees' parents' world rotations, read once for
    # every block (4 joints, 0.38x here) and what their reads make on the way. The whole
    # matrix was 1x more, every frame's hips' and ankles' local rotations 0.38x more
    _long_paths(monkeypatch)
    reference = _tiled(load_bvh(clip("cmu_02_01_walk")), 12_000)
    fixed = _fixed(reference)
    channels = reference.channels.nbytes
    assert _save_peak(fixed, 256) < 0.85 * channels
    assert fixed.computed("channels") is None


def test_the_elbows_limits_hold_one_arm_at_a_time(clip, monkeypatch):
    """While the second arm's arrays are made, the first arm's are gone but for its result:
    the peak of limited_hinges over what it returns stays within one arm's temporaries."""
    _long_paths(monkeypatch)
    reference = _tiled(load_bvh(clip("cmu_02_01_walk")), 6_000)
    eq = Equalizer(reference)
    gains = np.ones((len(eq.joint_names), len(eq.bands)))
    gains[:, 1] = 1.6
    edit = eq.apply_matrix(gains)
    from eqapp.core.motion.roles import find_roles

    arms = find_roles(reference).arms
    assert len(arms) == 2
    limits = [posture.hinge_limits(reference, (a.shoulder, a.elbow, a.wrist)) for a in arms]
    want = posture.limited_hinges(edit, reference, arms, limits=limits)
    assert len(want) == 2  # both arms turned: both chains' arrays made
    one = 72 * reference.n_frames  # one joint's (F, 3, 3)
    tracemalloc.start()
    try:
        before, _ = tracemalloc.get_traced_memory()
        got = posture.limited_hinges(edit, reference, arms, limits=limits)
        after, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    for j, value in want.items():
        np.testing.assert_array_equal(got[j], value)
    # the results (2 joints) and one arm's work at a time: its world rotations rebuilt and
    # their frames-first copy, the local rotations, the hinge turn; both arms' were 2 more
    assert peak - after < 5.5 * one
    assert after - before <= 2.2 * one


def test_a_long_system_s_factor_is_made_again_not_held(monkeypatch):
    """Factors of more than LONGEST_HELD of the cache's budget are not held (a long clip's
    whole-clip ones stayed alive through its rectify and save): made again, the same bits;
    a short one is held and found again."""
    from eqapp.core.feet import banded

    monkeypatch.setattr(banded, "FACTORS", banded._Factors(6000))
    monkeypatch.setattr(banded, "LONGEST_HELD", 750)  # (3, n) and (n, 3): n <= 125 held
    rng = np.random.default_rng(3)
    for n in (100, 1000):
        diag = 4.0 + rng.random(n)
        off1, off2 = -rng.random(n), 0.1 * rng.random(n)
        first = banded._cholesky(diag, off1, off2)
        again = banded._cholesky(diag, off1, off2)
        np.testing.assert_array_equal(again, first)
        assert np.shares_memory(again, first) == (n == 100)
    assert len(banded.FACTORS) == 1
