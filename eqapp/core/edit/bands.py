"""Wavelet multiresolution analysis (paper eq. 1): S = A_J + Σ_{j=1..J} D_j, every band full length.

Glossary: F frames, n signals (columns), J levels, B = J + 1 bands; bands are ordered
"A", "DJ", …, "D1" (D1 the finest) and stacked as one (B, F, n) array.

Any length works: the signal is padded on both sides by a boundary extension (``mode``) long
enough to hold the level-J filters, and to a multiple of 2^J; the transform then runs
periodically on the padded signal, every band is reconstructed alone and trimmed back to the
clip. The sum of the bands is the signal to floating-point precision whatever the wavelet,
transform, mode or length. The default extension, ``"antireflect"`` (odd reflection about the
end sample), continues a signal's value and slope through the ends, so a boosted band does not
ring there the way a zero or periodic extension does.
"""

from __future__ import annotations

import copy
import functools
import math

import numpy as np
import pywt
import scipy.fft

TRANSFORMS = ("swt", "dwt")
#: Boundary extensions (PyWavelets' names; see ``pywt.Modes``).
MODES = ("antireflect", "symmetric", "reflect", "periodic", "constant", "zero")
#: The top of the approximation band sits near this frequency by default (Hz).
A_TOP_HZ = 4.0


def default_levels(fps: float) -> int:
    """J such that the approximation A_J covers 0 … fs/2^(J+1) ≈ 4 Hz (J = 4 at 120 fps)."""
    return max(1, round(math.log2(fps / (2.0 * A_TOP_HZ))))


def band_names(levels: int) -> list[str]:
    """["A", "DJ", …, "D1"]."""
    return ["A", *(f"D{j}" for j in range(levels, 0, -1))]


def band_hz(fps: float, levels: int) -> dict[str, tuple[float, float]]:
    """Each band's frequency range in Hz: D_j covers fs/2^(j+1) … fs/2^j, A_J 0 … fs/2^(J+1)."""
    out = {"A": (0.0, fps / 2 ** (levels + 1))}
    for j in range(levels, 0, -1):
        out[f"D{j}"] = (fps / 2 ** (j + 1), fps / 2**j)
    return out


#: Overlaps thinner than this (octaves) are not shared: rates within 9 % of each other (or of
#: a power of two times the other: 125 and 120 fps, 120.0005 and 120) keep band for band,
#: rather than a band taking a sliver of its neighbour's gain (×1.03 for a 125 fps D2).
_MIN_OVERLAP = 0.125


def band_shares(
    source_fps: float, source_levels: int, fps: float, bands: list[str]
) -> dict[str, dict[str, float]]:
    """{band of a clip at ``fps``: {band of a split at ``source_fps`` into ``source_levels``
    levels: the share of the clip band's octaves it holds}}, so what is written for one frame
    rate means the same motion at another. A is A. A detail band's shares sum to 1 over the
    frequencies the source has; a band wholly above the source's reach is left out. Bands
    of rates a power of two apart are each one band of the other (24 and 120 fps are not)."""
    source = band_hz(source_fps, source_levels)
    out: dict[str, dict[str, float]] = {}
    levels = max((int(band[1:]) for band in bands if band != "A"), default=1)
    for band, (lo, hi) in band_hz(fps, levels).items():
        if band not in bands:
            continue
        if band == "A":
            out[band] = {"A": 1.0}
            continue
        overlaps = {
            name: math.log2(min(hi, s_hi) / max(lo, s_lo if s_lo > 0 else lo))
            for name, (s_lo, s_hi) in source.items()
        }
        held = {name: o for name, o in overlaps.items() if o > _MIN_OVERLAP}
        total = sum(held.values())
        if held:
            out[band] = {name: o / total for name, o in held.items()}
    return out


def shared_gains(gains: dict[str, float], shares: dict[str, dict[str, float]]) -> dict:
    """{band: gain} written for the source's bands (``gains``, 1 where unsaid) as the clip's
    bands' gains: each the mean of the source gains it shares, by share. A band sharing no
    band ``gains`` names is left out; a band wholly one source band gets its gain exactly."""
    out = {}
    for band, row in shares.items():
        if any(name in gains for name in row):
            if len(row) == 1:
                out[band] = float(gains[next(iter(row))])
            else:
                out[band] = float(sum(f * gains.get(name, 1.0) for name, f in row.items()))
    return out


def format_bands(names: list[str]) -> str:
    """ "A, D4..D1" for messages."""
    details = names[1:]
    if not details:
        return names[0]
    if len(details) == 1:
        return f"{names[0]}, {details[0]}"
    return f"{names[0]}, {details[0]}..{details[-1]}"


