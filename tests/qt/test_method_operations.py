"""The operation stack, texture and blend panels and A/B in the real window."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PySide6.QtCore import Qt
from PySide6.QtTest import QTest

from eqapp.core.document.operations import Blend, Texture
from eqapp.core.document.recipe import run_recipe
from eqapp.core.document.state import Equalize
from eqapp.qt.weight_slider import SCALE
from tests.qt.conftest import LEGS, save_shot, wait_output

WALK = "cmu_02_01_walk"
JOG = "cmu_unidentified_jog"


def _drag(weight_slider, weight: float, session=None) -> None:
    s = weight_slider.slider
    s.setSliderDown(True)
    for value in np.linspace(s.value(), weight * SCALE, 6).round().astype(int)[1:]:
        s.setValue(int(value))
        # a drag streams: the panels that follow it refresh after its results
        assert session is None or session.live
    s.setSliderDown(False)
    assert session is None or not session.live


def _add(window, qtbot, kind: str):
    menu = window.operations.add_button.menu()
    action = next(a for a in menu.actions() if a.text() == kind)
    before = window.session.output
    action.trigger()
    return wait_output(qtbot, window, previous=before)


def _ops(window) -> list[str]:
    return [op.op for op in window.session.state.operations]


def _open_source(window, qtbot, opener, path):
    count = len(window.session.state.sources)
    opener(path)
    qtbot.waitUntil(lambda: len(window.session.state.sources) > count, timeout=20000)
    return wait_output(qtbot, window)


def _same_as_apply(window, tmp_path) -> None:
    path = tmp_path / "from_window.json"
    path.write_text(json.dumps(window.session.to_recipe(path)))
    expected = run_recipe(path).channels
    np.testing.assert_allclose(window.session.output.channels, expected, atol=1e-9)


def test_texture_panel_drag_is_one_undo_step_and_matches_apply(window, qtbot, clip, tmp_path):
    session = window.session
    _add(window, qtbot, "Texture")
    assert _ops(window) == ["equalize", "texture"] and session.state.active == 1
    panel = window.operations.panels[Texture]
    assert window.operations.pages.currentWidget() is panel
    # Not the walk: the sample clip is that walk without its T-pose frame, which an opened
    # source loses too, so its details would be the clip's own.
    _open_source(window, qtbot, panel.open_clip, clip(JOG))
    assert session.state.operations[1].texture == JOG
    assert panel.clip_box.currentText() == JOG
    assert panel.clip_box.toolTip().startswith(f"{JOG}:")  # the narrow box's whole name
    session.set_selection(LEGS)
    panel.use_selection()
    assert session.state.operations[1].joints == LEGS
    assert "Hz" in panel.sliders["D1"].label.text()
    steps = window.undo.count()
    before = wait_output(qtbot, window)
    _drag(panel.sliders["D1"], 1.0, session)
    _drag(panel.sliders["D2"], 0.8, session)
    after = wait_output(qtbot, window, previous=before)
    assert window.undo.count() == steps + 2  # one step per drag
    assert session.state.operations[1].weight("D1") == pytest.approx(1.0)
    assert panel.sliders["D2"].value_label.text() == "0.80"
    assert not np.allclose(after.channels, before.channels, atol=1e-6)
    _same_as_apply(window, tmp_path)
    save_shot(window, "method_texture")
    window.undo.undo()
    undone = wait_output(qtbot, window, previous=after)
    assert session.state.operations[1].weight("D2") == 0.0
    assert panel.sliders["D2"].value_label.text() == "0.00"
    assert not np.allclose(undone.channels, after.channels, atol=1e-6)


def test_blend_panel_keeps_the_sum_rule_visibly(window, qtbot, clip, tmp_path):
    session = window.session
    _add(window, qtbot, "Blend")
    panel = window.operations.panels[Blend]
    _open_source(window, qtbot, panel.add_clip, clip(JOG))
    op = session.state.operations[1]
    assert len(op.clips) == 2
    assert panel.sliders["A", 0].isEnabled() and not panel.sliders["A", 1].isEnabled()
    before = wait_output(qtbot, window)
    _drag(panel.sliders["A", 0], 0.3)
    after = wait_output(qtbot, window, previous=before)
    row = session.state.operations[1].row("A")
    assert row == pytest.approx((0.3, 0.7), abs=1e-9)
    assert panel.sliders["A", 1].value_label.text() == "0.70"  # the follower shows its weight
    # a drag lands where the mouse leaves it, any pixel: the weights shown sum to 1.00
    from PySide6.QtWidgets import QStyle

    s = panel.sliders["A", 0].slider
    for x in range(1, s.width(), 2):  # drags let go across the groove
        s.setSliderDown(True)
        s.setValue(QStyle.sliderValueFromPosition(s.minimum(), s.maximum(), x, s.width()))
        s.setSliderDown(False)
        qtbot.waitUntil(lambda: not session.busy, timeout=20000)
        shown = [float(panel.sliders["A", k].value_label.text()) for k in (0, 1)]
        assert sum(shown) == pytest.approx(1.0, abs=1e-9), (x, shown)
    assert not np.allclose(after.channels, before.channels, atol=1e-6)
    _same_as_apply(window, tmp_path)
    save_shot(window, "method_blend")
    # a row that breaks the rule (as a hand-written recipe may) is red until Normalise
    from eqapp.core.document import stack

    bad = session.state.operations[1].with_row("D1", [0.5, 0.8])
    session.set_state(stack.with_replaced(session.state, 1, bad))
    assert "c0392b" in panel.sliders["D1", 0].value_label.styleSheet()
    assert panel.normalise_button.isEnabled()
    panel.normalise_button.click()
    assert session.state.operations[1].row_valid("D1")
    assert panel.sliders["D1", 0].value_label.styleSheet() == ""


def test_a_t_pose_source_clip_is_trimmed_as_an_undo_step_of_its_own(window, qtbot, clip):
    from eqapp.core.motion.bvh import load_bvh

    session = window.session
    _add(window, qtbot, "Texture")
    panel = window.operations.panels[Texture]
    whole = load_bvh(clip(WALK))  # cgspeed: frame 0 is a calibration T-pose
    _open_source(window, qtbot, panel.open_clip, clip(WALK))
    (source,) = session.state.sources
    assert source.frames == (1, whole.n_frames - 1)
    np.testing.assert_array_equal(source.motion.channels, whole.channels[1:])
    assert "T-pose" in window.statusBar().currentMessage()
    window.undo.undo()  # the trim only: the texture clip stays, whole
    (source,) = session.state.sources
    assert source.frames is None and source.motion.n_frames == whole.n_frames
    assert session.state.operations[1].texture == WALK
    window.undo.undo()  # then the opening
    assert session.state.sources == () and session.state.operations[1].texture != WALK


def test_the_wheel_scrolls_the_panel_instead_of_changing_a_weight_passed_over(active_window, qtbot):
    window = active_window
    from PySide6.QtCore import QPoint, QPointF
    from PySide6.QtGui import QWheelEvent
    from PySide6.QtWidgets import QApplication

    _add(window, qtbot, "Texture")
    slider = window.operations.panels[Texture].sliders["A"].slider

    def wheel() -> None:
        centre = QPointF(slider.rect().center())
        event = QWheelEvent(
            centre, QPointF(slider.mapToGlobal(centre.toPoint())), QPoint(), QPoint(0, -120),
            Qt.MouseButton.NoButton, Qt.KeyboardModifier.NoModifier,
            Qt.ScrollPhase.NoScrollPhase, False,
        )  # fmt: skip
        QApplication.sendEvent(slider, event)

    before = slider.value()
    wheel()
    assert slider.value() == before  # not focused: the wheel goes on to the scroll area
    slider.setFocus()
    qtbot.waitUntil(slider.hasFocus, timeout=2000)
    wheel()
    assert slider.value() != before  # clicked or tabbed to: the wheel sets it


def test_the_texture_weights_grooves_line_up_at_every_value(active_window, qtbot):
    """A column of band sliders: each groove starts and ends where the others do, whatever
    its band's label ("D4 3.75–7.5 Hz" is wider than "A 0–3.75 Hz") and its value."""
    window = active_window
    _add(window, qtbot, "Texture")
    panel = window.operations.panels[Texture]
    panel.sliders["D2"].set_weight(-0.5)
    panel.sliders["A"].set_weight(1.5)
    qtbot.waitUntil(lambda: panel.sliders["A"].slider.width() > 0, timeout=2000)

    def groove(s):
        left = s.slider.mapTo(panel, s.slider.rect().topLeft()).x()
        return left, left + s.slider.width()

    widths = {s.label.width() for s in panel.sliders.values()}
    assert len(widths) == 1  # one label width for the column
    assert len({groove(s) for s in panel.sliders.values()}) == 1


