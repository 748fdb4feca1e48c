"""Row helpers and smoothing constants shared by rectify's modules (rectify, its foot
roll, its reference plan): (F, 3) rows taken, set, normed and turned without numpy's
per-row reductions and buffered fancy indexing, grid crossings, brackets, cubic sampling
at fractional frames, and the time constants the corrections are eased over."""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np

# Smoothing time constants (seconds): how quickly corrections ease in and out.
ROOT_SMOOTH_S = 0.08
EASE_S = 0.12
DROP_SMOOTH_S = 0.3
ENVELOPE_PASSES = 4  # re-pinning passes: 12 move the hips < 0.2 mm more, at 3x the cost


def _cross_up(v: np.ndarray, up: int) -> np.ndarray:
    """(F, 3) v × e_up for vectors v (F, 3): np.cross's values, without its generality."""
    out = np.zeros_like(v)
    a, b = (up + 1) % 3, (up + 2) % 3
    out[:, a] = v[:, b]
    np.negative(v[:, a], out=out[:, b])
    return out


def _unit_rows(v: np.ndarray) -> np.ndarray:
    """(F, 3) rows of v scaled to unit length (a zero row stays zero)."""
    n = np.maximum(_row_norms(v), 1e-12)
    out = np.empty(v.shape)
    for a in range(3):  # a column at a time: broadcast, numpy divided three per loop
        np.divide(v[:, a], n, out=out[:, a])
    return out


