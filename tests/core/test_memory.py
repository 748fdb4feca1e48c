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
from eqapp.core.motion.kinematics import descendants, forward_kinematics
from eqapp.core.motion.motion import LazyPieces, OverlayPieces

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
    pg = fresh.world_fl()[1]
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
    from eqapp.core.feet.rectify import rectify
    from eqapp.core.feet.reference import _PREPARED

    m = _clip()
    eq = Equalizer(m)
    for gain in (1.1, 1.2, 1.3):  # new contacts detected per call: each plan dies with them
        rectify(eq.apply({"*": {"A": gain}}), m)
    gc.collect()
    assert all(e.source() is not None and e.contacts() is not None for e in _PREPARED[1:])
    assert len(_PREPARED) <= 1


def test_forward_kinematics_by_blocks_of_frames_gives_the_same_bits(monkeypatch):
    from eqapp.core.motion import motion as motion_module

    whole = _clip()
    Rg, pg = whole.world_fl()
    local = whole.local_rotations_fl()
    monkeypatch.setattr(motion_module, "_FRAME_BLOCK", 97)  # many blocks, a ragged last one
    blocks = _clip()
    np.testing.assert_array_equal(blocks.world_fl()[0], Rg)
    np.testing.assert_array_equal(blocks.world_fl()[1], pg)
    np.testing.assert_array_equal(blocks.local_rotations_fl(), local)
    assert np.shares_memory(blocks.global_positions(), blocks.world_fl()[1])


def test_local_rotations_are_made_per_joint_only_where_read():
    m = _clip()
    sk = m.skeleton
    eq = Equalizer(m)
    lazy = m.joint_pieces("local_rotations_fl")
    assert isinstance(lazy, LazyPieces) and lazy.made() == 0  # FK and the map made none
    assert m.computed("local_rotations_fl") is None
    G = np.ones((len(eq.joint_names), len(eq.bands)))
    G[:, 0] = 1.3  # every joint: none of the input's rotations is needed
    eq.apply_matrix(G).global_positions()
    assert lazy.made() == 0
    G = np.ones_like(G)
    G[2, 0] = 1.3  # one joint: its descendants' input rotations, nothing else
    Equalizer(m).apply_matrix(G).global_positions()
    below = set(descendants(sk.parents, [2]).tolist())
    assert 0 < lazy.made() <= len(below)
    whole = load_bvh(CLIP).local_rotations_fl()
    for j in range(sk.n_joints):  # the same bits as the whole array's, made or not
        np.testing.assert_array_equal(lazy[j], whole[:, :, j])
        assert not lazy[j].flags.writeable
    assert lazy[-1] is lazy[sk.n_joints - 1] and len(lazy[2:5]) == 3
    np.testing.assert_array_equal(m.local_rotations_fl(), whole)
    assert all(np.shares_memory(lazy[j], m.local_rotations_fl()) for j in range(sk.n_joints))


def test_overlay_pieces_read_their_own_then_the_base():
    base = [np.full((3, 4), float(j)) for j in range(5)]
    mine = np.zeros((3, 4))
    overlay = OverlayPieces(base, {2: mine})
    assert len(overlay) == 5 and overlay[2] is mine and overlay[-2] is base[3]
    assert [p[0, 0] for p in overlay] == [0.0, 1.0, 0.0, 3.0, 4.0]
    assert overlay[-3] is mine and len(overlay[1:3]) == 2


def test_a_spare_positions_array_is_rewritten_only_when_nobody_holds_it():
    """Successive moves' positions reuse a gone result's array (rewriting the joints that
    differ): the values stay those of a fresh engine, and an array still held (or a view
    of it) is never written."""
    m = _clip()
    eq = Equalizer(m)
    rng = np.random.default_rng(5)
    held, shown = [], None
    for k in range(12):
        G = np.ones((len(eq.joint_names), len(eq.bands)))
        G[rng.choice(len(G), 2, replace=False), rng.integers(len(eq.bands))] = 1.0 + 0.05 * k
        if k == 6:
            G = rng.uniform(0.5, 1.5, G.shape)  # every joint
        result = eq.apply_matrix(G)
        P = result.global_positions()
        want = Equalizer(m).apply_matrix(G).global_positions()
        np.testing.assert_allclose(P, want, rtol=0, atol=1e-12)
        if k % 3 == 0:
            held.append((P.copy(), P[:, 3]))  # a view kept: its array must stay as it is
        shown = result if k % 2 else None  # the window holds some results while moving on
        del result, P
        gc.collect()
    assert shown is None or shown.n_frames == m.n_frames
    for values, view in held:
        np.testing.assert_array_equal(values[:, 3], view)


def test_a_clip_with_rotations_made_per_joint_pickles_without_them():
    import pickle

    m = _clip()
    m.joint_pieces("local_rotations_fl")[3]  # one joint's made
    m.world_fl()
    back = pickle.loads(pickle.dumps(m))
    assert back._lazy_R is None
    np.testing.assert_array_equal(
        back.joint_pieces("local_rotations_fl")[3], m.local_rotations_fl()[:, :, 3]
    )
    np.testing.assert_array_equal(back.global_positions(), m.global_positions())


def _everything(out):
    """A result's arrays a reader can ask for, by name."""
    return {
        "channels": out.channels,
        "positions": out.global_positions(),
        "end sites": out.end_site_positions(),
        "local rotations": out.local_rotations_fl(),
        "world rotations": out.world_fl()[0],
    }


