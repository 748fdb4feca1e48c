import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from eqapp.core.edit.bands import decompose
from eqapp.core.edit.equalizer import Equalizer
from eqapp.core.motion.bvh import load_bvh, parse_bvh, save_bvh
from eqapp.core.motion.kinematics import TurnedSites

from ._clips import frames, load_clip

LEGS = ["LeftUpLeg", "RightUpLeg", "LeftLeg", "RightLeg"]


@pytest.fixture(scope="module")
def walk(clip_dir):
    return load_clip(clip_dir, "cmu_02_01_walk")


def _round_trip(motion, tmp_path):
    path = tmp_path / "out.bvh"
    save_bvh(motion, path)
    return load_bvh(path)


@pytest.mark.parametrize("n", [1, 2, 3, 7, 17, 100, 343])
@pytest.mark.parametrize("wavelet", ["haar", "db4", "sym5"])
@pytest.mark.parametrize("rotations", ["rotvec", "euler"])
@pytest.mark.parametrize("transform", ["swt", "dwt"])
def test_all_gains_one_gives_the_input_back(walk, tmp_path, transform, rotations, wavelet, n):
    clip = frames(walk, n)
    eq = Equalizer(clip, wavelet=wavelet, transform=transform, rotations=rotations)
    # 1 + 1e-13 is not 1: the whole path runs (sum of bands, inverse map, Euler channels, FK)
    G = np.full((len(eq.joint_names), len(eq.bands)), 1.0 + 1e-13)
    out = _round_trip(eq.apply_matrix(G, np.full(len(eq.bands), 1.0 + 1e-13)), tmp_path)
    np.testing.assert_allclose(out.channels, clip.channels, atol=1e-6)
    again = _round_trip(eq.apply({}), tmp_path)
    np.testing.assert_allclose(again.channels, clip.channels, atol=1e-6)


@pytest.mark.parametrize(
    "name",
    ["cmu_131_03_mj_start_hop_stop", "perception_neuron_milad_idle", "optitrack_arena_louise_long"],
)
def test_all_gains_one_on_other_skeletons(clip_dir, tmp_path, name):
    clip = load_bvh(clip_dir / f"{name}.bvh")  # wraps, |middle angle| > 90°, 6-channel joints
    eq = Equalizer(clip)
    G = np.full((len(eq.joint_names), len(eq.bands)), 1.0 + 1e-13)
    out = _round_trip(eq.apply_matrix(G), tmp_path)
    np.testing.assert_allclose(out.channels, clip.channels, atol=1e-6)


def test_the_api_shape(walk):
    eq = Equalizer(walk)
    assert eq.levels == 4
    assert eq.bands == ["A", "D4", "D3", "D2", "D1"]
    assert eq.band_hz["A"] == pytest.approx((0.0, 3.75), abs=1e-3)
    assert eq.band_hz["D1"] == pytest.approx((30.0, 60.0), abs=1e-3)
    assert eq.joint_names[0] == "Hips" and len(eq.joint_names) == 31
    assert eq.channel_names("Hips")[3:] == ["Xposition", "Yposition", "Zposition"]
    assert eq.channel_names("LeftLeg") == ["rotvec.x", "rotvec.y", "rotvec.z"]
    parts = eq.components("LeftLeg")
    assert list(parts) == eq.bands
    np.testing.assert_allclose(sum(parts.values()), eq.signal("LeftLeg"), atol=1e-10)
    assert eq.signal("Hips").shape == (walk.n_frames, 6)
    assert eq.band_arrays.shape == (5, walk.n_frames, 96)


def _swing(motion, joint):
    col = motion.skeleton.rotation_columns[motion.skeleton.index(joint)][2]  # Xrotation (ZYX)
    assert motion.skeleton.channels[motion.skeleton.index(joint)][-1] == "Xrotation"
    x = motion.channels[:, col]
    return np.ptp(x), x.mean()


@pytest.mark.parametrize("rotations", ["rotvec", "euler"])
def test_large_steps(walk, rotations):
    eq = Equalizer(walk, rotations=rotations)
    out = eq.apply({j: {"A": 1.5} for j in LEGS})
    for joint in LEGS:
        (p0, m0), (p1, m1) = _swing(walk, joint), _swing(out, joint)
        assert 1.35 < p1 / p0 < 1.65, (joint, p1 / p0)
        assert abs(m1 - m0) < 1.0, (joint, m1 - m0)


def _fine(bands):
    return (bands[3:] ** 2).sum()  # D2 + D1


def test_jittering_knees(walk):
    eq = Equalizer(walk)
    out = eq.apply({j: {"D1": 3.0, "D2": 3.0} for j in ("LeftLeg", "RightLeg")})
    for joint in ("LeftLeg", "RightLeg"):
        col = walk.skeleton.rotation_columns[walk.skeleton.index(joint)]
        before = decompose(walk.channels[:, col], levels=4)
        after = decompose(out.channels[:, col], levels=4)
        assert _fine(after) > 4 * _fine(before)
        assert np.abs(after[0] - before[0]).max() < 0.5  # degrees: A as it was


