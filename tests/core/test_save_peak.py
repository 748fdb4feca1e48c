"""The batch save path's rectify peak: a reference plan made for one call (its contacts
detected in it, so no later call can find it) is let go once the plan is made, the plan
holds none of the reference's ankle rotations, and the plan's own caches the reach does not
read go before it; the same bits as with the plan kept."""

from __future__ import annotations

import tracemalloc
import weakref

import numpy as np
import pytest

from eqapp.core.edit import equalizer as equalizer_module
from eqapp.core.edit.equalizer import Equalizer
from eqapp.core.feet import rectify as rm
from eqapp.core.feet import reference as reference_module
from eqapp.core.feet.contacts import detect_contacts
from eqapp.core.motion import motion as motion_module
from eqapp.core.motion.bvh import load_bvh
from eqapp.core.motion.motion import Motion
from eqapp.core.motion.roles import find_feet


def _edit(reference: Motion) -> Motion:
    eq = Equalizer(reference)
    gains = np.ones((len(eq.joint_names), len(eq.bands)))
    gains[:, 0] = 1.3
    gains[:, 1] = 1.6  # the elbows' limits turn the arms too
    return eq.apply_matrix(gains)


def _long_paths(monkeypatch) -> None:
    """The paths a long clip takes, forced on a short one (world rotations per joint, the
    equalizer's rotation vectors, the compact result)."""
    monkeypatch.setattr(equalizer_module, "DENSE_ROTATIONS_BYTES", 0)
    monkeypatch.setattr(motion_module, "WORLD_WHOLE_BYTES", 0)
    monkeypatch.setattr(rm, "COMPACT_RESULT_BYTES", 0)


class _PlanWatch:
    """A weak reference to each reference plan a solve makes or finds, and whether it was
    alive when the IK (or the optimizer) started."""

    def __init__(self, monkeypatch):
        self.plans: list[weakref.ref] = []
        self.alive_at_ik: list[bool] = []
        prepared, ik = rm._prepared, rm._Solver._ik_parts
        watch = self

        def watched_prepared(*args, **kwargs):
            entry = prepared(*args, **kwargs)
            watch.plans.append(weakref.ref(entry))
            return entry

        def watched_ik(self, *args):
            watch.alive_at_ik.append(watch.plans[-1]() is not None)
            return ik(self, *args)

        monkeypatch.setattr(rm, "_prepared", watched_prepared)
        monkeypatch.setattr(rm._Solver, "_ik_parts", watched_ik)


@pytest.mark.parametrize("name", ["cmu_02_01_walk", "cmu_01_01_playground_forward_jumps"])
def test_a_plan_of_contacts_found_in_the_call_is_gone_by_the_ik(clip, monkeypatch, name):
    reference = load_bvh(clip(name))
    edited = _edit(reference)
    watch = _PlanWatch(monkeypatch)
    rm.rectify(edited, reference)  # contacts detected in the call: the batch's way
    assert watch.alive_at_ik == [False]
    assert all(r() is None for r in watch.plans)
    # the caller's contacts (the window's): the plan stays for the next move, found again
    contacts = detect_contacts(reference, find_feet(reference))
    watch.plans.clear()
    watch.alive_at_ik.clear()
    rm.rectify(edited, reference, contacts)
    rm.rectify(edited, reference, contacts)
    assert watch.alive_at_ik == [True, True]
    assert watch.plans[0]() is not None and watch.plans[0]() is watch.plans[1]()


@pytest.mark.parametrize("mode", ["fast", "optimize"])
@pytest.mark.parametrize("limits", [True, False])
def test_the_plan_let_go_gives_the_kept_plan_s_bits(clip, mode, limits):
    """Rectify with its contacts detected in the call (the plan let go once made) and with
    the same contacts given (the plan kept): the same bits, every channel and position."""
    reference = load_bvh(clip("cmu_01_01_playground_forward_jumps"))
    edited = _edit(reference)
    own = rm.rectify(edited, reference, mode=mode, limits=limits)
    contacts = detect_contacts(reference, find_feet(reference))
    kept = rm.rectify(edited, reference, contacts, mode=mode, limits=limits)
    np.testing.assert_array_equal(own.channels, kept.channels)
    np.testing.assert_array_equal(own.global_positions(), kept.global_positions())


