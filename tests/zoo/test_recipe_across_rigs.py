"""One recipe, made on the canonical CMU clip, run by the batch on every zoo rig: its joint
names reach each rig by role, and each rig's output is the canonical output re-expressed."""

from __future__ import annotations

import numpy as np
import pytest

from eqapp.batch.task import edit_clip
from eqapp.core.document.carry import carried
from eqapp.core.document.recipe import load_recipe
from eqapp.core.motion.bvh import format_bvh, parse_bvh, save_bvh

from . import compare
from .rigs import RECIPES, build_rig, canonical, zoo_rigs
from .test_invariance import EDITABLE

CLIP = "cmu_02_01_walk"
LEGS = ("LeftUpLeg", "RightUpLeg", "LeftLeg", "RightLeg")


@pytest.fixture(scope="module")
def recipe(tmp_path_factory):
    folder = tmp_path_factory.mktemp("recipe")
    save_bvh(canonical(CLIP), folder / "walk.bvh")
    raw = {
        "eqapp_recipe": 1,
        "sources": {"walk": {"path": "walk.bvh"}},
        "base": "walk",
        "operations": [{"op": "equalize", "gains": {j: {"A": 1.5} for j in LEGS}}],
        "rectify": {"enabled": True},
    }
    return load_recipe(raw, base_dir=folder)


def _output(recipe, motion, named_for=None):
    data = format_bvh(motion).encode("utf-8")
    result = edit_clip(recipe, {}, "clip.bvh", data, named_for)
    assert result["status"] == "ok"
    return parse_bvh(result["output"], "out.bvh")


@pytest.fixture(scope="module")
def canonical_output(recipe):
    return _output(recipe, canonical(CLIP))


RIGS = [r for c, r in EDITABLE if c == CLIP]


@pytest.mark.parametrize("name", RIGS)
def test_the_batch_runs_a_cmu_recipe_on_every_rig(recipe, canonical_output, name):
    rig = next(r for r in zoo_rigs(CLIP) if r.name == f"{CLIP}/{name}")
    out = _output(recipe, rig.motion, named_for=canonical(CLIP))
    assert compare.position_error(rig, out, canonical_output) < 1e-3


def test_names_the_clip_has_are_kept_and_a_joint_without_a_match_is_reported(recipe):
    canon = canonical(CLIP)
    assert carried(recipe, canon, canon) is recipe  # the same rig: nothing renamed
    odd = {**recipe, "operations": [{"op": "equalize", "gains": {"NoSuchJoint": {"A": 2.0}}}]}
    rig = next(r for r in zoo_rigs(CLIP) if r.name.endswith("/unreal_z_cm"))
    kept = carried(odd, canon, rig.motion)
    assert kept["operations"][0]["gains"] == {"NoSuchJoint": {"A": 2.0}}
    with pytest.raises(ValueError, match="unknown joint 'NoSuchJoint'"):
        edit_clip(odd, {}, "clip.bvh", format_bvh(rig.motion).encode(), canon)


def _plain(gains, root_gains=None, **op) -> dict:
    equalize = {
        "op": "equalize",
        "gains": gains,
        **({"root_gains": root_gains} if root_gains else {}),
    }
    ops = [equalize] + ([op] if op else [])
    return {"base": "walk", "decomposition": {"levels": None}, "operations": ops}


def test_a_recipes_bands_reach_a_clip_of_another_rate_by_frequency():
    canon = canonical(CLIP)  # 120 fps: A, D4 (3.75–7.5 Hz), D3 (7.5–15), D2, D1 (30–60)
    rig = build_rig(CLIP, "mixamo_x_cm_30").motion  # 30 fps: A, D2 (3.75–7.5), D1 (7.5–15)
    texture = {"op": "texture", "texture": "walk", "joints": ["LeftUpLeg"], "weights": {"D4": 0.5}}
    raw = _plain({"LeftUpLeg": {"A": 1.5, "D4": 2.0, "D3": 0.5, "D1": 3.0}}, {"D3": 2.0}, **texture)
    equalize, textured = carried(raw, canon, rig)["operations"]
    (row,) = equalize["gains"].values()
    assert row == {"A": 1.5, "D2": 2.0, "D1": 0.5}  # D1 (30–60 Hz) is above 30 fps's reach
    assert equalize["root_gains"] == {"D1": 2.0} and textured["weights"] == {"D2": 0.5}
    assert raw["operations"][0]["gains"]["LeftUpLeg"]["D1"] == 3.0  # the recipe is untouched
    assert carried(raw, canon, canon) is raw


def _ankle_change(original, edited) -> float:
    from eqapp.core.motion.roles import find_roles

    ankles = [foot.ankle for foot in find_roles(original).feet]
    moved = edited.global_positions()[:, ankles] - original.global_positions()[:, ankles]
    return float(np.sqrt(np.mean(np.sum(moved**2, axis=-1))))


@pytest.mark.parametrize("name", [r for r in RECIPES if RECIPES[r][3] is not None])
def test_the_batch_changes_a_clip_at_another_rate_as_it_changes_the_recipes_own(tmp_path, name):
    canon = canonical(CLIP)
    save_bvh(canon, tmp_path / "walk.bvh")
    gains = {j: {"D4": 2.5, "D3": 2.0} for j in LEGS}  # a livelier, jittery gait (4–15 Hz)
    raw = {"eqapp_recipe": 1, "sources": {"walk": {"path": "walk.bvh"}}, "base": "walk"}
    recipe = load_recipe({**raw, "operations": [{"op": "equalize", "gains": gains}]}, tmp_path)
    rig = build_rig(CLIP, name)
    there = _ankle_change(rig.motion, _output(recipe, rig.motion, named_for=canon)) / rig.scale
    here = _ankle_change(canon, _output(recipe, canon))
    # 24 fps bands straddle 120 fps's (edges 3, 6, 12 Hz against 3.75, 7.5, 15): 1.18 there
    assert 0.85 < there / here < 1.25, (there, here)
