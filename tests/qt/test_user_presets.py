"""The animator's own presets: the gains on screen saved under a name, listed in the Presets
menu from then on, and laid on another clip (another rig, another frame rate) by its groups
and frequencies; a preset file from anywhere opens, and a bad one is one clear line."""

from __future__ import annotations

import json
import math

import pytest

from eqapp.core.motion.bvh import save_bvh
from eqapp.core.motion.roles import joint_groups
from eqapp.qt.presets import preset_summary
from tests.qt.conftest import wait_output
from tests.zoo.rigs import build_rig


def _names_in_menu(window) -> list[str]:
    window.presets.menu.aboutToShow.emit()
    return [a.text() for a in window.presets.menu.actions()]


def test_gains_saved_as_a_preset_are_listed_and_fit_another_rig(window, qtbot, tmp_path):
    session = window.session
    legs = joint_groups(session.clip)["legs"]
    gains = {j: {"A": 1.5} for j in legs}
    session.set_state(session.with_all_gains(gains))
    wait_output(qtbot, window, session.output)
    window.presets.ask_name = lambda: "Big strides"
    window.presets.save()
    assert "Big strides" in window.statusBar().currentMessage()
    saved = json.loads(next((tmp_path / "presets").glob("*.json")).read_text())
    assert saved["gains"] == {"legs": {"A": 1.5}} and saved["fps"] == pytest.approx(120, 1e-3)
    assert "Big strides" in _names_in_menu(window)

    rig = build_rig("cmu_02_01_walk", "rigify_m_24").motion  # DEF-thigh.L …, metres, 24 fps
    path = tmp_path / "rigify.bvh"
    save_bvh(rig, path)
    assert window.open_path(path)
    wait_output(qtbot, window)
    preset = next(p for a, p in window.preset_actions if a.text() == "Big strides")
    window.apply_preset(preset)
    legs = joint_groups(session.clip)["legs"]
    assert set(session.gains) == set(legs) and "DEF-thigh.L" in legs
    # 24 fps's D2 (3–6 Hz) holds 3–3.75 Hz of the 120 fps A: a share of its ×1.5 as well
    assert all(session.gains[j]["A"] == 1.5 for j in legs)
    assert all(1.0 < session.gains[j]["D2"] < 1.5 for j in legs)


def _listed(window, name: str):
    _names_in_menu(window)
    return next(p for a, p in window.preset_actions if a.text() == name)


def test_a_preset_name_taken_is_replaced_only_when_the_animator_says_so(window, qtbot):
    session = window.session
    session.set_state(session.with_all_gains({"Spine": {"D1": 2.0}}))
    window.presets.ask_name = lambda: "Mine"
    window.presets.save()
    session.set_state(session.with_all_gains({"Spine": {"D1": 0.5}}))
    window.confirm = lambda *args: False
    window.presets.save()
    assert _listed(window, "Mine").gains == {"Spine": {"D1": 2.0}}
    window.confirm = lambda *args: True
    window.presets.save()
    assert _listed(window, "Mine").gains == {"Spine": {"D1": 0.5}}
    assert _names_in_menu(window).count("Mine") == 1


def test_nothing_to_save_and_a_bad_preset_file_are_one_line_each(window, tmp_path, monkeypatch):
    window.presets.ask_name = lambda: "Empty"
    window.presets.save()
    assert "no joint has a gain" in window.last_error
    bad = tmp_path / "bad.json"
    bad.write_text('{"name": "x", "gains": {"legs": {"Q": 2}}}')
    monkeypatch.setattr("eqapp.qt.file_dialogs.open_path", lambda *args: str(bad))
    window.presets.open()
    assert "gains.legs.Q: a band is A or D1" in window.last_error
    assert "\n" not in window.last_error


def test_a_preset_naming_joints_of_another_rig_applies_the_rest_and_says_so(
    window, tmp_path, monkeypatch
):
    path = tmp_path / "theirs.json"
    path.write_text(
        json.dumps({"name": "Theirs", "gains": {"thighs": {"A": 1.4}, "DEF-jaw": {"A": 2}}})
    )
    monkeypatch.setattr("eqapp.qt.file_dialogs.open_path", lambda *args: str(path))
    window.presets.open()
    assert window.session.gains == {"LeftUpLeg": {"A": 1.4}, "RightUpLeg": {"A": 1.4}}
    assert "1 joint not in this clip, left out (DEF-jaw)" in window.statusBar().currentMessage()


