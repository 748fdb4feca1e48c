"""Preset files (the parts that are not about joint roles): reading, errors, bands, names."""

from __future__ import annotations

import json
import math

import pytest

from eqapp.core.document.presets import (
    MAX_PRESET_BYTES,
    Preset,
    builtin_presets,
    is_preset_file,
    load_preset,
    resolve_preset,
    resolve_root_gains,
    save_preset,
    unknown_keys,
)
from eqapp.core.edit.bands import band_shares, shared_gains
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


_24 = math.log2(3.75 / 3)  # of the octave 3–6 Hz, 3–3.75 Hz lies in 120 fps's A


@pytest.mark.parametrize(
    ("fps", "bands", "shares"),
    [
        (120, ["A", "D4", "D1"], {"A": {"A": 1}, "D4": {"D4": 1}, "D1": {"D1": 1}}),
        # 30 fps: D2 is 3.75–7.5 Hz and D1 7.5–15 Hz, 120 fps's D4 and D3
        (30, ["A", "D2", "D1"], {"A": {"A": 1}, "D2": {"D4": 1}, "D1": {"D3": 1}}),
        (60, ["A", "D3", "D1"], {"A": {"A": 1}, "D3": {"D4": 1}, "D1": {"D2": 1}}),
        # 24 fps: D2 3–6 Hz and D1 6–12 Hz straddle 120 fps's bands (edges at 3.75 and 7.5)
        (
            24,
            ["A", "D2", "D1"],
            {"A": {"A": 1}, "D2": {"A": _24, "D4": 1 - _24}, "D1": {"D4": _24, "D3": 1 - _24}},
        ),
        # 240 fps's D1 (60–120 Hz) is finer than any band of a 120 fps split
        (240, ["A", "D2", "D1"], {"A": {"A": 1}, "D2": {"D1": 1}}),
        # 5 levels at 120 fps: D5 (1.9–3.75 Hz) lies in a 4-level split's A
        (120, ["A", "D5", "D4"], {"A": {"A": 1}, "D5": {"A": 1}, "D4": {"D4": 1}}),
        # a rate a hair off (120.0005, a file's rounded frame time) shares nothing more, nor
        # one 4 % off (125 fps: its D2, 15.6–31 Hz, holds a sliver of 120 fps's D1)
        (120.0005, ["A", "D2", "D1"], {"A": {"A": 1}, "D2": {"D2": 1}, "D1": {"D1": 1}}),
        (125, ["A", "D2", "D1"], {"A": {"A": 1}, "D2": {"D2": 1}, "D1": {"D1": 1}}),
        # 100 fps: D1 (25–50 Hz) is 0.26 octave of 120's D2 (15–30) and 0.74 of its D1
        (100, ["A", "D1"], {"A": {"A": 1}, "D1": {"D2": math.log2(1.2), "D1": 1 - math.log2(1.2)}}),
    ],
)
def test_a_band_shares_the_source_bands_of_its_frequencies(fps, bands, shares):
    got = band_shares(120, 4, fps, bands)
    assert got.keys() == shares.keys()
    for band, row in shares.items():
        assert got[band] == pytest.approx(row, abs=1e-12), band


def test_gains_shared_are_exact_for_one_band_and_a_mean_across_two():
    shares = band_shares(120, 4, 24, ["A", "D2", "D1"])
    got = shared_gains({"A": 1.5, "D4": 2.0}, shares)
    assert got["A"] == 1.5 and got["D2"] == pytest.approx(_24 * 1.5 + (1 - _24) * 2.0)
    assert got["D1"] == pytest.approx(_24 * 2.0 + (1 - _24) * 1.0)  # D3 unsaid: 1
    assert shared_gains({"D1": 3.0}, shares) == {}  # 30–60 Hz: nothing at 24 fps holds it


def test_a_120_fps_preset_on_a_30_fps_clip_sets_the_bands_of_its_frequencies(clip):
    skeleton = load_bvh(clip("cmu_02_01_walk")).skeleton
    preset = Preset("p", "", {"Hips": {"A": 2.0, "D4": 0.5, "D3": 3.0, "D1": 9.0}}, fps=120)
    got = resolve_preset(preset, skeleton, ["A", "D2", "D1"], fps=30)
    assert got == {"Hips": {"A": 2.0, "D2": 0.5, "D1": 3.0}}


