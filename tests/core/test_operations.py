"""The operation stack: the window's result equals `eqapp apply`'s, edits are states, the
preparations are cached so a weight change is one weighted sum."""

from __future__ import annotations

import json

import numpy as np
import pytest

from eqapp.core.document import stack
from eqapp.core.document.operations import BASE, Blend, Texture
from eqapp.core.document.recipe import run_recipe
from eqapp.core.document.session import Session
from eqapp.core.document.session_io import edit_record, recipe_state, state_from_record
from eqapp.core.document.state import Equalize

WALK, JOG = "cmu_02_01_walk", "cmu_unidentified_jog"


def _write(tmp_path, recipe, name="r.json"):
    path = tmp_path / name
    path.write_text(json.dumps(recipe))
    return path


@pytest.fixture
def texture_recipe(clip, tmp_path):
    return _write(tmp_path, {
        "eqapp_recipe": 1,
        "sources": {"walk": {"path": str(clip(WALK))}, "jog": {"path": str(clip(JOG))}},
        "base": "walk",
        "operations": [
            {"op": "equalize", "gains": {"LeftUpLeg": {"A": 1.4}, "*": {"D1": 0.8}}},
            {"op": "texture", "texture": "jog", "joints": ["Hips", "LeftUpLeg", "RightUpLeg"],
             "weights": {"D1": 1.0, "D2": 0.7, "D3": 0.5}, "warp": "auto"},
        ],
    })  # fmt: skip


@pytest.fixture
def blend_recipe(clip, tmp_path):
    return _write(tmp_path, {
        "eqapp_recipe": 1,
        "sources": {"walk": {"path": str(clip(WALK))}, "jog": {"path": str(clip(JOG))}},
        "base": "walk",
        "decomposition": {"levels": 3},
        "operations": [
            {"op": "equalize", "gains": {"Hips": {"D1": 1.5}}, "root_gains": {"A": 1.0}},
            {"op": "blend", "clips": ["walk", "jog"],
             "weights": {"A": [0.7, 0.3], "D1": [-0.2, 1.2], "D3": [0.5, 0.5]},
             "warp": [[0, 0], [120, 100], [300, 260]]},
        ],
    })  # fmt: skip


@pytest.fixture
def cross_rig_recipe(clip, tmp_path):
    """A texture and a blend of a CMU walk with an Xsens jog (Z-up, metres, 60 fps)."""
    from eqapp.core.motion.bvh import save_bvh
    from tests.zoo.rigs import build_rig

    save_bvh(build_rig(JOG, "xsens_m_60").motion, tmp_path / "xsens_jog.bvh")
    return _write(tmp_path, {
        "eqapp_recipe": 1,
        "sources": {"walk": {"path": str(clip(WALK))}, "jog": {"path": "xsens_jog.bvh"}},
        "base": "walk",
        "operations": [
            {"op": "equalize", "gains": {"LeftUpLeg": {"A": 1.3}}},
            {"op": "texture", "texture": "jog", "joints": ["Hips", "LeftUpLeg", "RightLeg"],
             "weights": {"D1": 1.0, "D2": 0.7}, "warp": "auto"},
            {"op": "blend", "clips": ["walk", "jog"], "weights": {"A": [0.6, 0.4]},
             "warp": [[0, 0], [120, 50], [300, 130]]},
        ],
    })  # fmt: skip


def _opened(path) -> Session:
    session = Session(sync=True)
    state, _ = recipe_state(session, path)
    session.set_state(state, saved=True)
    return session


@pytest.mark.parametrize("recipe", ["texture_recipe", "blend_recipe", "cross_rig_recipe"])
def test_the_window_computes_what_eqapp_apply_computes(recipe, request, tmp_path):
    path = request.getfixturevalue(recipe)
    session = _opened(path)
    expected = run_recipe(path).channels
    np.testing.assert_allclose(session.output.channels, expected, rtol=0, atol=1e-9)
    assert not np.allclose(expected, session.clip.channels, atol=1e-3)  # the edit did something
    # and the recipe the window saves replays to the same clip
    saved = tmp_path / "saved.json"
    saved.write_text(json.dumps(session.to_recipe(saved)))
    np.testing.assert_allclose(run_recipe(saved).channels, expected, rtol=0, atol=1e-9)


