import numpy as np
import pytest

from eqapp.core.edit.bands import decompose
from eqapp.core.edit.texture import texture

from ._clips import load_clip


@pytest.fixture(scope="module")
def clips(clip_dir):
    return load_clip(clip_dir, "cmu_02_01_walk"), load_clip(clip_dir, "cmu_unidentified_jog")


def test_all_weights_zero_gives_the_dominating_clip(clips):
    walk, jog = clips
    out = texture(walk, jog, ["Hips", "LeftUpLeg"], {"D1": 0, "D2": 0, "D3": 0, "D4": 0})
    np.testing.assert_allclose(out.channels, walk.channels, atol=1e-6)


def test_texture_brings_the_details_and_keeps_the_approximation(clips):
    walk, jog = clips
    joint = "LeftUpLeg"
    out = texture(walk, jog, [joint], {"D1": 1, "D2": 1, "D3": 1, "D4": 1}, warp=None)
    col = walk.skeleton.rotation_columns[walk.skeleton.index(joint)]
    a_walk = decompose(walk.channels[:, col], levels=4)[0]
    a_out = decompose(out.channels[:, col], levels=4)[0]
    # the walk's overall motion stays (exactly in rotation-vector space; Euler angles bend it)
    assert np.abs(a_out - a_walk).max() < 3.0
    assert not np.allclose(out.channels[:, col], walk.channels[:, col], atol=0.5)
    other = walk.skeleton.rotation_columns[walk.skeleton.index("RightUpLeg")]
    np.testing.assert_allclose(out.channels[:, other], walk.channels[:, other], atol=1e-6)


def test_texture_from_itself_is_the_clip(clips):
    walk, _ = clips
    out = texture(walk, walk, ["LeftLeg"], {"D1": 1.0, "D2": 0.5}, warp=None)
    np.testing.assert_allclose(out.channels, walk.channels, atol=1e-6)


def test_texture_with_auto_warp_runs(clips):
    walk, jog = clips
    out = texture(walk, jog, ["Hips"], {"D1": 1, "D2": 1}, warp="auto")
    assert out.n_frames == walk.n_frames


def test_bad_arguments(clips):
    walk, jog = clips
    with pytest.raises(ValueError, match=r"outside \[-0.5, 1.5\]"):
        texture(walk, jog, ["Hips"], {"D1": 2.0})
    with pytest.raises(KeyError, match="unknown band 'D9'"):
        texture(walk, jog, ["Hips"], {"D9": 1.0})
    with pytest.raises(KeyError):
        texture(walk, jog, ["Nope"], {"D1": 1.0})


# -- the window's incremental path equals the whole rebuild ------------------------------------

TEXTURE_STEPS = ([0, 0, 0.3, 0.5, 1.0], [0, 0, 0.35, 0.5, 1.0], [1.5, -0.5, 0, 0, 0.2], [0] * 5)


@pytest.mark.parametrize("joints", (["LeftUpLeg", "LeftLeg"], ["Hips", "Spine1", "RightFoot"]))
def test_incremental_weight_changes_equal_the_whole_rebuild(clips, joints):
    from eqapp.core.edit.texture import TextureMix

    walk, jog = clips
    mix = TextureMix(walk, jog, joints, warp="auto")
    for w in map(np.array, TEXTURE_STEPS):
        fast, whole = mix.apply(w), mix.rebuild(w)
        np.testing.assert_allclose(fast.channels, whole.channels, rtol=0, atol=1e-9)
        np.testing.assert_allclose(fast.global_positions(), whole.global_positions(), atol=1e-9)
        np.testing.assert_allclose(fast.end_site_positions(), whole.end_site_positions(),
                                   atol=1e-9)  # fmt: skip


def test_a_weight_change_recomputes_only_the_textured_joints_and_below(clips):
    from eqapp.core.edit.texture import TextureMix

    walk, jog = clips
    sk = walk.skeleton
    mix = TextureMix(walk, jog, ["LeftLeg"], warp=None)
    out = mix.apply(np.array([0.0, 0.5, 1.0, 1.0, 1.0]))
    below = {sk.index(n) for n in ("LeftFoot", "LeftToeBase")}  # the knee turns them
    p, p0 = out.global_positions(), walk.global_positions()
    for j in range(sk.n_joints):
        if j in below:
            assert not np.allclose(p[:, j], p0[:, j], atol=1e-3), sk.names[j]
        else:  # the dominating clip's own arrays, to the bit (a rebuild differs by ~1e-13)
            assert np.array_equal(p[:, j], p0[:, j]), sk.names[j]
    untouched = np.setdiff1d(np.arange(sk.n_channels), sk.rotation_columns[sk.index("LeftLeg")])
    assert np.array_equal(out.channels[:, untouched], walk.channels[:, untouched])


def test_weights_on_no_joints_give_the_dominating_clip_without_work(clips):
    from eqapp.core.edit.texture import TextureMix

    walk, jog = clips
    mix = TextureMix(walk, jog, [], warp=None)
    out = mix.apply(np.array([0.0, 1.0, 1.0, 0.5, 0.2]))
    assert out is not walk  # a result of its own (the window takes each as new)
    np.testing.assert_array_equal(out.channels, walk.channels)
    np.testing.assert_array_equal(out.global_positions(), walk.global_positions())