def test_a_preset_file_dropped_on_the_window_is_applied_to_the_clip_on_screen(window, tmp_path):
    path = tmp_path / "strides.json"
    path.write_text(json.dumps({"name": "Strides", "fps": 120, "gains": {"knees": {"A": 1.7}}}))
    clip = window.session.clip
    asked = []
    window.ask_save = lambda doing: asked.append(doing)
    assert window.open_path(path, ask=True, background=True)
    assert window.session.clip is clip and not asked  # the clip stays; nothing to discard
    assert window.session.gains == {"LeftLeg": {"A": 1.7}, "RightLeg": {"A": 1.7}}
    recipe = tmp_path / "recipe.json"
    recipe.write_text(json.dumps({"eqapp_recipe": 1, "gains": {}}))
    window.open_path(recipe)  # a recipe is still read as one: its own error
    assert "gains: unknown key 'gains'; expected one of base" in window.last_error


def test_two_names_that_make_one_file_name_ask_before_one_replaces_the_other(window):
    session = window.session
    session.set_state(session.with_all_gains({"Spine": {"D1": 2.0}}))
    window.presets.ask_name = lambda: "walk/run"
    window.presets.save()
    asked = []
    window.confirm = lambda *args: asked.append(args) or False
    window.presets.ask_name = lambda: "walk_run"  # the same file name: walk_run.json
    window.presets.save()
    assert asked and "walk_run.json" in asked[0][1]
    assert _listed(window, "walk/run").gains == {"Spine": {"D1": 2.0}}  # kept, not replaced
    assert "walk_run" not in _names_in_menu(window)


def test_a_saved_preset_is_removed_only_when_the_animator_says_so(window, tmp_path):
    session = window.session
    session.set_state(session.with_all_gains({"Spine": {"D1": 2.0}}))
    window.presets.ask_name = lambda: "Gone soon"
    window.presets.save()
    _names_in_menu(window)
    (remove,) = window.presets.remove_menu.actions()
    assert remove.text() == "Gone soon" and window.presets.remove_menu.isEnabled()
    window.confirm = lambda *args: False
    remove.trigger()
    assert "Gone soon" in _names_in_menu(window)
    window.confirm = lambda *args: True
    window.presets.remove_menu.actions()[0].trigger()
    assert "Gone soon" not in _names_in_menu(window)
    assert not list((tmp_path / "presets").glob("*.json"))
    assert not window.presets.remove_menu.isEnabled()


def test_root_travel_gains_are_part_of_a_saved_preset_and_carried_by_frequency(
    window, qtbot, tmp_path
):
    session = window.session  # the 120 fps sample: A (below 3.75 Hz), D4 (3.75–7.5 Hz)..D1
    session.set_state(session.with_all_gains({}, {"A": 1.6, "D4": 2.0}))
    window.presets.ask_name = lambda: "Travel far"
    window.presets.save()
    saved = json.loads(next((tmp_path / "presets").glob("*.json")).read_text())
    assert saved["gains"] == {} and saved["root_gains"] == {"A": 1.6, "D4": 2.0}
    assert "not part" not in window.statusBar().currentMessage()

    rig = build_rig("cmu_02_01_walk", "rigify_m_24").motion
    save_bvh(rig, tmp_path / "rigify.bvh")
    assert window.open_path(tmp_path / "rigify.bvh")
    wait_output(qtbot, window)
    preset = _listed(window, "Travel far")
    assert "Root travel: A ×1.6" in preset_summary(session, preset)
    window.apply_preset(preset)
    root = session.state.equalize.root_dict()
    # at 24 fps A is 0–3 Hz, D2 3–6 Hz (the 120 fps A and D4, by octaves), D1 6–12 Hz
    a_share = math.log2(3.75 / 3) / math.log2(2)
    assert root["A"] == 1.6 and set(root) == {"A", "D2", "D1"}
    assert root["D2"] == pytest.approx(a_share * 1.6 + (1 - a_share) * 2.0)
    assert root["D1"] == pytest.approx(math.log2(7.5 / 6) * 2.0 + (1 - math.log2(7.5 / 6)))
    assert session.gains == {} and session.selected.root_travel  # the sliders read it


def test_about_names_the_version_and_where_the_animators_files_are(window, tmp_path):
    from eqapp import __version__

    help_menu = next(a.menu() for a in window.menuBar().actions() if a.text() == "&Help")
    assert "&About eqapp" in [a.text() for a in help_menu.actions()]
    text = window.about_text()
    assert f"eqapp {__version__}" in text and str(tmp_path / "presets") in text
