"""A long blend's engine (the window's weight drags) sums its clips' spectra, not their
concatenated bands: the same results as the dense engine and as the whole rebuild to 1e-9,
the reference's own weights given back exactly. "Long" is the equalizer's threshold
(``equalizer.DENSE_BANDS_BYTES``), lowered here so real short clips take the spectral path."""

from __future__ import annotations

import numpy as np
import pytest

from eqapp.core.edit import equalizer
from eqapp.core.edit.bands import SpectralBands, decompose_frames_last
from eqapp.core.edit.blend import BlendMix, check_blend_weights
from eqapp.core.edit.equalizer import Equalizer

from ._clips import load_clip, waved

ALL = ("A", "D4", "D3", "D2", "D1")
STEPS = (
    {"A": [0.7, 0.3]},
    {"A": [0.7, 0.3], "D4": [0.4, 0.6], "D3": [1.2, -0.2], "D2": [0.5, 0.5], "D1": [-0.5, 1.5]},
    {"A": [0.65, 0.35], "D4": [0.4, 0.6], "D3": [1.1, -0.1], "D2": [0.5, 0.5], "D1": [-0.4, 1.4]},
    {b: [1.0, 0.0] for b in ALL},  # back to the reference's own
    {"D1": [0.2, 0.8], "A": [1.5, -0.5]},
    {},
)


@pytest.fixture(scope="module")
def clips(clip_dir):
    walk = load_clip(clip_dir, "cmu_02_01_walk")
    jumps = load_clip(clip_dir, "cmu_01_01_playground_forward_jumps")
    return walk, jumps.with_channels(jumps.channels[: walk.n_frames + 40])


def _bytes_of_bands(motion) -> int:
    """The float64 bands of one clip's signals (what held_as_spectra weighs)."""
    return Equalizer(motion).held_bands.nbytes


def _long(monkeypatch, threshold: int) -> None:
    monkeypatch.setattr(equalizer, "DENSE_BANDS_BYTES", threshold)


def _check_steps(spectral: BlendMix, dense: BlendMix, reference) -> None:
    for weights in STEPS:
        W = check_blend_weights(weights, dense.bands, 2)
        fast, want, whole = spectral.apply(W), dense.apply(W), dense.rebuild(W)
        for got in (fast, spectral.rebuild(W)):
            np.testing.assert_allclose(got.channels, want.channels, rtol=0, atol=1e-9)
            np.testing.assert_allclose(got.channels, whole.channels, rtol=0, atol=1e-9)
            np.testing.assert_allclose(
                got.global_positions(), want.global_positions(), rtol=0, atol=1e-9
            )
        if not np.any(W[:, 1]):  # the reference's own: copied, not summed
            np.testing.assert_array_equal(fast.channels, reference.channels)
            np.testing.assert_array_equal(fast.global_positions(), reference.global_positions())
        else:
            assert not np.allclose(fast.channels, reference.channels, atol=1e-3)


def test_a_long_blend_s_engine_sums_spectra_with_a_short_reference_equalizer(clips, monkeypatch):
    """The window's case at 30,000 frames: the session equalizer keeps its bands (below the
    threshold alone), the blend of two clips is above it: the engine holds both clips'
    spectra (the reference's made from the equalizer's signals), no band array."""
    walk, jumps = clips
    dense = BlendMix([walk, jumps], None)
    eq = Equalizer(walk)
    one = _bytes_of_bands(walk)
    _long(monkeypatch, int(1.5 * one))
    assert isinstance(eq.held_bands, np.ndarray)
    spectral = BlendMix([walk, jumps], None, equalizer=eq)
    assert spectral.spectral and not dense.spectral
    assert spectral.smap is eq.signal_map  # the reference's signals held once
    assert isinstance(spectral.clip_bands[0], np.ndarray)  # the equalizer's, not a copy
    assert np.shares_memory(spectral.clip_bands[0], eq.held_bands)
    assert isinstance(spectral.clip_bands[1], SpectralBands)
    _check_steps(spectral, dense, walk)
    held = spectral.engine().held_bands
    assert isinstance(held, SpectralBands)
    assert held.shape == (eq.held_bands.shape[0], 10, walk.n_frames)
    assert held.sets[1] is spectral.clip_bands[1].spectra  # shared, not copied
    # two clips' spectra, less than one clip's bands (2/5 of them at length: the padding)
    assert sum(s.nbytes for s in held.sets) < 0.75 * one
    assert isinstance(eq.held_bands, np.ndarray) and eq.held_bands.nbytes == one  # left as it was


