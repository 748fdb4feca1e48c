"""Editing tools an animator reaches for: loop region and frame-range export, trimming the
T-pose frame, presets that replace (or ask), copying and mirroring gains."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt
from PySide6.QtGui import QColor
from PySide6.QtTest import QTest

from eqapp.core.motion.bvh import load_bvh
from eqapp.qt.band_slider import gain_to_position
from eqapp.qt.presets import preset_summary
from eqapp.qt.timeline import FOOT_COLOURS, Playback
from eqapp.render.composition import EDITED_STYLE, GHOST_STYLE
from tests.qt.conftest import drag, wait_output

DATA = Path(__file__).parents[1] / "data"


def _preset(window, name: str):
    return next(p for _a, p in window.preset_actions if p.name == name)


def test_playback_loops_inside_the_region():
    clock = Playback(fps=100.0)
    clock.region = (10, 19)
    clock.start(10, now=0.0)
    assert clock.frame_at(0.05, 100) == (15, True)
    assert clock.frame_at(0.12, 100) == (12, True)  # 22 wraps to 12
    clock.loop = False
    assert clock.frame_at(0.5, 100) == (19, False)


def test_loop_region_keys_and_export_of_the_range(active_window, qtbot, tmp_path):
    window = active_window
    session = window.session
    session.set_frame(20)
    QTest.keyClick(window, Qt.Key.Key_BracketLeft)
    session.set_frame(119)
    QTest.keyClick(window, Qt.Key.Key_BracketRight)
    assert window.timeline.region == (20, 119)
    assert "20–119" in window.timeline.region_label.text()
    drag(window.equalizer.sliders["A"], gain_to_position(1.5))
    output = wait_output(qtbot, window)
    out = tmp_path / "range.bvh"
    assert window.export_range_to(out)
    saved = load_bvh(out)
    assert saved.n_frames == 100
    np.testing.assert_allclose(saved.channels, output.channels[20:120], atol=1e-4)
    QTest.keyClick(window, Qt.Key.Key_BracketLeft, Qt.KeyboardModifier.AltModifier)
    assert window.timeline.region is None


def test_the_playback_menu_sets_the_loop_region_its_keys_set(window):
    """Every timeline key is a Playback menu entry showing its key: the loop region (what
    Export Frame Range saves) is found without knowing [ and ]."""
    menu = next(a.menu() for a in window.menuBar().actions() if a.text() == "P&layback")
    entries = {a.text().replace("&", ""): a for a in menu.actions() if not a.isSeparator()}
    keys = {text: a.shortcut().toString() for text, a in entries.items()}
    assert keys == {
        "Play / Pause": "Space",
        "First Frame": "Home",
        "Previous Frame": "Left",
        "Next Frame": "Right",
        "Last Frame": "End",
        "Loop Region Starts Here": "[",
        "Loop Region Ends Here": "]",
        "Clear Loop Region": "Alt+[",
    }
    session = window.session
    session.set_frame(30)
    entries["Loop Region Starts Here"].trigger()
    entries["Next Frame"].trigger()
    entries["Next Frame"].trigger()
    assert session.frame == 32
    entries["Loop Region Ends Here"].trigger()
    assert window.timeline.region == (30, 32)
    entries["Last Frame"].trigger()
    assert session.frame == session.clip.n_frames - 1
    entries["Clear Loop Region"].trigger()
    assert window.timeline.region is None
    assert "Alt+[" in window.timeline.region_label.toolTip()


def test_playing_starts_inside_the_region(window):
    window.timeline.set_region((50, 80))
    window.session.set_frame(5)
    window.timeline.set_playing(True)
    assert window.session.frame == 50
    window.timeline.set_playing(False)


def test_a_calibration_t_pose_is_offered_for_trimming(window, qtbot):
    before = window.session.output
    window.open_path(DATA / "cmu_02_01_walk.bvh")  # cgspeed: frame 0 is a T-pose
    wait_output(qtbot, window, previous=before)
    assert window.trim_action.isEnabled()
    assert "T-pose" in window.statusBar().currentMessage()
    n = window.session.clip.n_frames
    first_real = window.session.clip.channels[1].copy()
    window.trim_action.trigger()
    wait_output(qtbot, window)
    assert window.session.clip.n_frames == n - 1
    np.testing.assert_array_equal(window.session.clip.channels[0], first_real)
    assert window.session.dirty and window.isWindowModified()
    window.undo.undo()
    assert window.session.clip.n_frames == n and not window.session.dirty


def test_a_library_of_takes_is_told_where_the_body_jumps(window, qtbot, tmp_path):
    """Three walks one after another: the status bar names the seams once, when the clip's
    contacts arrive, and the contact strip has no stance over a seam."""
    from eqapp.core.motion.bvh import save_bvh

    take = load_bvh(DATA / "cmu_02_01_walk.bvh")
    take = take.with_channels(take.channels[1:])  # without the T-pose frame
    n = take.n_frames
    path = tmp_path / "library.bvh"
    save_bvh(take.with_channels(np.tile(take.channels, (3, 1))), path)
    before = window.session.output
    window.open_path(path)
    wait_output(qtbot, window, previous=before)
    message = window.statusBar().currentMessage()
    assert f"jumps at 2 frame(s) ({n}, {2 * n})" in message
    assert window.session.contacts.cuts == (n, 2 * n)
    # the contact strip marks each seam with a red line between its two frames
    strip = window.timeline.contacts
    strip.repaint()
    image = strip.grab().toImage()
    for cut in (n, 2 * n):
        x = int(strip.frame_x(cut - 0.5))
        colour = QColor(image.pixel(x, strip.height() // 2))
        assert colour.red() > 150 and colour.green() < 90, (cut, colour.getRgb())
    for foot in window.session.contacts.feet:
        assert all(not (s < n <= e) for s, e in window.session.contacts.intervals(foot))
    assert "Split Into Takes" in message and window.split_action.isEnabled()
    # each take written as a clip of its own, to edit alone (Apply Edit to Clips)
    paths = window.split_takes_to(tmp_path / "takes")
    assert [p.name for p in paths] == [f"library_take0{k}.bvh" for k in (1, 2, 3)]
    for written in paths:
        np.testing.assert_allclose(load_bvh(written).channels, take.channels, atol=1e-4)
    window.confirm = lambda *args: False  # asked before replacing them: no
    paths[0].write_text("mine")
    assert window.split_takes_to(tmp_path / "takes") == [] and paths[0].read_text() == "mine"
    window.statusBar().clearMessage()
    window.levels_box.setValue(3)  # decomposed again: not told twice
    window.levels_box.editingFinished.emit()
    qtbot.waitUntil(lambda: window.session.bands == ["A", "D3", "D2", "D1"], timeout=20000)
    wait_output(qtbot, window)
    assert "jumps" not in window.statusBar().currentMessage()


def test_the_sample_walk_has_nothing_to_trim(window):
    assert not window.trim_action.isEnabled()
    assert not window.split_action.isEnabled()  # nor takes to split


def test_a_preset_replaces_the_gains_after_asking(window, qtbot):
    session = window.session
    session.set_selection(["Spine"])
    drag(window.equalizer.sliders["D1"], gain_to_position(2.0))
    asked = []
    window.ask_preset = lambda preset: asked.append(preset.name) or "replace"
    window.apply_preset(_preset(window, "Longer steps"))
    assert asked == ["Longer steps"]
    assert session.gain("Spine", "D1") == 1.0  # replaced, not merged
    assert session.gain("LeftUpLeg", "A") == pytest.approx(1.5)
    window.undo.undo()
    assert session.gain("Spine", "D1") == pytest.approx(2.0, abs=0.01)
    window.ask_preset = lambda preset: "merge"
    window.apply_preset(_preset(window, "Longer steps"))
    assert session.gain("Spine", "D1") == pytest.approx(2.0, abs=0.01)
    assert session.gain("LeftUpLeg", "A") == pytest.approx(1.5)
    window.ask_preset = lambda preset: "cancel"
    count = window.undo.count()
    window.apply_preset(_preset(window, "Longer steps"))
    assert window.undo.count() == count


def test_a_preset_says_which_joints_it_changes(window):
    text = preset_summary(window.session, _preset(window, "Longer steps"))
    assert "LeftUpLeg" in text and "A ×1.5" in text and "Replaces" in text


def test_copy_paste_and_mirror_gains(window, qtbot):
    session = window.session
    session.set_selection(["LeftArm"])
    drag(window.equalizer.sliders["D2"], gain_to_position(0.5))
    window.copy_gains()
    session.set_selection(["Spine", "Neck"])
    window.paste_gains()
    assert session.gain("Spine", "D2") == pytest.approx(0.5, abs=0.01)
    assert session.gain("Neck", "D2") == pytest.approx(0.5, abs=0.01)
    session.set_selection(["LeftArm"])
    window.mirror_gains()
    assert session.gain("RightArm", "D2") == pytest.approx(0.5, abs=0.01)
    window.undo.undo()
    assert session.gain("RightArm", "D2") == 1.0


def test_contact_strip_colours_are_not_the_views_colours():
    views = [tuple(round(255 * c) for c in s.color) for s in (EDITED_STYLE, GHOST_STYLE)]
    for colour in FOOT_COLOURS:
        rgb = np.array(colour.getRgb()[:3])
        assert all(np.abs(rgb - np.array(v)).sum() > 120 for v in views)


def test_a_trim_goes_into_the_recipe_and_comes_back_with_it(window, qtbot, tmp_path):
    from eqapp.core.document.recipe import run_recipe

    before = window.session.output
    window.open_path(DATA / "cmu_02_01_walk.bvh")
    wait_output(qtbot, window, previous=before)
    n = window.session.clip.n_frames
    window.trim_action.trigger()
    wait_output(qtbot, window)
    shown = window.session.output.channels.copy()
    path = tmp_path / "trimmed.json"
    assert window.save_recipe_to(path)
    np.testing.assert_allclose(run_recipe(path).channels, shown, atol=1e-9)  # apply = window
    window.open_path(DATA / "cmu_02_01_walk.bvh")  # the whole clip again
    wait_output(qtbot, window)
    assert window.session.clip.n_frames == n
    assert window.open_recipe(path)
    wait_output(qtbot, window)
    assert window.session.clip.n_frames == n - 1
    assert window.session.state.clip_frames == (1, n - 1)
    np.testing.assert_allclose(window.session.output.channels, shown, atol=1e-9)


def test_the_contact_strip_moves_its_playhead_without_redrawing_the_feet(window, qtbot):
    strip, session = window.timeline.contacts, window.session

    def dark_column(frame: int) -> bool:
        image = strip.grab().toImage()
        x = int(strip.frame_x(frame))
        return QColor(image.pixel(x, strip.height() // 2)).value() < 60

    session.set_frame(40)
    qtbot.waitUntil(lambda: dark_column(40), timeout=3000)
    drawn = strip._cached[3]
    session.set_frame(200)
    qtbot.waitUntil(lambda: dark_column(200), timeout=3000)
    assert not dark_column(40)
    assert strip._cached[3] is drawn  # the feet's intervals were not painted again
    window.timeline.set_region((10, 60))
    qtbot.waitUntil(lambda: strip._cached[3] is not drawn, timeout=3000)  # the region shows


def test_scrubbing_the_bar_clears_the_strips_old_playhead(window, qtbot, monkeypatch):
    """Dragging the scrub bar moves it before the frame changes: the column repainted as the
    playhead leaves is the one it was painted in, not the bar's new value (a line stayed
    behind at every frame scrubbed from)."""
    strip, timeline = window.timeline.contacts, window.timeline
    window.session.set_frame(40)
    strip.repaint()  # the playhead painted at frame 40
    repainted: list = []
    monkeypatch.setattr(strip, "update", lambda *rect: repainted.append(rect))
    timeline.slider.setValue(200)  # as a drag or a click on the bar does
    assert window.session.frame == 200
    columns = {x for (x, _y, w, _h) in repainted for x in range(x, x + w)}
    assert {int(strip.frame_x(40)), int(strip.frame_x(200))} <= columns


def test_the_contact_strip_draws_each_frame_under_the_scrub_bar_handle(window, qtbot):
    """The strip sits under the scrub bar, and a frame's playhead line is where the bar's
    handle is centred at that frame: at the first frame, the last, and between."""
    from PySide6.QtWidgets import QStyle, QStyleOptionSlider

    timeline, session = window.timeline, window.session
    strip, slider = timeline.contacts, timeline.slider
    last = session.clip.n_frames - 1
    for frame in (0, last // 3, last):
        session.set_frame(frame)
        qtbot.waitUntil(lambda f=frame: slider.value() == f, timeout=3000)
        option = QStyleOptionSlider()
        slider.initStyleOption(option)
        handle = slider.style().subControlRect(
            QStyle.ComplexControl.CC_Slider, option, QStyle.SubControl.SC_SliderHandle, slider
        )
        centre = slider.mapTo(timeline, handle.center()).x() + 0.5
        drawn = strip.mapTo(timeline, QPoint(int(strip.frame_x(frame)), 0)).x()
        assert abs(drawn - centre) <= 1.0, (frame, drawn, centre)
        image = strip.grab().toImage()
        x = strip.mapFrom(timeline, QPoint(int(centre), 0)).x()
        dark = [QColor(image.pixel(x + d, strip.height() // 2)).value() < 60 for d in (-1, 0, 1)]
        assert any(dark), frame


def test_reloading_a_trimmed_clip_keeps_the_trim(window, qtbot, tmp_path):
    clip = tmp_path / "walk.bvh"
    shutil.copy(DATA / "cmu_02_01_walk.bvh", clip)
    assert window.open_path(clip)
    wait_output(qtbot, window)
    n = window.session.clip.n_frames
    window.trim_action.trigger()
    wait_output(qtbot, window)
    trimmed = window.session.clip
    window.reload_clip()
    qtbot.waitUntil(lambda: window.session.clip is not trimmed, timeout=10000)
    assert window.session.state.clip_frames == (1, n - 1)
    np.testing.assert_array_equal(window.session.clip.channels, load_bvh(clip).channels[1:])
    wait_output(qtbot, window)


def test_trimmed_texture_and_blend_sources_survive_a_save(window, qtbot, tmp_path):
    """A hand-written recipe's frames on texture and blend sources: the window keeps them,
    saves them, and apply of the saved recipe is what the window shows."""
    import json

    from eqapp.core.document.recipe import read_recipe, run_recipe

    walk, jog = DATA / "cmu_02_01_walk.bvh", DATA / "cmu_unidentified_jog.bvh"
    n_walk, n_jog = load_bvh(walk).n_frames, load_bvh(jog).n_frames
    trims = {"jog": [5, n_jog - 20], "walk_b": [3, n_walk - 8]}
    recipe = {
        "eqapp_recipe": 1,
        "sources": {
            "walk": {"path": str(walk), "frames": [1, n_walk - 1]},
            "jog": {"path": str(jog), "frames": trims["jog"]},
            "walk_b": {"path": str(walk), "frames": trims["walk_b"]},
        },
        "base": "walk",
        "operations": [
            {"op": "texture", "texture": "jog", "joints": ["LeftUpLeg", "RightUpLeg"],
             "weights": {"D1": 1.0, "D2": 0.5}, "warp": "auto"},
            {"op": "blend", "clips": ["walk", "walk_b"], "weights": {"A": [0.5, 0.5]},
             "warp": [[0, 0], [n_walk - 12, n_walk - 12]]},
        ],
    }  # fmt: skip
    path = tmp_path / "hand.json"
    path.write_text(json.dumps(recipe))
    before = window.session.output
    assert window.open_recipe(path)
    shown = wait_output(qtbot, window, previous=before).channels.copy()
    assert window.last_error is None
    np.testing.assert_allclose(shown, run_recipe(path).channels, atol=1e-9)
    saved = tmp_path / "saved.json"
    assert window.save_recipe_to(saved)
    sources = json.loads(saved.read_text())["sources"]
    for name, frames in trims.items():
        assert sources[name]["frames"] == frames
    assert sources[json.loads(saved.read_text())["base"]]["frames"] == [1, n_walk - 1]
    _recipe, clips = read_recipe(saved)
    assert clips["jog"].n_frames == trims["jog"][1] - trims["jog"][0] + 1
    np.testing.assert_allclose(run_recipe(saved).channels, shown, atol=1e-9)


def test_export_of_the_range_writes_the_edit_on_screen_even_while_it_computes(
    active_window, qtbot, tmp_path
):
    """Asked at once after a drag (the worker still on it; a long clip's shown result keeps
    only its points meanwhile), the export computes the state on screen, as a save does."""
    window = active_window
    window.timeline.set_region((5, 54))
    drag(window.equalizer.sliders["A"], gain_to_position(1.7))
    out = tmp_path / "now.bvh"
    assert window.export_range_to(out)
    expected = wait_output(qtbot, window)
    saved = load_bvh(out)
    assert saved.n_frames == 50
    np.testing.assert_allclose(saved.channels, expected.channels[5:55], atol=1e-4)
    assert not np.allclose(saved.channels, window.session.clip.channels[5:55], atol=1e-2)
