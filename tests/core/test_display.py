"""The viewport's frame: centimetres, Y up, ground at 0, for any unit and up axis."""

from __future__ import annotations

import numpy as np
import pytest

from eqapp.core.document.display import (
    display_points,
    estimate_ground,
    figure_of,
    from_display_frame,
    to_display_frame,
)
from eqapp.core.motion.bvh import load_bvh
from eqapp.core.motion.units import Units, guess_units


def units(up: str, scale: float) -> Units:
    return Units(unit="test", up_axis=up, scale_to_cm=scale, height=1.0)


@pytest.mark.parametrize("up", ["y", "z"])
def test_display_frame_round_trip(up):
    u = units(up, 2.54)
    p = np.random.default_rng(1).normal(size=(7, 4, 3))
    shown = to_display_frame(p, u, ground=0.3)
    np.testing.assert_allclose(from_display_frame(shown, u, ground=0.3), p, atol=1e-12)


def test_z_up_becomes_y_up_right_handed_in_centimetres():
    u = units("z", 100.0)  # metres
    shown = to_display_frame(np.eye(3), u, ground=0.0)
    np.testing.assert_allclose(shown, [[100, 0, 0], [0, 0, -100], [0, 100, 0]], atol=1e-12)
    x, y, z = shown
    np.testing.assert_allclose(np.cross(x, y), z * 100, atol=1e-9)


def test_ground_sits_at_zero_and_ignores_a_single_low_frame(clip):
    motion = load_bvh(clip("cmu_02_01_walk"))
    u = guess_units(motion)
    ground = estimate_ground(motion, u)
    points = display_points(motion, u, ground)
    lowest = points[..., 1].min(axis=1)
    assert np.percentile(lowest, 5) == pytest.approx(0.0, abs=1e-9)
    sunk = motion.channels.copy()
    sunk[100, u.up_index] -= 1000.0  # one bad frame drops the whole body
    # the minimum would fall by 1000; a percentile moves by less than a step's spacing
    assert abs(estimate_ground(motion.with_channels(sunk), u) - ground) < 0.05


def test_figure_lists_joints_then_end_sites(clip):
    motion = load_bvh(clip("cmu_02_01_walk"))
    figure = figure_of(motion)
    sk = motion.skeleton
    assert figure.n_joints == 31 and len(figure.parents) == 31 + len(sk.end_sites)
    np.testing.assert_array_equal(figure.parents[:31], sk.parents)
    assert all(figure.parents[31:] == [s.parent for s in sk.end_sites])
    assert display_points(motion, guess_units(motion)).shape == (344, 38, 3)


def test_no_bone_is_drawn_into_the_pelvis_from_a_helper_root():
    from tests.zoo.rigs import build_rig

    for recipe in ("game_inch_24", "cc_y_cm", "cmu_zroot_mm_120"):
        motion = build_rig("cmu_02_01_walk", recipe).motion
        sk = motion.skeleton
        parents = figure_of(motion).parents
        pelvis = next(j for j, n in enumerate(sk.names) if n.lower() in PELVIS_NAMES)
        above = set()
        k = pelvis
        while k >= 0:
            above.add(k)
            k = sk.parents[k]
        assert len(above) >= 2, recipe  # the rig has a helper above its pelvis
        drawn_from = [*sk.parents, *(site.parent for site in sk.end_sites)]
        want = [-1 if j in above else p for j, p in enumerate(drawn_from)]
        np.testing.assert_array_equal(parents, want, err_msg=recipe)


PELVIS_NAMES = ("hips", "cc_base_pelvis", "pelvis")


@pytest.mark.parametrize("up", ["y", "z", "x"])
def test_frame_points_are_the_display_points_a_frame_at_a_time(clip, up):
    from eqapp.core.document.display import FramePoints
    from eqapp.core.edit.equalizer import Equalizer

    motion = load_bvh(clip("cmu_02_01_walk"))
    eq = Equalizer(motion)
    edited = eq.apply({"LeftUpLeg": {"A": 1.6}, "Spine": {"D2": 2.0}})  # pieces, not arrays
    u = Units(unit="test", up_axis=up, scale_to_cm=2.54, height=1.0)
    whole = display_points(edited, u, ground=0.7)
    lazy = FramePoints(edited, u, ground=0.7)
    assert lazy.shape == whole.shape and len(lazy) == len(whole)
    for f in (0, 1, 171, len(whole) - 1, -1, -len(whole)):
        np.testing.assert_allclose(lazy[f], whole[f], rtol=0, atol=1e-12)
    np.testing.assert_allclose(lazy[10, :, 1], whole[10, :, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(lazy), whole, rtol=0, atol=1e-12)
    with pytest.raises(IndexError):
        lazy[len(whole)]
    assert not lazy[5].flags.writeable  # a frame is shared with the next caller
