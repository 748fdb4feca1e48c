"""The animator's loop in a real window: open, select, drag, compare, undo, save."""

from __future__ import annotations

import numpy as np
import pytest

from eqapp import load_bvh
from tests.qt.conftest import LEGS, drag, grab, save_shot, wait_output


def test_starts_with_the_sample_walk(window):
    session = window.session
    assert session.clip is not None and session.clip_path.name == "sample_walk.bvh"
    assert session.clip.n_frames == 343
    assert session.bands[0] == "A" and session.bands[-1] == "D1"
    assert set(window.equalizer.sliders) == set(session.bands)
    assert "LeftUpLeg" in session.selection  # legs preselected, ready to drag
    assert not session.dirty
    save_shot(window, "window_start")


def test_slider_drag_changes_output_and_curve_and_undo_restores(window, qtbot):
    session = window.session
    session.set_selection(LEGS)
    before = wait_output(qtbot, window)
    curve_before = window.plots.outputs[-1].getData()[1].copy()
    slider = window.equalizer.sliders["A"]
    from eqapp.qt.band_slider import gain_to_position

    drag(slider, gain_to_position(1.5))
    after = wait_output(qtbot, window, previous=before)
    assert session.gain("LeftUpLeg", "A") == pytest.approx(1.5, abs=0.01)
    assert window.undo.count() == 2  # the open, then one step for the whole drag
    col = session.clip.skeleton.rotation_columns[session.clip.skeleton.index("LeftUpLeg")][-1]
    swing = np.ptp(after.channels[:, col]) / np.ptp(before.channels[:, col])
    assert 1.3 < swing < 1.7

    # The dashed curve follows the output (at most 50 ms behind while outputs stream in).
    def curve_shows_output() -> bool:
        curve = window.plots.outputs[-1].getData()[1]
        return curve is not None and np.allclose(curve, after.channels[:, col])

    qtbot.waitUntil(curve_shows_output, timeout=2000)
    assert not np.allclose(curve_before, window.plots.outputs[-1].getData()[1])
    assert session.dirty and window.isWindowModified()
    save_shot(window, "window_after_drag")

    window.undo.undo()
    restored = wait_output(qtbot, window, previous=after)
    assert session.gain("LeftUpLeg", "A") == 1.0
    np.testing.assert_allclose(restored.channels, before.channels, atol=1e-9)
    assert slider.gain() == pytest.approx(1.0)
    assert not session.dirty
    window.undo.redo()
    redone = wait_output(qtbot, window, previous=restored)
    np.testing.assert_allclose(redone.channels, after.channels, atol=1e-9)


def test_malformed_file_shows_error_and_keeps_clip(window, tmp_path):
    bad = tmp_path / "broken.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xrotation Yrotation\n")
    clip = window.session.clip
    assert window.open_path(bad) is False
    assert window.session.clip is clip
    assert "broken.bvh:5:" in window.last_error  # file and line


def test_save_then_load_gives_the_edited_motion(window, qtbot, tmp_path):
    session = window.session
    session.set_selection(LEGS)
    before = session.output
    window.equalizer.sliders["A"].gain_set.emit(1.4)
    edited = wait_output(qtbot, window, previous=before)
    out = tmp_path / "walk_eq.bvh"
    assert window.save_to(out)
    reloaded = load_bvh(out)
    np.testing.assert_allclose(reloaded.channels, edited.channels, rtol=1e-6, atol=1e-6)
    assert not session.dirty
    original = session.clip_path.read_bytes()
    asked = []
    window.confirm = lambda *a: asked.append(a) or False
    assert window.save_to(session.clip_path) is False  # never overwrites the opened file unasked
    assert asked and session.clip_path.read_bytes() == original


def test_a_save_says_so_with_a_wait_cursor_while_it_writes(window, tmp_path, monkeypatch):
    # the window's own thread writes: a long clip takes seconds, the window must say why
    from PySide6.QtCore import Qt
    from PySide6.QtWidgets import QApplication

    from eqapp.qt import main_window

    seen = []
    real_save = main_window.save_bvh

    def save(motion, path):
        cursor = QApplication.overrideCursor()
        seen.append((cursor and cursor.shape(), window.statusBar().currentMessage()))
        real_save(motion, path)

    monkeypatch.setattr(main_window, "save_bvh", save)
    out = tmp_path / "walk_eq.bvh"
    assert window.save_to(out) and window.export_range_to(tmp_path / "range.bvh")
    wait = Qt.CursorShape.WaitCursor
    assert seen == [(wait, f"Saving {out}…"), (wait, f"Exporting to {tmp_path / 'range.bvh'}…")]
    assert QApplication.overrideCursor() is None  # restored
    assert window.statusBar().currentMessage().startswith("Exported frames")


def test_unsaved_edits_prompt_on_close(window, qtbot):
    from PySide6.QtWidgets import QMessageBox

    window.session.set_selection(LEGS)
    window.equalizer.sliders["D1"].gain_set.emit(2.0)
    asked = []
    window.ask_save = lambda doing: asked.append(doing) or QMessageBox.StandardButton.Cancel
    assert window.close() is False and window.isVisible()
    assert asked == ["close"]


def test_viewport_shows_edited_skeleton_and_ghost(window, qtbot):
    window.viewport.frame_character()
    qtbot.wait(50)
    pixels = grab(window.viewport).astype(int)
    h, w, _ = pixels.shape
    orange = (pixels[..., 0] > 170) & (pixels[..., 1] < 150) & (pixels[..., 2] < 90)
    bluish = (pixels[..., 2] > pixels[..., 0] + 40) & (pixels[..., 2] > 150)
    assert orange.sum() > 200, "edited skeleton not visible"
    ys, xs = np.nonzero(orange)
    assert abs(ys.mean() - h / 2) < h * 0.3 and abs(xs.mean() - w / 2) < w * 0.35
    ghost_cols = np.nonzero(bluish & ~orange)[1]
    assert ghost_cols.size > 100, "ghost not visible"
    assert abs(ghost_cols.mean() - xs.mean()) > 20  # beside, not on top
    assert np.ptp(ys) > h * 0.25  # not tiny
    save_shot(window.viewport, "viewport")


def test_playback_advances_in_real_time(window, qtbot):
    window.timeline.set_playing(True)
    qtbot.wait(500)
    window.timeline.set_playing(False)
    frame = window.session.frame
    # 120 fps for half a second is ~60 frames; a slow machine drops draws, not time.
    assert 35 <= frame <= 100
    assert window.viewport.draw_count > 5


def test_the_heap_is_trimmed_once_after_a_burst_of_results(window, qtbot, monkeypatch):
    from eqapp.core import memory

    calls = []
    monkeypatch.setattr(memory, "release_free_memory", lambda: calls.append(1) or True)
    window._trim_timer.setInterval(150)
    qtbot.waitUntil(lambda: not window._trim_timer.isActive(), timeout=5000)
    calls.clear()
    session = window.session
    session.set_selection(["LeftUpLeg"])
    for gain in (1.1, 1.2, 1.3):  # three results, the session busy and idle in between
        before = session.output
        session.set_state(session.with_selected_gain("A", gain))
        qtbot.waitUntil(
            lambda before=before: session.output is not before and not session.busy, timeout=20000
        )
    qtbot.waitUntil(lambda: calls == [1], timeout=3000)
    qtbot.wait(300)
    assert calls == [1]  # once, after the last: not per result