def test_recipe_operations_become_stack_values(texture_recipe):
    state, _ = recipe_state(Session(sync=True), texture_recipe)
    eq, tex = state.operations
    assert eq.gain("LeftUpLeg", "A") == 1.4 and eq.gain("Spine", "D1") == 0.8
    assert eq.root_gain("D1") == 0.8  # the root travel follows the root joint, as in apply
    assert tex == Texture("jog", ("Hips", "LeftUpLeg", "RightUpLeg"),
                          (("D1", 1.0), ("D2", 0.7), ("D3", 0.5)), "auto")  # fmt: skip
    assert [s.name for s in state.sources] == ["jog"]


def test_a_disabled_operation_is_skipped_and_kept_in_the_recipe(texture_recipe, tmp_path):
    session = _opened(texture_recipe)
    session.set_state(stack.with_enabled(session.state, 1, False))
    only_eq = run_recipe(texture_recipe)  # both on
    assert not np.allclose(session.output.channels, only_eq.channels, atol=1e-6)
    saved = tmp_path / "off.json"
    recipe = session.to_recipe(saved)
    assert recipe["operations"][1]["enabled"] is False
    saved.write_text(json.dumps(recipe))
    np.testing.assert_allclose(run_recipe(saved).channels, session.output.channels, atol=1e-9)
    reopened = _opened(saved)
    assert reopened.state.operations[1].enabled is False


def test_stack_edits_are_new_states(texture_recipe):
    state, _ = recipe_state(Session(sync=True), texture_recipe)
    moved = stack.with_moved(state, 1, 0)
    assert [op.op for op in moved.operations] == ["texture", "equalize"] and moved.active == 0
    assert [op.op for op in state.operations] == ["equalize", "texture"]  # untouched
    added = stack.with_operation(moved, Blend.of([BASE], {}), at=None)
    assert [op.op for op in added.operations] == ["texture", "blend", "equalize"]
    assert added.active == 1
    gone = stack.without_operation(added, 0)
    assert [op.op for op in gone.operations] == ["blend", "equalize"]
    assert gone.sources == ()  # nothing reads the jog any more
    assert gone.active == 0


def test_reordering_changes_the_result(texture_recipe):
    session = _opened(texture_recipe)
    before = session.output.channels
    session.set_state(stack.with_moved(session.state, 1, 0))
    assert session.output.channels.shape == before.shape
    assert not np.allclose(session.output.channels, before, atol=1e-9)


def test_a_weight_change_reuses_the_preparation(texture_recipe, monkeypatch):
    from eqapp.core.edit import texture, warp

    session = _opened(texture_recipe)
    calls, align = [], warp.alignment
    counted = lambda *a: calls.append(1) or align(*a)  # noqa: E731
    monkeypatch.setattr(texture, "alignment", counted)
    monkeypatch.setattr(warp, "alignment", counted)  # the stack aligns for the texture too
    tex = session.state.operations[1]
    for w in (0.2, 0.4, 0.9):
        session.set_state(stack.with_replaced(session.state, 1, tex.with_weight("D1", w)))
    assert calls == []  # aligned (and DTW'd) once, at open
    one = tex.with_weight("D1", 0.9)
    expected = _run_state(session, stack.with_replaced(session.state, 1, one))
    np.testing.assert_allclose(session.output.channels, expected, atol=1e-9)
    calls.clear()  # run_recipe aligned once more
    # a gain change upstream prepares the texture anew (its input changed)
    eq = session.state.operations[0].with_gain(["Spine"], "A", 1.2, False)
    session.set_state(stack.with_replaced(session.state, 0, eq))
    assert calls == [1]


