"""Contacts edited in the window: drag an interval's end, add, delete; each one undo step,
saved in the recipe's rectify.contacts; the result's foot metrics follow every change."""

from __future__ import annotations

import json

import numpy as np
from PySide6.QtCore import QPoint, Qt

from eqapp.core.document import contact_edits
from eqapp.core.document.recipe import run_recipe
from tests.qt.conftest import save_shot, wait_output


def _repairing(window, qtbot):
    before = window.session.output
    window.rectify_action.setChecked(True)
    wait_output(qtbot, window, previous=before)
    editor = window.contact_editor
    qtbot.waitUntil(lambda: editor.values is not None, timeout=20000)
    return editor


def test_moved_end_stays_clear_of_neighbours(window):
    contacts = window.session.contacts
    foot = contacts.feet[0]
    first, second = contacts.intervals(foot)[:2]
    edited, iv = contact_edits.moved_end(contacts, foot, first, "end", second[0] + 50)
    assert iv == (first[0], second[0] - 2) and edited.intervals(foot)[1] == second
    edited, iv = contact_edits.moved_end(contacts, foot, first, "start", first[1] + 9)
    assert iv == (first[1], first[1])  # at least one frame long


def test_contact_editing_in_the_window(window, qtbot, tmp_path):
    session = window.session
    editor = _repairing(window, qtbot)
    assert window.contacts_dock.isVisible()
    metrics = dict(editor.values)
    assert set(metrics) == {"slide", "penetration", "float", "pelvis_drop"}
    assert "slide" in editor.metrics.text() and "pelvis drop" in editor.metrics.text()
    rows = editor.rows
    foot = session.contacts.feet[0]
    interval = session.contacts.intervals(foot)[1]
    steps = window.undo.count()
    start = rows.end_point(foot, interval, "end").toPoint()
    qtbot.mousePress(rows, Qt.MouseButton.LeftButton, pos=start)
    for dx in (-4, -8, -12):
        qtbot.mouseMove(rows, start + QPoint(dx, 0))
    qtbot.mouseRelease(rows, Qt.MouseButton.LeftButton, pos=start + QPoint(-12, 0))
    assert window.undo.count() == steps + 1
    moved = session.state.contacts.intervals(foot)[1]
    assert moved[0] == interval[0] and moved[1] < interval[1]
    out = wait_output(qtbot, window)
    qtbot.waitUntil(lambda: editor.values != metrics, timeout=20000)  # the metrics followed
    save_shot(window, "method_contacts")
    path = tmp_path / "contacts.json"
    path.write_text(json.dumps(session.to_recipe(path)))
    saved = json.loads(path.read_text())["rectify"]["contacts"]
    assert {"foot": foot, "start": moved[0], "end": moved[1]} in saved
    assert run_recipe(path).n_frames == out.n_frames
    # right-click deletes the interval, double-click adds one
    count = len(session.state.contacts.intervals(foot))
    middle = (
        rows.end_point(foot, moved, "start")
        + (rows.end_point(foot, moved, "end") - rows.end_point(foot, moved, "start")) / 2
    )
    qtbot.mouseClick(rows, Qt.MouseButton.RightButton, pos=middle.toPoint())
    assert len(session.state.contacts.intervals(foot)) == count - 1
    qtbot.mouseDClick(rows, Qt.MouseButton.LeftButton, pos=middle.toPoint())
    assert len(session.state.contacts.intervals(foot)) == count
    window.undo.undo()
    window.undo.undo()
    window.undo.undo()
    assert session.state.contacts is None  # back to the detected ones
    window.rectify_action.setChecked(False)
    assert not window.contacts_dock.isVisible()
    np.testing.assert_array_equal(
        session.contacts.mask(foot), window.session.decomposed.contacts.mask(foot)
    )