def test_all_gains_zero_gives_the_mean_pose(walk):
    eq = Equalizer(walk)
    out = eq.apply({"*": {b: 0.0 for b in eq.bands}})
    q = out.local_quaternions()
    q = q * np.sign(q[..., 3:4] + 1e-12)
    assert np.abs(q - q[0]).max() < 1e-9  # every joint holds one rotation
    mean = Rotation.from_quat(walk.local_quaternions()[:, walk.skeleton.index("LeftLeg")]).mean()
    got = Rotation.from_quat(q[0, walk.skeleton.index("LeftLeg")])
    assert (got * mean.inv()).magnitude() < 1e-3
    height = out.channels[:, 1]
    assert np.ptp(height) < 1e-9
    np.testing.assert_allclose(height[0], walk.channels[:, 1].mean())


def test_an_edit_crossing_180_degrees_in_euler_mode_has_no_jump():
    n = 240
    t = np.arange(n)
    sweep = 170 + 20 * t / (n - 1) + 2 * np.sin(t / 3.0)  # 170 → 190 with a wiggle
    wrapped = (sweep + 180) % 360 - 180  # written as … 179, -179 … -170
    rows = "\n".join(f"0 10 0 0 0 0 10 {y:.6f} 5" for y in wrapped)
    text = (
        "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition "
        "Zrotation Yrotation Xrotation\nJOINT Spin\n{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation "
        "Yrotation Xrotation\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\n}\n"
        f"MOTION\nFrames: {n}\nFrame Time: 0.0083333\n{rows}\n"
    )
    clip = parse_bvh(text)
    eq = Equalizer(clip, rotations="euler")
    out = eq.apply({"Spin": {"A": 1.3, "D2": 2.0, "D1": 2.0}})
    y = out.channels[:, 7]
    step = np.abs(np.diff(np.unwrap(y, period=360)))
    assert step.max() < 5.0  # the unwrapped channel is smooth
    R = Rotation.from_quat(out.local_quaternions()[:, 1])
    assert (R[1:] * R[:-1].inv()).magnitude().max() < np.deg2rad(5)
    unwrapped = np.unwrap(y, period=360)
    assert unwrapped.max() > 185  # the edit really went through 180°


def test_incremental_edits_match_a_fresh_equalizer(walk):
    eq = Equalizer(walk)
    rng = np.random.default_rng(3)
    for _ in range(5):
        gains = {
            str(j): {"A": float(rng.uniform(0, 2)), "D1": float(rng.uniform(0, 2))}
            for j in rng.choice(eq.joint_names, 4, replace=False)
        }
        root = {"A": float(rng.uniform(0, 2))}
        out = eq.apply(gains, root)
        fresh = Equalizer(walk).apply(gains, root)
        np.testing.assert_allclose(out.channels, fresh.channels, atol=1e-9)
        np.testing.assert_allclose(out.global_positions(), fresh.global_positions(), atol=1e-9)
        from eqapp.core.motion.motion import Motion

        plain = Motion(walk.skeleton, walk.frame_time, out.channels)
        np.testing.assert_allclose(out.global_positions(), plain.global_positions(), atol=1e-8)


def test_successive_results_stay_correct_and_independent(walk):
    # the results share the joints a move leaves alone: an older one must not change when a
    # newer one is made, and each must be what a fresh equalizer gives for its own gains
    from eqapp.core.motion.motion import Motion

    eq = Equalizer(walk)
    steps = [
        ({"LeftUpLeg": {"A": 1.7}}, None),
        ({"LeftUpLeg": {"A": 1.7}, "Spine": {"D1": 0.2}}, {"A": 0.5}),
        ({"LeftUpLeg": {"A": 1.0}, "Spine": {"D1": 0.2}}, {"A": 1.0}),
        ({"*": {"A": 0.3}}, None),
    ]
    results = []
    for gains, root in steps:
        out = eq.apply(gains, root)
        out.global_positions()  # each result's arrays built before the next move
        results.append(out)
    for (gains, root), out in zip(steps, results, strict=True):
        fresh = Equalizer(walk).apply(gains, root)
        np.testing.assert_array_equal(out.channels, fresh.channels)
        np.testing.assert_array_equal(out.global_positions(), fresh.global_positions())
        np.testing.assert_array_equal(out.world_fl()[0], fresh.world_fl()[0])
        np.testing.assert_array_equal(out.local_rotations_fl(), fresh.local_rotations_fl())
        plain = Motion(walk.skeleton, walk.frame_time, out.channels)
        np.testing.assert_allclose(out.global_positions(), plain.global_positions(), atol=1e-8)
    assert not np.allclose(results[0].channels, results[1].channels)
    assert not results[0].channels.flags.writeable
    assert not results[0].global_positions().flags.writeable


def test_a_result_pickles_with_its_arrays(walk):
    import pickle

    out = Equalizer(walk).apply({"LeftLeg": {"D1": 0.0}})
    back = pickle.loads(pickle.dumps(out))
    np.testing.assert_array_equal(back.channels, out.channels)
    np.testing.assert_allclose(back.global_positions(), out.global_positions(), atol=1e-9)