@pytest.mark.parametrize("recipe", ["texture_recipe", "blend_recipe"])
def test_a_weight_drag_ends_where_eqapp_apply_is(recipe, request):
    """Every step of a drag goes through the incremental engines; the last result, and one
    halfway, equal a whole run of the same recipe."""
    session = _opened(request.getfixturevalue(recipe))
    op = session.state.operations[1]
    for k, w in enumerate(np.linspace(0.1, 0.9, 6)):
        changed = op.with_weight("D1", w) if isinstance(op, Texture) else op.with_weight("A", 0, w)
        session.set_state(stack.with_replaced(session.state, 1, changed))
        if k in (2, 5):
            expected = _run_state(session, session.state)
            np.testing.assert_allclose(session.output.channels, expected, rtol=0, atol=1e-9)


def _run_state(session, state):
    from eqapp.core.document.session_io import recipe_of

    return run_recipe(recipe_of(state, session.bands)).channels


def test_solo_an_operation_shows_only_its_step(texture_recipe):
    session = _opened(texture_recipe)
    session.set_solo_operation(0)
    only_eq = stack.with_enabled(session.state, 1, False)
    np.testing.assert_allclose(session.output.channels, _run_state(session, only_eq), atol=1e-9)
    session.set_solo_operation(None)
    np.testing.assert_allclose(session.output.channels, run_recipe(texture_recipe).channels,
                               atol=1e-9)  # fmt: skip


def test_mute_acts_on_the_edited_equalize_only(texture_recipe):
    session = _opened(texture_recipe)
    session.set_state(session.with_flags(muted=frozenset({"D1"})))
    recipe = session.to_recipe()
    assert recipe["operations"][0]["gains"]["*"]["D1"] == 0.0
    np.testing.assert_allclose(session.output.channels, run_recipe(recipe).channels, atol=1e-9)


def test_blend_weights_keep_the_sum_rule():
    blend = Blend.of([BASE, "jog", "run"], {})
    b = blend.with_weight("A", 0, 0.5)
    assert b.row("A") == (0.5, 0.0, 0.5) and b.row_valid("A")
    c = b.with_weight("A", 2, 1.5)  # the last moved: the first follows
    assert c.row("A") == pytest.approx((-0.5, 0.0, 1.5))
    d = b.with_weight("A", 1, 1.5)  # the follower (last) would leave the range: stops
    assert d.row("A") == pytest.approx((0.5, 1.0, -0.5)) and d.row_valid("A")
    bad = b.with_row("D1", [0.2, 0.2, 0.2])
    assert not bad.row_valid("D1")
    assert bad.normalised("D1").row("D1") == pytest.approx((1 / 3, 1 / 3, 1 / 3))


def test_edit_records_keep_the_stack(texture_recipe):
    session = _opened(texture_recipe)
    record = json.loads(json.dumps(edit_record(session.state)))
    base = session.with_clip(session.clip, session.clip_path)
    state = state_from_record(base, record)
    assert state.operations == session.state.operations
    assert [s.path for s in state.sources] == [s.path for s in session.state.sources]


def test_the_first_equalize_is_created_when_a_stack_has_none(texture_recipe):
    state, _ = recipe_state(Session(sync=True), texture_recipe)
    tex_only = stack.without_operation(stack.with_active(state, 1), 0)
    assert tex_only.equalize == Equalize() and tex_only.equalize_index() is None
    edited = tex_only.with_equalize(Equalize.of({"Hips": {"A": 2.0}}))
    assert [op.op for op in edited.operations] == ["equalize", "texture"]


@pytest.fixture
def texture_blend_recipe(clip, tmp_path):
    """A texture followed by a blend that reads the textured clip as its reference."""
    return _write(tmp_path, {
        "eqapp_recipe": 1,
        "sources": {"walk": {"path": str(clip(WALK))}, "jog": {"path": str(clip(JOG))}},
        "base": "walk",
        "operations": [
            {"op": "texture", "texture": "jog", "joints": ["Hips", "LeftUpLeg", "LeftLeg"],
             "weights": {"D1": 0.5, "A": 0.3}, "warp": "auto"},
            {"op": "blend", "clips": ["walk", "jog"],
             "weights": {"A": [0.6, 0.4], "D2": [1.2, -0.2]},
             "warp": [[0, 0], [120, 100], [300, 260]]},
        ],
    })  # fmt: skip


