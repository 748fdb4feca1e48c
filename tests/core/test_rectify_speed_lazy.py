"""What a short rectified result makes only when read (its unturned joints' positions, its
childless joints' world rotations), the pieces made once per solve or per process (the
envelope's Gaussian kernel, the legs' length terms), and that each gives the values the
eager code gave, to the bit."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.ndimage import correlate1d, gaussian_filter1d

from eqapp.core.edit.equalizer import Equalizer
from eqapp.core.feet import rectify as rect
from eqapp.core.feet import reference
from eqapp.core.feet.contacts import detect_contacts
from eqapp.core.feet.rows import _gaussian_weights
from eqapp.core.motion.bvh import load_bvh
from eqapp.core.motion.kinematics import LazyPiece, _rotate_fl, descendants

DATA = Path(__file__).resolve().parents[1] / "data"


def _same_bits(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and np.array_equal(a.view(np.uint8), b.view(np.uint8))


@pytest.fixture(scope="module")
def walk():
    m = load_bvh(DATA / "cmu_02_01_walk.bvh")
    eq = Equalizer(m)
    G = np.ones((len(eq.joint_names), len(eq.bands)))
    G[:, 0] = 1.3
    G[:, 1] = 1.6  # the elbows' limits turn the arms too
    return m, eq.apply_matrix(G), detect_contacts(m)


def _turned(result, edited) -> set[int]:
    """The joints whose world rotations the result holds anew (turned and below them)."""
    own = result._pieces["rotations_fl"].own
    return set(descendants(edited.skeleton.parents, list(own)).tolist())


def test_unturned_positions_are_made_when_read_as_the_edit_moved_by_the_root(walk):
    m, edited, contacts = walk
    res = rect.solve_rectify(edited, m, contacts)
    out = res.motion
    positions = out._pieces["positions_fl"]
    turned = _turned(out, edited)
    sk = edited.skeleton
    # the root's shift, as the plan makes it (the same every time: the plan is kept)
    shift = rect._Solver(edited, m, contacts, rect.find_feet(m)).plan()[0]
    move = np.ascontiguousarray(shift.T)
    lazy = [j for j in range(sk.n_joints) if isinstance(positions.own[j], LazyPiece)]
    assert lazy and not set(lazy) & turned
    for j in lazy:
        assert positions.own[j].held() is None  # nothing made before it is read
    for j in lazy:
        p = out.joint_pieces("positions_fl")[j]
        assert _same_bits(p, edited.joint_pieces("positions_fl")[j] + move)
        assert positions.own[j].held() is p  # kept once read
        assert not p.flags.writeable


def test_childless_world_rotations_are_their_parents_times_their_own(walk):
    m, edited, contacts = walk
    out = rect.solve_rectify(edited, m, contacts).motion
    sk = edited.skeleton
    own = out._pieces["rotations_fl"].own
    childless = set(range(sk.n_joints)) - {int(p) for p in sk.parents}
    lazy = [j for j, v in own.items() if isinstance(v, LazyPiece)]
    assert lazy and set(lazy) <= childless
    world = out.joint_pieces("rotations_fl")
    local = out.local_rotations_fl()
    for j in lazy:
        at = slice(10, 40)
        part = own[j].frames(at)  # a drawn block alone, before the whole is made
        whole = world[j]
        parent = world[int(sk.parents[j])]
        assert _same_bits(whole, _rotate_fl(parent, edited_local(edited, j), None))
        assert _same_bits(part, whole[..., at])
        assert np.allclose(local[:, :, j], edited.local_rotations_fl()[:, :, j], atol=1e-12)


def edited_local(edited, j):
    return edited.joint_pieces("local_rotations_fl")[j]


def test_a_move_against_the_kept_plan_is_a_fresh_plans_to_the_bit(walk):
    """The window's moves reuse the reference's plan: the same result as one made anew."""
    m, edited, contacts = walk
    rect.solve_rectify(edited, m, contacts)  # the plan made and kept
    kept = reference._prepared(m, contacts, rect.find_feet(m), m.fps)
    again = rect.solve_rectify(edited, m, contacts)
    assert reference._prepared(m, contacts, rect.find_feet(m), m.fps) is kept
    reference._PREPARED.clear()
    fresh = rect.solve_rectify(edited, m, contacts)
    assert _same_bits(again.anchors, fresh.anchors)
    assert _same_bits(again.motion.channels, fresh.motion.channels)
    assert _same_bits(again.motion.global_positions(), fresh.motion.global_positions())


@pytest.mark.parametrize("n", [5, 97, 2752])
@pytest.mark.parametrize("sigma", [0.75, 9.0, 9.25, 36 / 4])
def test_the_kept_gaussian_kernel_gives_gaussian_filter1d_to_the_bit(n, sigma):
    x = np.maximum(np.random.default_rng(n).standard_normal(n), 0.0)
    want = gaussian_filter1d(x, sigma, mode="nearest")
    assert _same_bits(correlate1d(x, _gaussian_weights(sigma), mode="nearest"), want)
    assert _gaussian_weights(sigma) is _gaussian_weights(sigma)  # made once


def test_the_legs_length_terms_are_made_once_a_solve_and_give_the_formula(walk):
    m, edited, contacts = walk
    solver = rect._Solver(edited, m, contacts, rect.find_feet(m))
    f = solver.feet[0]
    a2, b2 = solver._bones2(f)
    for flexion in (0.0, 0.4, 2.5, 4.0):
        got = solver._length_at(f, flexion)
        c = np.cos(min(max(flexion, 0.0), np.pi))
        assert _same_bits(got, np.sqrt(a2 + b2 + 2 * np.sqrt(a2 * b2) * c))
    terms = solver._lengths[f.name]
    solver._length_at(f, 1.0)
    assert solver._lengths[f.name] is terms


def test_ground_height_clamps_to_the_fitted_floor_as_np_clip(walk):
    _, _, contacts = walk
    assert contacts.ground_extent is not None
    (lo1, hi1), (lo2, hi2) = contacts.ground_extent
    h1, h2 = (a for a in range(3) if a != contacts.up_index)
    rng = np.random.default_rng(3)
    points = rng.uniform(-2, 2, (500, 3)) * (max(hi1 - lo1, hi2 - lo2) + 1.0)
    c0, c1, c2 = contacts.ground
    want = c0 + c1 * np.clip(points[:, h1], lo1, hi1) + c2 * np.clip(points[:, h2], lo2, hi2)
    assert _same_bits(contacts.ground_height(points), want)
