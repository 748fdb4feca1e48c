"""Time-warp pins in the real window: choose pins, Suggest (DTW off the UI thread), drag,
add and delete pins; each change one undo step; the result is what `eqapp apply` computes."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt

from eqapp.core.document.operations import Texture
from eqapp.core.document.recipe import run_recipe
from eqapp.qt.warp_pins import compressed_spans, moved_pair
from tests.qt.conftest import LEGS, save_shot, wait_output
from tests.qt.test_method_operations import JOG, _add, _open_source


@pytest.fixture
def textured(window, qtbot, clip):
    _add(window, qtbot, "Texture")
    panel = window.operations.panels[Texture]
    _open_source(window, qtbot, panel.open_clip, clip(JOG))
    window.session.set_selection(LEGS)
    panel.use_selection()
    panel._set("D1", 1.0)
    panel._set("D2", 1.0)
    wait_output(qtbot, window)
    return panel


def _pins(window):
    return window.session.state.operations[window.session.state.active].warp


def test_compression_and_monotone_moves():
    pairs = ((0.0, 0.0), (100.0, 150.0), (200.0, 200.0))
    assert compressed_spans(pairs, 201) == [(0.0, 100.0, 1.5)]
    moved = moved_pair(pairs, 1, 1, 500.0, 201, 300)
    assert moved[1] == (100.0, 199.0)  # stops before the next pin
    assert moved_pair(pairs, 0, 0, -5.0, 201, 300)[0] == (0.0, 0.0)


def test_pins_suggest_drag_add_delete(window, textured, qtbot, tmp_path):
    session = window.session
    pins = window.warp_pins
    textured.warp_box.setCurrentIndex(2)
    textured.warp_box.activated.emit(2)
    assert pins.isVisible()
    n_ref, n_other = session.clip.n_frames, session.state.sources[0].motion.n_frames
    assert _pins(window) == ((0.0, 0.0), (n_ref - 1.0, n_other - 1.0))
    steps = window.undo.count()
    pins.suggest_button.click()
    assert pins.status.text() == "suggesting…"  # the UI goes on while DTW runs
    qtbot.waitUntil(lambda: len(_pins(window)) > 2, timeout=20000)
    assert window.undo.count() == steps + 1
    suggested = _pins(window)
    wait_output(qtbot, window)
    save_shot(window, "method_warp_pins")
    # drag the second pin's lower end to the right: one undo step
    view = pins.view
    start = view.end_point(1, 1).toPoint()
    qtbot.mousePress(view, Qt.MouseButton.LeftButton, pos=start)
    for dx in (5, 10, 15):
        qtbot.mouseMove(view, start + QPoint(dx, 0))
    qtbot.mouseRelease(view, Qt.MouseButton.LeftButton, pos=start + QPoint(15, 0))
    dragged = _pins(window)
    assert dragged[1][1] > suggested[1][1] and dragged[1][0] == suggested[1][0]
    assert window.undo.count() == steps + 2
    out = wait_output(qtbot, window)
    path = tmp_path / "pins.json"
    path.write_text(json.dumps(session.to_recipe(path)))
    assert json.loads(path.read_text())["operations"][1]["warp"][1] == list(dragged[1])
    np.testing.assert_allclose(out.channels, run_recipe(path).channels, atol=1e-9)
    # right-click deletes a pin, double-click adds one
    qtbot.mouseClick(view, Qt.MouseButton.RightButton, pos=view.end_point(1, 0).toPoint())
    assert len(_pins(window)) == len(dragged) - 1
    a, b = view.end_point(0, 0), view.end_point(1, 0)
    middle = QPoint(int((a.x() + b.x()) / 2), int(a.y()))
    qtbot.mouseDClick(view, Qt.MouseButton.LeftButton, pos=middle)
    assert len(_pins(window)) == len(dragged)
    window.undo.undo()
    assert len(_pins(window)) == len(dragged) - 1
