"""The 3D view as a user handles it: click a joint to select it, the selection highlighted,
camera views from the keyboard, the ghost beside the edit on screen."""

from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt
from PySide6.QtTest import QTest

from eqapp.render.composition import SELECTED_STYLE
from tests.qt.conftest import grab, save_shot


def _screen_position(viewport, joint: str) -> QPoint:
    """Where ``joint`` of the edit is drawn in the viewport now, in widget pixels."""
    k = viewport.session.clip.skeleton.index(joint)
    pose = viewport.skeletons()[0][0]
    pixels, visible = viewport.camera.project(pose[[k]], (viewport.width(), viewport.height()))
    assert visible[0]
    return QPoint(round(pixels[0, 0]), round(pixels[0, 1]))


def _click(view, spot: QPoint, ctrl: bool = False) -> None:
    modifier = Qt.KeyboardModifier.ControlModifier if ctrl else Qt.KeyboardModifier.NoModifier
    QTest.mouseClick(view.window_gl, Qt.MouseButton.LeftButton, modifier, spot)


def test_clicking_a_joint_selects_it(active_window, qtbot):
    view = active_window.viewport
    active_window.joint_tree.mirror.setChecked(False)
    _click(view, _screen_position(view, "Head"))
    qtbot.waitUntil(lambda: active_window.session.selection == ("Head",), timeout=3000)
    assert active_window.joint_tree.items["Head"].isSelected()
    # Ctrl+click adds a second joint; a click on empty sky clears, as in Maya and Blender.
    _click(view, _screen_position(view, "LeftHand"), ctrl=True)
    assert set(active_window.session.selection) == {"Head", "LeftHand"}
    _click(view, QPoint(3, 3))
    assert active_window.session.selection == ()


def test_a_click_with_link_left_right_selects_the_mirror_too(active_window, qtbot):
    view, session = active_window.viewport, active_window.session
    assert active_window.joint_tree.mirror.isChecked()  # on by default, as in the tree
    _click(view, _screen_position(view, "LeftHand"))
    qtbot.waitUntil(lambda: set(session.selection) == {"LeftHand", "RightHand"}, timeout=3000)
    assert active_window.joint_tree.items["RightHand"].isSelected()
    _click(view, _screen_position(view, "Head"), ctrl=True)  # no mirror: itself only
    assert set(session.selection) == {"LeftHand", "RightHand", "Head"}
    _click(view, _screen_position(view, "RightHand"), ctrl=True)  # toggles the pair off
    assert session.selection == ("Head",)


def test_a_drag_orbits_and_does_not_select(active_window, qtbot):
    view = active_window.viewport
    before = active_window.session.selection
    yaw = view.camera.yaw
    spot = _screen_position(view, "Head")
    QTest.mousePress(
        view.window_gl, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, spot
    )
    QTest.mouseMove(view.window_gl, spot + QPoint(40, 0))
    QTest.mouseRelease(
        view.window_gl,
        Qt.MouseButton.LeftButton,
        Qt.KeyboardModifier.NoModifier,
        spot + QPoint(40, 0),
    )
    assert active_window.session.selection == before
    assert view.camera.yaw != yaw


def test_selected_joints_are_highlighted_in_the_view(window, qtbot):
    view = window.viewport
    window.session.set_selection(["Head"])
    highlight = [s for s in view.skeletons() if s[2] is SELECTED_STYLE]
    assert len(highlight) == 1 and len(highlight[0][0]) == 1
    spot = _screen_position(view, "Head")
    box = (slice(max(0, spot.y() - 15), spot.y() + 15), slice(max(0, spot.x() - 15), spot.x() + 15))

    def yellow_near_head() -> int:
        img = grab(view)[box].astype(int)
        return int(((img[..., 0] > 200) & (img[..., 1] > 170) & (img[..., 2] < 90)).sum())

    shown = yellow_near_head()
    window.session.set_selection([])
    assert shown > 40 and yellow_near_head() < shown // 5  # the orange shading has a few


def test_camera_keys_give_front_side_top_and_reset(active_window, qtbot):
    view = active_window.viewport
    QTest.keyClick(active_window, Qt.Key.Key_7)
    assert view.camera.back[1] > 0.99  # top: looking down
    QTest.keyClick(active_window, Qt.Key.Key_1)
    assert abs(view.camera.pitch) < 0.1
    front = view.camera.yaw
    QTest.keyClick(active_window, Qt.Key.Key_3)
    assert abs(abs((view.camera.yaw - front + np.pi) % (2 * np.pi) - np.pi) - np.pi / 2) < 1e-6
    QTest.keyClick(active_window, Qt.Key.Key_0)
    np.testing.assert_allclose(view.camera.yaw, np.radians(30.0))
    save_shot(active_window, "camera_reset")


def test_ghost_stays_beside_the_edit_on_screen_when_the_view_turns(window):
    view = window.viewport
    for yaw in np.linspace(-3.0, 3.0, 5):
        view.camera.yaw = float(yaw)
        edit, ghost = view.skeletons()[0][0], view.skeletons()[-1][0]
        size = (view.width(), view.height())
        a, _ = view.camera.project(edit, size)
        b, _ = view.camera.project(ghost, size)
        # The two figures' screen extents do not overlap sideways.
        assert a[:, 0].min() > b[:, 0].max() or b[:, 0].min() > a[:, 0].max()


def test_the_app_hands_the_gil_to_the_session_worker_within_a_millisecond():
    # conftest ran prepare_application() as the app does; Python's default is 5 ms, which
    # made a slider step's worker wait behind the UI thread's paint (see prepare_application).
    import sys

    from eqapp.qt.viewport import GIL_SWITCH_INTERVAL_S

    assert GIL_SWITCH_INTERVAL_S <= 0.001
    assert sys.getswitchinterval() == pytest.approx(GIL_SWITCH_INTERVAL_S)


def test_the_view_animates_while_the_timeline_plays(window, qtbot):
    """While playing, the 3D view caches no view (a repeated view is a pause of the camera)."""
    assert not window.viewport.animating
    window.timeline.set_playing(True)
    assert window.viewport.animating
    qtbot.wait(150)
    window.timeline.set_playing(False)
    assert not window.viewport.animating
