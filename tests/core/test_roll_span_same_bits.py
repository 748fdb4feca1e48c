"""The foot roll turns a foot only over the span of frames it rolls (a
roll of +0 is R = I outside it): its targets, orientations and toe vectors are the whole clip's
rotation formulas' to the bit, and the toes kept flat the same."""

from __future__ import annotations

import numpy as np
import pytest

from eqapp.core.feet import rectify as rm
from eqapp.core.feet import roll, rows
from eqapp.core.motion.kinematics import matmul_fl, matvec_fl
from eqapp.core.motion.rotations import axis_angle_fl

from ._rectify_clips import roll_inputs


def _solver(clip_dir, name: str, gain: float = 1.5):
    import eqapp
    from eqapp.core.feet.contacts import detect_contacts
    from eqapp.core.motion.roles import find_feet

    original = eqapp.load_bvh(clip_dir / f"{name}.bvh")
    feet = find_feet(original)
    legs = [original.skeleton.names[j] for f in feet for j in (f.hip, f.knee)]
    edited = eqapp.Equalizer(original).apply({j: {"A": gain} for j in legs})
    return rm._Solver(edited, original, detect_contacts(original, feet), feet)


def _dense(solver, f, target, toe_vec, foot_R, rolled):
    """The roll's rotations on every frame, as the round before made them."""
    plan = solver.prep.foot[f.name]
    k = rolled.reach.axes(plan, solver.up)
    R = axis_angle_fl(np.ascontiguousarray(k.T), rolled.roll)
    turned = matvec_fl(R, toe_vec.T).T
    ankle = target + plan.pivot[:, None] * (toe_vec - turned)
    return solver._above_ground(f, ankle, turned), matmul_fl(R, foot_R), turned, R


@pytest.mark.parametrize("name", ["cmu_unidentified_jog", "cmu_01_01_playground_forward_jumps"])
def test_the_roll_on_its_turning_frames_is_the_whole_clips(clip_dir, name):
    solver = _solver(clip_dir, name)
    rolled_any = False
    for f, target, toe_vec, foot_R, delta, allowance in roll_inputs(solver, solver.feet):
        rolled = solver.roller.roll(f, target, toe_vec, foot_R, delta, allowance)
        if rolled is None:
            continue
        rolled_any = True
        start, stop = rolled.span
        assert 0 < stop - start < len(target)  # a few windows, not the clip
        want_target, want_R, want_toe, R = _dense(solver, f, target, toe_vec, foot_R, rolled)
        assert np.array_equal(rolled.target, want_target)
        assert np.array_equal(rolled.foot_R, want_R)
        assert np.array_equal(rolled.toe_vec, want_toe)
        assert np.array_equal(rolled.R, R[:, :, start:stop])
        still = np.r_[rolled.roll[:start], rolled.roll[stop:]]
        assert (still == 0).all() and not np.signbit(still).any()
        assert rolled.roll[start] != 0 and rolled.roll[stop - 1] != 0
    assert rolled_any


def test_flat_toes_as_with_the_whole_clips_rotations(clip_dir):
    solver = _solver(clip_dir, "cmu_unidentified_jog")
    solver.plan()
    rolls = solver.roller.rolls
    assert rolls
    got = solver.roller.flat_toes()
    feet = [f for f in rolls if f.toe_joint != f.ankle]
    for f in feet:
        (start, stop), R_at, rolled = rolls[f]
        R = np.broadcast_to(np.eye(3)[:, :, None], rolled.shape).copy()
        R[:, :, start:stop] = R_at
        unrolled = matmul_fl(R, rolled, transpose_a=True)
        edit = solver.local_R[f.toe_joint]
        whole = matmul_fl(rolled, matmul_fl(unrolled, edit), transpose_a=True)
        toe = got[f.toe_joint]
        # turned on the span alone: outside it the edit's own toe (rolledᵀ·rolled·local
        # is that to rounding), on it the whole clip's formula
        assert np.array_equal(toe[:, :, :start], edit[:, :, :start])
        assert np.array_equal(toe[:, :, stop:], edit[:, :, stop:])
        assert np.abs(toe - whole).max() < 1e-14


def test_the_knees_of_a_long_result_share_one_stack_per_read():
    rng = np.random.default_rng(9)
    n = 50
    parents = [-1, 0, 1, 0, 3]  # two legs: hips 1, 3 and knees 2, 4 hanging from them
    world_R = [axis_angle_fl(rows._unit_rows(rng.standard_normal((n, 3))).T, rng.random(n))]
    world_R *= 5
    hip_G = np.stack([world_R[1], world_R[3]], axis=2)
    knee_local = np.stack([world_R[0], world_R[0]], axis=2)
    knees = rm._KneesWorld(parents, [1, 3], [2, 4], world_R, hip_G, knee_local)
    whole = knees.stacked()
    first = knees.joint(0)()
    second = knees.joint(1)()
    assert second.base is first.base  # one stack while a reader holds a knee of it
    assert np.array_equal(first, whole[:, :, 0]) and np.array_equal(second, whole[:, :, 1])
    assert not first.flags.writeable
    base = first.base
    del first, second
    again = knees.joint(1)()
    assert np.array_equal(again, whole[:, :, 1])
    del base, again
    assert knees._shared is not None and knees._shared() is None  # let go with its readers


def test_the_roll_window_systems_named_by_their_pins_are_their_weights_systems():
    rng = np.random.default_rng(19)
    fps = 120.0
    systems = roll._RollSystems()
    w = np.where(rng.random(200) < 0.4, roll.ROLL_HEEL_W, 1.0)
    first = systems.get((3, 203), w, fps)
    w[[5, 6]] += 7.0  # the caller pins on: the held system keeps the weights it was made of
    assert systems.get((3, 203), w, fps) is first
    assert first.w[5] != w[5]
    pinned = systems.get((3, 203, b"pins"), w, fps)
    fresh = roll._roll_system(w.copy(), fps)
    assert np.array_equal(pinned.w, fresh.w) and np.array_equal(pinned.factor, fresh.factor)
    for a, b in zip(pinned.bands, fresh.bands, strict=True):
        assert np.array_equal(a, b)


def test_a_foot_plans_roll_smoothing_is_the_same_with_its_systems_held(clip_dir):
    solver = _solver(clip_dir, "cmu_01_01_playground_forward_jumps")
    values = np.zeros(solver.edited.n_frames)
    values[[200, 201, 202, 1100, 1950]] = [0.2, 0.3, 0.25, 0.4, 0.1]
    for f in solver.feet:
        plan = solver.prep.foot[f.name]
        plan.roll_systems._held.clear()
        cold = solver.roller.smoothing.smooth_above(values, plan)
        assert len(plan.roll_systems._held)
        assert np.array_equal(solver.roller.smoothing.smooth_above(values, plan), cold)