def test_stack_list_enables_reorders_and_deletes(window, qtbot):
    session = window.session
    _add(window, qtbot, "Texture")
    _add(window, qtbot, "Equalize")
    assert _ops(window) == ["equalize", "texture", "equalize"]
    listing = window.operations.list
    assert listing.count() == 3
    # the view shows every row (not only the model holding them)
    assert all(listing.visualItemRect(listing.item(k)).height() > 0 for k in range(3))
    tops = [listing.visualItemRect(listing.item(k)).top() for k in range(3)]
    assert tops == sorted(tops) and tops[0] < tops[2]
    listing.item(1).setCheckState(Qt.CheckState.Unchecked)
    assert session.state.operations[1].enabled is False
    window.operations.list.setCurrentRow(2)
    window.operations.up_button.click()
    assert _ops(window) == ["equalize", "equalize", "texture"]
    assert session.state.active == 1
    window.operations.delete_button.click()
    assert _ops(window) == ["equalize", "texture"]
    steps = window.undo.count()
    window.undo.undo()
    window.undo.undo()
    assert _ops(window) == ["equalize", "texture", "equalize"]
    assert window.undo.count() == steps


def test_the_equalizer_edits_the_selected_equalize(window, qtbot):
    session = window.session
    _add(window, qtbot, "Equalize")
    session.set_selection(LEGS)
    from eqapp.qt.band_slider import gain_to_position
    from tests.qt.conftest import drag

    drag(window.equalizer.sliders["A"], gain_to_position(1.5))
    first, second = session.state.operations
    assert first == Equalize() and second.gain("LeftUpLeg", "A") == pytest.approx(1.5, abs=0.01)