def test_repair_mode_and_knee_limits_in_the_panel(window, qtbot, tmp_path):
    session = window.session
    editor = _repairing(window, qtbot)
    fast = session.output
    editor.limits.setChecked(False)
    assert session.state.repair.limits is False and window.undo.undoText() == "Repair options"
    free = wait_output(qtbot, window, previous=fast)
    assert not np.allclose(free.channels, fast.channels)  # the limits changed the repair
    editor.mode.setCurrentText("optimize")
    assert session.state.repair.mode == "optimize"
    wait_output(qtbot, window, previous=free)
    path = tmp_path / "repair.json"
    assert window.save_recipe_to(path)
    rect = json.loads(path.read_text())["rectify"]
    assert (rect["enabled"], rect["mode"], rect["limits"]) == (True, "optimize", False)
    np.testing.assert_allclose(session.output.channels, run_recipe(path).channels, atol=1e-9)
    window.undo.undo()
    window.undo.undo()
    assert session.state.repair.mode == "fast" and session.state.repair.limits
    assert editor.mode.currentText() == "fast" and editor.limits.isChecked()


def test_the_strip_shows_the_repaired_results_contacts_under_the_held_ones(window, qtbot):
    from eqapp.core.feet.contacts import detect_contacts
    from eqapp.qt.contact_editor import BLOCK, MARGIN, ROW

    session = window.session
    session.set_state(session.with_all_gains({"LeftUpLeg": {"A": 1.6}, "RightUpLeg": {"A": 1.6}}))
    editor = _repairing(window, qtbot)
    rows = editor.rows
    qtbot.waitUntil(lambda: rows.result_contacts is not None, timeout=20000)
    found = detect_contacts(session.output, units=session.units)
    assert session.result.rectified
    for foot in found.feet:
        for part in ("heel", "toe"):
            np.testing.assert_array_equal(rows.result_contacts.mask(foot, part),
                                          found.mask(foot, part))  # fmt: skip
    held = session.contacts  # the original's, which the repair holds: not what it shows here
    assert any(not np.array_equal(found.mask(f, p), held.mask(f, p))
               for f in found.feet for p in ("heel", "toe"))  # fmt: skip
    # painted: under each foot's row, the result's heel (upper half) where it is planted
    image = rows.grab().toImage()
    foot = found.feet[0]
    start, end = found.intervals(foot, "heel")[0]
    x = round(rows._x((start + end) / 2))
    y_heel = 4 + ROW + 2  # the result row's upper half, first foot
    assert image.pixelColor(x, y_heel).name() != "#e1e1e1"  # not the empty groove
    planted = found.mask(foot)
    free = next(f for f in range(end, found.n_frames) if not planted[f - 3 : f + 4].any())
    assert image.pixelColor(round(rows._x(free)), y_heel).name() == "#e1e1e1"
    assert rows._row_of(4 + ROW + 3) is None  # the result row is not editable
    assert rows._row_of(4 + BLOCK + 3) == found.feet[1] and MARGIN > 0
    window.rectify_action.setChecked(False)
    assert rows.result_contacts is None


def test_the_timeline_strip_shows_the_results_contacts_as_the_editor_does(window, qtbot):
    """The strip under the scrub bar and the contact editor agree: held contacts as bars,
    the repaired result's as a thin dark line at the foot of each row."""
    from eqapp.qt.timeline import RESULT_LINE

    session = window.session
    session.set_state(session.with_all_gains({"LeftUpLeg": {"A": 1.6}, "RightUpLeg": {"A": 1.6}}))
    editor = _repairing(window, qtbot)
    strip = window.timeline.contacts
    qtbot.waitUntil(lambda: strip.result_contacts is not None, timeout=20000)
    assert strip.result_contacts is editor.rows.result_contacts
    found, held = strip.result_contacts, session.contacts
    image = strip.grab().toImage()
    height = strip.height() / len(found.feet)
    foot = found.feet[0]
    planted = found.mask(foot)
    start, end = found.intervals(foot)[0]
    y = int(height - 2)  # the first row's result line
    assert image.pixelColor(int(strip.frame_x((start + end) / 2)), y) == RESULT_LINE
    free = next(f for f in range(end, found.n_frames) if not planted[max(0, f - 3) : f + 4].any())
    assert image.pixelColor(int(strip.frame_x(free)), y) != RESULT_LINE
    assert held is not found
    window.rectify_action.setChecked(False)
    assert strip.result_contacts is None