def test_gain_matrix(walk):
    eq = Equalizer(walk)
    G = eq.gain_matrix({"*": {"D1": 0.0}, "LeftLeg": {"A": 1.5, "D1": 2.0}})
    assert G.shape == (31, 5)
    assert G[0, 4] == 0.0 and G[eq.joint_names.index("LeftLeg"), 4] == 2.0
    assert G[eq.joint_names.index("LeftLeg"), 0] == 1.5 and G[0, 0] == 1.0
    with pytest.raises(KeyError, match="unknown joint 'Nope'"):
        eq.gain_matrix({"Nope": {"A": 1}})
    with pytest.raises(KeyError, match=r"unknown band 'Z'; bands are A, D4..D1"):
        eq.gain_matrix({"LeftLeg": {"Z": 1}})
    with pytest.raises(ValueError, match=r"\(31, 5\)"):
        eq.apply_matrix(np.ones((3, 5)))


def test_root_gains_move_the_travel_not_the_rotation(walk):
    eq = Equalizer(walk)
    out = eq.apply({}, root_gains={"A": 0.0, "D4": 0.0, "D3": 0.0, "D2": 0.0, "D1": 0.0})
    assert np.ptp(out.channels[:, 1]) < 1e-9  # height flat
    np.testing.assert_allclose(out.channels[:, 3:], walk.channels[:, 3:], atol=1e-9)


def test_every_joint_changing_at_once_matches_the_signal_map(walk):
    # the worst case (a "*" slider, a preset) through the incremental fast path, against the
    # plain inverse map and forward kinematics from the channels alone
    eq = Equalizer(walk)
    rng = np.random.default_rng(8)
    for _ in range(3):
        G = rng.uniform(0.0, 2.0, size=(len(eq.joint_names), len(eq.bands)))
        out = eq.apply_matrix(G)
        W = G[eq._map.column_joint].T
        S = (eq.band_arrays * W[:, None, :]).sum(axis=0)
        want = eq._map.to_motion(S)
        np.testing.assert_allclose(out.channels, want.channels, atol=1e-8)
        from eqapp.core.motion.motion import Motion

        plain = Motion(walk.skeleton, walk.frame_time, out.channels)
        np.testing.assert_allclose(out.global_positions(), plain.global_positions(), atol=1e-8)
        np.testing.assert_allclose(out.global_matrices(), plain.global_matrices(), atol=1e-10)


@pytest.mark.parametrize("compact", [False, True])
def test_a_long_clip_equalizes_and_rectifies_without_its_world_rotations_whole(
    clip, monkeypatch, compact
):
    import eqapp.core.edit.equalizer as equalizer_module
    import eqapp.core.motion.motion as motion_module
    from eqapp.core.feet.rectify import rectify

    whole = load_bvh(clip("cmu_01_01_playground_forward_jumps"))
    monkeypatch.setattr(motion_module, "WORLD_WHOLE_BYTES", 0)  # every clip counts as long
    if compact:  # and every result's rotations as long: its world rotations let go
        monkeypatch.setattr(equalizer_module, "DENSE_ROTATIONS_BYTES", 0)
    m = load_bvh(clip("cmu_01_01_playground_forward_jumps"))
    outputs, results = [], []
    for clip_ in (whole, m):
        eq = Equalizer(clip_)
        G = np.ones((len(eq.joint_names), len(eq.bands)))
        G[:, 0] = 1.3
        every = eq.apply_matrix(G)
        fixed = rectify(every, clip_)
        G[:] = 1.0
        G[2, 1] = 1.4  # one leg: the others' world rotations are the input's
        one = eq.apply_matrix(G)
        outputs.append(
            (
                every.global_positions(),
                fixed.channels,
                fixed.global_positions(),
                one.global_positions(),
                one.end_site_positions(),
                one.world_fl()[0],
                every.world_fl()[0],  # a long result's built in one pass
                fixed.world_fl()[0],  # and through rectify's overlay of them
            )
        )
        results.append(every)
    for mine, theirs in zip(*outputs, strict=True):
        np.testing.assert_array_equal(mine, theirs)
    assert m.computed("rotations_fl") is None
    assert m.joint_pieces("rotations_fl").made() < m.skeleton.n_joints
    held = results[1].joint_pieces("rotations_fl").own.values()
    # (the joints without children's, made when read, are made: world_fl read them)
    arrays = sum(
        isinstance(R, np.ndarray) or getattr(R, "held", lambda: None)() is not None for R in held
    )
    # a long result keeps what rebuilds its world rotations when read, not them; for its
    # End Sites' parents with their sites' offsets turned (the window draws each result's)
    sites = {s.parent for s in m.skeleton.end_sites}
    assert arrays == (0 if compact else m.skeleton.n_joints)
    if compact:
        own = results[1].joint_pieces("rotations_fl").own
        assert {j for j, R in own.items() if isinstance(R, TurnedSites)} == sites
