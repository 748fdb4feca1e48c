"""Motion and forward kinematics: hand-computed chains, scipy as the reference, real clips."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

import eqapp
from eqapp.core.motion.motion import Motion, euler_channels, forward_kinematics, motion_from_local
from eqapp.core.motion.rotations import euler_to_matrices
from eqapp.core.motion.skeleton import EndSite, Skeleton

ORDERS = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]
ROT = {"X": "Xrotation", "Y": "Yrotation", "Z": "Zrotation"}
POS = ("Xposition", "Yposition", "Zposition")


def chain(channels, offsets, end_site=None) -> Skeleton:
    """A single chain: joint k's parent is k - 1."""
    n = len(channels)
    sites = () if end_site is None else (EndSite(n - 1, tuple(end_site)),)
    return Skeleton(
        tuple(f"J{k}" for k in range(n)),
        np.arange(-1, n - 1),
        np.array(offsets, dtype=float),
        tuple(tuple(c) for c in channels),
        sites,
    )


def rot(order: str) -> tuple[str, ...]:
    return tuple(ROT[a] for a in order)


# -- hand-computed chains ----------------------------------------------------------------


def test_three_joint_chain_with_90_degree_turns():
    sk = chain([rot("Z"), rot("Z"), rot("Z")], [[0, 0, 0], [1, 0, 0], [1, 0, 0]], [1, 0, 0])
    m = Motion(sk, 0.1, [[90, 90, 0], [0, 0, 0], [-90, 0, 90]])
    assert_allclose(
        m.global_positions(),
        [
            [[0, 0, 0], [0, 1, 0], [-1, 1, 0]],
            [[0, 0, 0], [1, 0, 0], [2, 0, 0]],
            [[0, 0, 0], [0, -1, 0], [0, -2, 0]],
        ],
        atol=1e-12,
    )
    assert_allclose(m.end_site_positions(), [[[-2, 1, 0]], [[3, 0, 0]], [[1, -2, 0]]], atol=1e-12)
    assert m.end_site_positions().shape == (3, 1, 3)


@pytest.mark.parametrize(
    ("order", "angles", "expected"),
    [
        # intrinsic, as BVH composes its channels: R = R_first · R_second · R_third
        ("ZX", [90, 90], [0, 0, 1]),  # Rz(90)·Rx(90)·(0,1,0)
        ("XZ", [90, 90], [-1, 0, 0]),  # Rx(90)·Rz(90)·(0,1,0)
        ("YXZ", [90, 90, 0], [1, 0, 0]),  # Ry(90)·Rx(90)·(0,1,0)
        ("XYZ", [0, 90, 90], [0, 0, 1]),  # Ry(90)·Rz(90)·(0,1,0) = Ry(90)·(-1,0,0)
        ("ZYX", [90, 0, 90], [0, 0, 1]),  # Rz(90)·Rx(90)·(0,1,0)
        ("YZX", [90, 90, 0], [0, 0, 1]),  # Ry(90)·Rz(90)·(0,1,0) = Ry(90)·(-1,0,0)
    ],
)
def test_rotation_order_is_intrinsic_in_channel_order(order, angles, expected):
    sk = chain([rot(order), ()], [[0, 0, 0], [0, 1, 0]])
    m = Motion(sk, 0.1, [angles])
    assert_allclose(m.global_positions()[0, 1], expected, atol=1e-12)


def test_channel_values_land_in_their_own_order():
    # "Yrotation Xrotation Zrotation" holds Y first: R = Ry·Rx·Rz.
    sk = chain([rot("YXZ"), ()], [[0, 0, 0], [0, 0, 1]])
    angles = [30.0, -50.0, 70.0]
    m = Motion(sk, 0.1, [angles])
    R = Rotation.from_euler("YXZ", angles, degrees=True).as_matrix()
    assert_allclose(m.local_matrices()[0, 0], R, atol=1e-15)
    assert_allclose(m.global_positions()[0, 1], R @ [0, 0, 1], atol=1e-15)


