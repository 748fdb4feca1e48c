"""Preset files (the parts that are not about joint roles): reading, errors, bands, names."""

from __future__ import annotations

import json

import pytest

from eqapp.core.document.presets import Preset, builtin_presets, load_preset, resolve_preset
from eqapp.core.motion.bvh import load_bvh


def write(tmp_path, data, name="p.json"):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return path


def test_a_preset_file_reads_into_a_frozen_preset(tmp_path):
    path = write(tmp_path, {"name": "Stiff", "gains": {"Hips": {"A": 0.5}}})
    preset = load_preset(path)
    assert preset == Preset("Stiff", "", {"Hips": {"A": 0.5}})
    with pytest.raises(AttributeError):
        preset.name = "x"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('{"name": "x",\n "gains": {', r"p\.json:2: not valid JSON"),
        ('{"gains": {}}', r"p\.json: preset needs a 'name' key"),
        ('{"name": "x"}', r"p\.json: preset needs a 'gains' key"),
        ('{"name": "x", "gains": {}, "colour": 1}', r"p\.json: unknown preset key 'colour'"),
    ],
)
def test_bad_preset_files_name_the_file_and_the_problem(tmp_path, text, message):
    with pytest.raises(ValueError, match=message):
        load_preset(write(tmp_path, text))


def test_the_bundled_presets_load_with_names_and_descriptions():
    presets = builtin_presets()
    names = [p.name for p in presets]
    assert "Longer steps" in names and len(names) == len(set(names)) >= 4
    assert all(p.description and p.gains for p in presets)


def test_joint_names_resolve_and_missing_bands_are_skipped(clip):
    skeleton = load_bvh(clip("cmu_02_01_walk")).skeleton
    preset = Preset("p", "", {"Hips": {"A": 2, "D4": 0.5}, "Spine": {"D4": 3.0}})
    assert resolve_preset(preset, skeleton, ["A", "D3", "D2", "D1"]) == {"Hips": {"A": 2.0}}


def test_an_unknown_key_and_an_empty_result_are_errors(clip):
    skeleton = load_bvh(clip("cmu_02_01_walk")).skeleton
    with pytest.raises(ValueError, match="'Tail' is neither a joint group"):
        resolve_preset(Preset("p", "", {"Tail": {"A": 2}}), skeleton, ["A"])
    with pytest.raises(ValueError, match="names no joint"):
        resolve_preset(Preset("p", "", {"Hips": {"D9": 2}}), skeleton, ["A"])
