"""Issue #10's repaired large-step edit in optimize mode on the rigs with twist joints *in*
the leg chain (Daz lThighTwist between thigh and knee; MakeHuman upperleg02 there and
lowerleg02 between knee and ankle): feet planted (slide <= 0.05 cm/frame) and above the
ground (penetration <= 2 mm), as in fast mode and on every other rig.

The optimizer once hung the ankle from the knee: with a calf twist between them it put the
ankle at the twist's offset (half the shin) and turned the foot by the twist's angle, and
the MakeHuman rigs' repaired jog slid 0.06-0.07 cm/frame and sank 4.1-5.3 mm into the
ground (the hop too). Fast mode's saved channels turned the foot by the twist likewise.
"""

from __future__ import annotations

import numpy as np
import pytest

from eqapp.core.feet.contacts import detect_contacts
from eqapp.core.feet.metrics import foot_metrics
from eqapp.core.feet.rectify import rectify
from eqapp.core.motion.motion import Motion
from eqapp.core.motion.roles import find_feet
from eqapp.core.motion.units import guess_units

from . import compare
from .rigs import RECIPES, build_rig

CLIPS = ("cmu_unidentified_jog", "cmu_131_03_mj_start_hop_stop")
IN_CHAIN = [r for r in RECIPES if "twist_chain" in RECIPES[r][1]]
CASES = [(clip, recipe) for clip in CLIPS for recipe in IN_CHAIN]


def _repaired(clip: str, recipe: str, mode: str):
    reference = build_rig(clip, recipe).motion
    feet = find_feet(reference)
    contacts = detect_contacts(reference, feet, guess_units(reference))
    edited = compare.long_steps(reference)
    out = rectify(edited, reference=reference, contacts=contacts, mode=mode)
    return out, reference, contacts, feet


def test_the_zoo_has_calf_twists_in_the_chain():
    # the case this file is about: a joint between knee and ankle on some rig
    assert IN_CHAIN
    found = False
    for recipe in IN_CHAIN:
        m = build_rig(CLIPS[0], recipe).motion
        found |= any(m.skeleton.parents[f.ankle] != f.knee for f in find_feet(m))
    assert found


@pytest.mark.parametrize(("clip", "recipe"), CASES, ids=[f"{c}-{r}" for c, r in CASES])
def test_optimize_keeps_the_feet_planted_and_above_the_ground(clip, recipe):
    out, reference, contacts, feet = _repaired(clip, recipe, "optimize")
    m = foot_metrics(out, reference=reference, contacts=contacts, feet=feet)
    assert m["penetration_max_mm"] <= 2.0
    assert m["slide_mean_cm"] <= 0.05


@pytest.mark.parametrize("mode", ["fast", "optimize"])
@pytest.mark.parametrize("recipe", IN_CHAIN)
def test_the_saved_channels_give_the_repaired_joints(recipe, mode):
    # what a BVH file of the result holds: its channels, through the twist joints
    out, reference, _, feet = _repaired(CLIPS[0], recipe, mode)
    again = Motion(out.skeleton, out.frame_time, out.channels)
    leg = np.linalg.norm(
        reference.global_positions()[:, feet[0].ankle]
        - reference.global_positions()[:, feet[0].hip],
        axis=-1,
    ).max()
    assert np.abs(again.global_positions() - out.global_positions()).max() <= 1e-9 * leg
