"""Style texturing (paper §3.2, eq. 3): S_n = A_dJ + Σ_j [ w_j·D_tj + (1 − w_j)·D_dj ].

The approximation of a dominating clip d keeps the overall motion; on chosen joints, each
detail band D_j is mixed with the texture clip t's, weight w_j per band. The texture clip is
first put in phase with the dominating one (:func:`eqapp.core.edit.warp.align_to`) and turned to
its heading and start (:func:`eqapp.core.edit.signals.align_heading`). Both clips are
expressed in the dominating clip's signal frame (its mean rotations), so their bands mix as
like with like.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..motion.motion import Motion
from .bands import band_names, check_options, decompose, default_levels, format_bands
from .signals import SignalMap, align_heading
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
    names = band_names(levels)
    w = np.zeros(len(names))
    for band, value in weights.items():
        if band not in names:
            raise KeyError(f"unknown band {band!r}; bands are {format_bands(names)}")
        w[names.index(band)] = check_weight(value, band)
    for j in joints:
        dominating.skeleton.index(j)
        if j not in texture_clip.skeleton.names:
            raise KeyError(f"the texture clip has no joint named {j!r}")
    smap = SignalMap(dominating, rotations)
    if not joints or not w.any():
        return smap.to_motion(smap.signals)
    aligned = align_heading(dominating, align_to(dominating, texture_clip, warp), smap.up_axis)
    cols = np.concatenate([smap.joint_columns[dominating.skeleton.index(j)] for j in joints])
    S_t = smap.signals_of(aligned, strict=False)[:, cols]
    S_d = smap.signals[:, cols]
    bands = decompose(S_t - S_d, wavelet, transform, levels, mode)  # (B, F, k), linear
    S = np.array(smap.signals)
    S[:, cols] += np.tensordot(w, bands, axes=1)
    return smap.to_motion(S)


def check_weight(value, where: str) -> float:
    value = float(value)
    lo, hi = WEIGHT_RANGE
    if not lo <= value <= hi:
        raise ValueError(f"{where}: weight {value:g} is outside [{lo}, {hi}]")
    return value