def _tiled(motion: Motion, n: int) -> Motion:
    reps = -(-n // motion.n_frames)
    return motion.with_channels(np.tile(motion.channels, (reps, 1))[:n])


def test_a_plan_for_one_call_holds_no_ankle_rotations(clip, monkeypatch):
    # the reference's ankle orientations are read from it when asked for; the plan's
    # stack of both feet's was 0.19x the channels of a 31-joint clip (9 * 8 * 2 bytes a
    # frame over 8 * 96), held through every solve
    _long_paths(monkeypatch)
    reference = _tiled(load_bvh(clip("cmu_02_01_walk")), 6000)
    reference.global_positions()
    feet = find_feet(reference)
    contacts = detect_contacts(reference, feet)
    tracemalloc.start()
    try:
        before, _ = tracemalloc.get_traced_memory()
        # a plan for one call (rectify's contacts detected in it)
        plan = reference_module._Prepared(reference, contacts, feet, reference.fps, False)
        after, _ = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    ankles = 72 * len(feet) * reference.n_frames
    assert (after - before) / reference.channels.nbytes < 1.14  # 1.04; with the stack 1.23
    want = reference.joint_pieces("rotations_fl")
    kept = reference_module._Prepared(reference, contacts, feet, reference.fps)  # the window's
    for f in feet:
        np.testing.assert_array_equal(plan.ankle_R(f), want[f.ankle])
        np.testing.assert_array_equal(kept.ankle_R(f), want[f.ankle])
    assert not any(
        isinstance(v, np.ndarray) and v.nbytes >= ankles / len(feet) for v in vars(plan).values()
    )


def _batch_rectify_peak(clip, monkeypatch, name: str) -> float:
    """Rectify's traced peak on ``name`` tiled to 6,000 frames along the long paths, contacts
    detected in the call, over what was alive before it (the reference and the edit, their
    positions), in channel-matrix units."""
    _long_paths(monkeypatch)
    reference = _tiled(load_bvh(clip(name)), 6000)
    edited = _edit(reference)
    reference.global_positions()
    edited.global_positions()
    tracemalloc.start()
    try:
        before, _ = tracemalloc.get_traced_memory()
        out = rm.rectify(edited, reference)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert out.n_frames == reference.n_frames
    return (peak - before) / reference.channels.nbytes


def test_a_long_batch_rectify_peaks_lower(clip, monkeypatch):
    # 6.9x now; the plan held to the result and its caches through the reach: 8.0x
    assert _batch_rectify_peak(clip, monkeypatch, "cmu_02_01_walk") < 7.4


class _SystemsWatch:
    """The reference plan's smoothing systems as the reach (after both roll passes) finds
    them."""

    def __init__(self, monkeypatch):
        self.at_reach: list[dict[str, bool]] = []
        reach = rm._Solver._within_reach
        watch = self

        def watched_reach(self, *args):
            prep = self.prep
            feet = prep.foot.values()
            watch.at_reach.append(
                {
                    "root": prep.root is not None,
                    "envelope": prep.envelope is not None,
                    "ease": any(p.ease is not None for p in feet),
                    "roll_ease": any(p.roll_ease is not None for p in feet),
                }
            )
            return reach(self, *args)

        monkeypatch.setattr(rm._Solver, "_within_reach", watched_reach)


def test_a_plan_for_one_call_lets_its_smoothing_systems_go(clip, monkeypatch):
    """The root's, the envelope's and each foot's ease and roll systems (7 floats a frame
    each, ~0.06x a 31-joint clip's channels) go after their last use when no later call can
    find the plan (contacts detected in the call); the window's plan keeps them, and a read
    of one let go fails loudly."""
    reference = load_bvh(clip("cmu_02_01_walk"))
    edited = _edit(reference)
    watch = _SystemsWatch(monkeypatch)
    rm.rectify(edited, reference)
    assert watch.at_reach == [dict.fromkeys(("root", "envelope", "ease", "roll_ease"), False)]
    contacts = detect_contacts(reference, find_feet(reference))
    watch.at_reach.clear()
    rm.rectify(edited, reference, contacts)
    assert watch.at_reach == [dict.fromkeys(("root", "envelope", "ease", "roll_ease"), True)]
    plan = reference_module._prepared(reference, contacts, find_feet(reference), reference.fps)
    plan.let_go("root")
    with pytest.raises(AssertionError, match="root"):
        plan.system("root")


def test_foot_orientations_in_blocks_are_the_whole_clip_s_bits(clip, monkeypatch):
    """_foot_orientations a block of frames at a time (a last block of one frame joined to
    the one before): every frame's the same bits as made whole."""
    reference = load_bvh(clip("cmu_01_01_playground_forward_jumps"))
    edited = _edit(reference)
    feet = find_feet(reference)
    contacts = detect_contacts(reference, feet)
    solver = rm._Solver(edited, reference, contacts, feet)
    whole = solver._foot_orientations()
    n = reference.n_frames
    for block in (7, (n - 1) // 3, n - 1):  # n - 1: a last block of one frame alone
        monkeypatch.setattr(rm, "IK_BLOCK", block)
        blocks = rm._paired_blocks(n)
        assert min(b.stop - b.start for b in blocks) >= 2 and blocks[-1].stop == n
        for name, R in solver._foot_orientations().items():
            np.testing.assert_array_equal(R, whole[name])


def _own_need_rise(monkeypatch) -> list[float]:
    """Record the traced rise through each _own_need that computes (in channel units)."""
    rises: list[float] = []
    own = rm._Solver._own_need

    def watched(self):
        if self.prep.own_need is not None:
            return own(self)
        now, _ = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        out = own(self)
        _, peak = tracemalloc.get_traced_memory()
        rises.append((peak - now) / self.source.channels.nbytes)
        return out

    monkeypatch.setattr(rm._Solver, "_own_need", watched)
    return rises


def test_the_reference_s_own_need_lets_each_foot_s_caches_go(clip, monkeypatch):
    """The reference against itself (_own_need) lets each foot's moved ankle, planted
    offsets and toe point go before the next foot's targets: its rise 0.60 -> 0.44x of a
    long clip's channels (a 6,000-frame walk on the long paths)."""
    _long_paths(monkeypatch)
    reference = _tiled(load_bvh(clip("cmu_02_01_walk")), 6000)
    edited = _edit(reference)
    reference.global_positions()
    edited.global_positions()
    rises = _own_need_rise(monkeypatch)
    tracemalloc.start()
    try:
        rm.rectify(edited, reference)
    finally:
        tracemalloc.stop()
    assert len(rises) == 1 and rises[0] < 0.5  # 0.44; 0.60 with each foot's caches kept


def test_a_long_batch_rectify_of_the_jog_peaks_lower(clip, monkeypatch):
    """On the jog (rolling feet, landings moved): the plan's systems let go, the first roll
    pass's orientations not made, the own need's caches let go, the foot orientations in
    blocks: 7.21 -> 6.84x."""
    assert _batch_rectify_peak(clip, monkeypatch, "cmu_unidentified_jog") < 7.0
