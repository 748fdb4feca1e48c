"""Multiresolution blending (paper §3.3): aligned clips blended level by level.

S = Σ_b Σ_k w_bk · band_b(S_k): each band has one weight per clip, weights in [−0.5, 1.5]
summing to 1 (mild extrapolation only). The first clip is the reference: the others are put in
phase with it (frame rate, length, warp), turned about the up axis to its heading and moved to
its start (:func:`~eqapp.core.edit.signals.align_heading`), and expressed in its signal frame
(mean rotations and travel line), so the blended travel is the blend of the travels: a walk
blended with one going another way still walks, the reference's way. Nothing is turned back
after mixing: the reference is the frame the result lives in (the blend takes its heading and
start), so the others' turn and shift are only the alignment.

:meth:`BlendMix.rebuild` computes a result whole (``eqapp apply``); :meth:`BlendMix.apply`
gives the same through the reference's equalizer engine (the window's weight drags). A blend
weight is per band for the whole body, so a change moves every joint; the engine saves the
rebuild's whole-clip assembly and, for weights back at the reference's own, copies it exactly.

What a blend holds: a short one every clip's bands (B per signal and frame; the engine's
concatenated, the others' its views). A long one (the bands of all its clips above what the
long-clip equalizer would hold dense, :func:`~.equalizer.held_as_spectra`) each clip's
spectra instead, and its engine sums them: a weighted sum of bands is linear in them, so each
signal's blend is one inverse FFT of Σ_k spectrum_k · (Σ_b w_bk · kernel_b) — the same to
rounding, about one number per frame and signal a clip (two 30,000-frame clips: 2x a clip's
channels, not 10x). It prepares bare copies of the other clips, so the rotations their
preparation computes are let go (made again when :meth:`BlendMix.rereferenced` needs them).
"""

from __future__ import annotations

import copy
import threading
from collections.abc import Mapping, Sequence
from typing import Any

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
from .retarget import hanging, lacking, on_reference, one_convention, rehung
from .signals import SignalMap, heading_turn, turned, turned_root
from .texture import check_weight, engine_base
from .warp import alignment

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
    carried_from: Motion | None = None,
) -> Motion:
    """The band-by-band blend of ``clips`` on the first clip's timeline and skeleton.

    ``weights``: band → one weight per clip; a band not named takes the first clip's
    ([1, 0, …]). ``warp``: None (clips in phase: same time, same pose; a shorter clip holds
    its end), "auto", a list of (t_ref, t_other) pairs (two clips), or one such list (or
    None / "auto") per clip after the first. ``carried_from``: see :class:`BlendMix`.
    """
    if len(clips) < 1:
        raise ValueError("blend needs at least one clip")
    check_options(transform, mode, levels)
    levels = default_levels(clips[0].fps) if levels is None else levels
    W = check_blend_weights(weights, band_names(levels), len(clips))
    needed = [bool(v) for v in np.any(W, axis=0)]  # a clip weighted 0 everywhere is not read
    mix = BlendMix(
        clips, warp, wavelet, transform, levels, rotations, mode, needed,
        carried_from=carried_from, once=True,
    )  # fmt: skip
    return mix.rebuild(W)


