"""Projection to pixels, picking the nearest joint, named views, and what the stage draws
for the ghost, the selection and the footprints."""

import math

import numpy as np

from eqapp.render import OrbitCamera
from eqapp.render.camera import VIEW_PRESETS, nearest_on_screen
from eqapp.render.composition import (
    FOOTPRINT_NOW,
    SELECTED_STYLE,
    footprints,
    screen_ghost_offset,
    stage,
)


def test_the_target_projects_to_the_centre_and_up_is_up():
    cam = OrbitCamera(target=np.array([0.0, 90.0, 0.0]), distance=300.0)
    pixels, visible = cam.project([[0, 90, 0], [0, 150, 0], [0, 90, 1000]], (800, 600))
    np.testing.assert_allclose(pixels[0], [400, 300], atol=1e-3)
    assert pixels[1, 1] < 300  # higher in the world, higher on screen (smaller y)
    assert visible[:2].all()


def test_points_behind_the_camera_are_not_visible():
    cam = OrbitCamera(yaw=0.0, pitch=0.0, distance=300.0)
    _, visible = cam.project([cam.eye + cam.back * 50.0, [np.nan, 0, 0]], (640, 480))
    assert not visible.any()


def test_nearest_on_screen_picks_within_the_radius_only():
    pixels = np.array([[100.0, 100.0], [130.0, 100.0], [300.0, 300.0]])
    visible = np.array([True, True, False])
    assert nearest_on_screen(pixels, visible, (126, 101), 10) == 1
    assert nearest_on_screen(pixels, visible, (300, 300), 10) is None  # hidden
    assert nearest_on_screen(pixels, visible, (200, 200), 10) is None  # empty space
    assert nearest_on_screen(np.zeros((0, 2)), np.zeros(0, bool), (0, 0), 10) is None


def test_named_views_face_the_character():
    cam = OrbitCamera()
    cam.look_from("front", facing_yaw=math.radians(90.0))  # walking towards +X
    np.testing.assert_allclose(
        cam.back[[0, 2]] / np.linalg.norm(cam.back[[0, 2]]), [1, 0], atol=1e-9
    )
    cam.look_from("side", facing_yaw=0.0)
    assert abs(cam.back[0]) > 0.99 * math.cos(cam.pitch)
    cam.look_from("top")
    assert cam.back[1] > 0.99
    cam.look_from("reset", facing_yaw=1.0)
    np.testing.assert_allclose((cam.yaw, cam.pitch), VIEW_PRESETS["reset"])


def test_screen_ghost_stands_beside_the_edit_whichever_way_the_view_turns():
    points = np.zeros((2, 3, 3))
    points[:, 1, 1] = 170.0
    for yaw in np.linspace(-3, 3, 7):
        right, _up, _back = OrbitCamera(yaw=yaw).basis()
        offset = screen_ghost_offset(points, right)
        assert abs(offset @ right) > 0.5 * 170 and abs(offset[1]) < 1e-9


def test_selected_joints_are_drawn_as_highlighted_spheres():
    parents = np.array([-1, 0, 1])
    pose = np.arange(18, dtype=float).reshape(2, 3, 3)
    out = stage(0, parents, pose, pose, selected=np.array([2]))
    highlight = [s for s in out if s[2] is SELECTED_STYLE]
    assert len(highlight) == 1
    np.testing.assert_array_equal(highlight[0][0], pose[0, [2]])
    assert (highlight[0][1] == -1).all()  # spheres only, no bones
    assert not any(s[2] is SELECTED_STYLE for s in stage(0, parents, pose, pose))


def test_footprints_mark_the_current_one_and_leave_out_far_ones():
    anchors = np.array([[0.0, 0, 0], [60.0, 0, 0], [2000.0, 0, 0]])
    now = np.array([True, False, False])  # the first one's stance holds this frame
    points, colours = footprints(anchors, np.array([[2.0, 5.0, 1.0]]), 170, now)
    assert len(points) == 2  # the one 20 m away is not drawn
    np.testing.assert_allclose(colours[0, :3], FOOTPRINT_NOW)
    assert colours[1, 3] < 1.0 and not np.allclose(colours[1, :3], FOOTPRINT_NOW)