def test_position_channels_replace_the_offset():
    sk = chain(
        [POS + rot("Z"), POS, ("Yposition",)],
        [[100, 100, 100], [5, 5, 5], [7, 8, 9]],
    )
    m = Motion(sk, 0.1, [[1, 2, 3, 90, 0.5, 0, 0, 4]])
    t = m.local_translations()[0]
    assert_allclose(t, [[1, 2, 3], [0.5, 0, 0], [7, 4, 9]])  # the OFFSET is not added
    p = m.global_positions()[0]
    assert_allclose(p[0], [1, 2, 3])
    assert_allclose(p[1], [1, 2.5, 3], atol=1e-12)  # Rz(90)·(0.5, 0, 0) = (0, 0.5, 0)
    assert_allclose(p[2], [1 - 4, 2.5 + 7, 3 + 9], atol=1e-12)  # Rz(90)·(7, 4, 9)


def test_six_channel_joint_below_the_root():
    sk = chain([rot("Z"), POS + rot("ZYX"), ()], [[0, 0, 0], [9, 9, 9], [1, 0, 0]], [0, 2, 0])
    m = Motion(sk, 0.1, [[90, 1, 0, 0, 90, 0, 0]])
    p = m.global_positions()[0]
    assert_allclose(p, [[0, 0, 0], [0, 1, 0], [-1, 1, 0]], atol=1e-12)
    assert_allclose(m.end_site_positions()[0, 0], [-1, -1, 0], atol=1e-12)  # Rz(180)·(0,2,0)
    assert_allclose(m.global_matrices()[0, 2], euler_to_matrices("Z", [180.0]), atol=1e-12)


def test_joint_without_channels_keeps_its_offset():
    sk = chain([rot("X"), (), rot("X")], [[0, 0, 0], [0, 1, 0], [0, 1, 0]])
    m = Motion(sk, 0.1, [[90, 90]])
    assert_allclose(m.global_positions()[0], [[0, 0, 0], [0, 0, 1], [0, 0, 2]], atol=1e-12)
    assert_allclose(m.local_matrices()[0, 1], np.eye(3))


def test_tree_with_two_branches_and_tiled_frames():
    sk = Skeleton(
        ("R", "A", "B", "A2"),
        np.array([-1, 0, 0, 1]),
        np.array([[0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0]], dtype=float),
        (rot("ZYX"), rot("XYZ"), rot("YZX"), rot("ZXY")),
    )
    rng = np.random.default_rng(1)
    one = rng.uniform(-180, 180, (1, 12))
    m1 = Motion(sk, 0.1, one)
    m5 = Motion(sk, 0.1, np.repeat(one, 5, axis=0))
    for f in range(5):
        assert_allclose(m5.global_positions()[f], m1.global_positions()[0], atol=1e-13)
        assert_allclose(m5.global_matrices()[f], m1.global_matrices()[0], atol=1e-13)
    # Hand composition for the deepest joint.
    R0 = Rotation.from_euler("ZYX", one[0, 0:3], degrees=True)
    R1 = Rotation.from_euler("XYZ", one[0, 3:6], degrees=True)
    expected = R0.apply([1, 0, 0]) + (R0 * R1).apply([0, 1, 0])
    assert_allclose(m1.global_positions()[0, 3], expected, atol=1e-13)


# -- Euler angles ---------------------------------------------------------------------------


@pytest.mark.parametrize("order", ORDERS)
def test_euler_to_matrices_equals_scipy(order):
    rng = np.random.default_rng(abs(hash(order)) % 2**32)
    angles = rng.uniform(-360, 360, (4, 5, 3))
    expected = Rotation.from_euler(order, angles.reshape(-1, 3), degrees=True).as_matrix()
    got = euler_to_matrices(order, angles)
    assert got.shape == (4, 5, 3, 3)
    assert_allclose(got, expected.reshape(4, 5, 3, 3), atol=1e-14)


@pytest.mark.parametrize("order", ["X", "Y", "Z", "ZX", "YZ", "XY"])
def test_euler_to_matrices_with_fewer_axes(order):
    angles = np.array([[12.5, -80.0][: len(order)], [170.0, 33.0][: len(order)]])
    expected = Rotation.from_euler(order, angles, degrees=True).as_matrix()
    assert_allclose(euler_to_matrices(order, angles), expected, atol=1e-14)


def test_euler_to_matrices_checks_the_angle_count():
    with pytest.raises(ValueError, match="needs 3 angles"):
        euler_to_matrices("ZYX", np.zeros((4, 2)))


# -- real clips against an independent slow FK ---------------------------------------------


