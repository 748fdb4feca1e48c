"""A change of every joint's gains at once: the series for the half angles, the reused
temporaries and rotation arrays (a result someone holds is never written over)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from eqapp.core.edit.equalizer import Equalizer, _Scratch
from eqapp.core.motion.kinematics import child_world
from eqapp.core.motion.rotations import (
    _half_angles,
    left_product_matrices,
    rotvec_matrices_fl,
)

from ._clips import load_clip


@pytest.fixture(scope="module")
def walk(clip_dir):
    return load_clip(clip_dir, "cmu_02_01_walk")


def test_half_angles_match_the_closed_form_across_and_beyond_the_series_range():
    theta = np.concatenate([np.linspace(0.0, 3 * np.pi, 4001), [1e-9, 1e-200, 0.0, 40.0]])
    u = (theta * theta)[None]
    out = np.empty((2, *u.shape))
    _half_angles(u, out)
    np.testing.assert_allclose(out[0, 0], np.cos(theta / 2), rtol=0, atol=4e-16)
    sinc = np.where(theta > 0, np.sin(theta / 2) / np.where(theta > 0, theta, 1.0), 0.5)
    np.testing.assert_allclose(out[1, 0], sinc, rtol=0, atol=4e-16)


def test_rotvec_matrices_are_m_times_exp_v_with_and_without_scratch():
    rng = np.random.default_rng(3)
    k, n = 5, 700
    mean = Rotation.random(k, random_state=4)
    v = rng.normal(scale=1.5, size=(k, 3, n))  # some angles above π: the tan path too
    K = left_product_matrices(mean.as_quat())
    scratch = np.full((15, 8, n), np.nan)  # room for more joints than given; stale values
    for s in (None, scratch, scratch):
        out = rotvec_matrices_fl(K, v[:, 0], v[:, 1], v[:, 2], np.empty((3, 3, k, n)), s)
        for i in range(k):
            want = (mean[i] * Rotation.from_rotvec(v[i].T)).as_matrix()
            np.testing.assert_allclose(out[:, :, i].transpose(2, 0, 1), want, atol=1e-14)


def test_child_world_is_the_parent_transform_applied():
    rng = np.random.default_rng(5)
    n = 300
    P = Rotation.random(n, random_state=6).as_matrix()
    R = Rotation.random(n, random_state=7).as_matrix()
    pp = rng.normal(size=(n, 3))
    offset = np.array([0.3, -1.2, 2.0])
    for t in (np.broadcast_to(offset[:, None], (3, n)), rng.normal(size=(3, n))):
        Rg, pg = child_world(P.transpose(1, 2, 0), pp.T, R.transpose(1, 2, 0), t)
        np.testing.assert_allclose(Rg.transpose(2, 0, 1), P @ R, atol=1e-15)
        want = pp + np.einsum("fab,bf->fa", P, t)
        np.testing.assert_allclose(pg.T, want, atol=1e-14)


def test_many_moves_of_every_joint_match_a_fresh_equalizer_and_spare_held_results(
    walk, monkeypatch
):
    """The rotation arrays of a result gone are written over by a later move: a result still
    held (or a view of its arrays) keeps its values, and every result equals a fresh
    equalizer's."""
    reused = []
    take = _Scratch.take

    def counted(self, shape):
        a = take(self, shape)
        reused.append(a is not None)
        return a

    monkeypatch.setattr(_Scratch, "take", counted)
    eq = Equalizer(walk)
    shape = (len(eq.joint_names), len(eq.bands))
    rng = np.random.default_rng(8)
    gains = [rng.uniform(0.0, 2.0, shape) for _ in range(6)]
    held = eq.apply_matrix(gains[0])
    held_R = [np.array(r) for r in held.joint_pieces("local_rotations_fl")]
    view = held.joint_pieces("local_rotations_fl")[5]  # a view of a chunk array, held alone
    view_copy = np.array(view)
    for G in gains[1:]:
        out = eq.apply_matrix(G)
        fresh = Equalizer(walk).apply_matrix(G)
        np.testing.assert_array_equal(out.global_positions(), fresh.global_positions())
        np.testing.assert_array_equal(out.channels, fresh.channels)
        del out
    for j, r in enumerate(held.joint_pieces("local_rotations_fl")):
        np.testing.assert_array_equal(r, held_R[j])
    np.testing.assert_array_equal(view, view_copy)
    assert sum(reused) >= 4  # the arrays of the results let go were written over
    again = eq.apply_matrix(gains[0])
    np.testing.assert_array_equal(again.global_positions(), held.global_positions())


def test_the_joints_without_children_rotations_are_made_only_when_read(walk):
    """Every joint's gains changed: drawing positions makes no childless joint's local or
    world rotations; read later they (and everything from them) are those of the clip made
    from the result's channels, and the End Sites' the same bits as when read first."""
    from eqapp.core.motion.kinematics import LazyPiece
    from eqapp.core.motion.motion import Motion

    sk = walk.skeleton
    ends = [j for j in range(sk.n_joints) if sk.parents[j] >= 0 and j not in set(sk.parents)]
    assert ends
    eq = Equalizer(walk)
    G = np.random.default_rng(3).uniform(0.0, 2.0, (len(eq.joint_names), len(eq.bands)))
    first = eq.apply_matrix(G)
    sites_first = first.end_site_positions()  # read first: made then
    eq.apply_matrix(np.ones_like(G))
    out = eq.apply_matrix(G)
    positions = out.global_positions()
    world, local = out.joint_pieces("rotations_fl"), out.joint_pieces("local_rotations_fl")
    for j in ends:
        for pieces in (world, local):
            piece = pieces.own[j]
            assert isinstance(piece, LazyPiece) and piece.held() is None
    np.testing.assert_array_equal(out.end_site_positions(), sites_first)
    assert all(world.own[j].held() is not None for j in ends)
    again = Motion(sk, walk.frame_time, out.channels)
    np.testing.assert_allclose(positions, again.global_positions(), rtol=0, atol=1e-9)
    np.testing.assert_allclose(out.global_matrices(), again.global_matrices(), atol=1e-12)
    np.testing.assert_allclose(out.local_matrices(), again.local_matrices(), atol=1e-12)


def test_a_drawn_frame_places_its_end_sites_from_that_frame_alone(walk):
    """Every joint's gains changed: the window's FramePoints draws a frame's End Sites from
    that frame's rotations of the childless joints, never making theirs for the whole clip;
    the points are display_points' (made after, from the whole arrays)."""
    from eqapp.core.document.display import FramePoints, display_points
    from eqapp.core.motion.units import Units

    sk = walk.skeleton
    parents = {s.parent for s in sk.end_sites}
    eq = Equalizer(walk)
    G = np.random.default_rng(5).uniform(0.0, 2.0, (len(eq.joint_names), len(eq.bands)))
    out = eq.apply_matrix(G)
    units = Units(unit="test", up_axis="z", scale_to_cm=2.54, height=1.0)
    points = FramePoints(out, units, ground=0.3)
    frames = [points[f] for f in (0, 7, len(points) - 1, 7)]
    world, local = out.joint_pieces("rotations_fl"), out.joint_pieces("local_rotations_fl")
    lazy = [j for j in parents if j in world.own and hasattr(world.own[j], "held")]
    assert lazy  # the walk's End Sites hang from joints made when read
    assert all(world.own[j].held() is None and local.own[j].held() is None for j in lazy)
    whole = display_points(out, units, ground=0.3)
    for f, frame in zip((0, 7, -1, 7), frames, strict=True):
        np.testing.assert_allclose(frame, whole[f], rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(points), whole, rtol=0, atol=1e-12)
