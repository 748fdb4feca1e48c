"""One recipe, made on the canonical CMU clip, run by the batch on every zoo rig: its joint
names reach each rig by role, and each rig's output is the canonical output re-expressed."""

from __future__ import annotations

import pytest

from eqapp.batch.task import edit_clip
from eqapp.core.document.carry import carried
from eqapp.core.document.recipe import load_recipe
from eqapp.core.motion.bvh import format_bvh, parse_bvh, save_bvh

from . import compare
from .rigs import canonical, zoo_rigs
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