def _bodies(window) -> list:
    """The skeletons the view draws, without the selected joints' highlight spheres (a
    figure whose every parent is -1)."""
    return [s for s in window.viewport.skeletons() if (s[1] >= 0).any()]


def test_bypass_key_and_solo(active_window, qtbot):
    window = active_window
    session = window.session
    session.set_selection(LEGS)
    session.set_state(session.with_selected_gain("A", 2.0))
    edited = wait_output(qtbot, window)
    assert window.viewport.skeletons()[0][0] is not session.original_points[session.frame]
    qtbot.keyPress(window, Qt.Key.Key_Backslash)
    assert window.viewport.bypass and window.operations.ab_button.isChecked()
    drawn = _bodies(window)
    assert len(drawn) == 1  # the unedited clip alone, in the edit's place
    np.testing.assert_allclose(drawn[0][0], session.original_points[session.frame])
    qtbot.keyRelease(window, Qt.Key.Key_Backslash)
    assert not window.viewport.bypass and len(_bodies(window)) == 2
    # From the 3D view too: a native window of its own, where key events arrive first.
    gl = window.viewport.window_gl
    QTest.keyPress(gl, Qt.Key.Key_Backslash)
    assert window.viewport.bypass
    QTest.keyRelease(gl, Qt.Key.Key_Backslash, Qt.KeyboardModifier.NoModifier, -1)
    assert not window.viewport.bypass
    _add(window, qtbot, "Blend")
    window.operations.list.setCurrentRow(1)
    window.operations.solo_button.setChecked(True)
    soloed = wait_output(qtbot, window, previous=session.output)
    # the blend of the clip with itself alone: the unedited clip, not the boosted one
    np.testing.assert_allclose(soloed.channels, session.clip.channels, atol=1e-6)
    window.operations.solo_button.setChecked(False)
    back = wait_output(qtbot, window, previous=soloed)
    np.testing.assert_allclose(back.channels, edited.channels, atol=1e-9)


def test_a_texture_recipe_opens_in_the_window(window, qtbot, clip, tmp_path):
    recipe = {
        "eqapp_recipe": 1,
        "sources": {"walk": {"path": str(clip(WALK))}, "jog": {"path": str(clip(JOG))}},
        "base": "walk",
        "operations": [
            {"op": "texture", "texture": "jog", "joints": ["Hips", "LeftUpLeg"],
             "weights": {"D1": 1.0, "D2": 0.5}, "warp": "auto"},
        ],
    }  # fmt: skip
    path = tmp_path / "texture.json"
    path.write_text(json.dumps(recipe))
    before = window.session.output
    assert window.open_path(path)
    after = wait_output(qtbot, window, previous=before)
    assert window.last_error is None
    assert _ops(window) == ["texture"] and window.operations.list.count() == 1
    np.testing.assert_allclose(after.channels, run_recipe(path).channels, atol=1e-9)