def _cos_sin(angle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(cos, sin) of angles (F,) ≥ 0 that are zero on most frames (a foot's roll): made
    only where they are not (libm's values element by element; exactly 1 and +0 at +0)."""
    turning = np.flatnonzero((angle != 0) | np.signbit(angle))  # a -0 keeps its own sine
    if 2 * len(turning) > len(angle):
        return np.cos(angle), np.sin(angle)
    c, s = np.ones(len(angle)), np.zeros(len(angle))
    a = angle[turning]
    c[turning], s[turning] = np.cos(a), np.sin(a)
    return c, s


def _rows(x: np.ndarray, frames: np.ndarray) -> np.ndarray:
    """``x[frames]`` for an index array ``frames`` (the same values): np.take's copy, where
    numpy's fancy indexing of (F, 3) rows copies each row through a buffered iterator
    (13x slower on 1,500 rows)."""
    if x.ndim == 2 and not x.flags.c_contiguous and x.flags.f_contiguous:
        # frames last ((3, F) transposed): taken along the frames of that layout (np.take
        # along axis 0 made a transposing C copy of the whole array first: 12x slower)
        return np.take(x.T, frames, axis=1).T
    return np.take(x, frames, axis=0)


def _set_rows(x: np.ndarray, frames: np.ndarray, values: np.ndarray) -> None:
    """(in place) ``x[frames] = values`` for an index array ``frames``: a component at a
    time where ``x`` (F, 3) is frames last (numpy's 2-D fancy assignment there copied
    each three-element row through a buffered iterator: 4x slower)."""
    if x.ndim == 2 and not x.flags.c_contiguous and x.flags.f_contiguous:
        by_axis = x.T
        for a in range(x.shape[1]):
            by_axis[a][frames] = values[:, a]
    else:
        x[frames] = values


def _any_rows(x: np.ndarray) -> np.ndarray:
    """(F,) ``np.any(x, axis=-1)`` of booleans (F, 3), without a reduction per row."""
    return x[:, 0] | x[:, 1] | x[:, 2]


@functools.lru_cache(maxsize=8)
def _gaussian_weights(sigma: float) -> np.ndarray:
    """scipy.ndimage.gaussian_filter1d's kernel for ``sigma`` (truncated at 4 sigma), made
    once: its response to a unit impulse, the kernel's own values to the bit (every other
    tap meets a zero). Symmetric, so the correlation gaussian_filter1d runs with the
    reversed kernel is the same: correlate1d with these gives its values."""
    from scipy.ndimage import gaussian_filter1d

    radius = int(4.0 * float(sigma) + 0.5)
    impulse = np.zeros(2 * radius + 1)
    impulse[radius] = 1.0
    weights = gaussian_filter1d(impulse, sigma, mode="constant")
    weights.setflags(write=False)
    return weights


def _stacked(pieces: Sequence[np.ndarray], joints) -> np.ndarray:
    """(3, k, F) or (3, 3, k, F): the per-joint pieces of ``joints`` side by side."""
    return np.stack([pieces[j] for j in joints], axis=-2)


def _row_norms(v: np.ndarray) -> np.ndarray:
    """(...,) lengths of vectors v (..., 3): np.linalg.norm(v, axis=-1)'s values (the same
    squares summed in the same order), without a reduction per vector."""
    s = v * v
    return np.sqrt(s[..., 0] + s[..., 1] + s[..., 2])


def _stacked_moved(pieces: Sequence[np.ndarray], joints, shift: np.ndarray) -> np.ndarray:
    """(3, k, F) the positions (3, F) of ``joints`` side by side, each moved by ``shift``
    (F, 3): ``_stacked(pieces, joints) + shift.T[:, None]``, written in place."""
    out = np.empty((3, len(joints), shift.shape[0]))
    move = shift.T
    for i, j in enumerate(joints):
        np.add(pieces[j], move, out=out[:, i])
    return out


def _crossing(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(F,) where each column of y (len(x), F), falling along x, first reaches 0: linear
    between the grid points x; x[-1] where it never does."""
    ok = y <= 0
    i = np.where(ok.any(axis=0), ok.argmax(axis=0), len(x) - 1)
    j = np.maximum(i - 1, 0)
    cols = np.arange(y.shape[1])
    y0, y1 = y[j, cols], y[i, cols]
    t = np.where((i > 0) & (y0 > y1), y0 / np.where(y0 > y1, y0 - y1, 1.0), 1.0)
    # np.clip's values (but a zero's sign, which x[j] + t·(x[i] − x[j]) keeps only for a
    # grid point of -0) without its dispatch
    return x[j] + np.minimum(np.maximum(t, 0.0), 1.0) * (x[i] - x[j])


def _brackets(values: np.ndarray, pinned: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F,) each frame's range between zero and the ``values`` at the nearest ``pinned``
    frame on either side (a clip end counts as zero): low, high."""
    n = len(values)
    idx = np.arange(n)
    left = np.maximum.accumulate(np.where(pinned, idx, -1))
    right = np.minimum.accumulate(np.where(pinned, idx, n)[::-1])[::-1]
    a = np.where(left >= 0, values[np.maximum(left, 0)], 0.0)
    b = np.where(right < n, values[np.minimum(right, n - 1)], 0.0)
    return np.minimum(np.minimum(a, b), 0.0), np.maximum(np.maximum(a, b), 0.0)


def _at_times(x: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(n, ...) samples x (F, ...) at fractional frames t (n,), 0 <= t <= F - 1: cubic
    through the four frames around each (a hip passing its lowest point between two 24 fps
    frames is 3 mm under their straight line), linear on a clip of fewer than four."""
    n = len(x)
    i = np.clip(np.floor(t).astype(int), 0, n - 2)
    shape = (-1, *([1] * (x.ndim - 1)))
    if n < 4:
        u = (t - i).reshape(shape)
        return x[i] * (1.0 - u) + x[i + 1] * u
    # Lagrange weights of frames i - 1 .. i + 2 (shifted inside the clip at its ends)
    j = np.clip(i - 1, 0, n - 4)
    v = (t - j - 1).reshape(shape)
    w = [
        -v * (v - 1) * (v - 2) / 6,
        (v + 1) * (v - 1) * (v - 2) / 2,
        -(v + 1) * v * (v - 2) / 2,
        (v + 1) * v * (v - 1) / 6,
    ]
    return x[j] * w[0] + x[j + 1] * w[1] + x[j + 2] * w[2] + x[j + 3] * w[3]


def _passing(n: int) -> np.ndarray:
    """(n,) 0 → 1 over n frames (1 on the frame after), with continuous speed and
    acceleration at both ends: the integral of a sin² window (a constant-speed ramp's
    corners show as a jolt of the hips)."""
    u = np.arange(n) / max(n, 1)
    return u - np.sin(2 * np.pi * u) / (2 * np.pi)


def _nearest_true(mask: np.ndarray) -> np.ndarray:
    """(F,) for each frame the index of the nearest True frame of ``mask`` (itself where
    True; every frame where there is none)."""
    frames = np.arange(len(mask))
    hits = np.flatnonzero(mask)
    if len(hits) == 0:
        return frames
    after = np.clip(np.searchsorted(hits, frames), 0, len(hits) - 1)
    before = np.clip(after - 1, 0, len(hits) - 1)
    pick = np.where(np.abs(hits[before] - frames) <= np.abs(hits[after] - frames), before, after)
    return hits[pick]
