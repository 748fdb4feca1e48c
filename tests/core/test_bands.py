import numpy as np
import pytest
import pywt

from eqapp.core.edit.bands import band_hz, band_names, decompose, default_levels

WAVELETS = ["haar", "db4", "sym5"]
LENGTHS = [1, 2, 3, 7, 17, 100, 343]


@pytest.mark.parametrize("transform", ["swt", "dwt"])
@pytest.mark.parametrize("wavelet", WAVELETS)
@pytest.mark.parametrize("n", LENGTHS)
def test_bands_sum_to_the_signal(transform, wavelet, n):
    x = np.random.default_rng(n).normal(size=(n, 5)).cumsum(axis=0)
    bands = decompose(x, wavelet, transform, levels=4)
    assert bands.shape == (5, n, 5)
    np.testing.assert_allclose(bands.sum(axis=0), x, atol=1e-10)


@pytest.mark.parametrize("mode", ["antireflect", "symmetric", "reflect", "periodic", "zero"])
def test_every_boundary_mode_reconstructs(mode):
    x = np.linspace(0, 3, 50)[:, None] ** 2
    np.testing.assert_allclose(decompose(x, "db4", "swt", 3, mode).sum(0), x, atol=1e-10)


def test_default_levels_put_the_top_of_a_near_4_hz():
    assert default_levels(120) == 4
    assert default_levels(125) == 4
    assert default_levels(60) == 3
    assert default_levels(30) == 2
    for fps in (24, 30, 60, 100, 120, 240):
        top = band_hz(fps, default_levels(fps))["A"][1]
        assert 2.5 < top < 6.5


def test_band_names_and_hz():
    assert band_names(4) == ["A", "D4", "D3", "D2", "D1"]
    hz = band_hz(120, 4)
    assert hz == {
        "A": (0.0, 3.75),
        "D4": (3.75, 7.5),
        "D3": (7.5, 15.0),
        "D2": (15.0, 30.0),
        "D1": (30.0, 60.0),
    }


def test_a_linear_ramp_does_not_ring_at_the_ends():
    # Boosting the details of a trend must not add anything (antireflect continues the slope).
    x = np.linspace(-5, 20, 101)[:, None]
    bands = decompose(x, "db4", "swt", 4)
    assert np.abs(bands[1:]).max() < 1e-9


def test_swt_is_shift_invariant_away_from_the_ends():
    x = np.random.default_rng(0).normal(size=(400, 1))
    a = decompose(x, "db4", "swt", 3)
    b = decompose(x[7:], "db4", "swt", 3)
    np.testing.assert_allclose(a[:, 7 + 150 : 7 + 250], b[:, 150:250], atol=1e-10)


def test_bad_options_say_what_to_use():
    with pytest.raises(ValueError, match="unknown wavelet 'db99'"):
        decompose(np.zeros((8, 1)), "db99")
    with pytest.raises(ValueError, match="'swt' or 'dwt'"):
        decompose(np.zeros((8, 1)), transform="fft")


def _mra_reference(x, wavelet, transform, levels, mode):
    """The bands straight from pywt.mra on the padded signal (what decompose must equal)."""
    wav = pywt.Wavelet(wavelet) if isinstance(wavelet, str) else wavelet
    block = 2**levels
    pad = (wav.dec_len - 1) * block
    right = pad + (-(x.shape[0] + 2 * pad)) % block
    if x.shape[0] == 1 or mode == "constant":
        padded = np.pad(x, ((pad, right), (0, 0)), mode="edge")
    else:
        padded = pywt.pad(x, ((pad, right), (0, 0)), mode)
    bands = pywt.mra(padded, wav, level=levels, axis=0, transform=transform, mode="periodization")
    return np.stack(bands)[:, pad : pad + x.shape[0]]


@pytest.mark.parametrize("transform", ["swt", "dwt"])
@pytest.mark.parametrize("wavelet", ["haar", "db4", "sym5", "coif2"])
@pytest.mark.parametrize("n", [1, 5, 100, 343])
@pytest.mark.parametrize("mode", ["antireflect", "symmetric", "periodic", "constant"])
def test_bands_equal_pywavelets_mra(transform, wavelet, n, mode):
    # the SWT runs as FFT convolutions with cached kernels: the same bands as pywt.mra
    x = np.random.default_rng(n).normal(size=(n, 4)).cumsum(axis=0) * 50.0
    got = decompose(x, wavelet, transform, 3, mode)
    np.testing.assert_allclose(got, _mra_reference(x, wavelet, transform, 3, mode), atol=1e-10)


def test_a_custom_wavelet_object_works():
    db2 = pywt.Wavelet("db2")
    custom = pywt.Wavelet("mine", filter_bank=db2.filter_bank)
    custom.orthogonal = True
    x = np.random.default_rng(1).normal(size=(64, 2))
    np.testing.assert_allclose(
        decompose(x, custom, levels=2), decompose(x, "db2", levels=2), atol=1e-12
    )


@pytest.mark.parametrize("mode", ["antireflect", "symmetric", "periodic", "zero"])
@pytest.mark.parametrize("wavelet", WAVELETS)
@pytest.mark.parametrize("n", [1, 2, 17, 343, 1000])
def test_spectral_bands_equal_the_bands_they_stand_for(mode, wavelet, n):
    from eqapp.core.edit.bands import SpectralBands, decompose_frames_last

    rng = np.random.default_rng(n)
    x = rng.normal(size=(11, n)).cumsum(axis=1)  # (signals, frames): more than one chunk
    dense = decompose_frames_last(x, wavelet, "swt", 3, mode)
    spectral = SpectralBands(x, wavelet, 3, mode)
    assert spectral.shape == dense.shape
    scale = np.abs(x).max()
    np.testing.assert_allclose(spectral.bands(), dense, rtol=0, atol=1e-12 * scale)
    W = rng.uniform(-1, 3, size=(11, 4))  # per signal, per band
    want = np.einsum("kb,kbf->kf", W, dense)
    np.testing.assert_allclose(spectral.weighted_sum(W), want, rtol=0, atol=1e-12 * scale)
    rows = np.array([9, 2, 5])
    got = spectral.weighted_sum(W[rows], rows)
    np.testing.assert_allclose(got, want[rows], rtol=0, atol=1e-12 * scale)
    got = spectral.weighted_sum(W[3:6], slice(3, 6))
    np.testing.assert_allclose(got, want[3:6], rtol=0, atol=1e-12 * scale)
    # all weights 1: the signal back (what Equalizer.signal() gives for a long clip)
    ones = spectral.weighted_sum(np.ones((11, 4)))
    np.testing.assert_allclose(ones, x, rtol=0, atol=1e-12 * scale)
    if n >= 1000:  # about one number per frame and signal (and padding), not one per band
        assert 3 * spectral.spectra.nbytes < dense.nbytes
