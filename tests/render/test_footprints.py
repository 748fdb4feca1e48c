"""Footprints: left by the skeleton's feet (its roles), whatever else hangs low."""

from __future__ import annotations

import numpy as np

from eqapp.core.document.display import display_points, estimate_ground
from eqapp.core.motion.roles import find_feet
from eqapp.core.motion.units import guess_units
from eqapp.render.composition import FOOTPRINT_NOW, feet_now, foot_points, footprints
from tests.zoo.rigs import Build, build_rig, canonical, leaf

WALK = "cmu_02_01_walk"


def _owners(motion, points: np.ndarray) -> set[int]:
    """The joint each figure point is (or, for an End Site, hangs from)."""
    sk = motion.skeleton
    return {int(p) if p < sk.n_joints else sk.end_sites[p - sk.n_joints].parent for p in points}


def test_foot_points_are_the_ankles_and_toes_on_a_rig_with_fingers_and_many_toes():
    rig = build_rig(WALK, "makehuman165_m_60")  # fingers, a face and five toes per foot
    points = foot_points(rig.motion)
    sk = rig.motion.skeleton
    ankles = {f.ankle for f in find_feet(rig.motion)}
    owners = _owners(rig.motion, points)
    assert ankles <= owners
    for j in owners - ankles:  # toe digits: below an ankle, never a hand's finger
        assert sk.parents[j] in owners, sk.names[j]
    assert len(points) >= 2 + 2 * 5  # both ankles, five toes each, and their End Sites


def _with_low_tail():
    """The walk with a still helper joint hanging from the hips to the floor, behind them."""
    walk = canonical(WALK)
    b = Build.of(walk)
    hips = walk.skeleton.names.index("Hips")
    first = walk.global_positions()[0]
    drop = float(first[hips, 1] - first[:, 1].min())  # from the hips down to the floor
    tail = leaf(b, hips, "TailHelper", (0.0, -drop, -0.35 * drop))
    return b.motion(), tail


def test_a_low_helper_joint_leaves_no_footprint():
    motion, tail = _with_low_tail()
    units = guess_units(motion)
    points = display_points(motion, units, estimate_ground(motion, units))
    feet = foot_points(motion)
    assert tail not in feet
    frame = 40
    pose = points[frame]
    stature = float(np.ptp(points[0, :, 1]))
    lowest = feet_now(pose, np.zeros(0, dtype=np.intp))  # the old rule: the lowest points
    assert any(np.allclose(p, pose[tail]) for p in lowest)  # the helper is among them
    # A footprint under the helper and one under the left ankle: only the ankle's is "now".
    ankle = find_feet(motion)[0].ankle
    anchors = np.array([pose[tail] * [1, 0, 1], pose[ankle] * [1, 0, 1]])
    gap = np.linalg.norm((pose[feet] - pose[tail])[:, [0, 2]], axis=1).min()
    assert gap > 0.12 * stature  # the helper stands clear of both feet
    _, colours = footprints(anchors, feet_now(pose, feet), stature)
    assert not np.allclose(colours[0, :3], FOOTPRINT_NOW)
    np.testing.assert_allclose(colours[1, :3], FOOTPRINT_NOW)
    _, old = footprints(anchors, lowest, stature)
    np.testing.assert_allclose(old[0, :3], FOOTPRINT_NOW)  # what the lowest points marked


def test_a_figure_without_legs_falls_back_to_its_lowest_points():
    pose = np.array([[0.0, 100.0, 0.0], [0.0, 50.0, 0.0], [5.0, 1.0, 0.0]])
    np.testing.assert_array_equal(feet_now(pose, np.zeros(0, dtype=np.intp)), pose[[2]])
