"""The clip's display points a frame at a time (Session.original_points is a FramePoints):
every frame and every index the window uses gives exactly what display_points gives, and
reading them as the viewport does never builds the whole (F, P, 3) array (1.2x the channels
held for the session on a long clip)."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from eqapp.core.document.display import FramePoints, display_points, estimate_ground
from eqapp.core.document.session import Session
from eqapp.core.motion.bvh import load_bvh
from eqapp.core.motion.units import guess_units
from eqapp.render.composition import ghost_offset, screen_ghost_offset


@pytest.mark.parametrize("sites_placed", [False, True])
def test_every_frame_is_display_points(clip_path, sites_placed):
    clip = load_bvh(clip_path)
    units = guess_units(clip)
    # placed: estimate_ground has computed the End Sites (read from there); else they come
    # from their parents' world rotations
    ground = estimate_ground(clip, units) if sites_placed else 0.0
    points = FramePoints(clip, units, ground)
    expected = display_points(load_bvh(clip_path), units, ground)
    assert points.shape == expected.shape and points.size == expected.size
    frames = sorted({0, 1, len(expected) // 2, len(expected) - 1})
    for f in frames:
        np.testing.assert_array_equal(points[f], expected[f])
    np.testing.assert_array_equal(points[-1], expected[-1])
    np.testing.assert_array_equal(points[0, :, 1], expected[0, :, 1])
    np.testing.assert_array_equal(points[-1, 2], expected[-1, 2])
    np.testing.assert_array_equal(np.asarray(points), expected)


@pytest.mark.parametrize("edited", [False, True])
def test_playing_makes_frames_in_blocks_and_a_jump_makes_one(clip, monkeypatch, edited):
    # played forward a frame alone gathered every joint's and End Site's pieces for it
    # (1.2-1.5 ms a frame at 165 joints); a scrub's frame is still made alone
    from eqapp.core.document import display
    from eqapp.core.edit.equalizer import Equalizer

    motion = load_bvh(clip("cmu_01_01_playground_forward_jumps"))
    units = guess_units(motion)
    if edited:  # the childless joints' rotations made when read: for those frames alone
        eq = Equalizer(motion)
        motion = eq.apply_matrix(np.full((len(eq.joint_names), len(eq.bands)), 1.2))
    expected = display_points(motion, units, 0.0)
    points = FramePoints(motion, units, 0.0)
    made: list[int] = []
    frames = display.FramePoints._frames
    monkeypatch.setattr(
        display.FramePoints,
        "_frames",
        lambda self, at: made.append(at.stop - at.start) or frames(self, at),
    )
    played = range(500, 500 + 3 * display.FRAME_BLOCK, 2)  # 120 fps drawn at 60
    for f in played:
        np.testing.assert_array_equal(points[f], expected[f])
    assert made == [1, display.FRAME_BLOCK, display.FRAME_BLOCK, display.FRAME_BLOCK]
    made.clear()
    for f in (2000, 100, 1500, len(expected) - 1):  # scrubbed to
        np.testing.assert_array_equal(points[f], expected[f])
    assert made == [1, 1, 1, 1]
    np.testing.assert_array_equal(points[len(expected) - 1], expected[-1])  # kept
    assert not points[0].flags.writeable and not points[600].flags.writeable


def test_the_session_draws_the_clip_without_its_whole_points(clip):
    session = Session(sync=True)
    session.set_state(session.load(clip("optitrack_arena_louise_long")))
    points, body = session.original_points, session.figure.body
    expected = display_points(session.clip, session.units, session.ground)
    whole = expected.nbytes
    tracemalloc.start()
    try:
        frame = points[session.frame]
        side = ghost_offset(points, body)
        beside = screen_ghost_offset(points, np.array([1.0, 0.0, 0.0]))
        travel = points[-1, body] - points[0, body]
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 0.05 * whole  # a few frames' points, never the (F, P, 3) array
    np.testing.assert_array_equal(frame, expected[session.frame])
    np.testing.assert_array_equal(side, ghost_offset(expected, body))
    np.testing.assert_array_equal(beside, screen_ghost_offset(expected, np.array([1.0, 0, 0])))
    np.testing.assert_array_equal(travel, expected[-1, body] - expected[0, body])


@pytest.mark.parametrize("name", ["cmu_02_01_walk", "optitrack_arena_louise_long"])
def test_a_long_results_points_hold_its_end_sites_not_their_rotations(clip, monkeypatch, name):
    # the long-clip paths forced (rotation vectors, the compact rectified result: its
    # End Sites' parents' world rotations rebuilt on each read); its frames are those of
    # the dense result, to the bit
    from eqapp.core.edit import equalizer as equalizer_module
    from eqapp.core.edit.equalizer import Equalizer
    from eqapp.core.feet import rectify as rectify_module
    from eqapp.core.feet.rectify import rectify

    reference = load_bvh(clip(name))
    units = guess_units(reference)
    eq = Equalizer(reference)
    gains = np.ones((len(eq.joint_names), len(eq.bands)))
    gains[:, 0] = 1.3
    dense = display_points(rectify(eq.apply_matrix(gains), reference), units, 1.5)
    monkeypatch.setattr(equalizer_module, "DENSE_ROTATIONS_BYTES", 0)
    monkeypatch.setattr(rectify_module, "COMPACT_RESULT_BYTES", 0)
    eq = Equalizer(reference)
    compact = rectify(eq.apply_matrix(gains), reference)
    points = FramePoints(compact, units, 1.5)
    # placed once, for every frame, and held by the points (the motion keeps none)
    assert points._sites is not None and compact.computed("end_sites") is None
    assert not points._site_R  # no parent's rotations held for them
    for f in (0, len(dense) // 3, len(dense) - 1):
        np.testing.assert_array_equal(points[f], dense[f])
    np.testing.assert_array_equal(np.asarray(points), dense)
