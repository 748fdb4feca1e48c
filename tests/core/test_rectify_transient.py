"""What rectify's plan lets go of while it works (a long clip's transient peak), and that the
arrays it now makes piecewise are the same bits as made whole."""

from __future__ import annotations

import weakref

import numpy as np
import pytest

from eqapp.core.edit.equalizer import Equalizer
from eqapp.core.feet import rectify as rect
from eqapp.core.feet import roll as roll_module
from eqapp.core.motion.kinematics import matmul_fl
from eqapp.core.motion.rotations import exp_fl, log_fl

from ._rectify_clips import load

# clips whose feet roll in both of the plan's passes, the second for less than the first
ROLLING = ("cmu_01_01_playground_forward_jumps", "cmu_unidentified_jog", "cmu_02_01_walk")


def _edit(name: str, gain: float = 1.3):
    m = load(name)
    eq = Equalizer(m)
    G = np.ones((len(eq.joint_names), len(eq.bands)))
    G[:, 0] = gain
    return m, eq.apply_matrix(G)


class _Watch:
    """Weak references to the plan's arrays as it makes them, and what was still alive
    when the second roll pass made each rolled foot's rotations."""

    def __init__(self, monkeypatch):
        self.first: dict[str, list[weakref.ref]] = {}  # a foot's first-pass rotations
        self.current = ""
        self.alive_in_second: list[int] = []
        self.unrolled: dict[str, weakref.ref] = {}
        self.rolled_twice: set[str] = set()
        self.alive_at_ik: list[str] = []
        roll, orient, ik = (
            roll_module._FootRoll.roll,
            rect._Solver._foot_orientations,
            rect._Solver._ik_parts,
        )
        watch = self

        def watched_roll(self, f, target, toe_vec, foot_R, delta, allowance, before=None):
            second = before is not None
            last_R = None if before is None else weakref.ref(before.R)
            watch.current = f.name
            held = [before]  # handed on, not held here (a local would keep it alive)
            del before
            out = roll(self, f, target, toe_vec, foot_R, delta, allowance, held.pop())
            if out is None:
                return out
            if second and out.R is not last_R():
                watch.rolled_twice.add(f.name)  # rolled again, for less: new rotations
            if not second:
                watch.first[f.name] = [weakref.ref(out.R), weakref.ref(out.foot_R)]
            return out

        def watched_orient(self):
            out = orient(self)
            watch.unrolled = {k: weakref.ref(v) for k, v in out.items()}
            return out

        def watched_ik(self, *args):
            watch.alive_at_ik = [k for k, r in watch.unrolled.items() if r() is not None]
            return ik(self, *args)

        real_axis_angle = roll_module.axis_angle_fl

        def watched_axis_angle(*args):
            refs = watch.first.get(watch.current)
            if refs:  # the foot's second pass: what of its first pass is still alive
                watch.alive_in_second.append(sum(r() is not None for r in refs))
            return real_axis_angle(*args)

        monkeypatch.setattr(roll_module._FootRoll, "roll", watched_roll)
        monkeypatch.setattr(rect._Solver, "_foot_orientations", watched_orient)
        monkeypatch.setattr(rect._Solver, "_ik_parts", watched_ik)
        monkeypatch.setattr(roll_module, "axis_angle_fl", watched_axis_angle)


@pytest.mark.parametrize("name", ROLLING)
def test_the_second_roll_pass_holds_none_of_the_first_s_rotations(monkeypatch, name):
    """Where the second pass rolls a foot for less than the first did, that foot's first-pass
    rotations and rolled orientations (0.18x the channels of a long clip) are gone before
    it makes its own, and a foot it rolled has let its unrolled orientations go by the IK
    (they were held to its end)."""
    m, edited = _edit(name)
    watch = _Watch(monkeypatch)
    rect.rectify(edited, m)
    if not watch.rolled_twice:
        pytest.skip(f"{name}: no foot rolled again for less")
    assert watch.alive_in_second and max(watch.alive_in_second) == 0
    assert not set(watch.alive_at_ik) & watch.rolled_twice


@pytest.mark.parametrize("name", ROLLING)
def test_roll_blocks_give_the_whole_span_s_bits(monkeypatch, name):
    """The rolled foot orientations made ROLL_BLOCK frames at a time (a block of 7: many,
    the last short) are the same bits as in one block."""
    m, edited = _edit(name)
    monkeypatch.setattr(roll_module, "ROLL_BLOCK", 10**9)
    whole = rect.rectify(edited, m)
    monkeypatch.setattr(roll_module, "ROLL_BLOCK", 7)
    blocks = rect.rectify(edited, m)
    np.testing.assert_array_equal(blocks.channels, whole.channels)
    np.testing.assert_array_equal(blocks.global_positions(), whole.global_positions())


@pytest.mark.parametrize("name", ROLLING)
def test_each_foot_s_orientations_are_the_stacked_feet_s_bits(monkeypatch, name):
    """_foot_orientations, one foot at a time and each foot its own array, gives the bits
    both feet stacked gave (its earlier form: the correction's log, ease and exp over a
    (3, 3, L, F) stack)."""
    m, edited = _edit(name)
    orient, seen = rect._Solver._foot_orientations, []

    def checked(solver):
        got = orient(solver)
        feet = solver.feet
        stacked = np.stack([solver.world_R[f.ankle] for f in feet], axis=-2)
        want = np.stack([solver.prep.ankle_R(f) for f in feet], axis=2)
        corr = log_fl(matmul_fl(want, np.swapaxes(stacked, 0, 1)))
        eased = np.stack([solver._ease(corr[:, i].T, f.name).T for i, f in enumerate(feet)], 1)
        out = matmul_fl(exp_fl(eased), stacked)
        for i, f in enumerate(feet):
            np.testing.assert_array_equal(got[f.name], out[:, :, i], err_msg=f.name)
            assert got[f.name].base is None  # its own array: let go when the foot rolls
        seen.append(len(feet))
        return got

    monkeypatch.setattr(rect._Solver, "_foot_orientations", checked)
    rect.rectify(edited, m)
    assert seen and seen[0] >= 2


def test_a_long_reference_keeps_no_local_rotations_rectify_read(monkeypatch):
    """Above WORLD_WHOLE_BYTES a clip's local rotations are held weakly, as its world
    rotations: the reference's toes' and elbows' that rectify reads (0.375x the channels of
    a 100,000-frame clip, held for the reference's life) are gone once the result is, and
    made again they are the same bits."""
    from eqapp.core.motion import motion as motion_module
    from eqapp.core.motion.bvh import load_bvh

    from ._rectify_clips import clip_dir

    monkeypatch.setattr(motion_module, "WORLD_WHOLE_BYTES", 0)
    m = load_bvh(clip_dir() / "cmu_01_01_playground_forward_jumps.bvh")
    eq = Equalizer(m)
    G = np.ones((len(eq.joint_names), len(eq.bands)))
    G[:, 0] = 1.3
    pieces = m.joint_pieces("local_rotations_fl")
    out = rect.rectify(eq.apply_matrix(G), m)
    read = [j for j in range(m.skeleton.n_joints) if j in pieces._made]
    assert read  # rectify read some of the reference's
    held = {j: pieces.held(j) for j in read}
    kept = {j: np.array(a) for j, a in held.items() if a is not None}
    del out, held
    assert all(pieces.held(j) is None for j in read)
    for j, a in kept.items():
        np.testing.assert_array_equal(pieces[j], a)