def test_the_texture_clip_plays_as_its_own_ghost(window, qtbot, clip):
    session = window.session
    _add(window, qtbot, "Texture")
    assert len(_bodies(window)) == 2  # no texture clip yet: edit and original
    panel = window.operations.panels[Texture]
    _open_source(window, qtbot, panel.open_clip, clip(JOG))
    drawn = _bodies(window)
    assert len(drawn) == 3
    ghost = drawn[2][0]
    session.set_frame(100)
    later = _bodies(window)[2][0]
    assert not np.allclose(ghost, later)  # it plays
    # against the edit: on the other side from the original
    root, original = drawn[0][0][0], drawn[1][0][0]
    assert np.dot(ghost[0] - root, original - root) < 0
    window.operations.list.setCurrentRow(0)  # the equalize: no texture ghost
    assert len(_bodies(window)) == 2


def test_an_auto_warped_texture_clip_plays_warped_against_the_reference(window, qtbot, clip):
    from eqapp.core.document.ghosts import GhostCache

    session = window.session
    _add(window, qtbot, "Texture")
    panel = window.operations.panels[Texture]
    _open_source(window, qtbot, panel.open_clip, clip(JOG))
    session.set_selection(LEGS)
    before = session.output
    panel.use_selection()
    wait_output(qtbot, window, previous=before)
    source = session.state.sources[0]
    assert session.state.operations[1].warp == "auto"
    times = session.stack_cache.times(source.motion, "auto")
    assert times is not None and len(times) == session.clip.n_frames
    points = GhostCache().ghost(source).points
    session.set_frame(0)
    first = _bodies(window)[2][0]
    frame = int(np.argmax(np.abs(times - np.arange(len(times)))))  # where DTW moved most
    session.set_frame(frame)
    shown = _bodies(window)[2][0]
    warped = points[round(times[frame])] - points[round(times[0])]
    np.testing.assert_allclose(shown - first, warped, atol=1e-6)
    unwarped = points[min(frame, len(points) - 1)] - points[0]
    assert not np.allclose(shown - first, unwarped, atol=1.0)


def test_use_selected_takes_a_texture_clip_of_another_rig_by_role(window, qtbot, tmp_path):
    """The selection is the window's clip's joints; a texture clip from another exporter
    names them otherwise (Unreal's thigh_l for LeftUpLeg) and supplies them by role."""
    from eqapp.core.motion.bvh import save_bvh
    from tests.zoo.rigs import build_rig

    path = tmp_path / "unreal_jog.bvh"
    save_bvh(build_rig(JOG, "unreal_z_cm").motion, path)
    session = window.session
    _add(window, qtbot, "Texture")
    panel = window.operations.panels[Texture]
    _open_source(window, qtbot, panel.open_clip, path)
    assert not set(LEGS) & set(session.state.sources[0].motion.skeleton.names)
    session.set_selection(LEGS)
    before = session.output
    panel.use_selection()
    assert session.state.operations[1].joints == LEGS
    before = wait_output(qtbot, window, previous=before)
    _drag(panel.sliders["D1"], 1.0, session)
    after = wait_output(qtbot, window, previous=before)
    assert not np.allclose(after.channels, before.channels, atol=1e-6)
    # a selected joint the other rig lacks (CMU's LHipJoint: no role, no such name there)
    # stays out, and the status bar says so
    session.set_selection((*LEGS, "LHipJoint"))
    panel.use_selection()
    assert session.state.operations[1].joints == LEGS
    assert "no joint matching 1 of the selected" in window.statusBar().currentMessage()


def test_a_long_texture_clip_pinned_far_in_starts_beside_the_edit(window, qtbot, clip, tmp_path):
    """Pins (or a best stretch) that start 600 frames into a long jog: its ghost starts
    beside the edit, not where the jog has run to by then."""
    from dataclasses import replace

    from eqapp.core.motion.bvh import load_bvh, save_bvh
    from tests.bench.bench_scale import tiled

    path = tmp_path / "long_jog.bvh"
    save_bvh(tiled(load_bvh(clip(JOG)), 1200), path)
    session = window.session
    _add(window, qtbot, "Texture")
    _open_source(window, qtbot, window.operations.panels[Texture].open_clip, path)
    n = session.clip.n_frames
    op = replace(session.state.operations[1], warp=((0.0, 600.0), (n - 1.0, 600.0 + n - 1)))
    window.operations.edits.set(op, "pins")
    wait_output(qtbot, window)
    session.set_frame(0)
    edit, original, ghost = (bodies[0][0] for bodies in _bodies(window)[:3])
    stature = float(np.ptp(session.original_points[0, :, 1]))
    assert np.linalg.norm((ghost - edit)[[0, 2]]) < 2 * stature
    assert np.linalg.norm((original - edit)[[0, 2]]) < 2 * stature
