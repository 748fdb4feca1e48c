"""The same motion at any frame rate: the zoo's 24, 30 and 60 fps re-expressions of a clip
(tests/zoo/rigs.py, resampled) repaired after the same large-step edit keep the canonical
120 fps clip's knee swing, stride swing and pelvis drop.

Before stance edges (Contacts.stance_edges), rectify's reach need, which peaks on a
stance's first and last frames, was sampled up to a frame inside them: the jog's pelvis
drop went 2.21 cm at 120 fps to 0.60 at 24, its stride swing 1.299 to 1.263.
"""

from __future__ import annotations

import pytest

from eqapp.core.feet.contacts import GRID_HZ, detect_contacts
from eqapp.core.feet.metrics import posture_metrics
from eqapp.core.feet.rectify import rectify

from . import compare
from .rigs import RECIPES, build_rig, canonical

# Each rate once (the conventions are other tests' business), and the clips with strides.
RATES = {fps: r for r, (_, steps, _, fps) in reversed(RECIPES.items()) if fps in (24, 30, 60)}
GAITS = ("cmu_02_01_walk", "cmu_unidentified_jog", "cmu_131_03_mj_start_hop_stop")
CASES = [(clip, fps) for clip in GAITS for fps in sorted(RATES)]
# The measures themselves, on the 120 fps result re-expressed at 24-60 fps, move by up to
# 0.013 (the jog's stride swing at 30 fps) and 0.03 cm.
SWING_TOL = 0.025
DROP_TOL_CM = 0.3


def _repaired(clip: str, recipe: str | None):
    canon = canonical(clip)
    edited = compare.long_steps(canon)
    if recipe is None:
        return posture_metrics(rectify(edited, reference=canon), canon)
    rig = build_rig(clip, recipe)
    fixed = rectify(build_rig(clip, recipe, edited).motion, reference=rig.motion)
    return posture_metrics(fixed, rig.motion)


@pytest.mark.parametrize(("clip", "fps"), CASES, ids=[f"{c}-{f}" for c, f in CASES])
def test_the_repair_does_not_depend_on_the_frame_rate(clip, fps):
    mine, theirs = _repaired(clip, RATES[fps]), _repaired(clip, None)
    assert mine["pelvis_drop_cm"] == pytest.approx(theirs["pelvis_drop_cm"], abs=DROP_TOL_CM)
    if clip == "cmu_131_03_mj_start_hop_stop":
        return  # its stride swing measure alone moves 0.036 at 24 fps on the same motion
    for key in ("knee_swing_ratio", "stride_swing_ratio"):
        assert mine[key] == pytest.approx(theirs[key], abs=SWING_TOL), key


@pytest.mark.parametrize("fps", sorted(RATES))
def test_stance_edges_are_the_same_times_at_every_rate(fps):
    clip = "cmu_unidentified_jog"
    canon, rig = canonical(clip), build_rig(clip, RATES[fps]).motion
    theirs, mine = detect_contacts(canon), detect_contacts(rig)
    for foot in theirs.feet:
        edges, frames = mine.stance_edges(foot), mine.intervals(foot)
        assert len(edges) == len(theirs.intervals(foot))
        for (a, b), (s, e), (c, d) in zip(edges, frames, theirs.intervals(foot), strict=True):
            assert a <= s and b >= e and s - a < 1 and b - e < 1  # within a frame outside
            # the 120 fps clip's stance times, to a sample of the 120 Hz grid (its rate is
            # 120.0005 fps)
            assert abs(a / rig.fps - c / canon.fps) <= 1.01 / GRID_HZ
            assert abs(b / rig.fps - d / canon.fps) <= 1.01 / GRID_HZ
