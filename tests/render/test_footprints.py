"""Footprints: left by the skeleton's feet (its roles), whatever else hangs low."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from eqapp.core.document.display import display_points, estimate_ground
from eqapp.core.document.jobs import finish
from eqapp.core.document.state import Repair
from eqapp.core.feet.contacts import detect_contacts
from eqapp.core.motion.roles import find_feet
from eqapp.core.motion.units import guess_units
from eqapp.render.composition import (
    FOOTPRINT_NOW,
    feet_now,
    foot_points,
    footprints,
    planted_now,
)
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
    none = np.zeros(2, dtype=bool)
    _, colours = footprints(anchors, feet_now(pose, feet), stature, none)
    assert colours[1, 3] > 0.95  # under the ankle: fully drawn
    assert colours[0, 3] < colours[1, 3] - 0.03  # the helper's fades: it is no foot
    _, old = footprints(anchors, lowest, stature, none)
    assert old[0, 3] > 0.95  # what the lowest points would have drawn fully


def test_a_figure_without_legs_falls_back_to_its_lowest_points():
    pose = np.array([[0.0, 100.0, 0.0], [0.0, 50.0, 0.0], [5.0, 1.0, 0.0]])
    np.testing.assert_array_equal(feet_now(pose, np.zeros(0, dtype=np.intp)), pose[[2]])


def _is_now(colours: np.ndarray) -> np.ndarray:
    return np.all(np.isclose(colours[:, :3], FOOTPRINT_NOW), axis=1)


def test_the_now_footprint_is_the_stance_holding_the_frame():
    anchors = np.array([[0.0, 0, 0], [60.0, 0, 0], [120.0, 0, 0]])
    stances = np.array([[0, 10], [30, 40], [60, 70]])
    foot = np.array([[0.0, 20.0, 0.0]])  # right above the first footprint
    for frame, marked in [(5, [True, False, False]), (20, [False] * 3), (35, [False, True, False])]:
        _, colours = footprints(anchors, foot, 170.0, planted_now(stances, frame))
        assert list(_is_now(colours)) == marked, frame


def test_a_foot_swinging_over_an_earlier_footprint_does_not_light_it():
    """The walk with its feet repaired, as the window draws it: on every frame where a foot
    swings (in none of its contact intervals, as the contact strip shows them) over an
    earlier footprint, that footprint is not "now"; the planted feet's footprints are."""
    motion = canonical(WALK)
    units = guess_units(motion)
    feet = find_feet(motion)
    contacts = detect_contacts(motion, feet, units)
    how = SimpleNamespace(
        rectify=True, repair=Repair(), contacts=contacts, units=units,
        ground=estimate_ground(motion, units), key=(), frame=0, plotted=None,
    )  # fmt: skip
    result = finish(motion, motion, how)
    strip = {iv for f in contacts.feet for iv in contacts.intervals(f)}
    assert {tuple(iv) for iv in result.anchor_frames} == strip
    stature = float(np.ptp(result.points[0, :, 1]))
    swings = 0
    for frame in range(motion.n_frames):
        now = planted_now(result.anchor_frames, frame)
        ankles = result.points[frame, [f.ankle for f in feet]]
        points, colours = footprints(result.anchors, ankles, stature, now)
        lit = {tuple(p) for p in points[_is_now(colours)]}
        assert lit == {tuple(p) for p in result.anchors[now]}
        for f, ankle in zip(feet, ankles, strict=True):
            if contacts.mask(f.name)[frame]:
                continue  # planted
            gaps = np.linalg.norm(result.anchors[:, [0, 2]] - ankle[[0, 2]], axis=1)
            under = np.flatnonzero((result.anchor_frames[:, 1] < frame) & (gaps < 0.12 * stature))
            swings += bool(len(under))  # the old rule, distance alone, lit these
            assert not any(tuple(result.anchors[k]) in lit for k in under)
    assert swings > 10
