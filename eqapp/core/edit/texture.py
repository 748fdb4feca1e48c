"""Style texturing (paper §3.2, eq. 3): S_n = A_dJ + Σ_j [ w_j·D_tj + (1 − w_j)·D_dj ].

The approximation of a dominating clip d keeps the overall motion; on chosen joints, each
detail band D_j is mixed with the texture clip t's, weight w_j per band. The texture clip is
first put in phase with the dominating one (:func:`eqapp.core.edit.warp.align_to`) and turned to
its heading and start (:func:`eqapp.core.edit.signals.align_heading`). Both clips are
expressed in the dominating clip's signal frame (its mean rotations), so their bands mix as
like with like. The result stays in the dominating clip's frame (its heading, path and start):
the texture clip lends details, never its direction, so nothing is turned back.

Two ways to compute the same result: :meth:`TextureMix.rebuild` (one shot, as ``eqapp apply``
runs it: the whole clip from the mixed signals) and :meth:`TextureMix.apply` (the window's
weight drags: the equalizer's incremental engine, which recomputes only the textured joints and
their descendants' forward kinematics).
"""

from __future__ import annotations

import threading
from collections.abc import Mapping, Sequence

import numpy as np

from ..motion.motion import Motion
from .bands import (
    SpectralBands,
    band_names,
    check_options,
    decompose,
    default_levels,
    format_bands,
)
from .equalizer import Equalizer, held_as_spectra
from .matching import clip_name
from .retarget import hanging, lacking, on_reference, rehung
from .signals import SignalMap, align_heading
from .warp import alignment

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
    return mix.rebuild(w)


