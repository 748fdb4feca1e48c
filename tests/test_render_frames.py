"""`eqapp render` computes display points only for the frames it draws."""

from __future__ import annotations

import numpy as np

from eqapp.commands.render import GROUND_FRAMES, _frames_of, _ground_sample
from eqapp.core.document.display import display_points, estimate_ground
from eqapp.core.motion.bvh import load_bvh
from eqapp.core.motion.units import guess_units


def test_ground_sample_is_every_frame_of_a_short_clip_and_spread_over_a_long_one():
    np.testing.assert_array_equal(_ground_sample(7), np.arange(7))
    np.testing.assert_array_equal(_ground_sample(GROUND_FRAMES), np.arange(GROUND_FRAMES))
    long = _ground_sample(100_000)
    assert len(long) == GROUND_FRAMES
    assert long[0] == 0 and long[-1] == 99_999
    assert np.all(np.diff(long) > 0)


def test_a_sub_clip_gives_those_frames_points_exactly(clip_dir):
    clip = load_bvh(clip_dir / "cmu_01_01_playground_forward_jumps.bvh")
    units = guess_units(clip)
    ground = estimate_ground(clip, units)
    assert estimate_ground(_frames_of(clip, _ground_sample(clip.n_frames)), units) == ground
    shown = [0, 1234, clip.n_frames - 1, 1234]
    want = display_points(clip, units, ground)[shown]
    np.testing.assert_array_equal(display_points(_frames_of(clip, shown), units, ground), want)