def test_a_long_blend_with_a_long_reference_equalizer_shares_its_spectra(clips, monkeypatch):
    walk, jumps = clips
    dense = BlendMix([walk, jumps], None)
    _long(monkeypatch, 0)
    eq = Equalizer(walk)
    assert isinstance(eq.held_bands, SpectralBands)
    spectral = BlendMix([walk, jumps], None, equalizer=eq)
    assert spectral.clip_bands[0] is eq.held_bands  # not made dense for the blend
    _check_steps(spectral, dense, walk)
    held = spectral.engine().held_bands
    assert isinstance(held, SpectralBands) and held.sets[0] is eq.held_bands.spectra


def test_a_long_blend_without_an_equalizer_and_with_three_clips(clips, monkeypatch):
    walk, jumps = clips
    third = waved(jumps, range(jumps.skeleton.n_joints), degrees=10.0)
    dense = BlendMix([walk, jumps, third], None)
    _long(monkeypatch, 0)
    spectral = BlendMix([walk, jumps, third], None)
    assert all(isinstance(b, SpectralBands) for b in spectral.clip_bands)
    rows = (
        {"A": [0.5, 0.3, 0.2], "D1": [-0.5, 0.5, 1.0], "D3": [0.2, 1.3, -0.5]},
        {"A": [0.5, 0.0, 0.5], "D2": [1.0, 0.5, -0.5]},
        {},
    )
    for weights in rows:
        W = check_blend_weights(weights, dense.bands, 3)
        fast, want = spectral.apply(W), dense.apply(W)
        np.testing.assert_allclose(fast.channels, want.channels, rtol=0, atol=1e-9)
        np.testing.assert_allclose(fast.channels, dense.rebuild(W).channels, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(fast.channels, walk.channels)
    assert isinstance(spectral.engine().held_bands, SpectralBands)
    assert spectral.clip_bands[0].spectra is spectral.engine().held_bands.sets[0]


def test_a_long_blend_derived_for_an_edited_reference_equals_a_fresh_one(clips, monkeypatch):
    """An earlier operation's step (BlendMix.rereferenced): the touched joints' spectra made
    again, per clip; equal to the blend prepared afresh, dense or spectral."""
    walk, jumps = clips
    sk = walk.skeleton
    joints = [sk.index(n) for n in ("Hips", "LeftLeg", "RightArm")]
    edited = waved(walk, joints)
    W = check_blend_weights(STEPS[1], BlendMix([walk, jumps]).bands, 2)
    expected = BlendMix([edited, jumps]).rebuild(W)
    _long(monkeypatch, 0)
    mix = BlendMix([walk, jumps], equalizer=Equalizer(walk))
    before = mix.apply(W)
    derived = mix.rereferenced(edited, joints)
    assert derived is not None and isinstance(derived.engine().held_bands, SpectralBands)
    np.testing.assert_allclose(derived.apply(W).channels, expected.channels, rtol=0, atol=1e-9)
    np.testing.assert_allclose(derived.rebuild(W).channels, expected.channels, rtol=0, atol=1e-9)
    own = check_blend_weights({}, mix.bands, 2)
    np.testing.assert_allclose(derived.apply(own).channels, edited.channels, rtol=0, atol=1e-9)
    # the blend it was derived from is left as it was
    np.testing.assert_array_equal(mix.apply(W).channels, before.channels)


def test_joined_spectral_bands_sum_as_the_concatenated_bands():
    rng = np.random.default_rng(3)
    x, y = rng.normal(size=(2, 7, 300)).cumsum(axis=-1)
    a, b = SpectralBands(x, "db4", 3), SpectralBands(y, "db4", 3)
    both = a.joined(b)
    assert both.shape == (7, 8, 300) and both.sets == (a.spectra, b.spectra)
    dense = np.concatenate([decompose_frames_last(s, levels=3) for s in (x, y)], axis=1)
    W = rng.uniform(-0.5, 1.5, size=(7, 8))
    want = np.einsum("ck,ckf->cf", W, dense)
    np.testing.assert_allclose(both.weighted_sum(W), want, rtol=0, atol=1e-9)
    rows = np.array([5, 1, 2])
    np.testing.assert_allclose(both.weighted_sum(W[rows], rows), want[rows], rtol=0, atol=1e-9)
    W[:, 4:] = 0.0  # the second set not read: the first's sum alone
    np.testing.assert_array_equal(both.weighted_sum(W), a.weighted_sum(W[:, :4]))
    np.testing.assert_allclose(both.bands(), dense, rtol=0, atol=1e-9)
    assert both.part(1).sets == (b.spectra,) and both.part(1).shape == a.shape
    with pytest.raises(ValueError, match="spectral bands"):
        a.joined(SpectralBands(y[:, :200], "db4", 3))


CACHED = ("local_rotations_fl", "local_translations_fl", "rotations_fl", "positions_fl", "global_p")


@pytest.mark.parametrize("long", [True, False])
def test_a_long_blend_leaves_no_transforms_cached_on_the_other_clips(clips, monkeypatch, long):
    """Its preparation works on a bare copy of each other clip: the rotations and positions it
    computes there (7.8x a clip's channels) are let go, not kept on the source clip nor the
    mix; a short blend keeps them (a derivation for an edited reference reuses them)."""
    walk, jumps = clips
    other = jumps.with_channels(jumps.channels)  # nothing cached yet
    if long:
        _long(monkeypatch, 0)
    mix = BlendMix([walk, other], [[0, 0], [100, 90], [300, 320]])
    mix.apply(check_blend_weights(STEPS[1], mix.bands, 2))
    kept = [m for m in (other, *mix._in_phase[1:], *mix._rehung[1:]) if m is not None]
    cached = [key for m in kept for key in CACHED if m.computed(key) is not None]
    assert (not cached) if long else cached


def test_the_window_s_blend_after_a_neutral_equalize_takes_the_session_s_equalizer(
    clips, monkeypatch
):
    """The stack's first equalize at every gain 1 gives the opened clip exactly: the blend
    after it reads that clip, so it takes the session's equalizer (no second one of the same
    clip is built) and gives what the recipe's blend gives."""
    from pathlib import Path

    from eqapp.core.document import stack
    from eqapp.core.document.operations import BASE, Blend, Source
    from eqapp.core.document.session import Session

    walk, jumps = clips
    built = []
    real = stack.Stack._equalizer
    monkeypatch.setattr(stack.Stack, "_equalizer", lambda s, m: built.append(m) or real(s, m))
    session = Session(sync=True)
    session.set_state(session.with_clip(walk, None), saved=True)
    state = stack.with_source(session.state, Source("jumps", Path("jumps.bvh"), jumps))
    weights = STEPS[1]
    session.set_state(stack.with_operation(state, Blend.of([BASE, "jumps"], weights), at=None))
    assert [op.op for op in session.state.operations] == ["equalize", "blend"]
    assert not built
    mix = BlendMix([walk, jumps])
    expected = mix.rebuild(check_blend_weights(weights, mix.bands, 2))
    np.testing.assert_allclose(session.output.channels, expected.channels, rtol=0, atol=1e-9)


@pytest.mark.parametrize("degrees", [0.0, 120.0, -75.0])
def test_an_other_clip_turned_at_its_root_has_the_signals_of_the_clip_turned_whole(clips, degrees):
    """The preparation turns another clip's body root alone (its other joints' signals are
    its own): the signals of the clip turned whole (its Euler angles made and read back), to
    1e-9, and so the blend's bands."""
    from eqapp.core.edit.signals import heading_turn, turned

    from .test_blend import _turned

    walk, jumps = clips
    mix = BlendMix([walk, jumps])
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    other = _turned(jumps, degrees, (40.0 * c, 0.0, 300.0 * s))
    turn = heading_turn(walk, other, mix.smap.up_axis)
    assert abs(turn[1]) > 0.1 or degrees == 0.0
    whole = mix.smap.signals_of(turned(other, turn, mix.smap.up_axis), strict=False)
    np.testing.assert_allclose(mix._turned_signals(other, turn), whole, rtol=0, atol=1e-9)
