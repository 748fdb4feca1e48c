"""The equalizer's fast path (rotation vectors → matrices a chunk of joints at a time, forward
kinematics per joint on the moved subtree, copy-on-write between results) against a naive
reference written here: scipy's exp map and a frame-by-frame forward kinematics, on a real
clip and on a zoo rig with deep chains, every joint at once and one joint at a time."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import eqapp.core.edit.equalizer as equalizer_module
from eqapp.core.edit.equalizer import Equalizer
from eqapp.core.motion.bvh import load_bvh
from eqapp.core.motion.motion import Motion

from ..zoo.rigs import build_rig


def reference_fk(motion: Motion) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World rotations (F, J, 3, 3), positions (F, J, 3) and End Sites (F, E, 3) of the
    clip's local rotations and translations, one joint at a time with frames-first matmul."""
    sk = motion.skeleton
    R, t = motion.local_matrices(), motion.local_translations()
    Rg, pg = np.empty_like(R), np.empty_like(t)
    for j, p in enumerate(sk.parents):
        if p < 0:
            Rg[:, j], pg[:, j] = R[:, j], t[:, j]
        else:
            Rg[:, j] = Rg[:, p] @ R[:, j]
            pg[:, j] = pg[:, p] + (Rg[:, p] @ t[:, j, :, None])[..., 0]
    sites = np.stack(
        [pg[:, s.parent] + Rg[:, s.parent] @ np.asarray(s.offset) for s in sk.end_sites], axis=1
    )
    return Rg, pg, sites


def reference_local(eq: Equalizer, G: np.ndarray) -> np.ndarray:
    """(F, Jr, 3, 3) the rotating joints' M · exp(v): v the gains' weighted sum of the bands
    (a plain sum over bands), M the mean rotation, through scipy."""
    smap = eq._map
    W = G[smap.column_joint].T  # (B, n)
    S = np.einsum("bn,nbf->nf", W, eq.band_arrays.transpose(2, 0, 1))
    v = np.stack([S[smap.joint_columns[j][:3]] for j in smap._rot_joints])  # (Jr, 3, F)
    mean = Rotation.from_quat(np.asarray(smap._mean_q))
    out = [(mean[i] * Rotation.from_rotvec(v[i].T)).as_matrix() for i in range(len(v))]
    return np.stack(out, axis=1)


def _gain_steps(eq: Equalizer, rng: np.random.Generator) -> list[np.ndarray]:
    """Every joint at once, then single joints and a pair (deep in the chain and near the
    root) moved one after another, then every joint again and back to all ones."""
    shape = (len(eq.joint_names), len(eq.bands))
    n = shape[0]
    steps = [rng.uniform(0.2, 1.8, shape)]
    G = np.ones(shape)
    for joints in ([n - 1], [n // 2], [1], [n // 3, 2 * n // 3], [0]):
        G = G.copy()
        G[joints, rng.integers(shape[1])] = rng.uniform(0.2, 1.8)
        steps.append(G)
    steps += [rng.uniform(0.2, 1.8, shape), np.ones(shape)]
    return steps


def _deep_rig() -> Motion:
    rig = build_rig("cmu_02_01_walk", "makehuman165_m")  # twist joints in the chains, toes
    return rig.motion


def _check(motion: Motion) -> None:
    eq = Equalizer(motion)
    extent = float(np.ptp(motion.global_positions())) or 1.0
    for G in _gain_steps(eq, np.random.default_rng(7)):
        out = eq.apply_matrix(G)
        local = out.local_matrices()[:, eq._map._rot_joints]
        np.testing.assert_allclose(local, reference_local(eq, G), rtol=0, atol=1e-9)
        Rg, pg, sites = reference_fk(out)
        np.testing.assert_allclose(out.global_matrices(), Rg, rtol=0, atol=1e-9)
        np.testing.assert_allclose(out.global_positions(), pg, rtol=0, atol=1e-9 * extent)
        np.testing.assert_allclose(out.end_site_positions(), sites, rtol=0, atol=1e-9 * extent)
        # the Euler channels written are the same rotations
        again = Motion(out.skeleton, out.frame_time, out.channels)
        np.testing.assert_allclose(again.local_matrices(), out.local_matrices(), atol=1e-9)


@pytest.mark.parametrize("compact", [False, True], ids=["dense", "long-clip path"])
def test_fast_path_equals_reference_on_a_real_clip(clip_dir, monkeypatch, compact):
    if compact:  # a long result's rotations: held as rotation vectors, world ones rebuilt
        monkeypatch.setattr(equalizer_module, "DENSE_ROTATIONS_BYTES", 0)
    motion = load_bvh(clip_dir / "cmu_01_01_playground_forward_jumps.bvh")
    _check(motion.with_channels(motion.channels[1:900]))


@pytest.mark.parametrize("compact", [False, True], ids=["dense", "long-clip path"])
def test_fast_path_equals_reference_on_a_deep_zoo_rig(monkeypatch, compact):
    if compact:
        monkeypatch.setattr(equalizer_module, "DENSE_ROTATIONS_BYTES", 0)
    motion = _deep_rig()
    depth = np.zeros(motion.skeleton.n_joints, dtype=int)
    for j, p in enumerate(motion.skeleton.parents):
        depth[j] = 0 if p < 0 else depth[p] + 1
    assert depth.max() >= 8  # a deep chain: many levels of forward kinematics
    _check(motion)
