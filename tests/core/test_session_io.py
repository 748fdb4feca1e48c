"""Recipes into and out of the session, the autosave's edit records, and source stamps."""

from __future__ import annotations

import hashlib
import json
import shutil

import numpy as np
import pytest

from eqapp.core.document.recipe import RecipeError, run_recipe
from eqapp.core.document.session import Session
from eqapp.core.document.session_io import (
    edit_record,
    recipe_of,
    recipe_state,
    state_from_record,
)
from eqapp.core.document.sources import (
    SourceChangedWarning,
    source_change,
    stamp_file,
)
from eqapp.core.document.state import Equalize

WALK = "cmu_02_01_walk"


@pytest.fixture
def walk(tmp_path, clip):
    path = tmp_path / "walk.bvh"
    shutil.copy(clip(WALK), path)
    return path


@pytest.fixture
def session(walk):
    s = Session(sync=True)
    s.set_state(s.load(walk), saved=True)
    return s


def edit(session):
    session.set_state(session.with_all_gains({"LeftLeg": {"A": 1.5}}, {"D1": 0.5}))
    session.set_state(session.with_decomposition(wavelet="db2"))
    session.set_state(session.with_flags(muted=frozenset({"D2"})))


def test_a_saved_recipe_replays_what_the_session_shows(session, tmp_path):
    edit(session)
    path = tmp_path / "sub" / "edit.json"
    path.parent.mkdir()
    recipe = session.to_recipe(path)
    assert recipe["sources"]["clip"]["path"] == "../walk.bvh"
    path.write_text(json.dumps(recipe))
    replayed = run_recipe(path)
    np.testing.assert_allclose(replayed.channels, session.output.channels, atol=1e-9)


def test_mute_is_baked_into_the_recipe(session):
    edit(session)
    op = session.to_recipe()["operations"][0]
    assert op["gains"] == {"LeftLeg": {"A": 1.5, "D2": 0.0}, "*": {"D2": 0.0}}
    assert op["root_gains"] == {"D1": 0.5, "D2": 0.0}


def test_recipe_state_reads_back_the_edit(session, tmp_path):
    session.set_state(session.with_all_gains({"LeftLeg": {"A": 1.5}}, {"D1": 0.5}))
    path = tmp_path / "edit.json"
    path.write_text(json.dumps(session.to_recipe(path)))
    state, changes = recipe_state(Session(sync=True), path)
    assert changes == []
    assert state.equalize == session.state.equalize
    assert state.decomposition == session.state.decomposition
    assert state.clip_stamp == stamp_file(session.clip_path)


def test_star_gains_expand_to_every_joint(session, walk, tmp_path):
    recipe = {
        "eqapp_recipe": 1,
        "sources": {"w": {"path": str(walk)}},
        "base": "w",
        "operations": [{"op": "equalize", "gains": {"*": {"D1": 0.5}, "Hips": {"D1": 2.0}}}],
    }
    path = tmp_path / "star.json"
    path.write_text(json.dumps(recipe))
    state, _ = recipe_state(session, path)
    assert state.equalize.gain("Hips", "D1") == 2.0 and state.equalize.gain("Spine", "D1") == 0.5


def test_a_texture_recipe_opens_as_a_stack(session, clip, tmp_path):
    recipe = {
        "eqapp_recipe": 1,
        "sources": {"a": {"path": str(clip(WALK))}, "b": {"path": str(clip(WALK))}},
        "base": "a",
        "operations": [{"op": "texture", "texture": "b", "joints": ["Hips"], "weights": {"D1": 1}}],
    }
    path = tmp_path / "t.json"
    path.write_text(json.dumps(recipe))
    state, _ = recipe_state(session, path)
    assert [op.op for op in state.operations] == ["texture"]
    assert [s.name for s in state.sources] == ["b"]


def test_a_trimmed_texture_source_keeps_its_frames_in_the_recipe_and_the_record(
    session, walk, tmp_path
):
    recipe = {
        "eqapp_recipe": 1,
        "sources": {"a": {"path": str(walk)}, "b": {"path": str(walk), "frames": [4, 300]}},
        "base": "a",
        "operations": [{"op": "texture", "texture": "b", "joints": ["Hips"], "weights": {"D1": 1}}],
    }
    path = tmp_path / "t.json"
    path.write_text(json.dumps(recipe))
    state, _ = recipe_state(session, path)
    (source,) = state.sources
    assert source.frames == (4, 300) and source.motion.n_frames == 297
    assert recipe_of(state, [], path)["sources"]["b"]["frames"] == [4, 300]
    base = session.with_clip(session.clip, session.clip_path)
    again = state_from_record(base, json.loads(json.dumps(edit_record(state))))
    (source,) = again.sources
    assert source.frames == (4, 300)
    np.testing.assert_array_equal(source.motion.channels, state.sources[0].motion.channels)


