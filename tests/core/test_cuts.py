"""Where a clip jumps (eqapp.core.motion.cuts): concatenated takes, not fast motion."""

import numpy as np
import pytest

from eqapp.core.motion.cuts import body_cuts, jumps, take_paths, takes
from eqapp.core.motion.info import clip_info
from tests.zoo.rigs import RECIPES, Build, build_rig, canonical, resampled


def library(recipe: str, takes: int):
    """(the walk as ``recipe``, that walk written ``takes`` times one after another)."""
    take = build_rig("cmu_02_01_walk", recipe).motion
    return take, take.with_channels(np.tile(take.channels, (takes, 1)))


@pytest.mark.parametrize("recipe", ["unreal_z_cm", "mixamo_x_cm_30", "optitrack_mm"])
def test_the_seams_of_concatenated_takes_are_cuts_in_any_convention(recipe):
    take, lib = library(recipe, 4)
    n = take.n_frames
    assert body_cuts(lib).tolist() == [n, 2 * n, 3 * n]
    assert body_cuts(take).size == 0
    warnings = [w for w in clip_info(lib)["warnings"] if "jumps" in w]
    assert len(warnings) == 1 and f"{n}, {2 * n}, {3 * n}" in warnings[0]
    assert not [w for w in clip_info(take)["warnings"] if "jumps" in w]


def test_a_one_frame_glitch_is_two_cuts():
    hips = np.zeros((200, 3))
    hips[:, 0] = np.linspace(0.0, 2.0, 200)  # a walk's 1.2 legs/s at 120 fps
    hips[120] += (0.0, 0.0, 0.5)
    assert jumps(hips).tolist() == [120, 121]  # there and back


def test_fast_motion_at_a_low_frame_rate_is_no_cut():
    """The jog played 3x faster (~9 m/s) at 24 fps: the hips move half a leg a frame, as far
    in every frame about it."""
    jog = canonical("cmu_unidentified_jog")
    b = Build.of(jog.with_channels(jog.channels, frame_time=jog.frame_time / 3))
    resampled(b, 24.0)
    sprint = b.motion()
    from eqapp.core.motion.roles import find_feet, leg_length

    feet = find_feet(sprint)
    P = sprint.global_positions()
    hips = np.mean([P[:, f.hip] for f in feet], axis=0) / leg_length(sprint, feet)
    assert np.linalg.norm(np.diff(hips, axis=0), axis=1).max() > 0.25  # past CUT alone
    assert body_cuts(sprint).size == 0


@pytest.mark.parametrize("recipe", sorted(RECIPES))
def test_no_zoo_rig_of_the_free_clips_has_a_cut(recipe):
    for clip in ("cmu_02_01_walk", "cmu_unidentified_jog", "cmu_131_03_mj_start_hop_stop"):
        assert body_cuts(build_rig(clip, recipe).motion).size == 0


def test_takes_are_the_stretches_between_cuts_and_named_in_order(tmp_path):
    assert takes(10, []) == [(0, 9)]
    assert takes(10, [4, 7]) == [(0, 3), (4, 6), (7, 9)]
    assert takes(10, (7, 4, 0, 10)) == [(0, 3), (4, 6), (7, 9)]  # sorted; no empty takes
    names = [p.name for p in take_paths(tmp_path, "lib", 3)]
    assert names == ["lib_take01.bvh", "lib_take02.bvh", "lib_take03.bvh"]
    assert take_paths(tmp_path, "lib", 120)[0].name == "lib_take001.bvh"
