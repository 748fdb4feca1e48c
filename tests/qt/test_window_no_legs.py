"""A skeleton without legs (a torso, a prop) opens, edits and saves; Repair Feet says it needs
legs once, in the window's words, and the recipe's edit still shows, unrepaired."""

from __future__ import annotations

import json

from PySide6.QtWidgets import QMessageBox

from tests.conftest import tiny_frames
from tests.qt.conftest import wait_output

TORSO = tiny_frames(4)


def _boxes(window) -> list[QMessageBox]:
    return [b for b in window.findChildren(QMessageBox) if b.isVisible()]


def _open_torso(window, qtbot, tmp_path):
    path = tmp_path / "torso.bvh"
    path.write_text(TORSO)
    before = window.session.output
    assert window.open_path(path, ask=False)
    wait_output(qtbot, window, previous=before)
    return path


def test_repair_feet_on_a_torso_says_why_and_stays_off(window, qtbot, tmp_path):
    _open_torso(window, qtbot, tmp_path)
    window.rectify_action.setChecked(True)
    assert not window.rectify_action.isChecked()
    assert not window.session.state.rectify
    assert window.last_error.startswith("Repair Feet needs two legs: no feet found")
    assert "feet={" not in window.last_error  # the API's hint is not the window's
    assert len(_boxes(window)) == 1


def test_a_recipe_with_repair_on_opens_its_edit_unrepaired(window, qtbot, tmp_path):
    (tmp_path / "torso.bvh").write_text(TORSO)
    recipe = {
        "eqapp_recipe": 1,
        "sources": {"torso": {"path": "torso.bvh"}},
        "base": "torso",
        "operations": [{"op": "equalize", "gains": {"Chest": {"A": 1.5}}}],
        "rectify": {"enabled": True},
    }
    path = tmp_path / "torso.json"
    path.write_text(json.dumps(recipe))
    before = window.session.output
    assert window.open_path(path, ask=False)
    wait_output(qtbot, window, previous=before)
    assert not window.session.state.rectify
    assert window.session.state.equalize.gains_dict()["Chest"]["A"] == 1.5
    assert window.last_error.startswith("Repair Feet needs two legs")


def test_the_same_error_again_shows_one_box(window):
    for _ in range(5):
        window.show_error("Computation failed", "apply failed: the same thing")
    assert len(_boxes(window)) == 1
    window.show_error("Computation failed", "apply failed: something else")
    assert len(_boxes(window)) == 2