def slow_fk(m: Motion, frame: int) -> np.ndarray:
    """One frame, one joint at a time, with scipy Rotations and the channel names."""
    sk = m.skeleton
    values = m.channels[frame]
    col = 0
    R_glob, p_glob = [], []
    for j, chans in enumerate(sk.channels):
        t = np.array(sk.offsets[j], dtype=float)
        order, angles = "", []
        for name in chans:
            if name.endswith("position"):
                t["XYZ".index(name[0])] = values[col]
            else:
                order += name[0]
                angles.append(values[col])
            col += 1
        R = Rotation.from_euler(order, angles, degrees=True) if order else Rotation.identity()
        p = sk.parents[j]
        if p < 0:
            R_glob.append(R)
            p_glob.append(t)
        else:
            R_glob.append(R_glob[p] * R)
            p_glob.append(p_glob[p] + R_glob[p].apply(t))
    return np.array(p_glob)


@pytest.mark.parametrize(
    "name",
    [
        "cmu_131_01_mj_start_walk_stop",
        "optitrack_arena_louise_long",
        "perception_neuron_milad_idle",
    ],
)
def test_global_positions_agree_with_slow_fk(clip, name):
    m = eqapp.load_bvh(clip(name))
    p = m.global_positions()
    assert p.shape == (m.n_frames, m.skeleton.n_joints, 3)
    scale = np.abs(p).max()
    for f in (0, 1, m.n_frames // 3, m.n_frames - 1):
        assert_allclose(p[f], slow_fk(m, f), rtol=0, atol=1e-10 * scale)


def test_public_forward_kinematics_matches_motion(clip):
    m = eqapp.load_bvh(clip("perception_neuron_milad_idle"))
    R, p = forward_kinematics(m.skeleton, m.local_matrices(), m.local_translations())
    assert_allclose(p, m.global_positions(), atol=1e-12)
    assert_allclose(R, m.global_matrices(), atol=1e-14)


def test_quaternions_match_matrices(clip):
    m = eqapp.load_bvh(clip("cmu_02_01_walk"))
    q = m.global_quaternions()
    assert q.shape == (m.n_frames, 31, 4)
    back = Rotation.from_quat(q.reshape(-1, 4)).as_matrix().reshape(m.n_frames, 31, 3, 3)
    assert_allclose(back, m.global_matrices(), atol=1e-12)
    ql = m.local_quaternions()
    back = Rotation.from_quat(ql.reshape(-1, 4)).as_matrix().reshape(m.n_frames, 31, 3, 3)
    assert_allclose(back, m.local_matrices(), atol=1e-12)


def test_end_sites_on_a_real_clip(clip):
    m = eqapp.load_bvh(clip("cmu_02_01_walk"))
    sites = m.skeleton.end_sites
    e = m.end_site_positions()
    assert e.shape == (m.n_frames, len(sites), 3)
    R, p = m.global_matrices(), m.global_positions()
    for k, site in enumerate(sites):
        f = 100
        assert_allclose(e[f, k], p[f, site.parent] + R[f, site.parent] @ site.offset, atol=1e-12)


def test_derived_arrays_are_read_only_and_cached(clip):
    m = eqapp.load_bvh(clip("cmu_02_01_walk"))
    p = m.global_positions()
    assert m.global_positions() is p
    for array in (p, m.global_matrices(), m.local_matrices(), m.local_translations()):
        with pytest.raises(ValueError):
            array[0, 0, 0] = 1.0


# -- Euler channels back from rotations -----------------------------------------------------


@pytest.mark.parametrize("name", ["cmu_131_01_mj_start_walk_stop", "perception_neuron_milad_idle"])
def test_motion_from_local_round_trip(clip, name):
    m = eqapp.load_bvh(clip(name))
    back = motion_from_local(m, m.local_quaternions())
    assert back.skeleton is m.skeleton
    assert back.frame_time == m.frame_time
    scale = np.abs(m.global_positions()).max()
    assert_allclose(back.global_positions(), m.global_positions(), atol=1e-9 * scale)
    # Position channels come back as they were.
    for columns in m.skeleton.position_columns:
        for column in columns.values():
            assert_allclose(back.channels[:, column], m.channels[:, column])
    # Away from gimbal lock (middle angle within ±80°) the angles themselves come back.
    for cols in m.skeleton.rotation_columns:
        if len(cols) != 3:
            continue
        ok = np.abs(m.channels[:, cols[1]]) < 80
        assert_allclose(back.channels[ok][:, cols], m.channels[ok][:, cols], atol=1e-7)


def test_motion_from_local_matrices_and_rotation_objects():
    sk = chain([POS + rot("ZXY"), rot("XZ")], [[0, 0, 0], [0, 1, 0]])
    ch = np.array([[1, 2, 3, 10, 20, 30, 40, 50], [4, 5, 6, -10, -20, -30, -40, -50]], float)
    m = Motion(sk, 0.1, ch)
    for rotations in (m.local_matrices(), m.local_quaternions()):
        assert_allclose(motion_from_local(m, rotations).channels, ch, atol=1e-10)
    as_rotation = Rotation.from_quat(m.local_quaternions().reshape(-1, 4))
    assert_allclose(motion_from_local(m, as_rotation).channels, ch, atol=1e-10)


def test_motion_from_local_stays_near_the_template_angles():
    # 350° and -10° are the same rotation: the rebuilt channel keeps the template's 350.
    sk = chain([rot("ZYX")], [[0, 0, 0]])
    ch = np.array([[350.0, 10.0, 20.0], [352.0, 10.0, 20.0], [355.0, 11.0, 19.0]])
    m = Motion(sk, 0.1, ch)
    back = motion_from_local(m, m.local_quaternions())
    assert_allclose(back.channels, ch, atol=1e-10)


def test_motion_from_local_with_a_new_frame_count():
    sk = chain([POS + rot("ZYX")], [[0, 0, 0]])
    m = Motion(sk, 0.1, np.zeros((3, 6)))
    q = Rotation.from_euler("ZYX", [[10, 20, 30]] * 5, degrees=True).as_quat()[:, None]
    with pytest.raises(ValueError, match="translations are needed"):
        motion_from_local(m, q)
    t = np.tile([[[1.0, 2.0, 3.0]]], (5, 1, 1))
    out = motion_from_local(m, q, t, frame_time=0.05)
    assert out.n_frames == 5 and out.frame_time == 0.05
    assert_allclose(out.channels, np.tile([1, 2, 3, 10, 20, 30], (5, 1)), atol=1e-10)


def test_euler_channels_rejects_a_wrong_shape():
    sk = chain([rot("ZYX"), rot("ZYX")], [[0, 0, 0], [0, 1, 0]])
    with pytest.raises(ValueError, match="rotations must be"):
        euler_channels(sk, np.zeros((4, 3, 4)))


def test_euler_channels_at_gimbal_lock_is_quiet_and_exact():
    sk = chain([rot("ZYX"), ()], [[0, 0, 0], [1, 0.5, 0.25]])
    m = Motion(sk, 0.1, [[30.0, 90.0, 10.0]])
    back = motion_from_local(m, m.local_quaternions())  # filterwarnings=error would catch one
    assert_allclose(back.global_positions(), m.global_positions(), atol=1e-9)


# -- the Motion object ----------------------------------------------------------------------


def test_motion_validates_its_input():
    sk = chain([rot("ZYX")], [[0, 0, 0]])
    with pytest.raises(ValueError, match="channels must be"):
        Motion(sk, 0.1, np.zeros((2, 4)))
    with pytest.raises(ValueError, match="frame_time must be positive"):
        Motion(sk, 0.0, np.zeros((2, 3)))


def test_motion_copies_its_channels_and_with_channels_keeps_the_skeleton():
    sk = chain([rot("ZYX")], [[0, 0, 0]])
    ch = np.zeros((2, 3))
    m = Motion(sk, 0.1, ch)
    ch[0, 0] = 45.0
    assert m.channels[0, 0] == 0.0
    assert m.fps == pytest.approx(10.0) and m.duration == pytest.approx(0.2)
    n = m.with_channels(np.ones((4, 3)))
    assert n.skeleton is sk and n.n_frames == 4 and n.frame_time == 0.1
    assert "1 joints, 2 frames" in repr(m)


def _from_pieces(m: Motion, **extra) -> tuple[Motion, dict]:
    R, t = m.local_rotations_fl(), m.local_translations_fl()
    Rg, pg = m.world_fl()
    J = m.skeleton.n_joints
    pieces = {
        "local_rotations_fl": [R[:, :, j].copy() for j in range(J)],
        "local_translations_fl": [t[:, j].copy() for j in range(J)],
        "rotations_fl": [Rg[:, :, j].copy() for j in range(J)],
        "positions_fl": [pg[:, j].copy() for j in range(J)],
    }
    return Motion.from_arrays(m.skeleton, m.frame_time, m.channels, pieces=pieces, **extra), pieces


def test_a_clip_built_from_pieces_gives_them_back_and_assembles_the_same_arrays(clip):
    import pickle

    m = eqapp.load_bvh(clip("cmu_02_01_walk"))
    built, pieces = _from_pieces(m)
    ankle = m.skeleton.index("LeftFoot")
    # handed out as they were given, nothing assembled
    assert built.joint_pieces("positions_fl")[ankle] is pieces["positions_fl"][ankle]
    assert built.computed("positions_fl") is None and built.computed("rotations_fl") is None
    np.testing.assert_array_equal(built.end_site_positions(), m.end_site_positions())
    np.testing.assert_array_equal(built.global_positions(), m.global_positions())
    assert built.computed("rotations_fl") is None  # neither needed the (3, 3, J, F) rotations
    for mine, theirs in zip(built.world_fl(), m.world_fl(), strict=True):
        np.testing.assert_array_equal(mine, theirs)
    np.testing.assert_array_equal(built.local_rotations_fl(), m.local_rotations_fl())
    assert not built.joint_pieces("rotations_fl")[ankle].flags.writeable
    # a clip without pieces hands out views of its whole arrays
    np.testing.assert_array_equal(
        m.joint_pieces("rotations_fl")[ankle], m.world_fl()[0][:, :, ankle]
    )
    again = pickle.loads(pickle.dumps(built))
    np.testing.assert_array_equal(again.global_positions(), m.global_positions())
    with pytest.raises(KeyError, match="pieces"):
        m.joint_pieces("global_p")


def test_pieces_must_be_one_per_joint_and_global_ones_go_together(clip):
    m = eqapp.load_bvh(clip("cmu_02_01_walk"))
    pg = m.joint_pieces("positions_fl")
    with pytest.raises(ValueError, match="together"):
        Motion.from_arrays(m.skeleton, m.frame_time, m.channels, pieces={"positions_fl": pg})
    with pytest.raises(ValueError, match="one per joint"):
        Motion.from_arrays(
            m.skeleton,
            m.frame_time,
            m.channels,
            pieces={"local_translations_fl": m.joint_pieces("local_translations_fl")[:3]},
        )
    with pytest.raises(ValueError, match="pieces"):
        Motion.from_arrays(m.skeleton, m.frame_time, m.channels, pieces={"global_p": pg})


def test_a_long_clip_makes_its_world_rotations_per_joint_with_the_same_values(clip, monkeypatch):
    import eqapp.core.motion.motion as motion_module
    from eqapp.core.feet.contacts import detect_contacts
    from eqapp.core.motion.roles import find_feet

    whole = eqapp.load_bvh(clip("cmu_02_01_walk"))
    Rg, pg = whole.world_fl()
    monkeypatch.setattr(motion_module, "WORLD_WHOLE_BYTES", 0)  # every clip counts as long
    m = eqapp.load_bvh(clip("cmu_02_01_walk"))
    np.testing.assert_array_equal(m.global_positions(), whole.global_positions())
    np.testing.assert_array_equal(m.end_site_positions(), whole.end_site_positions())
    feet = find_feet(m)
    contacts = detect_contacts(m, feet)
    assert contacts.feet == detect_contacts(whole, find_feet(whole)).feet
    ankle = feet[0].ankle
    pieces = m.joint_pieces("rotations_fl")
    np.testing.assert_array_equal(pieces[ankle], Rg[:, :, ankle])
    np.testing.assert_array_equal(m.joint_matrices(ankle), whole.global_matrices()[:, ankle])
    # the positions and the feet's chains only: the body's rotations never built whole
    assert m.computed("rotations_fl") is None
    assert 0 < pieces.made() < m.skeleton.n_joints
    assert np.shares_memory(m.positions_fl(), m.global_positions())
    # asked for whole, the same array; the pieces made so far become views of it
    np.testing.assert_array_equal(m.world_fl()[0], Rg)
    np.testing.assert_array_equal(m.world_fl()[1], pg)
    assert np.shares_memory(pieces[ankle], m.world_fl()[0])
