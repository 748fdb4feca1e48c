"""A long texture's engine (the window's weight drags) holds the dominating clip's and the
differences' spectra, not their bands concatenated: the same results as the dense engine and
the whole rebuild to 1e-9, weights 0 giving the dominating clip exactly. "Long" is the
equalizer's threshold (``equalizer.DENSE_BANDS_BYTES``), lowered here for real short clips."""

from __future__ import annotations

import numpy as np
import pytest

from eqapp.core.edit import equalizer
from eqapp.core.edit.bands import SpectralBands
from eqapp.core.edit.equalizer import Equalizer
from eqapp.core.edit.texture import TextureMix

from ._clips import load_clip

STEPS = (
    [0.0, 0.5, 1.0, 1.0, 1.0],
    [0.3, 1.5, -0.5, 0.7, 1.2],
    [0.0] * 5,  # back to the dominating clip
    [1.0, 0.0, 0.0, 0.2, 0.9],
)


@pytest.fixture(scope="module")
def clips(clip_dir):
    return load_clip(clip_dir, "cmu_02_01_walk"), load_clip(clip_dir, "cmu_unidentified_jog")


@pytest.mark.parametrize("threshold", [0, "one"])
@pytest.mark.parametrize("joints", (["LeftUpLeg", "LeftLeg"], ["Hips", "Spine1", "RightFoot"]))
def test_a_long_texture_s_engine_sums_spectra(clips, monkeypatch, joints, threshold):
    walk, jog = clips
    dense = TextureMix(walk, jog, joints, warp=None)
    eq = Equalizer(walk)
    one = eq.held_bands.nbytes
    # 0: the dominating clip's equalizer holds spectra too; else only the engine (2 sets)
    monkeypatch.setattr(equalizer, "DENSE_BANDS_BYTES", 0 if threshold == 0 else int(1.5 * one))
    eq = Equalizer(walk) if threshold == 0 else eq
    spectral = TextureMix(walk, jog, joints, warp=None, equalizer=eq)
    for w in map(np.array, STEPS):
        fast, want, whole = spectral.apply(w), dense.apply(w), dense.rebuild(w)
        np.testing.assert_allclose(fast.channels, want.channels, rtol=0, atol=1e-9)
        np.testing.assert_allclose(fast.channels, whole.channels, rtol=0, atol=1e-9)
        np.testing.assert_allclose(fast.global_positions(), want.global_positions(), atol=1e-9)
        np.testing.assert_allclose(
            fast.end_site_positions(), want.end_site_positions(), rtol=0, atol=1e-9
        )
        if not w.any():  # the dominating clip itself, copied
            np.testing.assert_array_equal(fast.channels, walk.channels)
            np.testing.assert_array_equal(fast.global_positions(), walk.global_positions())
    held = spectral.engine().held_bands
    assert isinstance(held, SpectralBands) and len(held.sets) == 2
    if threshold == 0:
        assert held.sets[0] is eq.held_bands.spectra  # the equalizer's, shared