class TextureMix:
    """The texture operation prepared once (both clips aligned and the difference of their
    signals on ``joints`` decomposed), so a weight change is one weighted sum: eq. 3 is
    linear in the weights, S_n = S_d + Σ_j w_j·(D_tj − D_dj).

    ``equalizer``: the dominating clip's :class:`~.equalizer.Equalizer` under the same
    decomposition, whose bands :meth:`apply` reuses (one is built on first need otherwise).
    """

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
        equalizer: Equalizer | None = None,
        aligned: tuple[Motion, np.ndarray] | None = None,
    ):
        """``aligned``: :func:`~.warp.alignment`'s result for the two clips under ``warp``
        when already known (then its times are kept even with no joints: a ghost plays the
        texture clip warped before any joint is chosen)."""
        check_options(transform, mode, levels)
        self.levels = default_levels(dominating.fps) if levels is None else levels
        self._options = {"wavelet": wavelet, "transform": transform, "levels": self.levels}
        self._options |= {"rotations": rotations, "mode": mode}
        self._equalizer = equalizer
        self._engine: Equalizer | None = None
        self._engine_lock = threading.Lock()
        self.bands = band_names(self.levels)
        sk = dominating.skeleton
        for j in joints:
            sk.index(j)
        self.smap = SignalMap(dominating, rotations)
        self.details: np.ndarray | None = None  # (B, F, k) bands of S_t − S_d on cols
        #: (F,) per frame, the texture clip's own frame time the aligned clip shows (or None)
        self.times: np.ndarray | None = None if aligned is None else aligned[1]
        if not joints or not align:
            return
        # on the dominating clip's joints (by name or role, another rig carried) and unit, in phase
        gone = lacking(dominating, texture_clip)
        absent = {sk.names[j] for j in gone}
        missing = [j for j in joints if j in absent]
        if missing:
            raise ValueError(
                f"texture: {clip_name(texture_clip)} has no joint matching "
                f"{', '.join(missing)} of {clip_name(dominating)} (by name or by role)"
            )
        in_phase, self.times = aligned or alignment(
            dominating, on_reference(dominating, texture_clip, "texture", ()), warp
        )
        if in_phase.skeleton.names == sk.names:  # carried: what hangs on joints it lacks
            in_phase = rehung(dominating, in_phase, hanging(dominating, gone))
        turned = align_heading(dominating, in_phase, self.smap.up_axis)
        self.cols = np.concatenate([self.smap.joint_columns[sk.index(j)] for j in joints])
        S_t = self.smap.signals_of(turned, strict=False)[:, self.cols]
        S_d = self.smap.signals[:, self.cols]
        self.details = decompose(S_t - S_d, wavelet, transform, self.levels, mode)

    def rebuild(self, w: np.ndarray) -> Motion:
        """The result for ``w`` (B,) weights in :attr:`bands` order (see
        :func:`texture_weights`), computed whole from the mixed signals."""
        if self.details is None or not np.any(w):
            return self.smap.to_motion(self.smap.signals)
        S = np.array(self.smap.signals)
        S[:, self.cols] += np.tensordot(np.asarray(w, dtype=np.float64), self.details, axes=1)
        return self.smap.to_motion(S)

    def apply(self, w: np.ndarray) -> Motion:
        """:meth:`rebuild`'s result, incrementally: only the columns of the textured joints
        are summed again, and only those joints and their descendants go through forward
        kinematics; every other joint is the previous result's (or the dominating clip's)."""
        if self.details is None:  # no joints yet: the dominating clip, as a new result
            return _alike(self.smap.motion)
        engine = self.engine()
        n_bands = len(self.bands)
        W = np.zeros((2 * n_bands, self.smap.n_signals))
        W[:n_bands] = 1.0
        W[n_bands:, self.cols] = np.asarray(w, dtype=np.float64)[:, None]
        return engine.apply_weights(W)

    def engine(self) -> Equalizer:
        """The dominating clip's equalizer over its bands and the texture's differences
        (built once; :meth:`apply` weighs the first 1 and the others by ``w``)."""
        with self._engine_lock:
            if self._engine is None:
                assert self.details is not None  # apply() returns early without joints
                eq = engine_base(self._equalizer, self.smap.motion, self._options)
                n, n_frames = self.smap.n_signals, eq.motion.n_frames
                if held_as_spectra(2 * n * n_frames, eq.transform, self.levels):
                    self._engine = eq.mixer(self._spectral_details(n))
                    return self._engine
                extra = np.zeros((n, len(self.bands), n_frames))
                extra[self.cols] = self.details.transpose(2, 0, 1)
                self._engine = eq.mixer(extra)
                self._equalizer = None  # its bands are copied into the engine's
            return self._engine

    def _spectral_details(self, n: int) -> SpectralBands:
        """The differences' bands of every signal column (zero off the textured ones) as
        their spectra, for a long clip's engine: with the clip's own spectra beside them,
        2x its channels, where its bands and these were 10x."""
        assert self.details is not None
        o = self._options
        x = np.zeros((n, self.details.shape[1]))
        x[self.cols] = self.details.sum(axis=0).T  # the difference itself: its bands' sum
        return SpectralBands(x, o["wavelet"], self.levels, o["mode"])


def _alike(motion: Motion) -> Motion:
    """A new clip sharing ``motion``'s (read-only) arrays: a result equal to it, at no cost
    once its transforms are known."""
    Rg, pg = motion.world_fl()
    return Motion.from_arrays(
        motion.skeleton,
        motion.frame_time,
        motion.channels,
        copy=False,
        source=motion.source,
        local_rotations_fl=motion.local_rotations_fl(),
        local_translations_fl=motion.local_translations_fl(),
        rotations_fl=Rg,
        positions_fl=pg,
    )


def engine_base(equalizer: Equalizer | None, motion: Motion, options: dict) -> Equalizer:
    """``equalizer`` if it is ``motion``'s under ``options`` (the decomposition), else a new one."""
    if equalizer is None:
        return Equalizer(motion, **options)
    ours = (equalizer.levels, equalizer.rotations, equalizer.transform, equalizer.mode)
    wanted = (options["levels"], options["rotations"], options["transform"], options["mode"])
    if equalizer.motion is not motion or ours != wanted:
        raise ValueError("the equalizer given is not of this clip under this decomposition")
    return equalizer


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
