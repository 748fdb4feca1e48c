"""Presets across exporters and frame rates: a preset changes the same motion alike whatever
its joint names, rest pose, unit or rate (its bands mean frequencies, its keys joint groups),
and a preset saved from one clip is written in groups another rig understands."""

import numpy as np
import pytest

from eqapp.core.document.presets import Preset, builtin_presets, preset_of_gains, resolve_preset
from eqapp.core.edit.equalizer import Equalizer
from eqapp.core.motion.roles import find_roles, joint_groups

from .rigs import RECIPES, build_rig, canonical

CLIP = "cmu_02_01_walk"


def _preset(name: str) -> Preset:
    return next(p for p in builtin_presets() if p.name == name)


def _ankle_change(motion, preset: Preset, at_rate: bool = True) -> float:
    """RMS over frames of how far the preset moves the feet's ankles, in file units."""
    eq = Equalizer(motion)
    gains = resolve_preset(preset, motion, eq.bands, motion.fps if at_rate else None)
    G = np.ones((len(eq.joint_names), len(eq.bands)))
    for joint, row in gains.items():
        for band, gain in row.items():
            G[eq.joint_names.index(joint), eq.bands.index(band)] = gain
    out = eq.apply_matrix(G)
    ankles = [foot.ankle for foot in find_roles(motion).feet]
    moved = out.global_positions()[:, ankles] - motion.global_positions()[:, ankles]
    return float(np.sqrt(np.mean(np.sum(moved**2, axis=-1))))


@pytest.fixture(scope="module")
def walk():
    return canonical(CLIP)


@pytest.mark.parametrize("name", ["Jittery walk", "Calm"])
@pytest.mark.parametrize("recipe", [r for r in RECIPES if RECIPES[r][3] is not None])
def test_a_preset_moves_the_feet_alike_at_every_rate_and_on_every_rig(walk, recipe, name):
    rig = build_rig(CLIP, recipe)
    assert not np.isclose(rig.motion.fps, walk.fps) or recipe.endswith("_120")
    here = _ankle_change(rig.motion, _preset(name)) / rig.scale
    there = _ankle_change(walk, _preset(name))
    # resampling drops what lies above the new rate's Nyquist, so a lower rate loses a little
    assert 0.6 < here / there < 1.4, (recipe, here, there)


def test_band_names_read_as_the_clips_own_would_change_a_30_fps_clip_far_more(walk):
    rig = build_rig(CLIP, "mixamo_x_cm_30")
    as_written = _ankle_change(rig.motion, _preset("Jittery walk"), at_rate=False) / rig.scale
    assert as_written / _ankle_change(walk, _preset("Jittery walk")) > 3.0


def test_a_preset_saved_from_one_clip_names_groups_that_fit_every_rig(walk):
    eq_bands = Equalizer(walk).bands
    groups = joint_groups(walk)
    gains = {j: {"A": 1.5} for j in groups["legs"]}
    gains.update({j: {"D4": 0.5, "D3": 0.5} for j in groups["arms"]})  # at every rate
    for j in groups["knees"]:
        gains[j] = {"A": 1.8}
    preset = preset_of_gains("Mine", "", gains, walk, eq_bands)
    assert list(preset.gains) == ["legs", "arms", "knees"]
    assert preset.fps == pytest.approx(walk.fps, rel=1e-4)
    for recipe in RECIPES:
        rig = build_rig(CLIP, recipe).motion
        bands = Equalizer(rig).bands
        got = resolve_preset(preset, rig, bands, rig.fps)
        there = joint_groups(rig)
        assert set(got) == set(there["legs"]) | set(there["arms"]), recipe
        assert all(got[j]["A"] == 1.8 for j in there["knees"]), recipe
        # at 24 fps D2 (3–6 Hz) holds 3–3.75 Hz of 120 fps's A as well: ×1.5 on that share
        assert all(got[j]["A"] == 1.5 for j in there["thighs"]), recipe


@pytest.mark.parametrize("recipe", ["cc_y_cm_60", "rigify_m_24", "neuron_cm"])
def test_a_saved_preset_gives_its_own_clip_its_gains_back(recipe):
    rig = build_rig(CLIP, recipe).motion
    bands = Equalizer(rig).bands
    names = rig.skeleton.names
    rng = np.random.default_rng(7)
    gains = {}
    for j in rng.choice(len(names), size=len(names) // 3, replace=False):
        gains[names[j]] = {b: float(rng.choice([0.5, 1.5, 2.0])) for b in bands[:2]}
    for j in joint_groups(rig)["left leg"]:  # a whole group, so one key says it
        gains[j] = {bands[0]: 1.25}
    preset = preset_of_gains("Mine", "", gains, rig, bands)
    assert len(preset.gains) < len(gains)  # the leg's joints under one group key or two
    got = resolve_preset(preset, rig, bands, rig.fps)
    for joint in names:
        for band in bands:
            assert got.get(joint, {}).get(band, 1.0) == gains.get(joint, {}).get(band, 1.0)
