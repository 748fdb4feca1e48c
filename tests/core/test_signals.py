import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from eqapp.core.edit.signals import SignalMap, matrices_to_channels
from eqapp.core.motion.bvh import load_bvh, parse_bvh

from ._clips import load_clip

CLIPS = [
    "cmu_02_01_walk",
    "cmu_131_03_mj_start_hop_stop",
    "optitrack_arena_louise_long",
    "perception_neuron_milad_idle",
    "cmu_01_14_playground_climb_jump_down",
]


@pytest.mark.parametrize("rotations", ["rotvec", "euler"])
@pytest.mark.parametrize("name", CLIPS)
def test_signals_map_back_to_the_same_channels(clip_dir, name, rotations):
    m = load_bvh(clip_dir / f"{name}.bvh")  # T-pose frame, wraps and all
    smap = SignalMap(m, rotations)
    out = smap.to_motion(smap.signals)
    np.testing.assert_allclose(out.channels, m.channels, atol=1e-6)
    np.testing.assert_allclose(out.global_positions(), m.global_positions(), atol=1e-6)


def test_layout_labels_and_root_translation(clip_dir):
    m = load_clip(clip_dir, "cmu_02_01_walk")
    smap = SignalMap(m)
    assert smap.n_signals == 31 * 3 + 3
    assert smap.labels[0] == [
        "rotvec.x",
        "rotvec.y",
        "rotvec.z",
        "Xposition",
        "Yposition",
        "Zposition",
    ]
    assert SignalMap(m, "euler").labels[0][:3] == ["Zrotation", "Yrotation", "Xrotation"]
    # horizontal travel is detrended: the walk goes ~tens of units, the residual is small
    travel = m.channels[:, [0, 2]]
    residual = smap.signals[:, smap.joint_columns[0][[3, 5]]]
    assert np.ptp(travel, axis=0).max() > 5 * np.ptp(residual, axis=0).max()


def test_rotation_vectors_stay_continuous_through_a_turn_around():
    # A root turning 350° about Y (the channel passing ±180° on the way): no jump in v.
    n = 200
    yaw = np.linspace(-170, 180, n)
    rows = "\n".join(f"0 0 0 {a:.6f} 0 0" for a in yaw)
    text = (
        "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition "
        "Yrotation Xrotation Zrotation\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\n"
        f"MOTION\nFrames: {n}\nFrame Time: 0.01\n{rows}\n"
    )
    m = parse_bvh(text)
    smap = SignalMap(m)
    v = smap.signals[:, :3]
    assert np.abs(np.diff(v, axis=0)).max() < np.deg2rad(3)
    assert np.ptp(v[:, 1]) > np.deg2rad(340)
    out = smap.to_motion(smap.signals)
    np.testing.assert_allclose(out.channels, m.channels, atol=1e-6)


def test_euler_channels_follow_the_reference_branch():
    # (a, b, c) and (a+180, 180-b, c+180) are the same rotation: the reference decides.
    angles = np.array([[30.0, 120.0, -40.0]])
    R = Rotation.from_euler("ZYX", angles, degrees=True).as_matrix()
    text = (
        "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Yrotation Xrotation\n"
        "End Site\n{\nOFFSET 0 1 0\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.01\n30 120 -40\n"
    )
    sk = parse_bvh(text).skeleton
    got = matrices_to_channels(sk, R[:, None], reference=angles)
    np.testing.assert_allclose(got, angles, atol=1e-9)
    principal = matrices_to_channels(sk, R[:, None])
    np.testing.assert_allclose(principal, [[210.0 - 360.0, 60.0, 140.0]], atol=1e-9)


def test_rotvec_matrices_match_scipy():
    from eqapp.core.edit.signals import rotvec_coefficients, rotvec_matrices_fl

    rng = np.random.default_rng(4)
    k, n = 4, 300
    mean = Rotation.random(k, random_state=5)
    v = rng.normal(size=(k, n, 3)) * 2.5  # angles past 180° and 360° too
    v[0, :5] = 0.0
    v[0, 5:10] *= 1e-9
    out = np.empty((3, 3, k, n))
    rotvec_matrices_fl(rotvec_coefficients(mean.as_quat()), *np.moveaxis(v, -1, 0), out)
    want = np.stack([(mean[i] * Rotation.from_rotvec(v[i])).as_matrix() for i in range(k)])
    np.testing.assert_allclose(out.transpose(2, 3, 0, 1), want, atol=1e-13)


@pytest.mark.parametrize("order", ["ZYX", "XYZ", "YXZ", "ZXY", "XZY", "YZX"])
def test_closed_form_euler_matches_nearest_solution(order):
    from eqapp.core.edit.signals import euler_from_entries, euler_nearest_fl, nearest_solution

    rng = np.random.default_rng(6)
    k, n = 3, 400
    R = Rotation.random(k * n, random_state=7).as_matrix().reshape(k, n, 3, 3)
    R_fl = np.ascontiguousarray(R.transpose(2, 3, 0, 1))
    reference = rng.uniform(-500, 500, size=(3, k, n))  # branches, whole turns, jumps
    got = euler_nearest_fl(order, R_fl, reference)
    first, mid, last = euler_from_entries(order, lambda a, b: R_fl[a, b].T)
    want = nearest_solution(first, mid, last, reference.transpose(2, 1, 0))
    np.testing.assert_allclose(got, want.transpose(2, 1, 0), atol=1e-9)
    back = Rotation.from_euler(order, got.transpose(1, 2, 0).reshape(-1, 3), degrees=True)
    np.testing.assert_allclose(back.as_matrix().reshape(k, n, 3, 3), R, atol=1e-12)


@pytest.mark.parametrize("name", CLIPS)
def test_local_quaternions_from_the_channels(clip_dir, name):
    from eqapp.core.edit.signals import local_quaternions

    m = load_bvh(clip_dir / f"{name}.bvh")
    q = local_quaternions(m)
    want = m.local_quaternions()
    sign = np.where(np.sum(q * want, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    np.testing.assert_allclose(q * sign, want, atol=1e-12)