def check_wavelet(wavelet: str | pywt.Wavelet) -> pywt.Wavelet:
    if isinstance(wavelet, pywt.Wavelet):
        return wavelet
    try:
        return pywt.Wavelet(wavelet)
    except (ValueError, TypeError):
        raise ValueError(
            f"unknown wavelet {wavelet!r}; use a discrete wavelet PyWavelets knows, "
            "e.g. 'haar', 'db4', 'sym5', 'coif2' (see pywt.wavelist(kind='discrete'))"
        ) from None


def check_options(transform: str, mode: str, levels: int | None) -> None:
    if transform not in TRANSFORMS:
        raise ValueError(f"unknown transform {transform!r}; use 'swt' or 'dwt'")
    if mode not in MODES:
        raise ValueError(f"unknown boundary mode {mode!r}; use one of {', '.join(MODES)}")
    if levels is not None and (
        isinstance(levels, bool) or not isinstance(levels, (int, np.integer)) or levels < 1
    ):
        raise ValueError(f"levels must be a whole number ≥ 1 or None, got {levels!r}")


def decompose(
    x: np.ndarray,
    wavelet: str | pywt.Wavelet = "db4",
    transform: str = "swt",
    levels: int = 4,
    mode: str = "antireflect",
) -> np.ndarray:
    """Additive bands of the (F, n) signals ``x`` along axis 0, as one (J+1, F, n) array.

    ``transform``: "swt" (stationary, shift-invariant: an edit does not depend on where the
    clip starts) or "dwt" (the paper's decimated transform). ``bands.sum(0)`` equals ``x``.
    """
    x = np.asarray(x, dtype=np.float64)
    squeeze = x.ndim == 1
    if squeeze:
        x = x[:, None]
    out = decompose_frames_last(x.T, wavelet, transform, levels, mode)  # (n, B, F)
    out = np.ascontiguousarray(out.transpose(1, 2, 0))
    return out[..., 0] if squeeze else out


#: Signals decomposed per step: the FFT temporaries (complex, B times the signal) stay small.
_SIGNAL_CHUNK = 8


def decompose_frames_last(
    x: np.ndarray,
    wavelet: str | pywt.Wavelet = "db4",
    transform: str = "swt",
    levels: int = 4,
    mode: str = "antireflect",
    dtype=np.float64,
) -> np.ndarray:
    """Like :func:`decompose` for signals held frames last, (n, F) → (n, J+1, F) contiguous.

    The stationary transform on the periodically closed, padded signal is linear and
    shift-invariant, so each band is a circular convolution of the signal with one kernel:
    the kernels are the bands of a unit impulse (one PyWavelets call, cached), and every
    signal's bands come from one real FFT, a product and one inverse FFT — the same bands
    as ``pywt.mra`` to rounding, many times faster. The decimated transform is not
    shift-invariant and goes through ``pywt.mra``. A few signals at a time, written into the
    result (of ``dtype``: float32 halves the equalizer's biggest array), so the temporaries
    never hold every signal's padded spectra at once.
    """
    check_options(transform, mode, levels)
    wav = check_wavelet(wavelet)
    x = np.asarray(x, dtype=np.float64)
    n_signals, n_frames = x.shape
    out = np.zeros((n_signals, levels + 1, n_frames), dtype=dtype)
    if n_frames == 0 or n_signals == 0:
        return out
    for start in range(0, n_signals, _SIGNAL_CHUNK):
        rows = slice(start, start + _SIGNAL_CHUNK)
        out[rows] = _decompose_rows(x[rows], wav, transform, levels, mode)
    return out


def _decompose_rows(x, wav, transform: str, levels: int, mode: str) -> np.ndarray:
    """(k, B, F) float64 bands of (k, F) signals (see :func:`decompose_frames_last`)."""
    n_frames = x.shape[1]
    pad, right = _padding(n_frames, wav, levels, transform)
    padded = _extend(x, pad, right, mode)  # (k, N)
    if transform == "swt":
        size = padded.shape[1]
        spectra = _swt_kernel_spectra(_wavelet_key(wav), levels, size)  # (B, N//2 + 1)
        X = scipy.fft.rfft(padded, axis=-1)  # (k, N//2 + 1)
        Y = X[:, None, :] * spectra[None]  # (k, B, N//2 + 1)
        bands = scipy.fft.irfft(Y, n=size, axis=-1)  # (k, B, N)
    else:
        bands = np.stack(
            pywt.mra(padded, wav, level=levels, axis=-1, transform=transform, mode="periodization"),
            axis=1,
        )
    return bands[:, :, pad : pad + n_frames]