def test_a_texture_step_before_a_blend_derives_the_blend(texture_blend_recipe, monkeypatch):
    """A texture weight step changes a few joints of the blend's reference: the blend is
    derived from its last preparation (not aligned and decomposed again), and every step —
    the blend's own weights moved between, a step back — equals a whole run to 1e-9."""
    from eqapp.core.edit import blend, warp

    session = _opened(texture_blend_recipe)
    calls = []
    monkeypatch.setattr(blend, "alignment", lambda *a: calls.append(1) or warp.alignment(*a))
    tex = session.state.operations[0]
    steps = [("tex", 0.7), ("tex", 0.9), ("blend", 0.3), ("tex", 1.2), ("tex", 0.7)]
    for kind, w in steps:
        ops = session.state.operations
        changed = tex.with_weight("D1", w) if kind == "tex" else ops[1].with_weight("A", 0, w)
        session.set_state(stack.with_replaced(session.state, 0 if kind == "tex" else 1, changed))
        calls_now = list(calls)
        expected = _run_state(session, session.state)
        calls.clear()
        assert calls_now == []  # the blend was never aligned again
        np.testing.assert_allclose(session.output.channels, expected, rtol=0, atol=1e-9)
    assert not np.allclose(session.output.channels, session.clip.channels, atol=1e-3)


def test_a_blend_with_an_auto_warp_is_prepared_again(texture_blend_recipe, monkeypatch):
    """Its alignment depends on every pose of the reference: no derivation, same result."""
    recipe = json.loads(texture_blend_recipe.read_text())
    recipe["operations"][1]["warp"] = "auto"
    texture_blend_recipe.write_text(json.dumps(recipe))
    session = _opened(texture_blend_recipe)
    tex = session.state.operations[0]
    session.set_state(stack.with_replaced(session.state, 0, tex.with_weight("D1", 0.9)))
    expected = _run_state(session, session.state)
    np.testing.assert_allclose(session.output.channels, expected, rtol=0, atol=1e-9)


def test_a_texture_without_joints_knows_its_warp_for_the_ghost(texture_recipe):
    """The ghost of an "auto" warped texture clip plays warped before any joint is chosen."""
    from eqapp.core.edit.warp import alignment

    session = _opened(texture_recipe)
    tex = session.state.operations[1]
    session.set_state(stack.with_replaced(session.state, 1, Texture(tex.texture, (), (), "auto")))
    source = session.state.sources[0]
    times = session.stack_cache.times(source.motion, "auto")
    assert times is not None
    expected = alignment(_equalized(session), source.motion, "auto")[1]  # the texture's input
    np.testing.assert_allclose(times, expected, atol=1e-9)
    assert np.abs(times - np.arange(len(times))).max() > 2  # DTW moved it: not the same frame


def _equalized(session):
    """The stack's first operation's result (the texture's input)."""
    from dataclasses import replace

    from eqapp.core.document.session_io import recipe_of

    ops = stack.solo_of(session.state.operations, 0)
    return run_recipe(recipe_of(replace(session.state, operations=ops), session.bands))


def test_an_equalize_before_a_blend_with_another_rig_is_what_apply_computes(
    cross_rig_recipe, monkeypatch
):
    """Each gain step before the blend derives the blend (the jog carried by the unedited
    walk's motion) instead of preparing it again: the result is the recipe's, step after step."""
    from eqapp.core.edit.blend import BlendMix

    session = _opened(cross_rig_recipe)
    prepared = []
    real_init = BlendMix.__init__
    monkeypatch.setattr(
        BlendMix, "__init__", lambda self, *a, **k: prepared.append(1) or real_init(self, *a, **k)
    )
    for k, gain in enumerate((1.1, 0.8, 1.6)):
        op = session.state.operations[0].with_gain(["LeftLeg"], "A", gain, root=False)
        session.set_state(stack.with_replaced(session.state, 0, op))
        if k != 1:
            made = len(prepared)
            expected = _run_state(session, session.state)
            np.testing.assert_allclose(session.output.channels, expected, rtol=0, atol=1e-9)
            del prepared[made:]  # the recipe's own blend
    assert not prepared
