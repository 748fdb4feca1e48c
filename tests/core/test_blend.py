import numpy as np
import pytest

from eqapp.core.edit.blend import blend
from eqapp.core.edit.warp import resample

from ._clips import load_clip

ALL = ("A", "D4", "D3", "D2", "D1")


@pytest.fixture(scope="module")
def clips(clip_dir):
    return load_clip(clip_dir, "cmu_02_01_walk"), load_clip(clip_dir, "cmu_unidentified_jog")


def test_weights_one_zero_give_the_first_clip(clips):
    walk, jog = clips
    out = blend([walk, jog], {b: [1.0, 0.0] for b in ALL})
    np.testing.assert_allclose(out.channels, walk.channels, atol=1e-6)


def test_a_blend_lies_between_the_clips(clips):
    walk, jog = clips
    out = blend([walk, jog], {b: [0.5, 0.5] for b in ALL}, warp="auto")
    assert out.n_frames == walk.n_frames
    col = walk.skeleton.rotation_columns[walk.skeleton.index("LeftLeg")][2]
    ptp = np.ptp(out.channels[:, col])
    assert min(np.ptp(walk.channels[:, col]), np.ptp(jog.channels[:, col])) * 0.8 < ptp


def test_clips_of_different_rates_and_lengths(clips):
    walk, _ = clips
    slow = resample(walk, 60)  # 60 fps, half the frames
    out = blend([walk, slow], {b: [0.5, 0.5] for b in ALL})
    assert out.n_frames == walk.n_frames and out.fps == pytest.approx(walk.fps)
    # the same motion at two rates blends to (nearly) itself
    err = np.linalg.norm(out.global_positions() - walk.global_positions(), axis=-1)
    assert np.median(err) < 0.05 and err.max() < 1.0  # CMU units (~5.6 cm)


def test_bad_weights(clips):
    walk, jog = clips
    with pytest.raises(ValueError, match=r"sum to 0\.9"):
        blend([walk, jog], {"A": [0.5, 0.4]})
    with pytest.raises(ValueError, match="outside"):
        blend([walk, jog], {"A": [2.0, -1.0]})
    with pytest.raises(ValueError, match="2 clips"):
        blend([walk, jog], {"A": [1.0]})


def _turned(motion, degrees: float, shift):
    """``motion`` with its root turned about Y (CMU is Y-up) and moved: same walk, another
    direction and place."""
    from eqapp.core.motion.motion import motion_from_local

    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    Q = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    L, T = np.array(motion.local_matrices()), np.array(motion.local_translations())
    L[:, 0] = Q @ L[:, 0]
    T[:, 0] = T[:, 0] @ Q.T + np.asarray(shift, dtype=float)
    return motion_from_local(motion, L, T)


def _travel(motion) -> float:
    p = motion.global_positions()[:, 0][:, [0, 2]]
    return float(np.linalg.norm(p[-1] - p[0]))


@pytest.mark.parametrize("degrees", (90.0, 180.0))
def test_a_blend_of_walks_in_different_directions_still_walks(clips, degrees):
    walk, _ = clips
    other = _turned(walk, degrees, (150.0, 0.0, -80.0))
    assert abs(_travel(other) - _travel(walk)) < 1e-6 * _travel(walk)
    out = blend([walk, other], {b: [0.5, 0.5] for b in ALL})
    assert _travel(out) >= 0.8 * (_travel(walk) + _travel(other)) / 2
    # It faces the reference's way: the blend of a clip with itself turned is the clip.
    np.testing.assert_allclose(out.global_positions(), walk.global_positions(), atol=1e-3)


def test_texture_from_a_turned_clip_is_the_clips_own_texture(clips):
    from eqapp.core.edit.texture import texture

    walk, _ = clips
    other = _turned(walk, 120.0, (40.0, 0.0, 300.0))
    out = texture(walk, other, ["Hips"], {"A": 1.0, "D1": 1.0}, warp=None)
    np.testing.assert_allclose(out.global_positions(), walk.global_positions(), atol=1e-3)


def test_incremental_weight_changes_equal_the_whole_rebuild(clips):
    from eqapp.core.edit.blend import BlendMix, check_blend_weights

    walk, jog = clips
    mix = BlendMix([walk, jog], warp="auto", levels=4)
    steps = (
        {"A": [0.7, 0.3]},
        {"A": [0.65, 0.35]},
        {"A": [0.65, 0.35], "D2": [-0.5, 1.5]},
        {"D1": [0.5, 0.5]},
        {},  # back to the reference alone
    )
    for weights in steps:
        W = check_blend_weights(weights, mix.bands, 2)
        fast, whole = mix.apply(W), mix.rebuild(W)
        np.testing.assert_allclose(fast.channels, whole.channels, rtol=0, atol=1e-9)
        np.testing.assert_allclose(fast.global_positions(), whole.global_positions(), atol=1e-9)
    np.testing.assert_allclose(fast.channels, walk.channels, atol=1e-9)


def test_a_blend_made_once_holds_spectra_and_gives_the_bands_blend(clips):
    # a recipe's blend only sums its clips' bands once: held as their spectra (B times
    # smaller), the same blend to rounding; a mix for weight drags still gets its bands
    from eqapp.core.edit.bands import SpectralBands
    from eqapp.core.edit.blend import BlendMix, check_blend_weights

    walk, jog = clips
    weights = {"A": [0.6, 0.4], "D2": [0.0, 1.0], "D1": [1.2, -0.2]}
    once = BlendMix([walk, jog], "auto", once=True)
    dense = BlendMix([walk, jog], "auto")
    assert all(isinstance(b, SpectralBands) for b in once.clip_bands)
    assert all(isinstance(b, np.ndarray) for b in dense.clip_bands)
    W = check_blend_weights(weights, once.bands, 2)
    expected = dense.rebuild(W).channels
    np.testing.assert_allclose(once.rebuild(W).channels, expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(blend([walk, jog], weights, "auto").channels, expected, atol=1e-9)
    drags = once.apply(W)  # the engine makes the other clips' bands from their spectra
    assert isinstance(once.clip_bands[1], np.ndarray)
    np.testing.assert_allclose(drags.channels, expected, rtol=0, atol=1e-9)


def test_a_mix_for_weight_drags_holds_the_other_clips_bands_once(clips):
    # the engine holds every clip's bands; the mix's own copy of the others' was a second
    from eqapp.core.edit.blend import BlendMix, check_blend_weights

    walk, jog = clips
    mix = BlendMix([walk, jog], "auto")
    W = check_blend_weights({"A": [0.3, 0.7], "D1": [1.0, 0.0]}, mix.bands, 2)
    expected = mix.rebuild(W).channels
    drags = mix.apply(W)
    assert np.shares_memory(mix.clip_bands[1], mix.engine().band_arrays)
    np.testing.assert_array_equal(mix.rebuild(W).channels, expected)
    np.testing.assert_allclose(drags.channels, expected, rtol=0, atol=1e-9)
