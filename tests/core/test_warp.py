import numpy as np
import pytest

from eqapp.core.edit.warp import (
    align_to,
    alignment,
    check_pairs,
    resample,
    suggest_warp,
    time_warp,
    warp_function,
)

from ._clips import load_clip


@pytest.fixture(scope="module")
def walk(clip_dir):
    return load_clip(clip_dir, "cmu_02_01_walk")


def test_identity_warp_gives_the_input(walk):
    n = walk.n_frames
    out = time_warp(walk, [(0, 0), (n - 1, n - 1)])
    np.testing.assert_allclose(out.channels, walk.channels, atol=1e-9)


def test_warp_samples_the_other_clip_at_h(walk):
    out = time_warp(walk, [(0, 10), (100, 60)])  # h(t) = 10 + t/2: half speed
    assert out.n_frames == 101
    np.testing.assert_allclose(out.global_positions()[40], walk.global_positions()[30], atol=1e-6)
    mid = 0.5 * (walk.global_positions()[30] + walk.global_positions()[31])
    np.testing.assert_allclose(out.global_positions()[41], mid, atol=0.05)


def test_compression_is_low_passed(walk):
    # h' = 3 drops two samples in three: the jitter a naive pick would alias is filtered out.
    jittery = walk.with_channels(
        walk.channels
        + np.where(np.arange(walk.n_frames) % 2, 1.0, -1.0)[:, None]
        * np.r_[np.zeros(6), np.ones(90)]
    )
    out = time_warp(jittery, [(0, 0), (100, 300)])
    naive = jittery.channels[::3][:101]
    col = 8 * 3  # a rotation column
    assert (
        np.abs(np.diff(out.channels[:, col], 2)).mean()
        < 0.5 * np.abs(np.diff(naive[:, col], 2)).mean()
    )


def test_suggest_warp_recovers_a_known_map(walk):
    n = walk.n_frames
    known = [(0, 0), (100, 130), (250, 260), (330, n - 1)]
    other = time_warp(walk, known)  # other(u) = walk(h(u))
    pairs = suggest_warp(walk, other)
    assert 2 <= len(pairs) <= 32
    expected = warp_function([(b, a) for a, b in known], n)  # h⁻¹
    got = warp_function(pairs, n)
    assert np.abs(got - expected).max() <= 2.0


def test_resample_and_a_warp_across_rates(walk):
    slow = resample(walk, 60)
    assert slow.fps == pytest.approx(60)
    assert abs(slow.n_frames - ((walk.n_frames - 1) // 2 + 1)) <= 1  # frame time .0083333
    np.testing.assert_allclose(slow.global_positions()[50], walk.global_positions()[100], atol=0.3)
    pairs = suggest_warp(walk, slow)
    assert pairs[-1][1] == pytest.approx(slow.n_frames - 1, abs=1)


def test_bad_pairs():
    with pytest.raises(ValueError, match="increase in both"):
        check_pairs([(0, 0), (10, 5), (20, 4)])
    with pytest.raises(ValueError, match="pairs"):
        check_pairs([1, 2, 3])


@pytest.mark.parametrize("ref_fps", (24, 30, 60, 120))
@pytest.mark.parametrize("other_fps", (24, 30, 60, 120))
def test_warp_lasts_the_references_duration_at_any_frame_rates(clip_dir, ref_fps, other_fps):
    # Two pieces of one real walk (different lengths), each resampled to its own rate.
    walk = load_clip(clip_dir, "cmu_02_01_walk")
    ref = resample(walk.with_channels(walk.channels[:240]), ref_fps)
    other = resample(walk.with_channels(walk.channels[20:290]), other_fps)
    out = time_warp(other, suggest_warp(ref, other), fps=ref_fps)
    duration = (ref.n_frames - 1) / ref_fps
    assert out.fps == pytest.approx(ref_fps)
    assert abs((out.n_frames - 1) / out.fps - duration) <= 1.0 / ref_fps + 1e-9
    aligned = align_to(ref, other)
    assert aligned.n_frames == ref.n_frames and aligned.fps == pytest.approx(ref_fps)


def test_alignment_says_which_frame_of_the_other_clip_each_frame_shows(walk):
    """The times a ghost of the other clip plays: its own frames, at any two frame rates."""
    other = walk.with_channels(walk.channels[10:250])
    pins = [(0, 0), (100, 60), (200, 150)]
    aligned, times = alignment(walk, other, pins)
    np.testing.assert_allclose(times, np.clip(warp_function(pins, walk.n_frames), 0, 239))
    np.testing.assert_allclose(aligned.channels[100], other.channels[60], atol=1e-9)
    slow = resample(other, 60)  # the same clip at half the rate: its frames are half as many
    _, times = alignment(walk, slow, None)  # in phase: the same instant
    instant = np.arange(walk.n_frames) * slow.fps / walk.fps
    np.testing.assert_allclose(times, np.minimum(instant, slow.n_frames - 1), atol=1e-3)
    aligned, times = alignment(walk, slow, "auto")
    pairs = suggest_warp(walk, resample(slow, walk.fps))
    expected = np.clip(warp_function(pairs, walk.n_frames), 0, None) * slow.fps / walk.fps
    np.testing.assert_allclose(times, np.minimum(expected, slow.n_frames - 1), atol=1e-3)
    assert np.abs(times - instant).max() > 2  # DTW moved it
