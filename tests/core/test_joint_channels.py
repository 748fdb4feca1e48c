"""Motion.joint_channels: a few joints' channel columns, bit-equal to the whole matrix's,
without building it for an equalizer result (the window's curve plots ask for one joint)."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from eqapp.core.edit.equalizer import Equalizer
from eqapp.core.feet.rectify import rectify
from eqapp.core.motion.bvh import format_bvh, load_bvh, save_bvh

from ._clips import frames, load_clip

# ZYX joints (CMU), ZXY and ZYX mixed (CMU 131), ZXY (OptiTrack), six channels per joint in
# XYZ order (Perception Neuron)
CLIPS = (
    "cmu_02_01_walk",
    "cmu_131_03_mj_start_hop_stop",
    "optitrack_arena_louise_long",
    "perception_neuron_milad_idle",
)


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.tobytes() == b.tobytes()


def _columns(motion, joints) -> np.ndarray:
    sk = motion.skeleton
    columns = [sk.channel_starts[j] + k for j in joints for k in range(len(sk.channels[j]))]
    return np.array(columns, dtype=np.intp)


def _edits(motion) -> list[dict]:
    """A change of every joint, then of one joint (the incremental path), then back."""
    names = motion.skeleton.names
    one = names[len(names) // 2]
    return [
        {"*": {"A": 1.3, "D1": 0.4}},
        {"*": {"A": 1.3, "D1": 0.4}, one: {"A": 0.2, "D2": 1.8}},
        {one: {"A": 0.2}},
    ]


def _joint_sets(motion) -> list[list[int]]:
    n = motion.skeleton.n_joints
    return [[j] for j in range(n)] + [[n - 1, 0, n // 2], []]


@pytest.mark.parametrize("rotations", ["rotvec", "euler"])
@pytest.mark.parametrize("name", CLIPS)
def test_an_equalizer_result_gives_its_joints_channels_without_the_whole_matrix(
    clip_dir, name, rotations
):
    clip = frames(load_clip(clip_dir, name), 240)
    asked = Equalizer(clip, rotations=rotations)  # its results: joints asked for first
    whole = Equalizer(clip, rotations=rotations)  # the same results: whole matrix only
    for k, gains in enumerate(_edits(clip)):
        out, reference = asked.apply(gains), whole.apply(gains).channels
        for joints in _joint_sets(clip):
            got = out.joint_channels(joints)
            assert _same_bits(got, reference[:, _columns(clip, joints)]), (name, k, joints)
        # the first result had no previous channels to patch: none were built for the plot
        if k == 0:
            assert out.computed("channels") is None
        assert _same_bits(out.channels, reference)  # built after, from the same angles
        assert _same_bits(pickle.loads(pickle.dumps(out)).channels, reference)


def test_a_clip_with_its_channels_and_a_rectified_result_index_the_matrix(clip_dir):
    clip = frames(load_clip(clip_dir, "cmu_02_01_walk"), 300)
    legs = {"LeftUpLeg": {"A": 1.5}, "RightUpLeg": {"A": 1.5}, "LeftLeg": {"A": 1.5}}
    edited = Equalizer(clip).apply(legs)
    fixed = rectify(edited, reference=clip)
    again = rectify(Equalizer(clip).apply(legs), reference=clip).channels
    for motion, reference in ((clip, clip.channels), (fixed, again)):
        for joints in _joint_sets(clip):
            got = motion.joint_channels(joints)
            assert _same_bits(got, reference[:, _columns(clip, joints)]), joints
    assert not np.array_equal(fixed.channels, edited.channels)  # rectify did change it


def test_joint_channels_are_a_fresh_array_for_the_plot(clip_dir):
    clip = frames(load_clip(clip_dir, "cmu_02_01_walk"), 60)
    out = Equalizer(clip).apply({"*": {"A": 1.2}})
    first = out.joint_channels([3])
    first += 1.0  # the caller's to write: the result's channels stay as they were
    assert _same_bits(out.joint_channels([3]), out.channels[:, _columns(clip, [3])])
    assert not np.array_equal(first, out.joint_channels([3]))


def test_a_result_plotted_first_saves_its_whole_channels(clip_dir, tmp_path):
    clip = frames(load_clip(clip_dir, "cmu_131_03_mj_start_hop_stop"), 200)
    gains = {"*": {"A": 1.4}, "LeftKnee": {"D1": 2.0}}
    plotted = Equalizer(clip).apply(gains)
    knee = clip.skeleton.index("LeftKnee")
    plotted.joint_channels([knee])  # what the window's plot asks for first
    save_bvh(plotted, tmp_path / "out.bvh")
    expected = Equalizer(clip).apply(gains)
    assert (tmp_path / "out.bvh").read_text() == format_bvh(expected)
    again = load_bvh(tmp_path / "out.bvh")
    np.testing.assert_allclose(again.channels, expected.channels, atol=1e-4)
    assert np.ptp(again.channels[:, clip.skeleton.rotation_columns[knee]]) > 1.0
