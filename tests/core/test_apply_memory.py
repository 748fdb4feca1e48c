"""A change of every joint's gains on a long clip: what the equalizer holds while it makes the
next result (the last one's arrays let go first), and that the results are the same bits."""

from __future__ import annotations

import gc
import tracemalloc

import numpy as np
import pytest

from eqapp.core.edit import equalizer
from eqapp.core.edit.equalizer import Equalizer

from ._clips import load_clip


def _outputs(result):
    """Every array a reader asks a result for, per joint and whole."""
    sk = result.skeleton
    out = {}
    for j in range(sk.n_joints):
        out[f"local rotations {j}"] = result.joint_pieces("local_rotations_fl")[j]
        out[f"world rotations {j}"] = result.joint_pieces("rotations_fl")[j]
        out[f"positions {j}"] = result.joint_pieces("positions_fl")[j]
    out["channels"] = result.channels
    out["positions"] = result.global_positions()
    out["end sites"] = result.end_site_positions()
    return out


@pytest.fixture(params=[False, True], ids=["dense", "compact"])
def compact(request, monkeypatch):
    """Above DENSE_ROTATIONS_BYTES (a long clip) the edited rotations are held as rotation
    vectors and the world rotations rebuilt when read: both ways."""
    if request.param:
        monkeypatch.setattr(equalizer, "DENSE_ROTATIONS_BYTES", 0)
    return request.param


def _gains(eq, rng, joints=None):
    G = np.ones((len(eq.joint_names), len(eq.bands)))
    rows = slice(None) if joints is None else joints
    G[rows] = rng.uniform(0.4, 1.6, G[rows].shape)
    return G


@pytest.mark.parametrize("hold", [False, True], ids=["let go", "held"])
def test_moves_after_the_last_result_is_let_go_give_a_fresh_equalizer_s_bits(
    clip_dir, compact, hold
):
    """A series of moves (every joint, one leg, back to the clip for some joints, a root
    band), each result let go or held by the caller before the next: every array each one
    gives is a fresh equalizer's of the same gains, to the bit, in any order of reading."""
    clip = load_clip(clip_dir, "cmu_02_01_walk")
    eq = Equalizer(clip)
    rng = np.random.default_rng(11)
    leg = eq.joint_names.index("LeftUpLeg")
    steps = [_gains(eq, rng), _gains(eq, rng, [leg]), _gains(eq, rng, [leg, leg + 1])]
    partly_back = _gains(eq, rng)
    partly_back[::3] = 1.0  # a third of the joints back to the clip exactly
    steps += [partly_back, _gains(eq, rng)]
    held = []
    for k, G in enumerate(steps):
        result = eq.apply_matrix(G)
        if k % 2:  # every other result read before the next move: its arrays built
            result.channels, result.global_positions()
        if hold:
            held.append(result)
        want = _outputs(Equalizer(clip).apply_matrix(G))
        for key, value in _outputs(result).items():
            np.testing.assert_array_equal(value, want[key], err_msg=f"step {k}: {key}")
        del result
    for k, result in enumerate(held):  # results held meanwhile are unchanged
        want = _outputs(Equalizer(clip).apply_matrix(steps[k]))
        for key, value in _outputs(result).items():
            np.testing.assert_array_equal(value, want[key], err_msg=f"held {k}: {key}")


def test_a_change_of_every_joint_lets_the_last_result_s_arrays_go_first(clip_dir, monkeypatch):
    """The window's drag on a long clip: the last result shown only as its points (its
    motion let go), every joint's gains changed. The equalizer frees that result's per-joint
    arrays (its rotation vectors, positions, End Sites' parents' rotations: 2.6x the channels)
    before it makes the new ones, so the move's peak above what was held is the new result
    and its temporaries less the last one's, not both results (+3.2x the channels before)."""
    monkeypatch.setattr(equalizer, "DENSE_ROTATIONS_BYTES", 0)  # the long clip's way
    monkeypatch.setattr(equalizer, "SCRATCH_BYTES", 0)  # no arrays kept from move to move
    clip = load_clip(clip_dir, "cmu_02_01_walk")
    eq = Equalizer(clip)
    channels = clip.channels.nbytes
    rng = np.random.default_rng(5)
    gc.collect()
    tracemalloc.start()  # before the first result: its arrays' frees are counted
    try:
        result = eq.apply_matrix(_gains(eq, rng))
        result.global_positions()  # the window's points read every joint's positions
        del result
        held = tracemalloc.get_traced_memory()[0]
        tracemalloc.reset_peak()
        G = _gains(eq, rng)
        result = eq.apply_matrix(G)
        now, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak - held < 0.8 * channels, (peak - held) / channels
    assert abs(now - held) < 0.2 * channels, (now - held) / channels  # one result's worth
    want = _outputs(Equalizer(clip).apply_matrix(G))
    for key, value in _outputs(result).items():
        np.testing.assert_array_equal(value, want[key], err_msg=key)


@pytest.mark.parametrize("rectified", [False, True], ids=["edit", "rectified"])
def test_a_long_edit_s_end_sites_are_drawn_from_their_turned_offsets(
    clip_dir, monkeypatch, rectified
):
    """A long edit holds its End Sites' parents' world rotations as what rebuilds them with
    the sites' offsets turned (TurnedSites, a third of them): the points drawn of it, and of
    its rectified result (the parents rectify leaves alone), are display_points' to the bit,
    and drawing them rebuilds none of those parents' rotations."""
    from eqapp.core.document.display import FramePoints, display_points
    from eqapp.core.feet.rectify import rectify
    from eqapp.core.motion import kinematics
    from eqapp.core.motion.units import guess_units

    monkeypatch.setattr(equalizer, "DENSE_ROTATIONS_BYTES", 0)
    clip = load_clip(clip_dir, "cmu_02_01_walk")
    eq = Equalizer(clip)
    result = eq.apply_matrix(_gains(eq, np.random.default_rng(2)))
    if rectified:
        result = rectify(result, clip, mode="fast")
    sk, units = clip.skeleton, guess_units(clip)
    rotations = result.joint_pieces("rotations_fl")
    turned = [
        s.parent
        for s in sk.end_sites
        if isinstance(_raw(rotations, s.parent), kinematics.TurnedSites)
    ]
    assert turned  # the head and hands at least, rectified or not
    rebuilt: list[int] = []
    world = kinematics.TurnedSites.__call__
    monkeypatch.setattr(
        kinematics.TurnedSites, "__call__", lambda self: rebuilt.append(1) or world(self)
    )
    points = FramePoints(result, units)
    assert not rebuilt
    expected = display_points(result, units)
    for f in (0, 1, len(expected) // 2, len(expected) - 1):
        np.testing.assert_array_equal(points[f], expected[f])


def _raw(pieces, j):
    from eqapp.core.motion.motion import raw_piece

    return raw_piece(pieces, j)
