"""A texture or blend clip much shorter or longer than the clip it goes onto, warp "auto":
played on in its own cycles (eqapp.core.edit.warp.looped), or its best-matching stretch
taken (best_stretch), where dynamic time warping alone, its slopes within 1/2 and 2, cannot
match it end to end."""

import numpy as np
import pytest

from eqapp.core.document.recipe import run_recipe
from eqapp.core.edit.signals import body_root, facing_axis, heading, turned
from eqapp.core.edit.warp import alignment, best_stretch, looped, resample, seam, suggest_pins
from tests.bench.bench_scale import tiled
from tests.zoo.rigs import build_rig

from ._clips import load_clip

LEGS = ["LeftUpLeg", "LeftLeg", "LeftFoot", "RightUpLeg", "RightLeg", "RightFoot"]


@pytest.fixture(scope="module")
def jog(clip_dir):
    return load_clip(clip_dir, "cmu_unidentified_jog")


@pytest.fixture(scope="module")
def walk(clip_dir):
    return load_clip(clip_dir, "cmu_02_01_walk")


def _pose_jump(motion, t: int) -> float:
    """Largest change of a local rotation (Frobenius) from frame t − 1 to t."""
    R = motion.local_matrices()
    return float(np.linalg.norm(R[t] - R[t - 1], axis=(-2, -1)).max())


def test_a_looped_clip_goes_on_from_each_cycle_as_a_step_does(jog):
    n = jog.n_frames
    out, own = looped(jog, 4 * n)
    a, b = seam(jog)
    assert out.n_frames == 4 * n and (b - a) >= n / 2
    np.testing.assert_array_equal(own[:b], np.arange(b))
    np.testing.assert_array_equal(own[b : 2 * b - a], np.arange(a, b))
    # every joint but the body's root is as in the clip's own frame
    sk = jog.skeleton
    root = body_root(jog)
    rest = np.setdiff1d(
        np.arange(sk.n_channels), [*sk.rotation_columns[root], *sk.position_columns[root].values()]
    )
    np.testing.assert_allclose(out.channels[:, rest], jog.channels[own][:, rest], atol=1e-9)
    # at each seam the pose changes about as much as from one frame to the next of the jog
    steps = [_pose_jump(jog, t) for t in range(1, n)]
    for seam_frame in range(b, out.n_frames, b - a):
        assert _pose_jump(out, seam_frame) <= 2 * np.percentile(steps, 90)
    # and the body travels on: the hips' horizontal step over a seam is a frame's step
    hips = out.global_positions()[:, 0][:, [0, 2]]
    step = np.linalg.norm(np.diff(hips, axis=0), axis=1)
    assert step[b - 1] <= 2 * np.percentile(step[: b - 1], 90)
    assert np.linalg.norm(hips[-1] - hips[0]) > 3 * np.linalg.norm(hips[n - 1] - hips[0])


@pytest.mark.parametrize("name", ["cmu_unidentified_jog", "cmu_02_01_walk"])
def test_the_cycle_is_the_same_in_seconds_at_any_frame_rate(clip_dir, name):
    clip = load_clip(clip_dir, name)
    a, b = seam(clip)
    for fps in (60.0, 30.0, 24.0):
        slow = resample(clip, fps)
        sa, sb = seam(slow)
        assert abs((sb - sa) / fps - (b - a) / clip.fps) <= 1.0 / fps + 1e-6
        assert abs(sa / fps - a / clip.fps) <= 0.1


def test_a_short_clip_aligns_to_a_long_one_by_its_cycles(walk, jog):
    long_walk = tiled(walk, 4 * jog.n_frames)  # the jog lasts a quarter of it
    aligned, times = alignment(long_walk, jog, "auto")
    assert aligned.n_frames == long_walk.n_frames
    assert times.min() >= 0 and times.max() <= jog.n_frames - 1
    assert (np.diff(times) < 0).sum() >= 2  # the ghost plays the jog's cycle again and again