def test_a_preset_saves_and_reads_back_equal(tmp_path):
    preset = Preset("Mine", "my look", {"legs": {"A": 1.5}, "Hips": {"D2": 0.25}}, fps=60.0)
    save_preset(preset, tmp_path / "mine.json")
    assert load_preset(tmp_path / "mine.json") == preset
    deeper = Preset("Mine", "", {"legs": {"D5": 1.5}}, fps=120.0, levels=5)
    save_preset(deeper, tmp_path / "mine.json")
    assert load_preset(tmp_path / "mine.json") == deeper
    save_preset(Preset("Mine", "", {"all": {"D1": 2.0}}), tmp_path / "mine.json")
    assert load_preset(tmp_path / "mine.json").gains == {"all": {"D1": 2.0}}


def test_root_travel_gains_save_read_back_and_mean_the_same_frequencies(tmp_path, clip):
    preset = Preset("Far", "", {}, fps=120.0, root_gains={"A": 1.4, "D4": 2.0, "D3": 3.0})
    save_preset(preset, tmp_path / "far.json")
    assert load_preset(tmp_path / "far.json") == preset
    # 30 fps's D2 holds 120 fps's D4; its D1 the D3 — the root's path scaled alike
    assert resolve_root_gains(preset, ["A", "D2", "D1"], fps=30) == {"A": 1.4, "D2": 2.0, "D1": 3.0}
    assert resolve_root_gains(preset, ["A", "D2", "D1"]) == {"A": 1.4}  # names as they are
    # a preset of the root travel alone is a preset: no joint is not an error
    skeleton = load_bvh(clip("cmu_02_01_walk")).skeleton
    assert resolve_preset(preset, skeleton, ["A", "D2", "D1"], fps=30) == {}
    assert "root_gains" not in json.loads(write_preset(tmp_path, Preset("n", "", {"all": {}})))


def write_preset(tmp_path, preset) -> str:
    save_preset(preset, tmp_path / "w.json")
    return (tmp_path / "w.json").read_text()


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"name": "x", "gains": {"legs": {"Z": 2}}}, r"gains\.legs\.Z: a band is A or D1"),
        ({"name": "x", "gains": {"legs": {"A": "2"}}}, r"gains\.legs\.A: a gain within"),
        ({"name": "x", "gains": {"legs": {"A": 99}}}, r"gains\.legs\.A: a gain within"),
        ({"name": "x", "gains": {"legs": 2}}, r"gains\.legs: an object"),
        ({"name": "x", "gains": [1]}, r"p\.json: gains: an object"),
        ({"name": "x", "fps": 0, "gains": {}}, r"p\.json: fps: a frame rate above 0"),
        (
            {"name": "x", "levels": 3, "gains": {}},
            r"p\.json: levels: a whole number 1\.\.12 beside",
        ),
        ([1, 2], r"p\.json: a preset is a JSON object"),
        ({"name": "x", "gains": {}, "root_gains": 2}, r"p\.json: root_gains: an object"),
        ({"name": "x", "gains": {}, "root_gains": {"B": 2}}, r"root_gains\.B: a band is"),
        ({"name": "x", "gains": {}, "root_gains": {"A": 50}}, r"root_gains\.A: a gain within"),
    ],
)
def test_bad_gains_name_the_key_path(tmp_path, data, message):
    with pytest.raises(ValueError, match=message):
        load_preset(write(tmp_path, data))


def test_joints_of_another_rig_are_named_and_can_be_left_out(clip):
    skeleton = load_bvh(clip("cmu_02_01_walk")).skeleton
    preset = Preset("p", "", {"legs": {"A": 1.5}, "thigh_l": {"A": 2.0}, "Hips": {"A": 3.0}})
    assert unknown_keys(preset, skeleton) == ["thigh_l"]
    with pytest.raises(ValueError, match="'thigh_l' is neither"):
        resolve_preset(preset, skeleton, ["A"])
    got = resolve_preset(preset, skeleton, ["A"], skip_unknown=True)
    assert got["Hips"] == {"A": 3.0} and got["LeftUpLeg"] == {"A": 1.5}


def test_a_folder_a_fifo_or_a_huge_file_is_refused_without_waiting(tmp_path):
    import os

    folder = tmp_path / "dir.json"
    folder.mkdir()
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    huge = tmp_path / "huge.json"
    huge.write_bytes(b" " * (MAX_PRESET_BYTES + 1))
    for path, message in ((folder, "a folder"), (fifo, "a FIFO"), (huge, "larger than")):
        with pytest.raises(ValueError, match=message):
            load_preset(path)
        assert not is_preset_file(path)
    assert is_preset_file(write(tmp_path, {"name": "x", "gains": {}}))
    assert not is_preset_file(write(tmp_path, {"eqapp_recipe": 1, "gains": {}}, "r.json"))