def _padding(n_frames: int, wav: pywt.Wavelet, levels: int, transform: str) -> tuple[int, int]:
    """Samples of boundary extension before and after a clip of ``n_frames``."""
    block = 2**levels
    pad = (wav.dec_len - 1) * block
    return pad, _padded_length(n_frames + 2 * pad, block, transform) - n_frames - pad


class SpectralBands:
    """The stationary-transform bands (n, B, F) of n signals (F, frames last), held as the
    spectra of the padded signals, (n, N//2 + 1) complex, and the B kernel spectra.

    A band is the signal circularly convolved with its kernel (see
    :func:`decompose_frames_last`), so a weighted sum of bands is one inverse FFT of the
    signal's spectrum times the weighted sum of the kernels' spectra: the same values to
    rounding, from about one number per frame and signal instead of B. What a long clip's
    equalizer holds; the sum costs an inverse FFT per signal, so a short clip's keeps the
    bands themselves (faster to sum, and small).

    :meth:`joined` stands for several such sets of the same signal columns (a blend's
    clips, each in the reference's signal frame) as one (n, S·B, F): a weighted sum over
    all of them is still one inverse FFT per signal, the sets' spectra times their weighted
    kernels summed before it.
    """

    def __init__(self, x: np.ndarray, wavelet="db4", levels: int = 4, mode="antireflect"):
        check_options("swt", mode, levels)
        wav = check_wavelet(wavelet)
        x = np.asarray(x, dtype=np.float64)
        n_signals, n_frames = x.shape
        self.shape = (n_signals, levels + 1, n_frames)
        self._pad, right = _padding(n_frames, wav, levels, "swt")
        self._size = n_frames + self._pad + right
        #: (B, N//2 + 1) the kernels' spectra (cached per length, wavelet and levels)
        self.kernels = _swt_kernel_spectra(_wavelet_key(wav), levels, self._size)
        self.spectra = np.empty((n_signals, self._size // 2 + 1), dtype=np.complex128)
        for start in range(0, n_signals, _SIGNAL_CHUNK):
            rows = slice(start, start + _SIGNAL_CHUNK)
            padded = _extend(x[rows], self._pad, right, mode) if n_frames else x[rows]
            self.spectra[rows] = scipy.fft.rfft(padded, n=self._size, axis=-1)
        self.spectra.setflags(write=False)
        #: per set, its (n, N//2 + 1) spectra (one set unless :meth:`joined`)
        self.sets: tuple[np.ndarray, ...] = (self.spectra,)

    def joined(self, *others: SpectralBands) -> SpectralBands:
        """These bands and ``others``' (the same signal columns, frames, wavelet and
        levels) as one set of (n, S·B, F) components, set by set; their spectra shared,
        not copied."""
        return self.with_sets(self.sets + tuple(s for o in others for s in o._checked(self)))

    def with_sets(self, sets) -> SpectralBands:
        """These bands over the (n, N//2 + 1) spectra ``sets`` instead (read-only from now;
        none: (n, 0, F) components)."""
        sets = tuple(sets)
        for spectra in sets:
            if spectra.shape != self.spectra.shape:
                raise ValueError(f"spectra must be {self.spectra.shape}; got {spectra.shape}")
            spectra.setflags(write=False)
        new = copy.copy(self)
        new.sets, new.spectra = sets, sets[0] if sets else self.spectra
        new.shape = (self.shape[0], self.kernels.shape[0] * len(sets), self.shape[2])
        return new

    def part(self, k: int) -> SpectralBands:
        """Set ``k``'s bands alone, (n, B, F)."""
        return self.with_sets(self.sets[k : k + 1])

    def _checked(self, like: SpectralBands) -> tuple[np.ndarray, ...]:
        same = self._size == like._size and self._pad == like._pad
        same = same and self.shape[::2] == like.shape[::2]
        if not same or not np.array_equal(self.kernels, like.kernels):
            raise ValueError("spectral bands of other signals, lengths or kernels")
        return self.sets

    def weighted_sum(self, weights: np.ndarray, rows=None) -> np.ndarray:
        """(k, F) Σ_b weights[i, b] · band_b of signal rows[i] (all signals by default):
        ``weights`` (k, S·B), set by set. A set weighted 0 in a step is not read; rows
        weighted alike (a blend's) share one weighted kernel, made once."""
        every = rows is None
        rows = np.arange(self.shape[0])[slice(None) if every else rows]
        n_frames, n_bands = self.shape[2], self.kernels.shape[0]
        out = np.empty((len(rows), n_frames))
        if not len(out):
            return out
        # the chunk's sum and one set's term, reused: fresh pages each chunk cost as much
        Y = np.empty((min(_SIGNAL_CHUNK, len(out)), self.kernels.shape[1]), np.complex128)
        term = np.empty_like(Y)
        alike: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # set -> (weights, kernel)
        for start in range(0, len(out), _SIGNAL_CHUNK):  # the spectra's temporaries stay small
            k = slice(start, start + _SIGNAL_CHUNK)
            at = k if every else _as_slice(rows[k])
            m, first = len(out[k]), True
            for s, spectra in enumerate(self.sets):
                w = weights[k, s * n_bands : (s + 1) * n_bands]
                if not first and not w.any():
                    continue
                into = Y[:m] if first else term[:m]
                if (w == w[0]).all():
                    last = alike.get(s)
                    if last is None or not np.array_equal(last[0], w[0]):
                        last = alike[s] = (np.array(w[0]), w[0] @ self.kernels)
                    np.multiply(spectra[at], last[1], out=into)
                else:
                    np.matmul(w, self.kernels, out=into)
                    into *= spectra[at]
                if not first:
                    Y[:m] += into
                first = False
            whole = scipy.fft.irfft(Y[:m], n=self._size, axis=-1, overwrite_x=True)
            out[k] = whole[:, self._pad : self._pad + n_frames]
        return out

    def bands(self, rows=None) -> np.ndarray:
        """(k, S·B, F) the bands of signal ``rows`` (all by default), float64."""
        rows = np.arange(self.shape[0]) if rows is None else np.asarray(rows).reshape(-1)
        n_bands = self.shape[1]
        eye = np.eye(n_bands)
        out = np.empty((len(rows), n_bands, self.shape[2]))
        for b in range(n_bands):
            out[:, b] = self.weighted_sum(np.broadcast_to(eye[b], (len(rows), n_bands)), rows)
        return out


def _as_slice(index: np.ndarray) -> np.ndarray | slice:
    """``index`` as a slice where it is a run of consecutive ones (read in place)."""
    if len(index) and index[-1] - index[0] == len(index) - 1 and np.all(np.diff(index) == 1):
        return slice(int(index[0]), int(index[-1]) + 1)
    return index


def _padded_length(minimum: int, block: int, transform: str) -> int:
    """The padded length: a multiple of 2^J at least ``minimum`` and, for the FFT path, one
    with no prime factor above 5 (30,000 frames padded to 16 × 1,889 took 5x as long as to
    16 × 1,890). The extra samples are boundary extension, trimmed away with the rest."""
    blocks = -(-minimum // block)
    if transform == "swt":
        blocks = scipy.fft.next_fast_len(blocks, real=True)
    return blocks * block


def _wavelet_key(wav: pywt.Wavelet):
    bank = tuple(tuple(float(c) for c in f) for f in wav.filter_bank)
    return wav.name, bank, bool(wav.orthogonal), bool(wav.biorthogonal)


def _wavelet_of(key) -> pywt.Wavelet:
    name, bank, orthogonal, biorthogonal = key
    try:
        wav = pywt.Wavelet(name)
        if _wavelet_key(wav) == key:
            return wav
    except (ValueError, TypeError):
        pass
    wav = pywt.Wavelet(name, filter_bank=bank)
    wav.orthogonal, wav.biorthogonal = orthogonal, biorthogonal
    return wav


@functools.lru_cache(maxsize=32)
def _swt_kernel_spectra(key, levels: int, size: int) -> np.ndarray:
    """(B, size//2 + 1) the spectra of the SWT band kernels on a circle of ``size`` samples."""
    impulse = np.zeros(size)
    impulse[0] = 1.0
    bands = pywt.mra(impulse, _wavelet_of(key), level=levels, transform="swt", mode="periodization")
    spectra = scipy.fft.rfft(np.stack(bands, axis=0), axis=-1)
    spectra.setflags(write=False)
    return spectra


def _extend(x: np.ndarray, left: int, right: int, mode: str) -> np.ndarray:
    """Pad (n, F) signals along the frames (last axis)."""
    if x.shape[1] == 1 or mode == "constant":
        return np.pad(x, ((0, 0), (left, right)), mode="edge")
    return pywt.pad(x, ((0, 0), (left, right)), mode)
