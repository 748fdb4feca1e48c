"""The one rotations module, checked against scipy and against hand-built cases."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from eqapp.core.motion.bvh import load_bvh, parse_bvh
from eqapp.core.motion.motion import euler_channels
from eqapp.core.motion.rotations import (
    align_angles,
    axis_angle_fl,
    axis_angle_matrices,
    continuous_log,
    euler_fl,
    euler_nearest_fl,
    euler_to_quaternions,
    exp_fl,
    exp_rotvecs,
    left_product_matrices,
    log_fl,
    log_matrices,
    mean_quaternions,
    rotation_between,
    rotation_between_fl,
    rotvec_matrices_fl,
)

ORDERS = ["ZYX", "XYZ", "YXZ", "ZXY", "XZY", "YZX"]


def test_axis_angle_equals_scipy_in_both_layouts():
    rng = np.random.default_rng(1)
    axis = rng.normal(size=(50, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    angle = rng.uniform(-4, 4, size=50)
    want = Rotation.from_rotvec(axis * angle[:, None]).as_matrix()
    assert_allclose(axis_angle_matrices(axis, angle), want, atol=1e-14)
    assert_allclose(np.moveaxis(axis_angle_fl(axis.T, angle), -1, 0), want, atol=1e-14)


def test_rotation_between_takes_a_to_b_by_the_shortest_arc():
    rng = np.random.default_rng(2)
    a, b = rng.normal(size=(40, 3)), rng.normal(size=(40, 3))
    R = rotation_between(a, b)
    a_hat = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b_hat = b / np.linalg.norm(b, axis=-1, keepdims=True)
    assert_allclose(np.einsum("fab,fb->fa", R, a_hat), b_hat, atol=1e-12)
    assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    angle = np.linalg.norm(Rotation.from_matrix(R).as_rotvec(), axis=-1)
    assert_allclose(angle, np.arccos(np.sum(a_hat * b_hat, axis=-1)), atol=1e-9)
    assert_allclose(np.moveaxis(rotation_between_fl(a.T, b.T), -1, 0), R, atol=1e-15)


def test_log_and_exp_equal_scipy_up_to_a_half_turn():
    rng = np.random.default_rng(3)
    axis = rng.normal(size=(200, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    v = axis * rng.uniform(0, np.pi - 1e-6, size=(200, 1))
    v[:5] = 0.0
    v[5:10] = axis[5:10] * (np.pi - 1e-4)  # the near-half-turn branch
    R = Rotation.from_rotvec(v).as_matrix()
    assert_allclose(exp_rotvecs(v), R, atol=1e-13)
    assert_allclose(log_matrices(R), v, atol=1e-9)
    assert_allclose(log_fl(np.moveaxis(R, 0, -1)).T, v, atol=1e-9)
    assert_allclose(np.moveaxis(exp_fl(v.T), -1, 0), R, atol=1e-13)


@pytest.mark.parametrize("order", [*ORDERS, "Z", "XY"])
def test_euler_to_quaternions_equals_scipy(order):
    rng = np.random.default_rng(4)
    angles = rng.uniform(-400, 400, size=(30, len(order)))
    got = Rotation.from_quat(euler_to_quaternions(order, angles))
    want = Rotation.from_euler(order, angles, degrees=True)
    assert np.all(got.approx_equal(want, atol=1e-12))


@pytest.mark.parametrize("order", ORDERS)
def test_principal_euler_equals_scipy_unwrapped(order):
    t = np.linspace(0, 1, 400)
    want = np.stack([300 * t - 150, 60 * np.sin(6 * t), 700 * t], axis=-1)  # b within ±90
    R = Rotation.from_euler(order, want, degrees=True).as_matrix()  # (F, 3, 3)
    got = euler_fl(order, R.transpose(1, 2, 0)[:, :, None])  # (3, 1, F)
    # scipy's principal angles, made continuous: the first angle starts in (-180, 180]
    assert_allclose(got[:, 0].T, want - [0, 0, 360 * np.round(want[0, 2] / 360)], atol=1e-9)


@pytest.mark.parametrize("order", ORDERS)
def test_nearest_euler_follows_the_reference_branch_and_turns(order):
    # Each joint's channels are one of the two Euler solutions, shifted by whole turns; a
    # reference within 40° of them must give exactly them back.
    rng = np.random.default_rng(5)
    k, n = 4, 300
    t = np.linspace(0, 1, n)
    a = 120 * np.sin(5 * t + rng.uniform(0, 6, size=(k, 1)))
    b = 70 * np.sin(3 * t + rng.uniform(0, 6, size=(k, 1)))
    c = 150 * np.cos(4 * t + rng.uniform(0, 6, size=(k, 1)))
    other = np.array([True, False, True, False])[:, None]
    truth = np.stack(
        [np.where(other, a + 180, a), np.where(other, 180 - b, b), np.where(other, c + 180, c)]
    )  # (3, k, n)
    truth += 360.0 * rng.integers(-2, 3, size=(3, k, 1))
    R = Rotation.from_euler(order, truth.transpose(1, 2, 0).reshape(-1, 3), degrees=True)
    R_fl = R.as_matrix().reshape(k, n, 3, 3).transpose(2, 3, 0, 1)
    reference = truth + rng.uniform(-40, 40, size=truth.shape)
    assert_allclose(euler_nearest_fl(order, R_fl, reference), truth, atol=1e-8)


def test_euler_channels_follow_the_reference_branch():
    # (a, b, c) and (a+180, 180-b, c+180) are the same rotation: the reference decides.
    angles = np.array([[30.0, 120.0, -40.0]])
    R = Rotation.from_euler("ZYX", angles, degrees=True).as_matrix()
    text = (
        "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Yrotation Xrotation\n"
        "End Site\n{\nOFFSET 0 1 0\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.01\n30 120 -40\n"
    )
    sk = parse_bvh(text).skeleton
    assert_allclose(euler_channels(sk, R[:, None], previous=angles), angles, atol=1e-9)
    principal = euler_channels(sk, R[:, None])
    assert_allclose(principal, [[210.0 - 360.0, 60.0, 140.0]], atol=1e-9)


def test_rotvec_matrices_match_scipy():
    rng = np.random.default_rng(4)
    k, n = 4, 300
    mean = Rotation.random(k, random_state=5)
    v = rng.normal(size=(k, n, 3)) * 2.5  # angles past 180° and 360° too
    v[0, :5] = 0.0
    v[0, 5:10] *= 1e-9
    out = np.empty((3, 3, k, n))
    rotvec_matrices_fl(left_product_matrices(mean.as_quat()), *np.moveaxis(v, -1, 0), out)
    want = np.stack([(mean[i] * Rotation.from_rotvec(v[i])).as_matrix() for i in range(k)])
    assert_allclose(out.transpose(2, 3, 0, 1), want, atol=1e-13)


def test_continuous_log_passes_a_half_turn_without_a_jump():
    angle = np.linspace(0, 1.5 * np.pi, 300)  # past 180° from the mean
    q = Rotation.from_rotvec(np.outer(angle, [0.0, 0.0, 1.0])).as_quat()[:, None]
    q[::3] *= -1  # either sign
    v = continuous_log(q, np.array([[0.0, 0.0, 0.0, 1.0]]))
    assert_allclose(v[:, 0, 2], angle, atol=1e-9)


def test_mean_quaternion_is_sign_blind_and_matches_scipy():
    rot = Rotation.from_euler("zyx", [[10, 20, 5], [30, -10, 0], [20, 5, 15]], degrees=True)
    q = rot.as_quat()[:, None]
    q[1] *= -1
    mean = Rotation.from_quat(mean_quaternions(q)[0])
    assert mean.approx_equal(rot.mean(), atol=1e-9)


def test_align_angles_shifts_whole_turns_only():
    ref = np.array([[0.0], [350.0], [710.0]])
    got = align_angles(np.array([[360.0], [-5.0], [-12.0]]), ref)
    assert_allclose(got, [[0.0], [355.0], [708.0]])


@pytest.mark.parametrize("name", ["cmu_02_01_walk", "perception_neuron_milad_idle"])
def test_motion_quaternions_equal_scipy_from_the_channels(clip_dir, name):
    m = load_bvh(clip_dir / f"{name}.bvh")
    q = m.local_quaternions()
    assert np.all(q[..., 3] >= 0)
    sk = m.skeleton
    for j, order in enumerate(sk.rotation_orders):
        want = Rotation.from_euler(order, m.channels[:, sk.rotation_columns[j]], degrees=True)
        assert np.all(Rotation.from_quat(q[:, j]).approx_equal(want, atol=1e-12))
