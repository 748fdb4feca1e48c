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


def test_a_long_batch_rectify_peaks_lower(clip, monkeypatch):
    """The long paths on a 6,000-frame clip, contacts detected in the call: rectify's traced
    peak over what was alive before it (the reference and the edit, their positions)."""
    _long_paths(monkeypatch)
    reference = _tiled(load_bvh(clip("cmu_02_01_walk")), 6000)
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
    # 6.9x now; the plan held to the result and its caches through the reach: 8.0x
    assert (peak - before) / reference.channels.nbytes < 7.4
