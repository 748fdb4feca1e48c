"""Issue #10's stride swing on every rig: the zoo's jog (tests/zoo/rigs.py, every exporter
convention, unit and frame rate) repaired after "Longer steps" keeps its knees' swing per
stride at 1.3x the original's or more, with the feet planted and the hips up.

Before the foot roll left the hips' drop its share (and turned the foot about its ankle off
the ground) the jog's rigs measured 1.299-1.305 (1.263 at 24 fps before stance edges).
"""

from __future__ import annotations

import pytest

from eqapp.core.feet.metrics import foot_metrics, posture_metrics
from eqapp.core.feet.rectify import rectify

from . import compare
from .rigs import RECIPES, build_rig, canonical

CLIP = "cmu_unidentified_jog"


@pytest.mark.parametrize("recipe", [None, *RECIPES])
def test_the_jogs_stride_swing_survives_on_every_rig(recipe):
    canon = canonical(CLIP)
    edited = compare.long_steps(canon)
    if recipe is None:
        reference, fixed = canon, rectify(edited, reference=canon)
    else:
        reference = build_rig(CLIP, recipe).motion
        fixed = rectify(build_rig(CLIP, recipe, edited).motion, reference=reference)
    m = posture_metrics(fixed, reference)
    assert m["stride_swing_ratio"] >= 1.3
    assert m["pelvis_drop_cm"] <= 3.0
    feet = foot_metrics(fixed, reference=reference)
    assert feet["penetration_max_mm"] <= 2.0 and feet["slide_mean_cm"] <= 0.05
