"""What an animator's first hour in the window showed (issue 12): redo keys, foot repair
per clip, mixed selections, the gain scale, solo/mute, dialogs' folders, recent files."""

from __future__ import annotations

from pathlib import Path

import pytest
from PySide6.QtCore import Qt
from PySide6.QtGui import QKeySequence
from PySide6.QtTest import QTest

from eqapp.qt.band_slider import TICK_GAINS, gain_to_position, position_to_gain
from eqapp.qt.dialogs import is_user_folder, recent_labels, start_folder
from eqapp.qt.shortcuts import SHORTCUTS, redo_keys
from tests.qt.conftest import drag, wait_output

DATA = Path(__file__).parents[1] / "data"


def test_redo_keys_are_each_bound_once(qapp):
    keys = [k.toString() for k in redo_keys()]
    assert "Ctrl+Shift+Z" in keys and "Ctrl+Y" in keys
    assert len(keys) == len(set(keys))


@pytest.mark.parametrize("keys", ["Ctrl+Shift+Z", "Ctrl+Y"])
def test_redo_from_the_keyboard(active_window, qtbot, keys):
    window = active_window
    drag(window.equalizer.sliders["A"], gain_to_position(2.0))
    assert window.undo.index() == 2
    QTest.keyClick(window, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    qtbot.waitUntil(lambda: window.undo.index() == 1, timeout=3000)
    sequence = QKeySequence(keys)[0]
    QTest.keyClick(window, sequence.key(), sequence.keyboardModifiers())
    qtbot.waitUntil(lambda: window.undo.index() == 2, timeout=3000)
    assert window.session.gain("LeftUpLeg", "A") == pytest.approx(2.0, abs=0.01)


def test_help_lists_save_as(active_window, qtbot):
    listed = {keys for _group, entries in SHORTCUTS for keys, _what in entries}
    assert {"Ctrl+Shift+S", "Ctrl+Shift+Z or Ctrl+Y", "F1"} <= listed
    QTest.keyClick(active_window, Qt.Key.Key_F1)
    qtbot.waitUntil(lambda: active_window.shortcuts_dialog is not None, timeout=3000)
    dialog = active_window.shortcuts_dialog
    assert dialog.isVisible() and "Ctrl+Shift+S" in dialog.label.text()
    # every line whole: nothing to scroll sideways
    from PySide6.QtWidgets import QScrollArea

    scroll = dialog.findChild(QScrollArea)
    qtbot.waitUntil(lambda: scroll.viewport().width() > 0, timeout=2000)
    assert scroll.horizontalScrollBar().maximum() == 0
    dialog.close()


def test_repair_feet_is_off_for_a_new_clip(window, qtbot):
    window.rectify_action.setChecked(True)
    qtbot.waitUntil(lambda: window.session.state.rectify, timeout=3000)
    assert window.isWindowModified()  # turning it on is an edit: the title says so
    before = window.session.output
    window.open_path(DATA / "cmu_02_01_walk.bvh")
    wait_output(qtbot, window, previous=before)
    assert not window.session.state.rectify
    assert not window.rectify_action.isChecked()
    assert not window.isWindowModified()
    # An unedited clip: what is shown is the clip itself.
    assert window.session.output.channels == pytest.approx(window.session.clip.channels)


def test_a_mixed_selection_shows_its_range_and_mean(window, qtbot):
    session = window.session
    session.set_selection(["LeftUpLeg"])
    drag(window.equalizer.sliders["A"], gain_to_position(1.5))
    session.set_selection(["LeftUpLeg", "RightUpLeg"])
    slider = window.equalizer.sliders["A"]
    assert slider.mixed == (pytest.approx(1.0), pytest.approx(1.5, abs=0.01))
    assert slider.field.value() == pytest.approx(1.25, abs=0.01)
    assert position_to_gain(slider.slider.value()) == pytest.approx(1.25, abs=0.01)
    assert "1.00–1.50" in slider.field.toolTip()
    session.set_selection(["LeftUpLeg"])
    assert slider.mixed is None and slider.field.prefix() == ""


def test_scale_marks_sit_where_the_slider_puts_each_gain(window):
    slider = window.equalizer.sliders["A"].slider
    ys = [slider.tick_y(g) for g in TICK_GAINS]
    assert ys == sorted(ys, reverse=True)  # 0 at the bottom, 3 at the top
    # Not linear: 1 is in the middle, and 2 is far above two thirds of the way up.
    top, bottom = slider.tick_y(3.0), slider.tick_y(0.0)
    assert slider.tick_y(1.0) == pytest.approx((top + bottom) / 2, abs=2)
    assert (bottom - slider.tick_y(2.0)) / (bottom - top) > 0.8


def test_soloed_out_and_muted_bands_are_greyed(window):
    sliders = window.equalizer.sliders
    sliders["D1"].solo.click()
    assert sliders["D1"].audible and not sliders["A"].audible
    assert "color" in sliders["A"].hz.styleSheet()
    window.undo.undo()
    assert all(s.audible for s in sliders.values())
    sliders["A"].mute.click()
    assert not sliders["A"].audible and sliders["D1"].audible


def test_bands_explain_themselves(window):
    sliders = window.equalizer.sliders
    assert "approximation" in sliders["A"].title.toolTip()
    assert "finest" in sliders["D1"].hz.toolTip()
    assert "swt" in window.transform_box.toolTip() and "rotvec" in window.rotations_box.toolTip()


def test_dialogs_never_start_in_the_installation(window, tmp_path):
    import eqapp.resources

    install = Path(eqapp.resources.__file__).parent
    assert not is_user_folder(Path(__import__("numpy").__file__).parent)
    assert start_folder(None, tmp_path) == tmp_path
    window.settings.setValue("last_folder", str(install))
    assert not Path(window._last_folder()).resolve().is_relative_to(Path(__import__("sys").prefix))


def test_recent_entries_tell_same_names_apart():
    labels = recent_labels(["/a/take1/walk.bvh", "/b/take1/walk.bvh", "/c/run.bvh"])
    assert len(set(labels)) == 3
    assert all(label.startswith(("walk.bvh", "run.bvh")) for label in labels)
    assert "a/take1" in labels[0] and "b/take1" in labels[1]


def test_joint_filter_keeps_ancestors(window):
    tree = window.joint_tree
    tree.filter.setText("toe")
    shown = [n for n, item in tree.items.items() if not item.isHidden()]
    assert "LeftToeBase" in shown and "LeftFoot" in shown and "Hips" in shown
    assert "Head" not in shown and "LeftHand" not in shown
    tree.filter.setText("")
    assert all(not item.isHidden() for item in tree.items.values())


def test_starting_on_a_bad_file_prompts_to_open(qtbot, settings, tmp_path):
    import shiboken6

    from eqapp.app import build_window

    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nnonsense\n")
    win = build_window(bad, play=False, settings=settings)
    win.show()
    qtbot.waitExposed(win)
    tree = win.joint_tree
    assert tree.placeholder.isVisible() and not tree.tree.isVisible()
    assert "bad.bvh" in win.statusBar().currentMessage()
    # the buttons and the filter stay at the top, the open button in the tree's room
    buttons = tree.group_buttons["all"].geometry()
    assert buttons.top() < 10 and tree.filter.geometry().bottom() < 0.25 * tree.height()
    middle = tree.placeholder.geometry().center().y()
    assert tree.filter.geometry().bottom() + 0.3 * tree.height() < middle
    win.close()
    shiboken6.delete(win)


def test_progress_shows_only_for_long_work_and_cancel_goes_back(window, qtbot):
    from eqapp.qt.progress import BusyIndicator

    indicator = BusyIndicator()
    indicator.set_busy(True)
    qtbot.wait(200)
    indicator.set_busy(False)
    qtbot.wait(450)
    assert not indicator.isVisible() and not indicator.isVisibleTo(None)  # a quick job: nothing
    indicator.set_busy(True, "decomposing…")
    qtbot.waitUntil(lambda: not indicator.isHidden(), timeout=2000)
    assert indicator.label.text() == "decomposing…"
    indicator.set_busy(False)
    assert indicator.isHidden()

    clip = window.session.clip
    window.open_path(DATA / "optitrack_arena_louise_long.bvh")
    assert window.session.busy
    window.cancel_computation()
    assert window.session.clip is clip
    wait_output(qtbot, window)
    assert "Cancelled" in window.statusBar().currentMessage()


def test_status_bar_leaves_room_for_messages(window):
    units = window.status_units
    # the short label, the whole unit guess on hover
    assert len(units.text()) < 50 and "height" in units.toolTip() and "cm" in units.toolTip()
    assert units.toolTip() not in units.text()


def test_the_view_is_repainted_before_a_chosen_clip_loads(window, qtbot, monkeypatch):
    """What a closed file dialog covered is painted again before the (blocking) load."""
    from eqapp.qt import file_dialogs

    path = str(DATA / "cmu_02_01_walk.bvh")
    monkeypatch.setattr(file_dialogs, "open_path", lambda *a, **k: path)
    drawn_before = window.viewport.draw_count
    seen = []
    load = window.session.load
    window.session.load = lambda p: seen.append(window.viewport.draw_count) or load(p)
    window.open_dialog()
    qtbot.waitUntil(lambda: window.session.clip_path == Path(path), timeout=20000)
    wait_output(qtbot, window)
    assert seen and seen[0] > drawn_before


def test_each_band_shows_its_energy_before_and_after(window, qtbot):
    session = window.session
    session.set_selection(["LeftUpLeg"])
    meters = {b: s.meter for b, s in window.equalizer.sliders.items()}
    assert sum(m.before for m in meters.values()) == pytest.approx(1.0)
    assert meters["A"].before > meters["D1"].before  # a thigh's swing is slow
    before_a = meters["A"].before
    drag(window.equalizer.sliders["A"], gain_to_position(2.0))
    assert meters["A"].after == pytest.approx(4.0 * before_a, rel=0.02)  # energy ~ gain²
    assert meters["D1"].after == pytest.approx(meters["D1"].before)
    window.equalizer.sliders["A"].mute.click()
    assert meters["A"].after == 0.0
    assert "%" in meters["A"].toolTip()
