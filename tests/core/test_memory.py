"""Memory: derived arrays are held once (views, not copies), with the same values."""

from __future__ import annotations

import gc
from pathlib import Path

import numpy as np
import pytest

from eqapp.core.edit import equalizer
from eqapp.core.edit.bands import SpectralBands
from eqapp.core.edit.equalizer import Equalizer
from eqapp.core.motion.bvh import load_bvh
from eqapp.core.motion.kinematics import forward_kinematics

CLIP = Path(__file__).resolve().parents[1] / "data" / "cmu_01_01_playground_forward_jumps.bvh"


def _clip():
    return load_bvh(CLIP)


def test_global_matrices_are_a_view_of_the_frames_last_rotations():
    m = _clip()
    R = m.global_matrices()
    Rg = m.world_fl()[0]
    assert np.shares_memory(R, Rg)
    assert not R.flags.writeable
    assert R.shape == (m.n_frames, m.skeleton.n_joints, 3, 3)
    np.testing.assert_array_equal(R[5, 3], Rg[:, :, 3, 5])


def test_a_result_s_channels_hold_its_patches_and_later_moves_are_unchanged():
    m = _clip()
    eq = Equalizer(m)
    G = np.ones((len(eq.joint_names), len(eq.bands)))
    G[[2, 7], 0] = 1.4
    out = eq.apply_matrix(G)
    channels = out.channels
    patches = eq._state.patches
    assert patches and all(np.shares_memory(v, channels) for v in patches.values())
    for G_next in (G.copy(), G.copy()):
        G_next[7, 0], G_next[11, 2] = 1.0, 0.6  # one joint back to 1, another moved
        moved = eq.apply_matrix(G_next).channels
        np.testing.assert_array_equal(moved, Equalizer(m).apply_matrix(G_next).channels)


def _moves(eq):
    """A slider drag's worth of gain matrices: every joint, then one, one back to 1, a band."""
    rng = np.random.default_rng(4)
    G = rng.uniform(0.2, 1.8, (len(eq.joint_names), len(eq.bands)))
    out = [G.copy()]
    G[2, 0] = 1.9
    out.append(G.copy())
    G[5] = 1.0
    out.append(G.copy())
    G[:, -1] = 0.4
    out.append(G.copy())
    return out


@pytest.mark.parametrize("rotations", ["rotvec", "euler"])
def test_a_long_clip_s_spectral_bands_give_the_dense_bands_results(monkeypatch, rotations):
    """What a long clip's equalizer holds (the signals' spectra, not the bands) changes
    nothing in its results beyond rounding: against the float64 bands, 1e-9."""
    m = _clip()
    dense = Equalizer(m, rotations=rotations)
    monkeypatch.setattr(equalizer, "DENSE_BANDS_BYTES", 0)
    spectral = Equalizer(m, rotations=rotations)
    assert isinstance(spectral._bands, SpectralBands) and not isinstance(
        dense._bands, SpectralBands
    )
    assert 4 * spectral._bands.spectra.nbytes < dense._bands.nbytes
    assert spectral._map._signals is None  # let go: the spectra give them back
    for G in _moves(dense):
        a, b = dense.apply_matrix(G), spectral.apply_matrix(G)
        np.testing.assert_allclose(b.global_positions(), a.global_positions(), rtol=0, atol=1e-9)
        np.testing.assert_allclose(b.end_site_positions(), a.end_site_positions(), atol=1e-9)
        np.testing.assert_allclose(b.channels, a.channels, rtol=0, atol=1e-9)
    root = np.linspace(0.5, 1.5, len(dense.bands))
    G = _moves(dense)[0]
    a, b = dense.apply_matrix(G, root), spectral.apply_matrix(G, root)
    np.testing.assert_allclose(b.channels, a.channels, rtol=0, atol=1e-9)
    for joint in ("LeftUpLeg", "Hips"):
        np.testing.assert_allclose(spectral.signal(joint), dense.signal(joint), atol=1e-12)
        for band, x in dense.components(joint).items():
            np.testing.assert_allclose(spectral.components(joint)[band], x, atol=1e-12)
    np.testing.assert_allclose(spectral.band_arrays, dense.band_arrays, atol=1e-12)
    np.testing.assert_allclose(spectral._map.signals, dense._map.signals, atol=0)


def test_constant_offsets_are_broadcast_pieces_and_positions_one_array():
    m = _clip()
    sk = m.skeleton
    pieces = m.joint_pieces("local_translations_fl")
    for j, piece in enumerate(pieces):
        assert piece.shape == (3, m.n_frames) and not piece.flags.writeable
        if not sk.position_columns[j]:
            assert piece.strides[-1] == 0  # the OFFSET, no memory per frame
    assert m.computed("local_translations_fl") is None  # the (3, J, F) never built
    np.testing.assert_array_equal(np.stack(pieces, axis=1), m.local_translations_fl())
    # the world transforms: one positions array for both layouts, the values of the
    # frames-first reference kernel
    R, p = forward_kinematics(sk.parents, m.local_matrices(), m.local_translations())
    fresh = load_bvh(CLIP)
    Rg, pg = fresh.world_fl()
    assert np.shares_memory(fresh.global_positions(), pg)
    np.testing.assert_allclose(fresh.global_positions(), p, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fresh.global_matrices(), R, rtol=0, atol=1e-15)


def test_the_equalizer_leaves_no_quaternions_on_its_clip():
    m = _clip()
    eq = Equalizer(m)
    assert m.computed("local_q") is None
    q = m.local_quaternions(keep=False)
    assert m.computed("local_q") is None
    np.testing.assert_array_equal(q, load_bvh(CLIP).local_quaternions())
    assert eq.apply({"LeftUpLeg": {"A": 1.2}}).n_frames == m.n_frames


def test_rectify_without_contacts_keeps_no_dead_plans():
    from eqapp.core.feet import rectify as rect

    m = _clip()
    eq = Equalizer(m)
    for gain in (1.1, 1.2, 1.3):  # new contacts detected per call: each plan dies with them
        rect.rectify(eq.apply({"*": {"A": gain}}), m)
    gc.collect()
    assert all(e.source() is not None and e.contacts() is not None for e in rect._PREPARED[1:])
    assert len(rect._PREPARED) <= 1