class BlendMix:
    """The blend prepared once: every clip aligned to the first and decomposed in its signal
    frame, so a weight change is one weighted sum over the cached bands.

    ``equalizer``: the first clip's :class:`~.equalizer.Equalizer` under the same
    decomposition; its bands are the first clip's (one is built on first need otherwise).
    """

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
        equalizer: Equalizer | None = None,
        carried_from: Motion | None = None,
        once: bool = False,
    ):
        """``needed``: per clip, whether to decompose it (default all; a clip left out must
        get zero weights in :meth:`apply`). ``carried_from``: the unedited clip the first
        one is an edit of, whose motion a clip of another rig is carried onto the first's
        skeleton by (:func:`~.retarget.on_reference`): then the blend derives for an edited
        first clip (:meth:`rereferenced`) whatever rigs the others are. ``once``: only
        :meth:`rebuild` will be asked for (a recipe's blend), so a stationary transform's
        clips are held as their spectra at any length (see :meth:`_decomposed`)."""
        self._once = once
        if len(clips) < 1:
            raise ValueError("blend needs at least one clip")
        check_options(transform, mode, levels)
        ref = clips[0]
        self.levels = default_levels(ref.fps) if levels is None else levels
        self.bands = band_names(self.levels)
        self._options: dict[str, Any] = {
            "wavelet": wavelet,
            "transform": transform,
            "levels": self.levels,
        }
        self._options |= {"rotations": rotations, "mode": mode}
        self._equalizer = equalizer
        self._engine: Equalizer | None = None
        self._engine_lock = threading.Lock()
        warps = self._warps = _per_clip_warps(warp, len(clips))
        if equalizer is not None:  # the reference's map is the equalizer's: held once
            self.smap = engine_base(equalizer, ref, self._options).signal_map
        else:
            self.smap = SignalMap(ref, rotations)
        #: whether the engine (weight drags) holds every clip's bands as their spectra: the
        #: bands of all of them, held as the long-clip equalizer decides (held_as_spectra)
        n_values = self.smap.n_signals * ref.n_frames * len(clips)
        self.spectral = held_as_spectra(n_values, transform, self.levels)
        self._in_phase: list[Motion | None] = [None] * len(clips)  # each other clip in phase
        self._turns: list = [None] * len(clips)  # and the heading turn put on it
        #: per clip, the signal columns of the reference's joints it lacks (the reference's)
        self._missing: list[np.ndarray] = [np.zeros(0, dtype=np.intp)] * len(clips)
        #: per clip, the joints it lacks that others it has hang below, and the clip in
        #: phase with what hangs there rehung on the reference's own (retarget.rehung)
        self._hanging: list[list[int]] = [[] for _ in clips]
        self._rehung: list[Motion | None] = [None] * len(clips)
        needed = [True] * len(clips) if needed is None else list(needed)
        #: whether a clip of another rig was carried by the first clip's own motion
        self._carried = False
        #: per clip (B, F, C), a long clip's SpectralBands (see _decomposed), or None
        self.clip_bands: list[np.ndarray | SpectralBands | None] = []
        #: per clip, (F,) its own frame time at each reference frame (None: not aligned)
        self.times: list[np.ndarray | None] = [None] * len(clips)
        for k, clip in enumerate(clips):
            if not needed[k]:
                self.clip_bands.append(None)
                continue
            if not k and equalizer is not None:  # the reference's bands are the equalizer's
                held = equalizer.held_bands
                if isinstance(held, np.ndarray):
                    held = held.transpose(1, 2, 0)  # (B, F, n), a view
                self.clip_bands.append(held)
                continue
            signals = self.smap.signals
            if k:
                # a long blend (or one made once) prepares a bare copy of the clip (the same
                # channels) and keeps bare ones: the rotations and positions its preparation
                # caches on the clips are let go (7.8x a 30,000-frame clip's channels, kept on
                # the source clip itself otherwise); rereferenced() makes them again
                bare = self.spectral or once
                clip = _bare(clip) if bare else clip
                missing = lacking(ref if carried_from is None else carried_from, clip)
                self._carried |= carried_from is None and not one_convention(ref, clip)
                # on the reference's joints and unit
                clip = on_reference(ref, clip, "blend", carried_from=carried_from)
                in_phase, self.times[k] = alignment(ref, clip, warps[k - 1])
                self._in_phase[k] = in_phase
                carried = in_phase.skeleton.names == ref.skeleton.names
                self._hanging[k] = hanging(ref, missing) if carried else []
                in_phase = self._rehung[k] = rehung(ref, in_phase, self._hanging[k])
                if ref.n_frames and in_phase.n_frames:
                    self._turns[k] = heading_turn(ref, in_phase, self.smap.up_axis)
                if bare:  # what was cached so far let go before the turn makes its own
                    self._in_phase[k], self._rehung[k] = _bares(self._in_phase[k], self._rehung[k])
                    clip = in_phase = _bare(in_phase)  # turned and read once, then let go
                signals = self._turned_signals(in_phase, self._turns[k])
                del in_phase, clip
                self._missing[k] = self.smap.columns(missing)
                signals[:, self._missing[k]] = self.smap.signals[:, self._missing[k]]
            self.clip_bands.append(self._decomposed(signals))

    def _turned_signals(self, clip: Motion, turn) -> np.ndarray:
        """(F, n) the signals of ``clip`` turned by ``turn`` (heading_turn's, or None): with
        rotation vectors, its own signals with its body root's columns taken from the turned
        root transform, as :meth:`_redo_other` makes them (the clip turned whole was 2.9x a
        clip's channels of copied rotations, its Euler angles made and read back)."""
        smap = self.smap
        if turn is None:
            return smap.signals_of(clip, strict=False)
        if smap.rotations != "rotvec" or clip.skeleton.names[turn[0]] not in smap.joint_names:
            return smap.signals_of(turned(clip, turn, smap.up_axis), strict=False)
        j, angle, shift = turn
        signals = smap.signals_of(clip, strict=False)
        L, T = turned_root(clip, j, angle, shift, smap.up_index)
        own = {smap.joint_names.index(clip.skeleton.names[j])}
        signals[:, smap.columns(own)] = smap.joint_signals(clip, own, (j, L, T))
        return signals

    def _decomposed(self, signals: np.ndarray) -> np.ndarray | SpectralBands:
        """The (B, F, C) bands of (F, C) ``signals``, or for a long blend's (or one made
        once) stationary transform their :class:`SpectralBands`: :meth:`rebuild` reads only
        their weighted sum, the engine of a long blend sums them as spectra (see
        :attr:`spectral`), and the bands are B times what the spectra hold (10x the
        channels held for a blend of two 30,000-frame walks); the engine of a short one
        made once makes the bands when it is built."""
        o = self._options
        if self.spectral or (self._once and o["transform"] == "swt"):
            return self._spectra_of(signals)
        return decompose(signals, o["wavelet"], o["transform"], self.levels, o["mode"])

    def _spectra_of(self, signals: np.ndarray) -> SpectralBands:
        o = self._options
        return SpectralBands(signals.T, o["wavelet"], self.levels, o["mode"])

    def rereferenced(self, reference: Motion, joints) -> BlendMix | None:
        """This blend with ``reference`` for its first clip, a clip like the current first
        clip but for the channels of ``joints`` (indices; an earlier operation's weight step),
        at the cost of what that changes: the columns of ``joints`` (their mean rotations
        moved) of every clip, and of an other clip's body root when its heading turn moved;
        the engine keeps its last result for every other joint. None when the blend cannot be
        derived so: an "auto" warp (the alignment depends on the reference's every pose),
        Euler signals, another frame rate or length, a clip of another rig carried by the
        reference's own motion (no ``carried_from``) or no engine built yet."""
        ref = self.smap.motion
        if (
            self._engine is None
            or self._carried
            or self.smap.rotations != "rotvec"
            or any(isinstance(w, str) for w in self._warps)
            or reference.frame_time != ref.frame_time
            or reference.skeleton.names != ref.skeleton.names
            or reference.n_frames != ref.n_frames
            or not ref.n_frames
        ):
            return None
        new = copy.copy(self)
        new.smap = smap = self.smap.rereferenced(reference, joints)
        new._equalizer, new._engine_lock = None, threading.Lock()
        held = self._engine.held_bands
        full: np.ndarray | list[np.ndarray]
        if isinstance(held, SpectralBands):  # per clip (n, N//2 + 1) spectra, copies
            full = [np.array(spectra) for spectra in held.sets]
        else:
            full = np.array(held)  # (n, K·B, F), a copy
        touched = set(int(j) for j in joints)
        new._turns = list(self._turns)
        self._redo(full, 0, smap.signals[:, smap.columns(touched)], touched)
        new._rehung = list(self._rehung)
        for k in range(1, len(self.clip_bands)):
            below = self._hung_below(k, touched)
            in_phase = self._in_phase[k]
            if below and in_phase is not None:  # the reference's turn of a joint it lacks moved
                new._rehung[k] = rehung(reference, in_phase, self._hanging[k])
            clip = new._other(k)
            new._turns[k] = heading_turn(reference, clip, smap.up_axis)
            touched |= self._redo_other(full, k, clip, smap, new._turns[k], touched | below)
        n_clips = len(self.clip_bands)
        if isinstance(held, SpectralBands):
            spectra = held.with_sets(full)
            store: np.ndarray | SpectralBands = spectra
            new.clip_bands = [spectra.part(k) for k in range(n_clips)]
        else:
            assert isinstance(full, np.ndarray)
            full.setflags(write=False)
            store, B = full, len(self.bands)
            parts = (full[:, k * B : (k + 1) * B] for k in range(n_clips))
            new.clip_bands = [part.transpose(1, 2, 0) for part in parts]
        new._engine = self._engine.rereferenced(reference, smap, store, sorted(touched))
        return new

    def _redo_other(self, full, k: int, clip: Motion, smap: SignalMap, turn, redo: set) -> set:
        """Other clip ``k``'s bands of the joints ``redo`` in ``full`` from ``clip`` (it in
        phase with the new reference) under the new reference's map ``smap`` and heading
        ``turn`` (and of its body root when the turn moved); returns the joints redone."""
        root = None
        if not _same_turn(turn, self._turns[k]):
            j, angle, shift = turn
            L, T = turned_root(clip, j, angle, shift, smap.up_index)
            redo.add(j)
            root = (j, L, T)
        signals = smap.joint_signals(clip, redo, root)
        cols = smap.columns(redo)
        lacking = np.isin(cols, self._missing[k])  # the reference's own, as at preparation
        signals[:, lacking] = smap.signals[:, cols[lacking]]
        self._redo(full, k, signals, redo)
        return redo

    def _other(self, k: int) -> Motion:
        """Other clip ``k`` in phase with the reference, what hangs on joints it lacks rehung
        on the reference's (every clip is prepared once the engine is built: it raises for one
        left unprepared)."""
        clip = self._rehung[k]
        assert clip is not None
        return clip

    def _hung_below(self, k: int, joints: set) -> set:
        """The children of those of ``joints`` that other clip ``k`` lacks between joints it
        has: rehung on an edited reference, their rotations change."""
        parents = self.smap.skeleton.parents
        edited = joints & set(self._hanging[k])
        return {c for c in range(len(parents)) if int(parents[c]) in edited}

    def _redo(self, full, k: int, signals: np.ndarray, joints) -> None:
        """Clip ``k``'s bands of ``joints`` in ``full`` (n, K·B, F) from their ``signals``,
        or (a spectral engine's, per clip (n, N//2 + 1)) their spectra."""
        if not joints:
            return
        cols = self.smap.columns(joints)
        if isinstance(full, list):
            full[k][cols] = self._spectra_of(signals).spectra
            return
        o = self._options
        bands = decompose(signals, o["wavelet"], o["transform"], self.levels, o["mode"])
        B = len(self.bands)
        full[cols, k * B : (k + 1) * B] = bands.transpose(2, 0, 1)

    def rebuild(self, W: np.ndarray) -> Motion:
        """The result for ``W`` (B, n_clips) weights in :attr:`bands` order
        (:func:`check_blend_weights`), computed whole from the blended signals."""
        S = np.zeros_like(self.smap.signals)
        for k in self._weighted(W):
            bands = self.clip_bands[k]
            if isinstance(bands, SpectralBands):
                S += bands.weighted_sum(np.broadcast_to(W[:, k], (bands.shape[0], len(W)))).T
            else:
                S += np.tensordot(W[:, k], self._bands(k), axes=1)
        return self.smap.to_motion(S)

    def apply(self, W: np.ndarray) -> Motion:
        """:meth:`rebuild`'s result, through the engine (the per-joint arrays of the previous
        call are replaced joint by joint; weights (1, 0, …) give the reference itself)."""
        self._weighted(W)
        W = np.asarray(W, dtype=np.float64)
        flat = W.T.reshape(-1)  # clip-major: the engine's components are clip 0's bands, ...
        return self.engine().apply_weights(np.repeat(flat[:, None], self.smap.n_signals, 1))

    def engine(self) -> Equalizer:
        """The reference's equalizer over its bands and every other clip's (built once)."""
        with self._engine_lock:
            if self._engine is None:
                if any(b is None for b in self.clip_bands):
                    raise ValueError("every clip must be prepared for weight changes")
                eq = engine_base(self._equalizer, self.smap.motion, self._options)
                if self.spectral:
                    self._engine = self._spectral_engine(eq)
                    return self._engine
                n, n_frames = self.smap.n_signals, eq.motion.n_frames
                others = [self._bands(k).transpose(2, 0, 1) for k in range(1, len(self.clip_bands))]
                extra = np.concatenate(others, axis=1) if others else np.zeros((n, 0, n_frames))
                del others
                self._engine = eq.mixer(extra)
                del extra
                # the other clips' bands as views of the engine's, which holds them all: kept
                # beside it, they were a second copy (5x a clip's channels each, at 5 bands)
                whole, B = self._engine.band_arrays, len(self.bands)
                for k in range(1, len(self.clip_bands)):
                    self.clip_bands[k] = whole[k * B : (k + 1) * B]
            return self._engine

    def _spectral_engine(self, eq: Equalizer) -> Equalizer:
        """The engine of a long blend: every clip's spectra (its own, an equalizer's that
        holds them, or the reference's made from its signals), summed per signal with one
        inverse FFT, not their bands concatenated (10x a clip's channels for two clips at 5
        bands, beside the reference equalizer's own 5x); the same results to rounding."""
        others = []
        for k in range(1, len(self.clip_bands)):
            bands = self.clip_bands[k]
            assert isinstance(bands, SpectralBands)  # decomposed so (see _decomposed)
            others.append(bands)
        first = self.clip_bands[0]
        like = first if isinstance(first, SpectralBands) else others[0] if others else None
        if like is None:  # the reference alone: its spectra, and nothing beside them
            like = eq.spectral_bands()
        engine = eq.mixer(like.with_sets([spectra for part in others for spectra in part.sets]))
        held = engine.held_bands
        if isinstance(first, SpectralBands) and isinstance(held, SpectralBands):
            self.clip_bands[0] = held.part(0)  # the engine's (one copy when made twice)
        return engine

    def _bands(self, k: int) -> np.ndarray:
        """Clip ``k``'s (B, F, C) bands (the callers have checked it was prepared), made from
        its spectra where it holds those (then kept instead of them)."""
        bands = self.clip_bands[k]
        assert bands is not None
        if isinstance(bands, SpectralBands):
            bands = self.clip_bands[k] = bands.bands().transpose(1, 2, 0)
        return bands

    def _weighted(self, W: np.ndarray) -> list[int]:
        """The clips ``W`` weighs (raises for one left unprepared)."""
        used = [k for k in range(len(self.clip_bands)) if W[:, k].any()]
        for k in used:
            if self.clip_bands[k] is None:
                raise ValueError(f"clip {k} was not prepared for a nonzero weight")
        return used


def _bare(motion: Motion) -> Motion:
    """A clip of ``motion``'s channels (shared, not copied) without its cached transforms
    (made when read)."""
    return Motion.from_arrays(
        motion.skeleton, motion.frame_time, motion.channels, copy=False, source=motion.source
    )


def _bares(*motions: Motion | None) -> list[Motion | None]:
    """:func:`_bare` of each, one copy for the same clip twice."""
    made: dict[int, Motion] = {}
    for m in motions:
        if m is not None and id(m) not in made:
            made[id(m)] = _bare(m)
    return [None if m is None else made[id(m)] for m in motions]


def _same_turn(a, b) -> bool:
    return a[0] == b[0] and a[1] == b[1] and np.array_equal(a[2], b[2])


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
