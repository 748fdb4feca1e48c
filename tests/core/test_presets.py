"""Gain presets resolve through the skeleton roles; a legless skeleton gets one clear line."""

import numpy as np
import pytest

from eqapp.core.document.presets import builtin_presets, resolve_preset
from eqapp.core.motion.skeleton import EndSite, Skeleton

from ._rectify_clips import load

BANDS = ["D1", "D2", "D3", "D4", "A"]


def _preset(name):
    return next(p for p in builtin_presets() if p.name == name)


def test_longer_steps_names_the_thighs_and_knees_of_every_convention():
    for clip, joints in (
        ("cmu_02_01_walk", {"LeftUpLeg", "RightUpLeg", "LeftLeg", "RightLeg"}),
        ("cmu_131_01_mj_start_walk_stop", {"LeftHip", "RightHip", "LeftKnee", "RightKnee"}),
    ):
        gains = resolve_preset(_preset("Longer steps"), load(clip).skeleton, BANDS)
        assert set(gains) == joints and all(g == {"A": 1.5} for g in gains.values())


def test_a_skeleton_without_legs_gets_a_clear_message_and_other_presets_work():
    sk = Skeleton(
        ("root", "Spine", "Head"),
        np.array([-1, 0, 1]),
        np.array([(0, 0, 0), (0, 10, 0), (0, 10, 0)], float),
        (("Xrotation",),) * 3,
        (EndSite(2, (0, 5, 0)),),
    )
    with pytest.raises(ValueError, match="no legs eqapp recognises"):
        resolve_preset(_preset("Longer steps"), sk, BANDS)
    calm = resolve_preset(_preset("Calm"), sk, BANDS)
    assert set(calm) == {"root", "Spine", "Head"}
