"""Rectify's fast paths compute numpy's own values to the bit: rows
taken with np.take, rotations and scalings a component at a time, right-hand sides a
column at a time, and the second roll pass reading the first's leg needs."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from eqapp.core.feet import banded, rows
from eqapp.core.feet import rectify as rm
from eqapp.core.motion.rotations import rotate_about

from ._rectify_clips import roll_inputs

RNG = np.random.default_rng(8)


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@pytest.mark.parametrize("n", [1, 7, 300])
def test_rotate_about_on_the_rolls_grid_is_rodrigues_to_the_bit(n):
    v, k = RNG.standard_normal((n, 3)), _unit(RNG.standard_normal((n, 3)))
    grid = np.radians(np.linspace(0.0, 40.0, 41))[:, None]  # (A, 1), the roll's grid
    for angle in (grid, RNG.standard_normal((5, n)), RNG.standard_normal(n)):
        c, s = np.cos(angle)[..., None], np.sin(angle)[..., None]
        kv = (k[..., 0] * v[..., 0] + k[..., 1] * v[..., 1] + k[..., 2] * v[..., 2])[..., None]
        formula = v * c + np.cross(k, v) * s + k * kv * (1 - c)
        assert np.array_equal(rotate_about(v, k, angle), formula)


def test_rows_unit_rows_and_any_rows_match_numpy():
    x = RNG.standard_normal((500, 3))
    x[::7] = 0.0
    for layout in (x, np.asfortranarray(x)):
        idx = np.sort(RNG.choice(500, 200, replace=False))
        assert np.array_equal(rows._rows(layout, idx), layout[idx])
        assert np.array_equal(rows._any_rows(layout != 0), np.any(layout != 0, axis=-1))
        v0, v1, v2 = layout[:, 0], layout[:, 1], layout[:, 2]
        want = layout / np.maximum(np.sqrt(v0 * v0 + v1 * v1 + v2 * v2), 1e-12)[:, None]
        assert np.array_equal(rows._unit_rows(layout), want)


@pytest.mark.parametrize("shape", [(400, 1), (400, 3), (400, 2)])
def test_weighted_and_one_column_solves_match_the_broadcast(shape):
    w = RNG.random(400) + 0.1
    y = RNG.standard_normal(shape)
    for layout in (y, np.asfortranarray(y), np.ascontiguousarray(y.T).T):
        rhs = banded._weighted(w, layout)
        assert rhs.flags.f_contiguous
        assert np.array_equal(rhs, w[:, None] * layout)
    system = banded.Banded(w, 3.0, 0.5, 1e-9)
    column = RNG.standard_normal(400)
    assert np.array_equal(system.solve_column(column), system.solve(column[:, None]).ravel())


def test_the_second_roll_pass_reads_what_a_fresh_one_computes(clip_dir):
    import eqapp
    from eqapp.core.feet.contacts import detect_contacts
    from eqapp.core.motion.roles import find_feet

    original = eqapp.load_bvh(clip_dir / "cmu_unidentified_jog.bvh")
    names = set(original.skeleton.names)
    legs = [j for j in ("LeftUpLeg", "RightUpLeg", "LeftLeg", "RightLeg") if j in names]
    edited = eqapp.Equalizer(original).apply({j: {"A": 1.5} for j in legs})
    feet = find_feet(original)
    contacts = detect_contacts(original, feet)

    solver = rm._Solver(edited, original, contacts, feet)
    rolled_any = False
    for f, target, toe_vec, foot_R, delta, allowance in roll_inputs(solver, feet):
        first = solver.roller.roll(f, target, toe_vec, foot_R, delta, allowance)
        if first is None:
            continue
        rolled_any = True
        lowered = allowance + 0.02 * solver.prep.leg_size * solver.prep.foot[f.name].planted
        again = solver.roller.roll(f, target, toe_vec, foot_R, delta, lowered, first)  # reads reach
        remade = replace(first, reach=solver.roller.reach(f, target, toe_vec, delta))
        fresh = solver.roller.roll(f, target, toe_vec, foot_R, delta, lowered, remade)
        for name in ("target", "foot_R", "toe_vec", "span", "R", "roll", "wanted"):
            assert np.array_equal(getattr(again, name), getattr(fresh, name)), name
    assert rolled_any


def test_set_rows_and_sparse_cos_sin_match_numpy():
    for layout in (RNG.standard_normal((300, 3)), RNG.standard_normal((3, 300)).T):
        idx = np.sort(RNG.choice(300, 120, replace=False))
        values = RNG.standard_normal((120, 3))
        want, got = np.array(layout), np.array(layout)
        want[idx] = values
        rows._set_rows(got, idx, values)
        assert np.array_equal(got, want)
    angle = np.zeros(500)
    angle[RNG.choice(500, 60, replace=False)] = RNG.random(60) * 0.7
    angle[3] = -0.0
    for a in (angle, RNG.random(50)):  # mostly zero, and mostly not
        c, s = rows._cos_sin(a)
        assert np.array_equal(c, np.cos(a)) and np.array_equal(s, np.sin(a))
        assert np.array_equal(np.signbit(s), np.signbit(np.sin(a)))
