"""Multiresolution blending (paper §3.3): aligned clips blended level by level.

S = Σ_b Σ_k w_bk · band_b(S_k): each band has one weight per clip, weights in [−0.5, 1.5]
summing to 1 (mild extrapolation only). The first clip is the reference: the others are put in
phase with it (frame rate, length, warp) and expressed in its signal frame (mean rotations and
travel line), so the blended travel is the blend of the travels.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..motion.motion import Motion
from .bands import band_names, check_options, decompose, default_levels, format_bands
from .signals import SignalMap
from .texture import check_weight
from .warp import align_to

SUM_TOLERANCE = 1e-6


def blend(
    clips: Sequence[Motion],
    weights: Mapping[str, Sequence[float]],
    warp=None,
    wavelet: str = "db4",
    transform: str = "swt",
    levels: int | None = None,
    rotations: str = "rotvec",
    mode: str = "antireflect",
) -> Motion:
    """The band-by-band blend of ``clips`` on the first clip's timeline and skeleton.

    ``weights``: band → one weight per clip; a band not named takes the first clip's
    ([1, 0, …]). ``warp``: None (clips in phase: same time, same pose; a shorter clip holds
    its end), "auto", a list of (t_ref, t_other) pairs (two clips), or one such list (or
    None / "auto") per clip after the first.
    """
    if len(clips) < 1:
        raise ValueError("blend needs at least one clip")
    check_options(transform, mode, levels)
    levels = default_levels(clips[0].fps) if levels is None else levels
    W = check_blend_weights(weights, band_names(levels), len(clips))
    needed = [bool(v) for v in np.any(W, axis=0)]  # a clip weighted 0 everywhere is not read
    mix = BlendMix(clips, warp, wavelet, transform, levels, rotations, mode, needed)
    return mix.apply(W)


class BlendMix:
    """The blend prepared once: every clip aligned to the first and decomposed in its signal
    frame, so a weight change is one weighted sum over the cached bands."""

    def __init__(
        self,
        clips: Sequence[Motion],
        warp=None,
        wavelet: str = "db4",
        transform: str = "swt",
        levels: int | None = None,
        rotations: str = "rotvec",
        mode: str = "antireflect",
        needed: Sequence[bool] | None = None,
    ):
        """``needed``: per clip, whether to decompose it (default all; a clip left out must
        get zero weights in :meth:`apply`)."""
        if len(clips) < 1:
            raise ValueError("blend needs at least one clip")
        check_options(transform, mode, levels)
        ref = clips[0]
        self.levels = default_levels(ref.fps) if levels is None else levels
        self.bands = band_names(self.levels)
        warps = _per_clip_warps(warp, len(clips))
        self.smap = SignalMap(ref, rotations)
        needed = [True] * len(clips) if needed is None else list(needed)
        self.clip_bands: list[np.ndarray | None] = []  # per clip (B, F, C) or None
        for k, clip in enumerate(clips):
            if not needed[k]:
                self.clip_bands.append(None)
                continue
            signals = self.smap.signals
            if k:
                signals = self.smap.signals_of(align_to(ref, clip, warps[k - 1]))
            self.clip_bands.append(decompose(signals, wavelet, transform, self.levels, mode))

    def apply(self, W: np.ndarray) -> Motion:
        """``W``: (B, n_clips) weights in :attr:`bands` order (:func:`check_blend_weights`)."""
        S = np.zeros_like(self.smap.signals)
        for k, bands in enumerate(self.clip_bands):
            if not W[:, k].any():
                continue
            if bands is None:
                raise ValueError(f"clip {k} was not prepared for a nonzero weight")
            S += np.tensordot(W[:, k], bands, axes=1)
        return self.smap.to_motion(S)


def check_blend_weights(weights: Mapping[str, Sequence[float]], names, n_clips: int) -> np.ndarray:
    """(B, n_clips) weights; raises naming the band."""
    W = np.zeros((len(names), n_clips))
    W[:, 0] = 1.0
    for band, row in weights.items():
        if band not in names:
            raise KeyError(f"unknown band {band!r}; bands are {format_bands(names)}")
        row = list(row)
        if len(row) != n_clips:
            raise ValueError(f"{band}: {len(row)} weights for {n_clips} clips")
        values = [check_weight(v, f"{band}[{i}]") for i, v in enumerate(row)]
        if abs(sum(values) - 1.0) > SUM_TOLERANCE:
            raise ValueError(f"{band}: weights sum to {sum(values):g}, not 1")
        W[names.index(band)] = values
    return W


def _per_clip_warps(warp, n_clips: int) -> list:
    others = n_clips - 1
    if warp is None or isinstance(warp, str):
        return [warp] * others
    items = list(warp)
    if items and all(_is_pair(p) for p in items):
        if others != 1:
            raise ValueError(
                f"one list of warp pairs given for {others} clips; give one list per clip"
            )
        return [items]
    if len(items) != others:
        raise ValueError(f"{len(items)} warps given for {others} clips to align")
    return items


def _is_pair(p) -> bool:
    return (
        isinstance(p, (list, tuple))
        and len(p) == 2
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in p)
    )
