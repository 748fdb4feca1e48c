"""Any rig: on every zoo rig, eqapp finds the canonical clip's unit, up axis, roles and
contact frames, and rectify gives the canonical joint positions.

The zoo (tests/zoo/rigs.py) re-expresses a few short free clips in 15 exporter conventions:
names, rest poses along X or bones along local +Y, m/cm/mm/inch, Z-up, static helper roots,
twist joints, face/finger/toe joints, 24/30/60/120 fps. The posed motion is the same, so
every answer must be too.
"""

from __future__ import annotations

import numpy as np
import pytest

from . import compare
from .rigs import CLIPS, RECIPES, canonical, zoo_rigs

RIGS = [(clip, recipe) for clip in CLIPS for recipe in RECIPES]
SAME_RATE = [  # outputs compare frame by frame
    (c, r) for c, r in RIGS if RECIPES[r][3] in (None, round(canonical(c).fps))
]
# Twist joints *between* thigh and knee (Daz lThighTwist, MakeHuman upperleg02): rectify's
# two-bone IK carries the joints between hip and knee along with the hip's swing.
IN_CHAIN = {"daz_cm", "makehuman165_m"}


def _rig(clip, recipe):
    return next(r for r in zoo_rigs(clip) if r.name == f"{clip}/{recipe}")


def _ids(rigs):
    return [f"{c}-{r}" for c, r in rigs]


def test_the_zoo_covers_the_conventions_of_issue_10():
    conventions = {RECIPES[r][0] for r in RECIPES}
    assert len(conventions) >= 12
    assert {RECIPES[r][2] for r in RECIPES} >= {"m", "cm", "mm", "inch"}
    assert {RECIPES[r][3] for r in RECIPES} >= {24, 30, 60, 120}
    steps = {s.split(":")[0] for r in RECIPES for s in RECIPES[r][1]}
    assert steps >= {"along_x", "bones_y", "z_up", "root", "twist_chain", "face", "multi_toe"}


@pytest.mark.parametrize(("clip", "recipe"), RIGS, ids=_ids(RIGS))
def test_units_and_up(clip, recipe):
    assert compare.unit_problems(_rig(clip, recipe)) == []


@pytest.mark.parametrize(("clip", "recipe"), RIGS, ids=_ids(RIGS))
def test_roles(clip, recipe):
    assert compare.role_problems(_rig(clip, recipe)) == []


@pytest.mark.parametrize(("clip", "recipe"), RIGS, ids=_ids(RIGS))
def test_contact_frames(clip, recipe):
    rig = _rig(clip, recipe)
    assert any(compare.contact_times(canonical(clip)).values())
    assert compare.contact_offset_frames(rig) <= 1.0 + 1e-9


@pytest.mark.parametrize(
    ("clip", "recipe"),
    SAME_RATE,
    ids=_ids(SAME_RATE),
)
def test_rectify_of_the_same_edit(clip, recipe):
    rig = _rig(clip, recipe)
    mine, theirs = compare.rectified_pair(rig)
    assert compare.position_error(rig, mine, theirs) < 1e-3


ARM_RIGS = [r for r in SAME_RATE if r[0] == "cmu_02_01_walk"]


@pytest.mark.parametrize(("clip", "recipe"), ARM_RIGS, ids=_ids(ARM_RIGS))
def test_elbow_limits_hold_on_every_rig(clip, recipe):
    # "Livelier arms" hyperextends the walk's elbows (up to 21 degrees past their range):
    # rectify keeps them within LIMIT_MARGIN_DEG on the rig as on the canonical clip.
    from eqapp.core.feet.posture import LIMIT_MARGIN_DEG, knee_past_range
    from eqapp.core.motion.roles import find_roles

    rig = _rig(clip, recipe)
    mine, theirs = compare.rectified_pair(rig, "Livelier arms")
    assert compare.position_error(rig, mine, theirs) < 1e-3
    arms = [(a.shoulder, a.elbow, a.wrist) for a in find_roles(rig.motion).arms]
    assert knee_past_range(mine, rig.motion, arms).max() <= LIMIT_MARGIN_DEG + 1e-6


# The equalizer sees an in-chain twist joint's own rotation, and the knee's rotation less it:
# the edit itself differs there, so those rigs are left to the rectify-only test above.
EDITABLE = [r for r in SAME_RATE if r[1] not in IN_CHAIN]


@pytest.mark.parametrize(("clip", "recipe"), EDITABLE, ids=_ids(EDITABLE))
def test_longer_steps_and_rectify(clip, recipe):
    rig = _rig(clip, recipe)
    canon_out = compare.repaired(canonical(clip))
    assert compare.position_error(rig, compare.repaired(rig.motion), canon_out) < 1e-3


@pytest.mark.parametrize(("clip", "recipe"), SAME_RATE, ids=_ids(SAME_RATE))
def test_foot_metrics(clip, recipe):
    from eqapp.core.feet.metrics import foot_metrics

    mine, theirs = foot_metrics(_rig(clip, recipe).motion), foot_metrics(canonical(clip))
    for key in ("slide_mean_cm", "penetration_max_mm", "skate_ratio", "root_travel_cm"):
        assert mine[key] == pytest.approx(theirs[key], rel=1e-6, abs=1e-9), key


@pytest.mark.parametrize(("clip", "recipe"), ARM_RIGS, ids=_ids(ARM_RIGS))
def test_posture_measures(clip, recipe):
    # Knee swing and travel are about the pelvis: a static helper root above it (Reference,
    # RL_BoneRoot) never travels, and measured from it the swing was the whole walk's length.
    from eqapp.core.feet.posture import knee_swing, travel_direction
    from eqapp.core.motion.roles import find_feet
    from eqapp.core.motion.units import guess_units

    rig, canon = _rig(clip, recipe).motion, canonical(clip)
    swing = knee_swing(rig, find_feet(rig))
    assert swing == pytest.approx(knee_swing(canon, find_feet(canon)), rel=1e-6)
    up = guess_units(rig).up_index
    assert abs(travel_direction(rig, up) @ (np.array(guess_units(rig).up_vector))) < 1e-9