@pytest.mark.parametrize("recipe", ["mixamo_x_cm_30", "unreal_z_cm"])
def test_a_short_texture_of_another_rig_and_rate_goes_onto_a_long_clip(walk, recipe):
    """The jog's details on a walk four times longer, the jog an X-facing 30 fps rig or a
    Z-up one in cm: the result lasts the walk, its details changed all along."""
    style = build_rig("cmu_unidentified_jog", recipe).motion
    base = tiled(walk, 4 * style.n_frames * round(walk.fps / style.fps))
    result = run_recipe(
        {
            "eqapp_recipe": 1,
            "sources": {"base": {"path": "base.bvh"}, "style": {"path": "style.bvh"}},
            "base": "base",
            "operations": [
                {"op": "texture", "texture": "style", "joints": LEGS,
                 "weights": {"D1": 1.0, "D2": 1.0}, "warp": "auto"},
            ],
        },
        sources={"base": base, "style": style},
    )  # fmt: skip
    assert result.n_frames == base.n_frames
    moved = np.abs(result.channels - base.channels).max(axis=1)
    quarters = np.array_split(moved, 4)
    assert all(q.max() > 0.5 for q in quarters)  # degrees: the texture in every quarter


def test_a_long_clip_gives_its_stretch_that_matches(clip_dir, walk):
    """A clip over twice the reference's length: the stretch of it nearest the reference,
    then dynamic time warping within it."""
    hop = load_clip(clip_dir, "cmu_131_03_mj_start_hop_stop")
    piece = hop.with_channels(hop.channels[400:600])
    assert best_stretch(piece, hop) == 400
    aligned, times = alignment(piece, hop, "auto")
    assert aligned.n_frames == piece.n_frames
    np.testing.assert_allclose(times, np.arange(400, 600), atol=1.0)
    long_jog = tiled(load_clip(clip_dir, "cmu_unidentified_jog"), 5 * walk.n_frames)
    aligned, times = alignment(walk, long_jog, "auto")
    assert aligned.n_frames == walk.n_frames and np.ptp(times) < 2 * walk.n_frames


def _bent(motion, degrees_per_second: float):
    """``motion`` turned a little more each frame about the up axis (Y): a walk round a bend."""
    frames = []
    for t in range(motion.n_frames):
        one = motion.with_channels(motion.channels[t : t + 1])
        angle = np.deg2rad(degrees_per_second) * t / motion.fps
        frames.append(turned(one, (body_root(motion), angle, np.zeros(3)), "y").channels)
    return motion.with_channels(np.concatenate(frames))


def _yaw(motion) -> np.ndarray:
    j = body_root(motion)
    return np.unwrap(heading(motion, 1, facing_axis(motion, 1, j), j))


def test_a_walk_round_a_bend_keeps_bending_lap_after_lap(walk):
    bend = _bent(walk, 20.0)  # 20 degrees a second
    out, _ = looped(bend, 4 * bend.n_frames)
    yaw = _yaw(out)
    a, b = seam(bend)
    step = np.abs(np.diff(_yaw(bend)))
    for seam_frame in range(b, out.n_frames, b - a):  # no snap back to the lap's start
        assert abs(yaw[seam_frame] - yaw[seam_frame - 1]) <= 2 * step.max()
    seconds = (out.n_frames - 1) / out.fps
    assert np.rad2deg(yaw[-1] - yaw[0]) == pytest.approx(20.0 * seconds, rel=0.15)


def test_pins_are_suggested_on_a_long_clips_stretch_in_its_own_frames(clip_dir):
    """Suggest (the warp pins panel) on a clip over twice as long: the pins land on the
    stretch that matches, in the long clip's own frames, at its own rate too."""
    hop = load_clip(clip_dir, "cmu_131_03_mj_start_hop_stop")
    piece = hop.with_channels(hop.channels[400:600])
    pairs = suggest_pins(piece, hop)
    ref, own = np.array(pairs).T
    assert ref[0] == 0 and ref[-1] == piece.n_frames - 1
    np.testing.assert_allclose(own, ref + 400, atol=1.0)
    half_rate = resample(hop, hop.fps / 2)  # its own frames are half as many per second
    _ref, own = np.array(suggest_pins(piece, half_rate)).T
    np.testing.assert_allclose(own, (_ref + 400) / 2, atol=1.0)


def test_pins_for_a_clip_under_half_the_length_say_why_there_are_none(jog, walk):
    short = jog.with_channels(jog.channels[: walk.n_frames // 3])
    with pytest.raises(ValueError, match=r"under half this clip's .*pins cannot loop it"):
        suggest_pins(walk, short)
