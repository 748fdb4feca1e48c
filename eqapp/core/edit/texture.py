"""Style texturing (paper §3.2, eq. 3): S_n = A_dJ + Σ_j [ w_j·D_tj + (1 − w_j)·D_dj ].

The approximation of a dominating clip d keeps the overall motion; on chosen joints, each
detail band D_j is mixed with the texture clip t's, weight w_j per band. The texture clip is
first put in phase with the dominating one (:func:`eqapp.core.edit.warp.align_to`). Both clips are
expressed in the dominating clip's signal frame (its mean rotations), so their bands mix as
like with like.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..motion.motion import Motion
from .bands import band_names, check_options, decompose, default_levels, format_bands
from .signals import SignalMap
from .warp import align_to

WEIGHT_RANGE = (-0.5, 1.5)


def texture(
    dominating: Motion,
    texture_clip: Motion,
    joints: Sequence[str],
    weights: Mapping[str, float],
    warp="auto",
    wavelet: str = "db4",
    transform: str = "swt",
    levels: int | None = None,
    rotations: str = "rotvec",
    mode: str = "antireflect",
) -> Motion:
    """``dominating`` with the detail bands of ``joints`` mixed from ``texture_clip``.

    ``weights``: band → w in [−0.5, 1.5] (a band not named keeps the dominating clip's, w = 0;
    "A" may be named too). ``warp``: see :func:`~eqapp.core.edit.warp.align_to`.
    """
    check_options(transform, mode, levels)
    levels = default_levels(dominating.fps) if levels is None else levels
    w = texture_weights(weights, band_names(levels))
    mix = TextureMix(
        dominating, texture_clip, joints, warp, wavelet, transform, levels, rotations, mode,
        align=bool(w.any()),
    )  # fmt: skip
    return mix.apply(w)


class TextureMix:
    """The texture operation prepared once (both clips aligned and the difference of their
    signals on ``joints`` decomposed), so a weight change is one weighted sum: eq. 3 is
    linear in the weights, S_n = S_d + Σ_j w_j·(D_tj − D_dj)."""

    def __init__(
        self,
        dominating: Motion,
        texture_clip: Motion,
        joints: Sequence[str],
        warp="auto",
        wavelet: str = "db4",
        transform: str = "swt",
        levels: int | None = None,
        rotations: str = "rotvec",
        mode: str = "antireflect",
        align: bool = True,
    ):
        check_options(transform, mode, levels)
        self.levels = default_levels(dominating.fps) if levels is None else levels
        self.bands = band_names(self.levels)
        for j in joints:
            dominating.skeleton.index(j)
            if j not in texture_clip.skeleton.names:
                raise KeyError(f"the texture clip has no joint named {j!r}")
        self.smap = SignalMap(dominating, rotations)
        self.details: np.ndarray | None = None  # (B, F, k) bands of S_t − S_d on cols
        if not joints or not align:
            return
        aligned = align_to(dominating, texture_clip, warp)
        sk = dominating.skeleton
        self.cols = np.concatenate([self.smap.joint_columns[sk.index(j)] for j in joints])
        S_t = self.smap.signals_of(aligned, strict=False)[:, self.cols]
        S_d = self.smap.signals[:, self.cols]
        self.details = decompose(S_t - S_d, wavelet, transform, self.levels, mode)

    def apply(self, w: np.ndarray) -> Motion:
        """``w``: (B,) weights in :attr:`bands` order (see :func:`texture_weights`)."""
        if self.details is None or not np.any(w):
            return self.smap.to_motion(self.smap.signals)
        S = np.array(self.smap.signals)
        S[:, self.cols] += np.tensordot(np.asarray(w, dtype=np.float64), self.details, axes=1)
        return self.smap.to_motion(S)


def texture_weights(weights: Mapping[str, float], names: Sequence[str]) -> np.ndarray:
    """(B,) weights in ``names`` order, 0 for a band not named; raises naming the band."""
    w = np.zeros(len(names))
    for band, value in weights.items():
        if band not in names:
            raise KeyError(f"unknown band {band!r}; bands are {format_bands(list(names))}")
        w[list(names).index(band)] = check_weight(value, band)
    return w


def check_weight(value, where: str) -> float:
    value = float(value)
    lo, hi = WEIGHT_RANGE
    if not lo <= value <= hi:
        raise ValueError(f"{where}: weight {value:g} is outside [{lo}, {hi}]")
    return value