def test_a_changed_source_is_named_by_the_window_and_warned_on_replay(session, walk, tmp_path):
    path = tmp_path / "edit.json"
    path.write_text(json.dumps(session.to_recipe(path)))
    text = walk.read_text()
    walk.write_text(text.replace("Frames: 344", "Frames: 343", 1).rsplit("\n", 2)[0] + "\n")
    _, changes = recipe_state(Session(sync=True), path)
    assert len(changes) == 1 and "walk.bvh changed since the recipe was saved" in changes[0]
    with pytest.warns(SourceChangedWarning, match="walk.bvh changed"):
        run_recipe(path)


def test_same_size_other_content_is_a_change(walk):
    stamp = stamp_file(walk)
    assert stamp.sha256 == hashlib.sha256(walk.read_bytes()).hexdigest()
    assert stamp.size == walk.stat().st_size
    spec = {"size": stamp.size, "sha256": stamp.sha256}
    assert source_change(walk, spec) is None
    data = bytearray(walk.read_bytes())
    data[-3] = ord("7") if data[-3] != ord("7") else ord("8")
    walk.write_bytes(bytes(data))
    assert "same size, other content" in source_change(walk, spec)
    walk.unlink()
    assert "cannot be read" in source_change(walk, spec)
    assert source_change(walk, {}) is None  # a hand-written recipe records nothing


@pytest.mark.parametrize(
    ("key", "value"), [("size", "12"), ("size", -1), ("sha256", "abc"), ("sha256", 5)]
)
def test_a_malformed_stamp_is_a_recipe_error_naming_the_key(walk, tmp_path, key, value):
    recipe = {"eqapp_recipe": 1, "sources": {"w": {"path": str(walk), key: value}}, "base": "w"}
    with pytest.raises(RecipeError, match=rf"sources\.w\.{key}"):
        run_recipe(recipe)


def test_edit_records_round_trip_through_json(session):
    edit(session)
    record = json.loads(json.dumps(edit_record(session.state)))
    base = session.with_clip(session.clip, session.clip_path)
    state = state_from_record(base, record)
    assert state.edit_key() == session.state.edit_key()
    assert state.equalize == Equalize.of({"LeftLeg": {"A": 1.5}}, {"D1": 0.5})


def test_recipe_of_needs_a_file(session):
    state = session.with_clip(session.clip, None)
    with pytest.raises(ValueError, match="no file yet"):
        recipe_of(state, session.bands)


# -- trim: the file's frames a session keeps ------------------------------------------------


def trim_first(session):
    """What the window's Trim does: drop frame 0 (the cgspeed T-pose) of the opened file."""
    from dataclasses import replace

    state = session.state
    n = state.clip.n_frames
    trimmed = state.clip.with_channels(state.clip.channels[1:])
    session.set_state(replace(state, clip=trimmed, clip_frames=(1, n - 1)))


def test_a_trimmed_clip_is_recorded_and_apply_replays_it(session, walk, tmp_path):
    file_frames = session.clip.channels.copy()
    trim_first(session)
    edit(session)
    path = tmp_path / "trimmed.json"
    recipe = session.to_recipe(path)
    assert recipe["sources"]["clip"]["frames"] == [1, len(file_frames) - 1]
    path.write_text(json.dumps(recipe))
    replayed = run_recipe(path)
    assert replayed.n_frames == len(file_frames) - 1
    np.testing.assert_allclose(replayed.channels, session.output.channels, atol=1e-9)


def test_opening_a_trimmed_recipe_restores_the_trim(session, walk, tmp_path):
    first_real = session.clip.channels[1].copy()
    trim_first(session)
    edit(session)
    path = tmp_path / "trimmed.json"
    path.write_text(json.dumps(session.to_recipe(path)))
    fresh = Session(sync=True)
    state, changes = recipe_state(fresh, path)
    assert changes == []
    assert state.clip_frames == session.state.clip_frames
    np.testing.assert_array_equal(state.clip.channels[0], first_real)
    fresh.set_state(state, saved=True)
    assert fresh.state.edit_key()[:3] == session.state.edit_key()[:3]  # path, length, frames
    np.testing.assert_allclose(fresh.output.channels, session.output.channels, atol=1e-9)


def test_an_untrimmed_recipe_names_no_frames(session, tmp_path):
    assert "frames" not in session.to_recipe(tmp_path / "r.json")["sources"]["clip"]


def test_the_trim_is_an_edit_and_survives_the_autosave_record(session):
    base = session.state
    trim_first(session)
    assert session.dirty
    again = state_from_record(base, json.loads(json.dumps(edit_record(session.state))))
    assert again.clip_frames == session.state.clip_frames
    np.testing.assert_array_equal(again.clip.channels, session.clip.channels)


@pytest.mark.parametrize("frames", [[5, 2], [0, 10**6], [-1, 3], [1], "1-3", [1.0, 3]])
def test_bad_source_frames_name_the_key(walk, tmp_path, frames):
    recipe = {"eqapp_recipe": 1, "sources": {"clip": {"path": str(walk), "frames": frames}}}
    recipe["base"] = "clip"
    with pytest.raises(RecipeError, match=r"^sources\.clip\.frames: must be \[first, last\]"):
        run_recipe(recipe)
