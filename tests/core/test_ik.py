import numpy as np

from eqapp.core.feet.ik import _two_bone_ik_fl, knee_hinge, two_bone_ik, two_bone_ik_fl
from eqapp.core.motion.rotations import axis_angle_matrices


def _leg(F, bend_deg=10.0):
    hip = np.zeros((F, 3))
    knee = np.tile([0.0, -45.0, 0.0], (F, 1))
    b = np.deg2rad(bend_deg)
    ankle = knee + 43.0 * np.array([0.0, -np.cos(b), -np.sin(b)])  # shin swings back
    axis = np.tile([1.0, 0.0, 0.0], (F, 1))  # thigh × shin for a backward shin
    return hip, knee, ankle, axis


def _solved_ankle(hip, knee, ankle, target, axis):
    swing, bend, _ = two_bone_ik(hip, knee, ankle, target, axis)
    shin = (axis_angle_matrices(axis, bend) @ (ankle - knee)[..., None])[..., 0]
    return hip + (swing @ (knee - hip + shin)[..., None])[..., 0], bend


def test_reaches_a_reachable_target():
    rng = np.random.default_rng(1)
    hip, knee, ankle, axis = _leg(50)
    target = rng.normal(size=(50, 3)) * 5 + [0.0, -65.0, 5.0]  # well inside the 88 reach
    reached, _ = _solved_ankle(hip, knee, ankle, target, axis)
    assert np.abs(reached - target).max() < 1e-6


def test_current_pose_is_a_fixed_point():
    hip, knee, ankle, axis = _leg(3, bend_deg=30)
    swing, bend, _ = two_bone_ik(hip, knee, ankle, ankle, axis)
    assert np.abs(bend).max() < 1e-9 and np.abs(swing - np.eye(3)).max() < 1e-9


def test_smooth_as_the_target_leaves_the_reach():
    F = 400
    hip, knee, ankle, axis = _leg(F)
    target = np.zeros((F, 3))
    target[:, 1] = -np.linspace(70.0, 95.0, F)  # the leg is 88 long
    _reached, bend = _solved_ankle(hip, knee, ankle, target, axis)
    knee_angle = np.rad2deg(bend) + 10.0  # flexion from straight
    assert np.all(np.diff(knee_angle) <= 1e-9)  # straightens monotonically
    assert knee_angle.min() > 0  # never past straight
    # No snap: the per-step change grows and decays continuously through the shoulder
    # (a hard clamp jumps from ~1° per step to 0 in one step).
    assert np.abs(np.diff(knee_angle)).max() < 2.0
    assert np.abs(np.diff(knee_angle, 2)).max() < 0.25
    assert np.abs(np.diff(knee_angle)[-50:]).max() < 1e-3  # settled, not stuck oscillating


def test_no_knee_flip_on_a_straight_leg():
    F = 100
    hip, knee, _, axis = _leg(F)
    ankle = knee + np.array([0.0, -43.0, 0.0])  # dead straight: the triangle has no normal
    target = np.zeros((F, 3))
    target[:, 1] = -np.linspace(87.0, 70.0, F)
    target[:, 2] = np.linspace(-3, 3, F)  # passing in front of and behind the hip
    reached, bend = _solved_ankle(hip, knee, ankle, target, axis)
    assert np.all(bend >= -1e-9)  # bends the natural way every frame
    shin = reached - (reached + knee) / 2  # rough: the knee goes forward, never back
    swing, _, _ = two_bone_ik(hip, knee, ankle, target, axis)
    new_knee = (swing @ (knee - hip)[..., None])[..., 0]
    assert np.all(new_knee[:, 2] > -1e-6) and shin.shape == (F, 3)


def test_hinge_axis_from_the_knee_frame():
    hip, knee, ankle, _ = _leg(5, bend_deg=20)
    R = np.broadcast_to(np.eye(3), (5, 3, 3))
    assert np.allclose(knee_hinge(hip, knee, ankle, R), [1, 0, 0])


def test_frames_last_ik_matches_frames_first():
    rng = np.random.default_rng(3)
    hip, knee, ankle, axis = _leg(20, bend_deg=25)
    target = rng.normal(size=(20, 3)) * 8 + [0.0, -70.0, 5.0]
    swing, bend, reached = two_bone_ik(hip, knee, ankle, target, axis)
    s2, b2, r2 = two_bone_ik_fl(hip.T, knee.T, ankle.T, target.T, axis.T)
    assert np.allclose(np.moveaxis(s2, -1, 0), swing) and np.allclose(b2, bend)
    assert np.allclose(r2.T, reached)


def test_a_limited_bends_cosine_and_sine_are_its_own():
    # algebraic where the limit left the bend alone, libm's where it moved it
    rng = np.random.default_rng(4)
    hip, knee, ankle, axis = _leg(80, 30.0)
    target = rng.normal(size=(80, 3)) * 8 + [0.0, -70.0, 5.0]
    moved = np.zeros(80, dtype=bool)
    moved[::5] = True

    def limit(bend):
        return np.where(moved, np.minimum(bend, 0.2), bend)

    fl = [np.ascontiguousarray(x.T) for x in (hip, knee, ankle, target, axis)]
    free = _two_bone_ik_fl(*fl)[1]
    _, bend, _, cb, sb = _two_bone_ik_fl(*fl, limit=limit)
    changed = bend != free
    assert changed.any() and not changed.all()
    assert np.array_equal(cb[changed], np.cos(bend[changed]))
    assert np.array_equal(sb[changed], np.sin(bend[changed]))
    assert np.abs(cb - np.cos(bend)).max() < 1e-15 and np.abs(sb - np.sin(bend)).max() < 1e-15