@pytest.mark.parametrize("bands_bytes", [None, 0])  # dense bands, spectral bands
def test_a_long_clip_s_edited_rotations_held_as_rotation_vectors_give_the_same_bits(
    monkeypatch, bands_bytes
):
    """Above DENSE_ROTATIONS_BYTES a result holds its edited joints' rotation vectors, not
    their matrices, and rebuilds the matrices when read: every output is the same to the bit
    as the matrices' path, through a drag of moves (a joint back to 1, one joint, a band)."""
    m = _clip()
    if bands_bytes is not None:
        monkeypatch.setattr(equalizer, "DENSE_BANDS_BYTES", bands_bytes)
    dense = Equalizer(m)
    monkeypatch.setattr(equalizer, "DENSE_ROTATIONS_BYTES", 0)
    compact = Equalizer(m)
    assert compact._compact and not dense._compact
    for G in _moves(dense):
        a, b = dense.apply_matrix(G), compact.apply_matrix(G)
        # only the joints' rotation vectors are held: a function, not (3, 3, F) matrices
        own = compact._state.R.own
        assert own and not any(isinstance(v, np.ndarray) for v in own.values())
        for j in range(m.skeleton.n_joints):  # one joint's matrices alone, then all of them
            key = "local_rotations_fl"
            np.testing.assert_array_equal(b.joint_pieces(key)[j], a.joint_pieces(key)[j])
        one = m.skeleton.names.index("LeftUpLeg")
        np.testing.assert_array_equal(b.joint_channels([one]), a.joint_channels([one]))
        for (name, x), y in zip(_everything(a).items(), _everything(b).values(), strict=True):
            np.testing.assert_array_equal(y, x, err_msg=name)


def test_a_compact_result_s_rotations_are_held_in_a_third_of_the_matrices(monkeypatch):
    """What the compact path keeps of an every-joint change: its rotation vectors (3 values
    a frame and joint), not the 9 of the matrices."""
    m = _clip()
    monkeypatch.setattr(equalizer, "DENSE_ROTATIONS_BYTES", 0)
    eq = Equalizer(m)
    G = np.full((len(eq.joint_names), len(eq.bands)), 1.2)
    eq.apply_matrix(G)
    own = eq._state.R.own
    held = {id(v.chunk.S): v.chunk.S for v in own.values()}  # type: ignore[union-attr]
    assert sum(S.nbytes for S in held.values()) == 3 * 8 * m.n_frames * len(own)


@pytest.mark.parametrize("order", ["ZYX", "XZY"])
def test_euler_nearest_a_few_joints_at_a_time_gives_the_same_bits(monkeypatch, order):
    """euler_nearest_fl over many joints of a long clip runs a few joints at a time (its
    temporaries were 10x the angles): the same values as all at once, wraps and gimbal
    lock included."""
    from eqapp.core.motion import rotations
    from eqapp.core.motion.rotations import euler_nearest_fl, euler_to_matrices

    rng = np.random.default_rng(3)
    angles = rng.uniform(-400, 400, (500, 7, 3))  # whole turns off the principal values
    angles[::50, 2, 1] = 90.0  # gimbal lock on a few frames of one joint
    R = euler_to_matrices(order, angles).transpose(2, 3, 1, 0)  # (3, 3, k, F)
    reference = np.cumsum(rng.normal(0, 30, (3, 7, 500)), axis=-1)
    whole = euler_nearest_fl(order, R, reference)
    monkeypatch.setattr(rotations, "_EULER_ELEMENTS", 1000)  # two joints a step, then one
    np.testing.assert_array_equal(euler_nearest_fl(order, R, reference), whole)
    monkeypatch.setattr(rotations, "_EULER_ELEMENTS", 1)
    np.testing.assert_array_equal(euler_nearest_fl(order, R, reference), whole)


def test_a_long_clip_s_world_rotations_are_held_only_while_a_reader_holds_them(monkeypatch):
    """A long clip makes each joint's world rotations when read and keeps them only while
    someone else holds them (rectify's plan keeps the ankles'; the knees', toes' and arms'
    it read while planning went for the session): a read after they went gives the same
    bits, and a held one is the same array."""
    from eqapp.core.motion import motion as motion_module

    whole = _clip()
    Rg = whole.world_fl()[0]
    monkeypatch.setattr(motion_module, "WORLD_WHOLE_BYTES", 0)  # every clip counts as long
    m = _clip()
    pieces = m.joint_pieces("rotations_fl")
    from eqapp.core.motion.roles import find_feet

    foot = find_feet(whole)[0]
    knee, ankle = foot.knee, foot.ankle
    assert m.skeleton.parents[ankle] == knee
    held = pieces[knee]
    assert pieces[knee] is held and pieces.held(knee) is held
    np.testing.assert_array_equal(held, Rg[:, :, knee])
    child = pieces[ankle]  # from the held knee's down
    np.testing.assert_array_equal(child, Rg[:, :, ankle])
    del held, child
    gc.collect()
    assert pieces.held(knee) is None and pieces.made() == 2
    np.testing.assert_array_equal(pieces[ankle], Rg[:, :, ankle])  # the whole chain again
    np.testing.assert_array_equal(pieces[knee], Rg[:, :, knee])
