"""The window's features one by one: presets, mute and solo, bands, the gain matrix, the
left/right link, foot repair, recipes, drag and drop, recent files, band curves, keys, title."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from PySide6.QtCore import QMimeData, QPoint, QPointF, Qt, QUrl
from PySide6.QtGui import QDropEvent
from PySide6.QtTest import QTest

from eqapp.qt.band_slider import gain_to_position
from eqapp.render.composition import FOOTPRINT_NOW
from eqapp.resources import sample_clip
from tests.qt.conftest import LEGS, drag, grab, save_shot, wait_output


def menu_action(window, menu_title: str, text: str):
    for menu_action in window.menuBar().actions():
        if menu_action.text().replace("&", "") == menu_title:
            for action in menu_action.menu().actions():
                if action.text().replace("&", "") == text:
                    return action
    raise AssertionError(f"no {menu_title} › {text} action")


def edited_pixels(widget) -> int:
    pixels = grab(widget).astype(int)
    orange = (pixels[..., 0] > 170) & (pixels[..., 1] < 150) & (pixels[..., 2] < 90)
    return int(orange.sum())


def test_longer_steps_preset_and_undo(window, qtbot):
    session = window.session
    before = session.output
    menu_action(window, "Presets", "Longer steps").trigger()
    after = wait_output(qtbot, window, previous=before)
    for joint in LEGS:
        assert session.gain(joint, "A") == pytest.approx(1.5)
    assert session.gain("LeftFoot", "A") == 1.0 and session.gain("Spine", "A") == 1.0
    assert window.undo.undoText() == "Preset Longer steps"
    assert not np.allclose(after.channels, before.channels)
    window.undo.undo()
    restored = wait_output(qtbot, window, previous=after)
    assert all(session.gain(j, "A") == 1.0 for j in LEGS)
    np.testing.assert_allclose(restored.channels, before.channels, atol=1e-9)


@pytest.mark.parametrize("flag", ["mute", "solo"])
def test_mute_and_solo_change_the_output_and_undo(window, qtbot, flag):
    session = window.session
    before = session.output
    slider = window.equalizer.sliders["A" if flag == "mute" else "D1"]
    getattr(slider, flag).click()
    after = wait_output(qtbot, window, previous=before)
    state = session.state
    assert (state.muted, state.soloed) == (({"A"}, set()) if flag == "mute" else (set(), {"D1"}))
    assert np.abs(after.channels - before.channels).max() > 1.0  # degrees: clearly audible
    assert getattr(slider, flag).isChecked()
    window.undo.undo()
    restored = wait_output(qtbot, window, previous=after)
    assert not session.state.muted and not session.state.soloed
    assert not getattr(slider, flag).isChecked()
    np.testing.assert_allclose(restored.channels, before.channels, atol=1e-9)


def test_levels_change_redecomposes_and_undo(window, qtbot):
    session = window.session
    bands = session.bands
    assert len(bands) > 4
    window.levels_box.setValue(3)
    window.levels_box.editingFinished.emit()
    qtbot.waitUntil(lambda: session.bands == ["A", "D3", "D2", "D1"], timeout=20000)
    wait_output(qtbot, window)
    assert list(window.equalizer.sliders) == ["A", "D3", "D2", "D1"]
    assert window.matrix.columnCount() == 4
    assert window.undo.undoText() == "Change bands"
    window.undo.undo()
    qtbot.waitUntil(lambda: session.bands == bands, timeout=20000)
    assert window.levels_box.value() == 0  # "auto"
    assert list(window.equalizer.sliders) == bands


def test_levels_change_keeps_gains_of_bands_that_remain(window, qtbot):
    session = window.session
    session.set_selection(LEGS)
    window.equalizer.sliders["D4"].gain_set.emit(2.0)
    window.equalizer.sliders["A"].gain_set.emit(1.4)
    wait_output(qtbot, window)
    window.levels_box.setValue(3)
    window.levels_box.editingFinished.emit()
    qtbot.waitUntil(lambda: session.bands == ["A", "D3", "D2", "D1"], timeout=20000)
    wait_output(qtbot, window)
    assert window.last_error is None
    assert window.equalizer.sliders["A"].gain() == pytest.approx(1.4)


def test_gain_matrix_shows_the_drag_and_selects_a_row(window, qtbot):
    session = window.session
    session.set_selection(LEGS)
    drag(window.equalizer.sliders["A"], gain_to_position(1.5))
    wait_output(qtbot, window)
    tabs = window.equalizer.parentWidget().parentWidget()
    tabs.setCurrentWidget(window.matrix)
    matrix = window.matrix
    row = matrix.joints.index("LeftUpLeg")
    col = matrix.bands.index("A")
    assert matrix.item(row, col).text() == "1.50"
    assert matrix.item(matrix.joints.index("Head"), col).text() == "1.00"
    target = matrix.joints.index("Spine")
    matrix.scrollToItem(matrix.item(target, 0))
    rect = matrix.visualItemRect(matrix.item(target, 0))
    QTest.mouseClick(matrix.viewport(), Qt.MouseButton.LeftButton, pos=rect.center())
    assert session.selection == ("Spine",)
    assert "Spine" in window.equalizer.heading.text()


def test_left_right_link_selects_the_mirror(window, qtbot):
    tree = window.joint_tree
    assert tree.mirror.isChecked()
    tree.tree.clearSelection()
    tree.items["LeftArm"].setSelected(True)
    assert set(window.session.selection) == {"LeftArm", "RightArm"}
    tree.mirror.setChecked(False)
    tree.tree.clearSelection()
    tree.items["LeftArm"].setSelected(True)
    assert window.session.selection == ("LeftArm",)


def test_repair_feet_rectifies_and_draws_anchors(window, qtbot):
    session = window.session
    menu_action(window, "Presets", "Longer steps").trigger()
    plain = wait_output(qtbot, window)
    window.rectify_action.setChecked(True)
    fixed = wait_output(qtbot, window, previous=plain)
    assert session.result.rectified and session.state.rectify
    assert window.viewport.contact_points() is not None
    sk = session.clip.skeleton
    feet = [sk.names[p] for p in window.viewport._foot_points if p < sk.n_joints]
    assert set(feet) == {"LeftFoot", "LeftToeBase", "RightFoot", "RightToeBase"}  # roles
    assert not np.allclose(fixed.channels, plain.channels)
    contacts = session.contacts  # what the contact strip shows
    swing = int(np.flatnonzero(~contacts.mask("left") & contacts.mask("right"))[5])
    session.set_frame(swing)  # the left foot swings: only the right's footprint is "now"
    points, colours = window.viewport.contact_points()
    lit = points[np.all(np.isclose(colours[:, :3], FOOTPRINT_NOW), axis=1)]
    (right,) = [s for s in contacts.intervals("right") if s[0] <= swing <= s[1]]
    row = np.all(session.result.anchor_frames == right, axis=1)
    assert row.sum() == 1
    np.testing.assert_allclose(lit, session.result.anchors[row])
    window.viewport.frame_character()
    qtbot.wait(50)
    assert edited_pixels(window.viewport) > 200, "skeleton gone with rectify on"
    save_shot(window, "window_rectify")
    window.undo.undo()
    back = wait_output(qtbot, window, previous=fixed)
    assert not session.result.rectified and not window.rectify_action.isChecked()
    assert window.viewport.contact_points() is None
    np.testing.assert_allclose(back.channels, plain.channels, atol=1e-9)


def test_recipe_round_trip_restores_the_gains(window, qtbot, tmp_path):
    session = window.session
    session.set_selection(LEGS)
    window.equalizer.sliders["A"].gain_set.emit(1.3)
    window.equalizer.sliders["D1"].mute.click()
    edited = wait_output(qtbot, window)
    recipe = tmp_path / "edit.json"
    assert window.save_recipe_to(recipe)
    assert json.loads(recipe.read_text())["eqapp_recipe"] == 1
    window.reset_all()
    wait_output(qtbot, window, previous=edited)
    assert session.gain("LeftUpLeg", "A") == 1.0
    assert window.open_recipe(recipe)
    reopened = wait_output(qtbot, window, previous=edited)
    assert session.gain("LeftUpLeg", "A") == pytest.approx(1.3)
    assert session.gain("Head", "A") == 1.0
    np.testing.assert_allclose(reopened.channels, edited.channels, atol=1e-6)
    assert not session.dirty
    assert str(recipe.resolve()) == window._recent()[0]


def drop_event(path, position: QPointF) -> QDropEvent:
    """What the window system sends when a file is dropped at ``position``."""
    mime = QMimeData()
    mime.setUrls([QUrl.fromLocalFile(str(path))])
    event = QDropEvent(
        position,
        Qt.DropAction.CopyAction,
        mime,
        Qt.MouseButton.LeftButton,
        Qt.KeyboardModifier.NoModifier,
    )
    event.keep_mime_alive = mime  # the event holds only a C++ pointer to it
    return event


def test_dropping_a_bvh_opens_it(window, qtbot, tmp_path):
    clip = tmp_path / "dropped_walk.bvh"
    shutil.copy(sample_clip(), clip)
    event = drop_event(clip, QPointF(200, 200))
    previous = window.session.output
    window.dropEvent(event)
    assert event.isAccepted()
    wait_output(qtbot, window, previous=previous)
    assert window.session.clip_path == clip
    assert "dropped_walk.bvh" in window.windowTitle()


def test_recent_files_list_updates(window, qtbot, tmp_path):
    def names_shown():
        return [a.text().split("  (")[0] for a in window.recent_menu.actions()]

    assert names_shown() == ["sample_walk.bvh"]
    other = tmp_path / "other_walk.bvh"
    shutil.copy(sample_clip(), other)
    assert window.open_path(other)
    wait_output(qtbot, window)
    assert names_shown() == ["other_walk.bvh", "sample_walk.bvh"]
    assert window.open_path(sample_clip())  # reopening moves it to the top, no duplicate
    assert names_shown() == ["sample_walk.bvh", "other_walk.bvh"]
    window.recent_menu.actions()[1].trigger()
    qtbot.waitUntil(lambda: window.session.clip_path == other.resolve(), timeout=5000)


def test_texture_recipe_opens_as_an_operation_stack(window, tmp_path):
    shutil.copy(sample_clip(), tmp_path / "walk.bvh")
    recipe = {
        "eqapp_recipe": 1,
        "sources": {"walk": {"path": "walk.bvh"}, "style": {"path": "walk.bvh"}},
        "base": "walk",
        "operations": [
            {"op": "texture", "texture": "style", "joints": ["Hips"], "weights": {"D1": 1.0}}
        ],
    }
    path = tmp_path / "texture.json"
    path.write_text(json.dumps(recipe))
    clip = window.session.clip
    assert window.open_path(path) is True  # issue #11: the window edits every recipe
    assert window.session.clip is not clip and window.last_error is None
    assert [op.op for op in window.session.state.operations] == ["texture"]
    assert window.undo.count() == 2


def test_band_plot_draws_one_curve_per_band(window, qtbot):
    plots = window.plots
    window.session.set_selection(["LeftLeg"])
    assert not plots.component.isVisible()  # no empty component box while bands are off
    menu_action(window, "View", "Show Bands in Curves").trigger()
    assert plots.show_bands.isChecked() and plots.band_plot.isVisible()
    assert plots.component.isVisible() and plots.component.count() == 3
    bands = window.session.bands
    assert len(plots.band_curves) == len(bands)
    names = [item.name() for item in plots.band_curves]
    assert names == bands
    # Lanes: band k (top first) fills its own lane around n-1-k, none of them flat.
    n = len(bands)
    for k, curve in enumerate(plots.band_curves):
        y = np.asarray(curve.getData()[1])
        assert np.all(np.abs(y - (n - 1 - k)) <= 0.5) and np.ptp(y) > 0.3
    assert all(band in plots.band_legend.text() for band in bands)  # D2, D1 included
    peaks = plots.band_legend.text()
    assert "°" in peaks  # rotation vectors shown in degrees, with their unit
    plots.component.setCurrentIndex(1)
    assert plots.band_legend.text() != peaks


def test_space_and_arrow_keys_step_the_frame(active_window, qtbot):
    window = active_window
    session = window.session
    session.set_frame(10)
    window.viewport.setFocus()
    QTest.keyClick(window, Qt.Key.Key_Right)
    assert session.frame == 11
    QTest.keyClick(window, Qt.Key.Key_Left)
    QTest.keyClick(window, Qt.Key.Key_Left)
    assert session.frame == 9
    QTest.keyClick(window, Qt.Key.Key_Space)
    assert window.timeline.playing
    qtbot.wait(100)
    QTest.keyClick(window, Qt.Key.Key_Space)
    assert not window.timeline.playing
    assert session.frame > 9


def test_arrow_keys_step_even_after_touching_a_slider(active_window, qtbot):
    window = active_window
    session = window.session
    session.set_frame(10)
    slider = window.equalizer.sliders["A"].slider
    slider.setFocus()
    before = slider.value()
    QTest.keyClick(window, Qt.Key.Key_Right)
    assert session.frame == 11 and slider.value() == before


def test_title_shows_modified_after_edit_not_after_save(window, qtbot, tmp_path):
    handle = window.windowHandle()
    assert "*" not in handle.title()
    window.session.set_selection(LEGS)
    window.equalizer.sliders["A"].gain_set.emit(1.2)
    wait_output(qtbot, window)
    assert window.isWindowModified()
    assert handle.title().startswith("sample_walk.bvh*")
    assert window.save_to(tmp_path / "out.bvh")
    assert not window.isWindowModified() and "*" not in handle.title()
    window.undo.undo()  # back before the saved state: modified again
    assert window.isWindowModified()


def test_viewport_click_keeps_window_shortcuts(active_window, qtbot):
    window = active_window
    session = window.session
    session.set_frame(5)
    QTest.mouseClick(window.viewport, Qt.MouseButton.LeftButton, pos=QPoint(50, 50))
    QTest.keyClick(window.viewport, Qt.Key.Key_Right)
    assert session.frame == 6


def test_dropping_a_bvh_on_the_3d_view_opens_it(window, qtbot, tmp_path):
    # The 3D view is a native GL window, so a drop over it arrives there, not on the
    # main window: it must be handed on.
    from PySide6.QtWidgets import QApplication

    clip = tmp_path / "dropped_on_view.bvh"
    shutil.copy(sample_clip(), clip)
    event = drop_event(clip, QPointF(50, 50))
    previous = window.session.output
    QApplication.sendEvent(window.viewport.window_gl, event)
    assert event.isAccepted()
    wait_output(qtbot, window, previous=previous)
    assert window.session.clip_path == clip


def test_the_viewport_paints_after_a_headless_render(window, qtbot):
    # The EGL context of eqapp.render's headless pictures, left current, made the window's
    # next paint fail to make its own context current and crash.
    from eqapp.render import SkeletonStyle, render_image

    points = window.session.original_points[0]
    image = render_image([(points, window.session.figure.parents, SkeletonStyle())], (64, 48))
    assert image.shape == (48, 64, 3)
    drawn = window.viewport.draw_count
    window.viewport.update()
    qtbot.waitUntil(lambda: window.viewport.draw_count > drawn, timeout=5000)
    picture = window.viewport.grabFramebuffer()
    assert not picture.isNull() and picture.width() > 100


def test_a_headless_render_while_the_window_context_is_current(window):
    # With the window's context current, the headless one used to stay not current and draw
    # into the window's: the picture came out wrong. Now the window's is set aside and back.
    import ctypes

    from eqapp.render import SkeletonStyle, render_image

    glx = ctypes.CDLL("libGL.so.1")
    glx.glXGetCurrentContext.restype = ctypes.c_void_p
    gl_window = window.viewport.window_gl
    gl_window.makeCurrent()
    try:
        before = glx.glXGetCurrentContext()
        points = window.session.original_points[0]
        image = render_image([(points, window.session.figure.parents, SkeletonStyle())], (64, 48))
        top = image[0].astype(int)
        assert (top[:, 2] - top[:, 0]).mean() > 15  # the blue sky, not the window's pixels
        assert glx.glXGetCurrentContext() == before
    finally:
        gl_window.doneCurrent()
