"""A change of every joint's gains: forward kinematics stepped after each chunk of rotations,
the rotation vectors summed component-major, one temporary for every joint's product; the
same values as one pass over the joints."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from eqapp.core.edit.equalizer import Equalizer, _ForwardSteps
from eqapp.core.motion.bvh import parse_bvh
from eqapp.core.motion.kinematics import forward_pieces
from eqapp.core.motion.motion import Motion
from eqapp.core.motion.rotations import _half_angles, _quaternion_matrices

from ._clips import load_clip

#: Rotation orders mixed so the equalizer's chunks (grouped by order) are not parents first:
#: the XYZ joints (Spine, Arm, Hand) come before their ZYX parents (Hips, Chest).
MIXED = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT Spine
  {
    OFFSET 0 10 0
    CHANNELS 3 Xrotation Yrotation Zrotation
    JOINT Chest
    {
      OFFSET 0 8 1
      CHANNELS 3 Zrotation Yrotation Xrotation
      JOINT Arm
      {
        OFFSET 5 0 0
        CHANNELS 3 Xrotation Yrotation Zrotation
        JOINT Hand
        {
          OFFSET 4 -1 0
          CHANNELS 3 Xrotation Yrotation Zrotation
          End Site
          {
            OFFSET 1 0 0
          }
        }
      }
    }
  }
  JOINT Leg
  {
    OFFSET 2 -9 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    End Site
    {
      OFFSET 0 -9 0
    }
  }
}
MOTION
"""


@pytest.fixture(scope="module")
def mixed() -> Motion:
    rng = np.random.default_rng(11)
    n = 240
    f = np.arange(n) / 30.0
    channels = np.concatenate(
        [
            np.stack([np.sin(f), 90 + 0.5 * np.cos(2 * f), 3 * f], axis=1),
            40 * np.sin(f[:, None] * rng.uniform(0.5, 3, 18) + rng.uniform(0, 6, 18))
            + rng.normal(scale=2.0, size=(n, 18)),
        ],
        axis=1,
    )
    rows = "\n".join(" ".join(f"{v:.6f}" for v in row) for row in channels)
    return parse_bvh(MIXED + f"Frames: {n}\nFrame Time: 0.0333333\n{rows}\n")


def _every_joint_gains(eq: Equalizer, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    shape = (len(eq.joint_names), len(eq.bands))
    return [rng.uniform(0.0, 2.0, shape) for _ in range(3)] + [np.ones(shape)]


def test_chunks_out_of_file_order_give_the_forward_kinematics_of_the_channels(mixed):
    """Chunks of one rotation order each, children's before their parents': forward
    kinematics waits for the parents, and every result is its own channels' clip."""
    assert mixed.skeleton.rotation_orders[1] != mixed.skeleton.rotation_orders[0]
    eq = Equalizer(mixed)
    for G in _every_joint_gains(eq, 3):
        out = eq.apply_matrix(G)
        fresh = Equalizer(mixed).apply_matrix(G)
        np.testing.assert_array_equal(out.global_positions(), fresh.global_positions())
        again = Motion(mixed.skeleton, mixed.frame_time, out.channels)
        np.testing.assert_allclose(out.global_positions(), again.global_positions(), atol=1e-9)
        np.testing.assert_allclose(out.world_fl()[0], again.world_fl()[0], atol=1e-12)


def test_forward_steps_equal_one_pass_in_any_order_of_chunks():
    rng = np.random.default_rng(5)
    parents = np.array([-1, 0, 1, 2, 1, 0, 5, 6, 6])
    n_frames, n = 50, len(parents)
    R = [Rotation.random(n_frames, random_state=i).as_matrix().transpose(1, 2, 0) for i in range(n)]
    t = [rng.normal(size=(3, 1)) * np.ones((1, n_frames)) for _ in range(n)]
    moved = np.arange(n)
    Rg_want, pg_want = [None] * n, [None] * n
    forward_pieces(parents, R, t, Rg_want, pg_want, moved)
    for chunks in ([[8, 3], [0, 1, 2], [4, 5, 6, 7]], [[0, 1, 2, 3, 4, 5, 6, 7, 8]], [[5], [0]]):
        Rg, pg = [None] * n, [None] * n
        steps = _ForwardSteps(parents, R, t, Rg, pg, moved)
        steps.expect([j for chunk in chunks for j in chunk])
        for chunk in chunks:
            steps.done(chunk)
        steps.finish()
        for j in range(n):
            np.testing.assert_array_equal(Rg[j], Rg_want[j])
            np.testing.assert_array_equal(pg[j], pg_want[j])


def test_rotation_vectors_are_the_weighted_sums_component_major(clip_dir):
    motion = load_clip(clip_dir, "cmu_02_01_walk")
    eq = Equalizer(motion)
    W = np.random.default_rng(2).uniform(0, 2, eq._identity.shape)
    # every joint, a few with gaps between them, one joint
    for joints in (np.flatnonzero(eq._rotating), np.array([1, 2, 5, 9, 10]), np.array([3])):
        S = eq._rotation_vectors(W, joints)
        cols = np.concatenate([eq._map.joint_columns[j][:3] for j in joints])
        want = eq.weighted_sum(W)[cols].reshape(len(joints), 3, -1)
        np.testing.assert_array_equal(S, want)
        assert S.transpose(1, 0, 2).flags.c_contiguous  # x, y, z: one block each


def test_half_angles_mend_large_angles_beside_a_nan():
    theta = np.array([[0.5, np.nan, 3.5 * np.pi / 2, 2.0]])
    out = np.empty((2, *theta.shape))
    _half_angles(theta * theta, out)
    ok = ~np.isnan(theta[0])
    np.testing.assert_allclose(out[0, 0, ok], np.cos(theta[0, ok] / 2), atol=4e-16)
    np.testing.assert_allclose(out[1, 0, ok], np.sin(theta[0, ok] / 2) / theta[0, ok], atol=4e-16)


def test_quaternion_matrices_are_the_homogeneous_form():
    """R(q) of any quaternion: c²·R(q/c), a unit one's the rotation (as the mean's 9×10
    coefficients gave it: no unit norm assumed)."""
    q = Rotation.random(400, random_state=9).as_quat().T[:, None]  # (4, 1, F)
    out, rows = np.empty((3, 3, 1, 400)), np.empty((9, 1, 400))
    _quaternion_matrices(q, rows, out)
    want = Rotation.from_quat(q[:, 0].T).as_matrix()
    np.testing.assert_allclose(out[:, :, 0].transpose(2, 0, 1), want, atol=1e-15)
    _quaternion_matrices(3.0 * q, rows, out)
    np.testing.assert_allclose(out[:, :, 0].transpose(2, 0, 1), 9.0 * want, atol=1e-14)
