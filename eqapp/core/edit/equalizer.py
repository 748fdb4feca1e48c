"""The motion equalizer (paper §3.1): per joint, per band gains on a clip decomposed once.

Glossary: J joints, B bands ("A", "DJ", …, "D1"), F frames, n signal columns (see
:mod:`eqapp.core.edit.signals`); G a (J, B) gain matrix.

The clip is decomposed in ``__init__`` and its bands cached as one array (held frames-last,
(n, B, F), so a signal's bands are one contiguous block) or, for a long clip, as its padded
signals' spectra (:class:`~.bands.SpectralBands`, B times smaller; see
:data:`DENSE_BANDS_BYTES`). A gain change is a weighted sum over
the cached bands (one batched matrix product), the inverse signal map (rotation vector →
M·exp(v), in closed form), forward kinematics and Euler channels (closed form, nearest the
input's; computed when the channels are first asked for) — and all of it only for the joints
whose gains changed since the previous call (and, for forward kinematics, their descendants):
the rest is taken from the previous result.
A slider drag on one joint therefore costs a few joints' work, whatever else is set; a change
of every joint runs the same code on all of them, grouped by rotation order and in chunks of
:data:`_CHUNK` joints so the temporaries stay in cache.

Gains act around the mean pose: every gain 0 gives the mean pose, every gain 1 the clip itself
(a joint whose gains are all 1 is copied from the input exactly).

The returned Motion's channels (the truth) are assembled on first use, its local and global
transforms handed over per joint (:meth:`Motion.from_arrays` ``pieces``): drawing a result
(positions, End Sites) or rectifying it never builds the channels nor their Euler angles.
"""

from __future__ import annotations

import copy
import sys
import threading
import weakref
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..motion.kinematics import (
    TurnedSites,
    as_index,
    descendants,
    forward_pieces,
    frames_first_pieces,
)
from ..motion.motion import (
    LazyPiece,
    Motion,
    OverlayPieces,
    WorldChain,
    euler_channels,
    frame_blocks,
)
from ..motion.rotations import (
    ROTVEC_SCRATCH_ROWS,
    align_angles,
    euler_nearest_fl,
    euler_to_matrices,
    left_product_matrices,
    rotvec_matrices_fl,
)
from ..threads import single_threaded
from .bands import (
    SpectralBands,
    band_hz,
    band_names,
    check_options,
    check_wavelet,
    decompose_frames_last,
    default_levels,
)
from .bands import format_bands as _format_bands
from .signals import SignalMap

WILDCARD = "*"
#: Above this many bytes of float64 bands (n signals · B · F · 8) a stationary-transform
#: equalizer holds the signals' spectra instead (:class:`~.bands.SpectralBands`: B times
#: less memory, an inverse FFT per summed signal); below it the bands, faster to sum.
DENSE_BANDS_BYTES = 128 * 2**20
#: Above this many bytes of a result's float64 local rotations (9 · 8 · J · F) the rotation
#: vectors' edited joints are held as their rotation vectors (3 values a frame, not 9) and
#: the matrices rebuilt each time they are read (:class:`_RotvecChunk`); below it the
#: matrices, faster to read again.
DENSE_ROTATIONS_BYTES = 128 * 2**20
#: Temporaries an equalizer keeps between moves, at most, and as much again of a gone
#: result's rotation arrays (see :class:`_Scratch`): the temporaries of up to ~8,700 frames
#: (960 bytes a frame), a result's local rotations up to ~3,700 frames of 31 joints.
SCRATCH_BYTES = 8 * 2**20
#: Joints per step of the rotation update: the temporaries stay in cache (one step for
#: every joint of a 2,752-frame clip took 5x as long: its temporaries are fresh pages).
_CHUNK = 8
#: Below this many runs of consecutive columns a weighted sum reads each run's bands in
#: place (one product per run) instead of gathering them.
_RUNS = 8


class Equalizer:
    """Per-joint, per-band gains on one clip.

    >>> eq = Equalizer(motion)                       # doctest: +SKIP
    >>> out = eq.apply({"LeftUpLeg": {"A": 1.5}})   # doctest: +SKIP

    ``wavelet``: a PyWavelets name or ``pywt.Wavelet``; ``transform``: "swt" (default,
    shift-invariant) or "dwt" (the paper's); ``levels``: J, by default so the top of A sits near
    4 Hz (4 at 120 fps); ``rotations``: "rotvec" (default) or "euler"; ``mode``: the boundary
    extension (see :mod:`eqapp.core.edit.bands`).
    """

    def __init__(
        self,
        motion: Motion,
        wavelet: str = "db4",
        transform: str = "swt",
        levels: int | None = None,
        rotations: str = "rotvec",
        mode: str = "antireflect",
    ):
        check_options(transform, mode, levels)
        self.wavelet = check_wavelet(wavelet).name
        self.transform = transform
        self.mode = mode
        self.rotations = rotations
        self.motion = motion
        self.levels = int(default_levels(motion.fps) if levels is None else levels)
        self.bands = band_names(self.levels)
        self.band_hz = band_hz(motion.fps, self.levels)
        self._map = SignalMap(motion, rotations)
        self.joint_names = tuple(motion.skeleton.names)
        self._joint_index = {name: j for j, name in enumerate(self.joint_names)}
        self._band_index = {b: k for k, b in enumerate(self.bands)}
        self._bands = _decomposed(self._map.signals.T, self.wavelet, transform, self.levels, mode)
        if isinstance(self._bands, SpectralBands):
            self._map.forget_signals()  # the spectra give them back: see signal()
        self._identity = np.ones(self._bands.shape[1::-1])  # (B, n) the weights of the clip
        self._column_joint = self._map.column_joint
        self._root_columns = self._map.root_translation_columns
        self._lock = threading.Lock()
        self._spare = _SparePositions()
        self._scratch = _Scratch()
        self._prepare_fast_path()

    def __repr__(self) -> str:
        return (
            f"Equalizer({self.motion!r}, wavelet={self.wavelet!r}, transform={self.transform!r}, "
            f"levels={self.levels}, rotations={self.rotations!r})"
        )

    # -- looking at the bands ------------------------------------------------------------------

    @property
    def band_arrays(self) -> np.ndarray:
        """The cached bands of every signal column, (B, F, n) (a read-only view)."""
        return self._dense_bands().transpose(1, 2, 0)

    def channel_names(self, joint: str) -> list[str]:
        """Names of the joint's filtered components ("rotvec.x"… or "Zrotation"…, "Xposition"…)."""
        return list(self._map.labels[self._joint(joint)])

    def signal(self, joint: str) -> np.ndarray:
        """(F, k) the joint's unfiltered signal (around its mean; translations detrended)."""
        cols = self._map.joint_columns[self._joint(joint)]
        if isinstance(self._bands, SpectralBands):  # the bands' sum, without the clip's map
            return self._bands.weighted_sum(np.ones((len(cols), len(self.bands))), cols).T
        return np.array(self._map.signals[:, cols])

    def components(self, joint: str) -> dict[str, np.ndarray]:
        """Band → (F, k) signal of that joint; the bands sum to :meth:`signal`."""
        cols = self._map.joint_columns[self._joint(joint)]
        bands = self._bands.bands(cols) if isinstance(self._bands, SpectralBands) else None
        if bands is None:
            bands = self._bands[cols]
        return {b: bands[:, k].T.copy() for k, b in enumerate(self.bands)}

    # -- gains -----------------------------------------------------------------------------

    def gain_matrix(self, gains: Mapping[str, Mapping[str, float]]) -> np.ndarray:
        """(J, B) gains: "*" sets every joint, a named joint overrides it; missing = 1."""
        G = np.ones((len(self.joint_names), len(self.bands)))
        if WILDCARD in gains:
            for band, value in self._band_gains(gains[WILDCARD], WILDCARD).items():
                G[:, band] = value
        for joint, row in gains.items():
            if joint == WILDCARD:
                continue
            j = self._joint(joint)
            for band, value in self._band_gains(row, joint).items():
                G[j, band] = value
        return G

    def root_gain_vector(self, root_gains: Mapping[str, float]) -> np.ndarray:
        """(B,) gains of the root translation; missing bands = 1."""
        out = np.ones(len(self.bands))
        for band, value in self._band_gains(root_gains, "root_gains").items():
            out[band] = value
        return out

    def apply(
        self,
        gains: Mapping[str, Mapping[str, float]],
        root_gains: Mapping[str, float] | None = None,
    ) -> Motion:
        """The clip with ``gains`` (joint → band → gain) applied.

        The root's translation follows the root joint's gains unless ``root_gains``
        (band → gain) are given.
        """
        G = self.gain_matrix(gains)
        R = None if root_gains is None else self.root_gain_vector(root_gains)
        return self.apply_matrix(G, R)

    def apply_matrix(self, G: np.ndarray, root_gains: np.ndarray | None = None) -> Motion:
        """The fast path: ``G`` (J, B) gains in :attr:`bands` order, ``root_gains`` (B,)."""
        G = np.asarray(G, dtype=np.float64)
        shape = (len(self.joint_names), len(self.bands))
        if G.shape != shape:
            raise ValueError(f"gain matrix must be {shape} (joints, bands); got {G.shape}")
        W = G[self._column_joint].T  # (B, n)
        if root_gains is not None:
            root_gains = np.asarray(root_gains, dtype=np.float64)
            if root_gains.shape != (len(self.bands),):
                raise ValueError(f"root gains must be ({len(self.bands)},); got {root_gains.shape}")
            W[:, self._root_columns] = root_gains[:, None]
        return self.apply_weights(W)

    def apply_weights(self, W: np.ndarray) -> Motion:
        """The clip of Σ_k W[k, c]·component_k[c] per signal column c: ``W`` (K, n), the
        components this clip's bands (K = B) or, for a :meth:`mixer`, those and its extra ones."""
        W = np.asarray(W, dtype=np.float64)
        if W.shape != self._identity.shape:
            raise ValueError(f"weights must be {self._identity.shape}; got {W.shape}")
        with self._lock, single_threaded():
            return self._apply_weights(W)

    def mixer(self, extra: np.ndarray | SpectralBands) -> Equalizer:
        """This clip's incremental engine over its bands and ``extra`` (n, K, F) additive
        components of the same signal columns, frames last (texture and blend: bands of other
        clips in this clip's signal frame). Its :meth:`apply_weights` takes (B + K, n) weights;
        1 on the bands and 0 on ``extra`` give this clip back exactly. ``extra`` held as
        :class:`~.bands.SpectralBands` (a long blend or texture): the engine holds this clip's
        bands as their spectra too (its own if it holds them so), and theirs beside them."""
        if not isinstance(extra, SpectralBands):
            extra = np.asarray(extra, dtype=np.float64)
        n, _, n_frames = self._bands.shape
        if len(extra.shape) != 3 or extra.shape[0] != n or extra.shape[2] != n_frames:
            raise ValueError(f"extra components must be ({n}, K, {n_frames}); got {extra.shape}")
        new = copy.copy(self)
        if isinstance(extra, SpectralBands):
            new._bands = self.spectral_bands().joined(extra)
        else:
            new._bands = np.concatenate([self._dense_bands(), extra], axis=1)
            new._bands.setflags(write=False)
        new._identity = np.concatenate([self._identity, np.zeros((extra.shape[1], n))])
        new._lock, new._spare, new._scratch = threading.Lock(), _SparePositions(), _Scratch()
        new._prepare_fast_path()
        return new

    def rereferenced(
        self, motion: Motion, smap: SignalMap, bands: np.ndarray | SpectralBands, joints
    ) -> Equalizer:
        """This engine for ``motion``, a clip like this one's but for the channels of
        ``joints`` (indices; an earlier edit's step), with ``smap`` its signal map and
        ``bands`` (n, K, F) its components: the last result is kept for every other joint, so
        the next :meth:`apply_weights` recomputes only ``joints`` and their descendants."""
        new = copy.copy(self)
        new.motion, new._map = motion, smap
        if isinstance(bands, SpectralBands) != isinstance(self._bands, SpectralBands):
            raise ValueError("components must be held as this engine holds its own")
        new._bands = bands if isinstance(bands, SpectralBands) else np.asarray(bands, np.float64)
        if new._bands.shape != self._bands.shape:
            raise ValueError(f"components must be {self._bands.shape}; got {new._bands.shape}")
        if isinstance(new._bands, np.ndarray):
            new._bands.setflags(write=False)
        new._lock, new._spare, new._scratch = threading.Lock(), _SparePositions(), _Scratch()
        new._prepare_fast_path()
        with self._lock:
            last, sk = self._state, motion.skeleton
        cols = np.isin(self._column_joint, np.asarray(list(joints), dtype=np.intp))
        W = np.array(last.W)
        W[:, cols] = np.nan  # never equal: those columns are computed at the next call
        mine = {int(c) for j in joints for c in sk.rotation_columns[j]}
        mine |= {int(c) for j in joints for c in sk.position_columns[j].values()}
        patches = {c: v for c, v in last.patches.items() if c not in mine}
        new._state = _State(W, patches, last.R, last.t, last.Rg, last.pg)
        return new

    def weighted_sum(self, W: np.ndarray, columns: np.ndarray | slice | None = None) -> np.ndarray:
        """(k, F) Σ_b W[b, c] · band_b[c] for per-column weights ``W`` (B, n), frames last,
        over ``columns`` (all by default; a slice of consecutive ones reads the bands in
        place, not gathered)."""
        if isinstance(self._bands, SpectralBands):
            return self._bands.weighted_sum(W.T if columns is None else W.T[columns], columns)
        if columns is None:
            return np.matmul(W.T[:, None, :], self._bands)[:, 0]
        if isinstance(columns, slice):
            return np.matmul(W.T[columns][:, None, :], self._bands[columns])[:, 0]
        columns = np.asarray(columns, dtype=np.intp)
        runs = np.flatnonzero(np.diff(columns) != 1) + 1  # where a run of consecutive ones starts
        if len(runs) < _RUNS:  # a run at a time, its bands read in place: nothing gathered
            out = np.empty((len(columns), self._bands.shape[-1]))
            for start, stop in zip((0, *runs), (*runs, len(columns)), strict=True):
                cols = slice(int(columns[start]), int(columns[stop - 1]) + 1)
                np.matmul(W.T[cols][:, None, :], self._bands[cols], out=out[start:stop, None])
            return out
        if 4 * len(columns) > W.shape[1]:
            return self.weighted_sum(W)[columns]  # cheaper than gathering most of the bands
        return np.matmul(W.T[columns][:, None, :], self._bands[columns])[:, 0]

    @property
    def signal_map(self) -> SignalMap:
        """The clip's signal map (a long clip's without its signals held: made when read)."""
        return self._map

    @property
    def held_bands(self) -> np.ndarray | SpectralBands:
        """The components as held: (n, K, F) read-only bands, or their spectra."""
        return self._bands

    def spectral_bands(self) -> SpectralBands:
        """The components as :class:`~.bands.SpectralBands`: those held, else this clip's
        bands' (made from its signals; a :meth:`mixer`'s dense extra components have none)."""
        if isinstance(self._bands, SpectralBands):
            return self._bands
        if self._bands.shape[1] != len(self.bands) or self.transform != "swt":
            raise ValueError("only a clip's own stationary-transform bands have spectra")
        return SpectralBands(self._map.signals.T, self.wavelet, self.levels, self.mode)

    def _dense_bands(self) -> np.ndarray:
        """(n, K, F) the components as one array (computed when held as spectra)."""
        if isinstance(self._bands, SpectralBands):
            return self._bands.bands()
        return self._bands

    # -- the incremental fast path -----------------------------------------------------------

    def _prepare_fast_path(self) -> None:
        m, smap, sk = self.motion, self._map, self.motion.skeleton
        # the input's frames-last transforms: its local rotations per joint, each made when
        # first read (a slider move's descendants; a change of every joint reads none)
        R0 = self._input_R = m.joint_pieces("local_rotations_fl")
        # per joint (3, F), a constant OFFSET broadcast (no memory)
        t0 = m.joint_pieces("local_translations_fl")
        # its world rotations per joint: views of the whole array, or (a long clip) each
        # joint's made when first read (a change of every joint reads none); its positions
        # views of the (F, J, 3) array, not copied
        Rg0 = m.joint_pieces("rotations_fl")
        pg0 = m.joint_pieces("positions_fl")
        self._input_state = _State(
            self._identity, {}, OverlayPieces(R0, {}), t0, OverlayPieces(Rg0, {}), tuple(pg0)
        )
        self._input_state.motion = self._motion_from(m, R0, t0, Rg0, pg0)
        self._state = self._input_state
        # per signal column: is it a rotation column, and which
        n = smap.n_signals
        self._col_kind = np.zeros(n, dtype=np.int8)  # 0 rotation, 1 translation
        self._col_kind[smap.translation_columns] = 1
        self._trend_fl = smap._trend(m.n_frames).T.copy()  # (nt, F)
        self._t_index = {int(c): k for k, c in enumerate(smap.translation_columns)}
        self._rotating = np.array([bool(o) for o in sk.rotation_orders])
        if self.rotations == "rotvec" and len(smap._rot_joints):
            self._exp_L = left_product_matrices(smap._mean_q)  # (Jr, 4, 4)
        self._compact = 72 * int(self._rotating.sum()) * m.n_frames > DENSE_ROTATIONS_BYTES
        # the joints without children (toes, hands' and head's ends): their world rotations,
        # and their local ones where an edit makes them, only when read (nothing below reads
        # them: their End Sites, rectify's toes and the metrics do; a change of every joint
        # made 7 of 31 joints' for nothing). A long clip releases its own way.
        parents = sk.parents
        below = {int(p) for p in parents if p >= 0}
        ends = (j for j in range(sk.n_joints) if parents[j] >= 0 and j not in below)
        self._later = frozenset(() if self._compact else ends)
        self._later_local = frozenset(j for j in self._later if len(sk.rotation_orders[j]) == 3)

    def _apply_weights(self, W: np.ndarray) -> Motion:
        """Copy-on-write at joint granularity: the new state's per-joint arrays are the last
        state's own (shared, never written) except for the joints this change touches."""
        last = self._state
        changed_cols = np.flatnonzero(np.any(W != last.W, axis=0))
        if not changed_cols.size:
            return self._motion_of(last)
        sk = self.motion.skeleton
        unit_cols = np.all(self._identity == W, axis=0)  # columns back to the input's
        joints_changed = np.unique(self._column_joint[changed_cols])
        moved = descendants(sk.parents, joints_changed)
        rot_joints = joints_changed[self._rotating[joints_changed]]
        previous = _Previous.of(last)
        # the last state without what this change rewrites, and the last state itself let
        # go: its arrays of the moved joints (and its Motion) are freed before the new ones
        # are made, unless someone else still holds that result (a change of every joint
        # held both results at once: +2.6x the channels on a long clip)
        # the arrays the last state's chains of the moved joints hold (the input's rotations,
        # made when read and held weakly by the input): held until the new chains hold them,
        # not made again (a drag on one leg of a long clip made them on every move: 3x its
        # time); the last state's own arrays are let go
        reread = _chain_arrays(last.Rg.own.get(int(j)) for j in moved)
        patches, R, t, Rg, pg = _carried(last, self._input_R, sk, rot_joints, moved)
        self._state = self._input_state  # until done: a failed call recomputes next time
        # of the last state's rotation arrays, only those a later move may reuse are held
        spare = self._scratch.bases(last.R.own.get(int(j)) for j in rot_joints)
        del last
        t_cols = changed_cols[self._col_kind[changed_cols] == 1]
        if t_cols.size:  # first: forward kinematics follows each chunk of rotations
            self._update_translations(t_cols, W, unit_cols, t, patches)
        steps = _ForwardSteps(sk.parents, R, t, Rg, pg, moved, self._later)
        if self._compact:
            # a long clip: each moved joint's world rotations let go once its children have
            # theirs, what rebuilds them kept instead (2.8x the channels for every joint's)
            if rot_joints.size:
                self._update_rotations(rot_joints, W, unit_cols, R, patches)
            release = _world_release(sk, R, Rg, moved)
            forward_pieces(sk.parents, R, t, Rg, pg, moved, release=release)
        else:
            if rot_joints.size:
                self._update_rotations(rot_joints, W, unit_cols, R, patches, steps)
            steps.finish()
        for a in (*patches.values(), *R.own.values(), *t, *Rg.own.values(), *pg):
            if isinstance(a, np.ndarray):
                a.setflags(write=False)
        self._state = _State(W, patches, R, tuple(t), Rg, tuple(pg))
        self._scratch.offer(spare)
        del reread  # the new state's chains hold them now
        return self._motion_of(self._state, previous, moved)

    def _update_rotations(self, joints, W, unit_cols, R, patches, steps=None) -> None:
        """``steps``: the forward kinematics told of each chunk's joints once their local
        rotations are made (it runs as far as it can while they are in cache)."""
        smap, sk = self._map, self.motion.skeleton
        n_rot = 3 if self.rotations == "rotvec" else None
        edited = []
        for j in joints:
            cols = smap.joint_columns[j][: n_rot or len(sk.rotation_orders[j])]
            if unit_cols[cols].all():  # back to the input exactly
                R.own.pop(j, None)
                for c in sk.rotation_columns[j]:
                    patches.pop(int(c), None)
            else:
                edited.append(j)
        if not edited:
            return
        if self.rotations == "euler":
            self._euler_update(np.array(edited, dtype=np.intp), W, R, patches)
            return
        # grouped by rotation order (each group's Euler angles in one go), in chunks of joints
        # small enough for the temporaries to stay in cache; the joints whose rotations are
        # made when read first, apart (nothing of theirs computed now, and each group's
        # columns in a few runs: summed in place, not gathered)
        orders, later = sk.rotation_orders, self._later_local
        edited.sort(key=lambda j: (len(orders[j]) != 3, orders[j], j))
        # the rotation vectors of a group's joints in one weighted sum of the bands (a gather
        # of them per chunk was a fifth of a change of every joint); per chunk where they are
        # held as spectra (an inverse FFT's temporaries per column summed), a long result
        # keeps each chunk's alone, or they would be large beside the world rotations the
        # forward kinematics makes meanwhile (every joint at 30,000 frames: +1.1x the channels)
        small = 24 * len(edited) * self.motion.n_frames <= SCRATCH_BYTES
        whole = small and not self._compact and not isinstance(self._bands, SpectralBands)
        groups = ([j for j in edited if j in later], [j for j in edited if j not in later])
        if steps is not None:
            steps.expect(groups[1])
        for deferred, group in zip((True, False), groups, strict=True):
            if group:
                self._rotvec_group(np.array(group), W, R, patches, deferred, whole, steps)

    def _rotvec_group(self, joints, W, R, patches, deferred, whole, steps) -> None:
        """:meth:`_update_rotations` of ``joints`` (sorted by rotation order), in chunks."""
        orders = self.motion.skeleton.rotation_orders
        K = self._exp_L[np.searchsorted(self._map._rot_joints, joints)]
        S = self._rotation_vectors(W, joints) if whole else None
        start = 0
        while start < len(joints):
            order = orders[joints[start]]
            stop = start + 1
            while stop < len(joints) and stop - start < _CHUNK and orders[joints[stop]] == order:
                stop += 1
            part = slice(start, stop)
            S_part = self._rotation_vectors(W, joints[part]) if S is None else S[part]
            self._rotvec_chunk(joints[part], S_part, K[part], R, patches, deferred)
            if steps is not None and not deferred:
                steps.done(joints[part])
            start = stop

    def _rotation_vectors(self, W, joints) -> np.ndarray:
        """(k, 3, F) the weighted sums of ``joints``' rotation-vector columns: a view of a
        (3, k, F) array, so that a component's rows of consecutive joints are one contiguous
        block (the exp map's ufuncs buffered and copied the interleaved ones: 2 MB a change
        of every joint)."""
        cols = np.concatenate([self._map.joint_columns[j][:3] for j in joints])
        out = np.empty((3, len(joints), self.motion.n_frames)).transpose(1, 0, 2)
        runs = np.flatnonzero(np.diff(cols) != 1) + 1  # where a run of consecutive ones starts
        if isinstance(self._bands, SpectralBands) or len(runs) >= _RUNS or np.any(runs % 3):
            out[...] = self.weighted_sum(W, as_index(cols)).reshape(len(joints), 3, -1)
            return out
        # a run of whole joints at a time, its bands read in place (as weighted_sum does)
        k_bands = self._bands.shape[1]
        for start, stop in zip((0, *runs), (*runs, len(cols)), strict=True):
            c = slice(int(cols[start]), int(cols[stop - 1]) + 1)
            n = (stop - start) // 3
            weights = W.T[c].reshape(n, 3, 1, k_bands)
            bands = self._bands[c].reshape(n, 3, k_bands, -1)
            np.matmul(weights, bands, out=out[start // 3 : stop // 3, :, None])
        return out

    def _rotvec_chunk(self, joints, S, K, R, patches, deferred: bool = False) -> None:
        """R and the Euler channels of ``joints`` (one rotation order) from their rotation
        vectors ``S`` (k, 3, F); ``deferred``: each joint's rotations made when first read
        (joints of :attr:`_later_local`)."""
        sk = self.motion.skeleton
        if deferred and S.base is not None and S.base.shape[1] > len(joints):
            S = _rotvec_layout(S)  # its own copy: a view would hold the other joints' too
        chunk = _RotvecChunk(K, S)
        Rj: np.ndarray | _RotvecChunk | _LaterChunk = chunk
        if deferred:
            Rj = _LaterChunk(chunk)
            for i, j in enumerate(joints):
                R.own[j] = Rj.pieces[i]
        elif self._compact:  # a long clip: rebuilt when read (forward kinematics next)
            for i, j in enumerate(joints):
                R.own[j] = chunk.joint(i)
        else:
            scratch = self._scratch
            Rj = chunk.matrices(
                scratch.get("rotvec", (ROTVEC_SCRATCH_ROWS, _CHUNK, S.shape[-1])),
                scratch.take((3, 3, *S[:, 0].shape)),
            )
            for i, j in enumerate(joints):
                R.own[j] = Rj[:, :, i]
        order = sk.rotation_orders[joints[0]]
        if len(order) != 3:
            _partial_channels(self, joints, chunk.matrices() if self._compact else Rj, patches)
            return
        rc = np.stack([sk.rotation_columns[j] for j in joints])  # (k, 3)
        # the channels are computed when asked for, nearest the input's (read then)
        later = _EulerLater(order, Rj, self.motion.channels, rc)
        for i in range(len(joints)):
            for a in range(3):
                patches[int(rc[i, a])] = _LaterColumn(later, a, i)

    def _euler_update(self, joints, W, R, patches) -> None:
        smap, sk, base = self._map, self.motion.skeleton, self.motion
        for j in joints:
            cols = smap.joint_columns[j][: len(sk.rotation_orders[j])]
            k0 = np.searchsorted(smap._euler_cols, cols)
            angles = smap._euler_mean[k0][:, None] + self.weighted_sum(W, cols)  # (k, F)
            rc = sk.rotation_columns[j]
            angles = align_angles(angles.T, base.channels[:, rc])
            for a, c in enumerate(rc):
                patches[int(c)] = angles[:, a]
            M = euler_to_matrices(sk.rotation_orders[j], angles)  # (F, 3, 3)
            R.own[j] = M.transpose(1, 2, 0)

    def _update_translations(self, cols, W, unit_cols, t, patches) -> None:
        smap, base = self._map, self._input_state
        S = self.weighted_sum(W, cols)
        for c, row in zip(cols, S, strict=True):
            k = self._t_index[int(c)]
            j, axis, chan = smap._t_joint[k], smap._t_axis[k], int(smap._t_chan[k])
            if not t[j].flags.writeable:  # the last state's (or the input's): copy on write
                t[j] = np.array(t[j])
            if unit_cols[c]:
                t[j][axis] = base.t[j][axis]
                patches.pop(chan, None)
            else:
                t[j][axis] = row + self._trend_fl[k]
                patches[chan] = t[j][axis]

    def _motion_of(self, state: _State, last: _Previous | None = None, moved=()) -> Motion:
        """The state's Motion: its full arrays assembled from the per-joint pieces on first
        use (a slider move that only draws positions never builds the channels or rotations).

        The channels and the (F, J, 3) positions are copied from ``last``'s result when that
        one has built them, and only the columns of this move (``moved`` joints) rewritten.
        """
        if state.motion is not None:
            return state.motion
        # the closures hold arrays, never a state or a Motion: no cycles, no chains of results
        base, patches = self.motion.channels, state.patches
        R, t, Rg, pg = state.R, state.t, state.Rg, state.pg
        prev_ch = None if last is None else last.channels
        # weakly: once the last result is gone its array may be the spare, rewritten in place
        prev_p_ref = None if last is None else last.positions
        changed = () if last is None or prev_ch is None else _changed_columns(last.patches, patches)
        spare, made = self._spare, dict[str, object]()
        state.motion = Motion.from_arrays(
            self.motion.skeleton,
            self.motion.frame_time,
            None,
            n_frames=self.motion.n_frames,
            source=self.motion.source,
            channel_columns=lambda columns: _patched_columns(base, patches, columns),
            channels_copy=lambda: _patched(prev_ch, base, patches, changed, keep=False),
            channel_blocks=lambda block: _patched_blocks(base, patches, block),
            deferred={
                "channels": lambda: _patched(prev_ch, base, patches, changed),
                "global_p": lambda: spare.positions(prev_p_ref, pg, moved, made),
            },
            # assembled on first use; rectify and the End Sites take a few joints' pieces
            pieces={
                "local_rotations_fl": R,
                "local_translations_fl": t,
                "rotations_fl": Rg,
                "positions_fl": pg,
            },
        )
        weakref.finalize(state.motion, spare.release, made)  # its positions: the next spare
        return state.motion

    def _motion_from(self, m: Motion, R, t, Rg, pg) -> Motion:
        # the input's arrays are read-only and never written: shared, not copied
        whole = m.computed("rotations_fl")
        return Motion.from_arrays(
            m.skeleton,
            m.frame_time,
            m.channels,
            copy=False,
            source=m.source,
            rotations_fl=whole,
            positions_fl=None if whole is None else m.positions_fl(),
            deferred=None if whole is not None else {"global_p": m.global_positions},
            pieces={"local_rotations_fl": R, "local_translations_fl": t}
            | ({} if whole is not None else {"rotations_fl": Rg, "positions_fl": pg}),
        )

    # -- names -----------------------------------------------------------------------------

    def _joint(self, name: str) -> int:
        try:
            return self._joint_index[name]
        except (KeyError, TypeError):
            raise KeyError(
                f"unknown joint {name!r}; the skeleton's joints are {_few(self.joint_names)}"
            ) from None

    def _band_gains(self, row: Mapping[str, float], where: str) -> dict[int, float]:
        if not isinstance(row, Mapping):
            raise TypeError(f"{where}: gains must map band names to numbers, got {row!r}")
        out = {}
        for band, value in row.items():
            k = self._band_index.get(band)
            if k is None:
                raise KeyError(
                    f"{where}: unknown band {band!r}; bands are {_format_bands(self.bands)}"
                )
            value = float(value)
            if not np.isfinite(value):
                raise ValueError(f"{where}.{band}: gain must be a finite number, got {value}")
            out[k] = value
        return out


@dataclass
class _State:
    """One result, per joint and read-only, so the next result shares what it leaves alone:
    weights (B, n); ``patches`` channel column → (F,) values (or a _LaterColumn) where they
    are not the input's;
    per joint local rotations (3, 3, F: the input's, made when read, where not its own),
    translations (3, F), global rotations and positions."""

    W: np.ndarray
    patches: dict[int, np.ndarray | _LaterColumn]
    R: OverlayPieces
    t: Sequence[np.ndarray]
    Rg: OverlayPieces
    pg: tuple[np.ndarray, ...]
    motion: Motion | None = None


@dataclass(frozen=True, eq=False)
class _Previous:
    """What the next result's assembly reads of the last one (:meth:`Equalizer._motion_of`):
    its channels if built, with the patches they were built from (views of them then: they
    hold nothing more), and a weak reference to its (F, J, 3) positions if built; never its
    Motion or its per-joint arrays, freed before the next result's are made."""

    channels: np.ndarray | None
    patches: dict
    positions: weakref.ref | None

    @classmethod
    def of(cls, state: _State) -> _Previous:
        motion = state.motion
        channels = None if motion is None else motion.computed("channels")
        positions = None if motion is None else motion.computed("global_p")
        ref = None if positions is None else weakref.ref(positions)
        return cls(channels, {} if channels is None else dict(state.patches), ref)


def _chain_arrays(pieces) -> list[np.ndarray]:
    """The arrays the world rotations' ``pieces`` (WorldChains, TurnedSites or arrays) hold
    or start from, not what rebuilds the edited joints' (those are let go with the state)."""
    out = []
    for piece in pieces:
        chain = piece.world if isinstance(piece, TurnedSites) else piece
        if isinstance(chain, WorldChain):
            out += [a for a in (chain.start, *chain.local) if isinstance(a, np.ndarray)]
    return out


def _carried(last: _State, input_R, sk, rot_joints, moved):
    """The mutable pieces of the next state: ``last``'s, without the rotation patches and
    local rotations of ``rot_joints`` nor the world rotations and positions of the
    ``moved`` joints (each rewritten by the change: held, they kept the last result's arrays
    alive beside the new ones). New containers: ``last`` (which a result of it may still
    read) is left as it was."""
    rotated, moving = {int(j) for j in rot_joints}, {int(j) for j in moved}
    gone = {int(c) for j in rotated for c in sk.rotation_columns[j]}
    patches = {c: v for c, v in last.patches.items() if c not in gone}
    R = OverlayPieces(input_R, {j: v for j, v in last.R.own.items() if j not in rotated})
    Rg = OverlayPieces(last.Rg.base, {j: v for j, v in last.Rg.own.items() if j not in moving})
    # a moved joint's position is written before it is read (parents first)
    pg = [None if j in moving else p for j, p in enumerate(last.pg)]
    return patches, R, list(last.t), Rg, pg


def _changed_columns(old: dict, new: dict) -> list[int]:
    """Channel columns whose patch differs between two states (set, replaced or dropped)."""
    return [c for c in new if old.get(c) is not new[c]] + [c for c in old if c not in new]


def _patched(prev, base: np.ndarray, patches: dict, changed, keep: bool = True) -> np.ndarray:
    """(F, C) channels: ``prev`` with the ``changed`` columns rewritten, or (without ``prev``)
    ``base`` with every patched column replaced. The patches then become views of its
    columns (read-only), so a result's channels are held once, not also as patches;
    ``keep=False``: a writable array for the caller, the patches left as they were."""
    out = np.array(base if prev is None else prev)
    columns = list(patches if prev is None else changed)
    # a chunk's angles let go once its columns are written: they are never all held at once;
    # a long clip's a joint at a time (a chunk's rebuilt matrices were 0.75x the channels)
    left: dict[object, int] = {}
    for c in columns:
        value = patches.get(c)
        if isinstance(value, _LaterColumn):
            left[value.key] = left.get(value.key, 0) + 1
    joint: dict[object, np.ndarray] = {}
    for c in columns:
        value = patches.get(c)
        if value is None:
            out[:, c] = base[:, c]
        elif isinstance(value, _LaterColumn):
            key = value.key
            if key is value.chunk:
                out[:, c] = value.values()
            else:
                if key not in joint:
                    joint[key] = value.chunk.joint_angles(value.joint, keep=False)
                out[:, c] = joint[key][value.axis]
            left[key] -= 1
            if not left[key]:
                value.chunk.forget()
                joint.pop(key, None)
        else:
            out[:, c] = value
    if not keep:
        return out
    out.setflags(write=False)
    for c in patches:  # the Euler chunks' angles (1x the channels) are let go
        patches[c] = out[:, c]
    return out


def _patched_blocks(base: np.ndarray, patches: dict, block: int):
    """(n, C) what :func:`_patched` gives on each of ``frame_blocks(F, block)``, each made
    from its frames alone (the patched joints' Euler angles per block, the same elementwise
    arithmetic: the same bits): the BVH writer saves a long result without its whole
    channel matrix (1x the channels at the save's peak)."""
    for at in frame_blocks(base.shape[0], block):
        out = np.array(base[at])
        angles: dict[object, np.ndarray] = {}
        for c, value in patches.items():
            if isinstance(value, _LaterColumn):
                key = (value.chunk, value.joint)
                if key not in angles:
                    angles[key] = value.chunk.joint_angles_at(value.joint, at)
                out[:, c] = angles[key][value.axis]
            else:
                out[:, c] = value[at]
        yield out


def _patched_columns(base: np.ndarray, patches: dict, columns: np.ndarray) -> np.ndarray:
    """(F, k) the ``columns`` of what :func:`_patched` gives, from those columns alone: only
    their joints' Euler angles are computed."""
    out = np.empty((base.shape[0], len(columns)))
    for k, c in enumerate(columns):
        value = patches.get(int(c))
        if value is None:
            out[:, k] = base[:, c]
        else:
            out[:, k] = value.joint_values() if isinstance(value, _LaterColumn) else value
    return out


class _RotvecChunk:
    """The local rotations M · exp(v) of one chunk of joints held as their rotation vectors
    ``S`` (k, 3, F) and M's left-product matrices ``K`` (k, 4, 4): a third of the (3, 3, k, F)
    matrices, which :meth:`matrices` rebuilds (the same elementwise arithmetic per joint as
    the whole chunk's: the same values)."""

    def __init__(self, K: np.ndarray, S: np.ndarray):
        S.setflags(write=False)
        self.K, self.S = K, S

    def matrices(
        self, scratch=None, out=None, joints: slice = slice(None), frames: slice = slice(None)
    ) -> np.ndarray:
        """(3, 3, k, F) the rotations of the chunk's ``joints`` (all by default) at
        ``frames`` (all by default), into ``out`` if given; ``scratch`` as
        :func:`rotvec_matrices_fl` takes it."""
        K, S = self.K[joints], self.S[joints, :, frames]
        if out is None:
            out = np.empty((3, 3, *S[:, 0].shape))
        return rotvec_matrices_fl(K, S[:, 0], S[:, 1], S[:, 2], out, scratch)

    def joint(self, i: int) -> _RotvecJoint:
        """What gives the chunk's ``i``-th joint's (3, 3, F) rotations when called."""
        return _RotvecJoint(self, i)


def _rotvec_layout(S: np.ndarray) -> np.ndarray:
    """(k, 3, F) a copy of the rotation vectors ``S``, a view of a (3, k, F) array as
    Equalizer._rotation_vectors makes them (each component's rows one block)."""
    out = np.empty((S.shape[1], S.shape[0], S.shape[2])).transpose(1, 0, 2)
    out[...] = S
    return out


class _LaterChunk:
    """The local rotations of a chunk of joints that nothing reads on most moves (joints
    without children: see Equalizer._later), per joint a :class:`LazyPiece`
    (:attr:`pieces`): the first read makes the whole chunk's, kept (whoever reads one reads
    the others: the End Sites hang there), in one go as a chunk made now would be, the same
    values. What an :class:`_EulerLater` reads them from, a joint at a time."""

    def __init__(self, chunk: _RotvecChunk):
        self._chunk = chunk
        self._all: np.ndarray | None = None
        # the frames last made alone (start, stop, step) and every joint's rotations there
        self._frames: tuple[tuple[int, int, int], np.ndarray] | None = None
        self.pieces = [LazyPiece(_LaterJoint(self, i)) for i in range(len(chunk.K))]

    def _joint(self, i: int) -> np.ndarray:
        whole = self._all
        if whole is None:  # two threads may both make it: the same values
            whole = self._all = self._chunk.matrices()
        return whole[:, :, i]

    def _joint_frames(self, i: int, at: slice) -> np.ndarray:
        """(3, 3, f) the ``i``-th joint's rotations at frames ``at``: while the whole
        chunk's are not made, every joint's there, kept for the others' next read (a drawn
        frame's End Sites read them all)."""
        whole, last = self._all, self._frames
        if whole is not None:
            return whole[:, :, i, at]
        key = at.indices(self._chunk.S.shape[-1])
        if last is None or last[0] != key:
            last = self._frames = (key, self._chunk.matrices(frames=at))
        return last[1][:, :, i]

    def matrices(
        self, scratch=None, out=None, joints: slice = slice(None), frames: slice = slice(None)
    ) -> np.ndarray:
        """(3, 3, k, F) the rotations of ``joints`` (all by default) at ``frames`` (all by
        default), into ``out`` if given: the chunk's if made, else made for this call and
        not kept (the Euler channels of a saved result read them once)."""
        whole = self._all
        if whole is None:
            return self._chunk.matrices(scratch, out, joints, frames)
        if out is None:
            return whole[:, :, joints, frames]
        out[...] = whole[:, :, joints, frames]
        return out


class _LaterJoint:
    """What makes one joint's rotations of a :class:`_LaterChunk` (its LazyPiece's compute):
    called, the whole chunk's; :meth:`frames`, a few frames of them alone."""

    __slots__ = ("chunk", "i")

    def __init__(self, chunk: _LaterChunk, i: int):
        self.chunk, self.i = chunk, i

    def __call__(self) -> np.ndarray:
        return self.chunk._joint(self.i)

    def frames(self, at: slice) -> np.ndarray:
        return self.chunk._joint_frames(self.i, at)


@dataclass(frozen=True, eq=False)
class _RotvecJoint:
    """One joint of a :class:`_RotvecChunk`: called, its (3, 3, F) rotations, read-only."""

    chunk: _RotvecChunk
    joint: int

    def __call__(self) -> np.ndarray:
        out = self.chunk.matrices(joints=slice(self.joint, self.joint + 1))[:, :, 0]
        out.setflags(write=False)
        return out


class _ForwardSteps:
    """Forward kinematics of the ``moved`` joints (parents first) run in steps: each as far
    as the joints whose local rotations are final allow (:meth:`done` after a chunk of
    them), so a chunk's rotations are read back while still in cache (a change of every
    joint: 6 MB of them otherwise read again from memory); the same per-joint arithmetic,
    the same values."""

    def __init__(self, parents, R, t, Rg, pg, moved, later=frozenset()):
        self._args = (parents, R, t, Rg, pg)
        self._later = later  # joints whose world rotations are made when read
        self._todo = [int(j) for j in moved]
        self._at = 0
        self._waiting: set[int] = set()

    def expect(self, joints) -> None:
        """The ``joints`` whose local rotations are still to be made."""
        self._waiting = {int(j) for j in joints}

    def done(self, joints) -> None:
        """The ``joints``' local rotations are made: on as far as the order allows."""
        self._waiting.difference_update(int(j) for j in joints)
        self._run()

    def finish(self) -> None:
        self._waiting.clear()
        self._run()

    def _run(self) -> None:
        todo, stop = self._todo, self._at
        while stop < len(todo) and todo[stop] not in self._waiting:
            stop += 1
        if stop > self._at:
            forward_pieces(*self._args, todo[self._at : stop], later=self._later)
            self._at = stop


def _raw(pieces: OverlayPieces, j: int):
    """What ``pieces`` holds for joint ``j``: its own value as it is (an array or what
    rebuilds it), else the base's array."""
    own = pieces.own.get(j)
    return pieces.base[j] if own is None else own


def _world_release(sk, R: OverlayPieces, Rg: OverlayPieces, moved):
    """For forward_pieces' ``release``: a moved joint → a :class:`WorldChain` of its chain
    from its nearest unmoved ancestor (whose world rotations the state keeps as they are);
    an End Site's parent's with its sites' offsets turned (:class:`TurnedSites`: the window
    draws every result's End Sites; the rotations held were 0.66x the channels at 31
    joints, the turned offsets a third of that)."""
    moved, parents = {int(j) for j in moved}, sk.parents
    sites: dict[int, list] = {}
    for site in sk.end_sites:
        sites.setdefault(int(site.parent), []).append(site.offset)

    def release(j: int) -> WorldChain | TurnedSites:
        chain = []
        k = j
        while k >= 0 and k in moved:
            chain.append(k)
            k = int(parents[k])
        start = None if k < 0 else _raw(Rg, k)
        world = WorldChain(start, tuple(_raw(R, i) for i in reversed(chain)))
        if j not in sites:
            return world
        made = Rg.own[j]
        assert isinstance(made, np.ndarray)  # just made by forward kinematics
        # its End Sites turned now, a third of the rotations: every result's are drawn
        # (their chains rebuilt for each cost more than the move), the rotations rarely read
        return TurnedSites(world, made, sites[j])

    return release


class _EulerLater:
    """The Euler channels (3, k, F) of one chunk of joints (one rotation order), nearest the
    input's ``channels`` (F, C) in columns ``rc`` (k, 3), computed on first use: a slider move
    that only draws positions never needs them (euler_nearest_fl is a fifth of a change of
    every joint's gains), and a plot of one joint computes that joint's alone (the same
    elementwise arithmetic: the same bits). Holds arrays only; the reference columns are
    gathered when used (a (C, F) copy of the channels kept for them was 1x the channels)."""

    def __init__(
        self,
        order: str,
        R: np.ndarray | _RotvecChunk | _LaterChunk,
        channels: np.ndarray,
        rc: np.ndarray,
    ):
        # R: the chunk's (3, 3, k, F) rotations, or (a long clip) what rebuilds them when used
        self.order, self.R, self.channels, self.rc = order, R, channels, rc
        self._angles: np.ndarray | None = None
        self._joints: dict[int, np.ndarray] = {}

    @property
    def reference(self) -> np.ndarray:
        """(3, k, F) the input's angles of the chunk's joints."""
        return self.channels[:, self.rc].transpose(2, 1, 0)

    def angles(self) -> np.ndarray:
        if self._angles is None:  # two threads may both compute it: the same values
            R = self.R if isinstance(self.R, np.ndarray) else self.R.matrices()
            angles = euler_nearest_fl(self.order, R, self.reference)
            angles.setflags(write=False)
            self._angles = angles
        return self._angles

    def forget(self) -> None:
        """Let the angles go (the channels that needed them hold them now); computed again,
        the same values, if asked for."""
        self._angles = None

    def joint_angles(self, i: int, keep: bool = True) -> np.ndarray:
        """(3, F) the chunk's ``i``-th joint's angles, without the others' if not yet built;
        ``keep=False``: not kept when made."""
        if self._angles is not None:
            return self._angles[:, i]
        one = self._joints.get(i)
        if one is None:
            at = slice(i, i + 1)
            R = self.R[:, :, at] if isinstance(self.R, np.ndarray) else self.R.matrices(joints=at)
            reference = self.channels[:, self.rc[at]].transpose(2, 1, 0)
            one = euler_nearest_fl(self.order, R, reference)[:, 0]
            one.setflags(write=False)
            if keep:
                self._joints[i] = one
        return one

    def joint_angles_at(self, i: int, frames: slice) -> np.ndarray:
        """(3, n) :meth:`joint_angles` at ``frames``, from those frames alone where they are
        not made (nothing kept)."""
        if self._angles is not None:
            return self._angles[:, i, frames]
        one = self._joints.get(i)
        if one is not None:
            return one[:, frames]
        at = slice(i, i + 1)
        if isinstance(self.R, np.ndarray):
            R = self.R[:, :, at, frames]
        else:
            R = self.R.matrices(joints=at, frames=frames)
        reference = self.channels[frames][:, self.rc[at]].transpose(2, 1, 0)
        return euler_nearest_fl(self.order, R, reference)[:, 0]


class _LaterColumn:
    """One channel column of an _EulerLater chunk: its ``axis`` of its ``joint``-th joint
    (a plain class with slots: a change of every joint makes one per rotation channel, and a
    frozen dataclass's construction cost 3x as much; never changed once made)."""

    __slots__ = ("axis", "chunk", "joint")

    def __init__(self, chunk: _EulerLater, axis: int, joint: int):
        self.chunk, self.axis, self.joint = chunk, axis, joint

    @property
    def key(self) -> object:
        """What :func:`_patched` computes at once for this column: the whole chunk's angles,
        or (a long clip's chunk, its matrices rebuilt when read) this joint's."""
        return self.chunk if isinstance(self.chunk.R, np.ndarray) else (self.chunk, self.joint)

    def values(self) -> np.ndarray:
        """(F,) the column's values (the whole chunk's angles computed)."""
        return self.chunk.angles()[self.axis, self.joint]

    def joint_values(self) -> np.ndarray:
        """(F,) the column's values (only its joint's angles computed)."""
        return self.chunk.joint_angles(self.joint)[self.axis]


class _Scratch:
    """Temporaries kept from move to move, and the rotation arrays of a result gone for the
    next move's (used under the equalizer's lock): the window moves many times on one clip,
    and fresh pages for a move's arrays (the allocator maps those above its threshold anew
    each time and gives them back when freed) cost as much as the arithmetic in them: a
    change of every joint's gains faulted in 6 MB a move. Only small ones are kept
    (:data:`SCRATCH_BYTES` of temporaries, as much again of spare arrays); a longer clip's
    are made per call."""

    def __init__(self):
        self._held: dict[str, np.ndarray] = {}
        self._spare: list[np.ndarray] = []

    @staticmethod
    def bases(arrays) -> list[np.ndarray]:
        """The chunk arrays under ``arrays`` (views of them; others ignored), as many as
        :meth:`offer` keeps: what a move holds of the last state's rotations to offer them
        once done (the rest let go at once)."""
        bases: dict[int, np.ndarray] = {}
        for a in arrays:
            base = a.base if isinstance(a, np.ndarray) else None
            if isinstance(base, np.ndarray) and base.ndim == 4 and base.base is None:
                bases[id(base)] = base
        kept, total = [], 0
        for base in bases.values():
            total += base.nbytes
            if total <= SCRATCH_BYTES:
                kept.append(base)
        return kept

    def offer(self, bases: list[np.ndarray]) -> None:
        """Chunk arrays (:meth:`bases`) the equalizer's state no longer holds: taken by
        :meth:`take` if nobody else holds them by then. Replaces what was offered before."""
        self._spare = bases

    def take(self, shape: tuple[int, ...]) -> np.ndarray | None:
        """A spare array of ``shape`` nobody else holds (written over by the caller), or
        None."""
        spare = self._spare
        for i in range(len(spare)):
            # held by the list and the call only: nobody has it or a view of it
            if spare[i].shape == shape and sys.getrefcount(spare[i]) <= 2:
                a = spare.pop(i)
                a.setflags(write=True)
                return a
        return None

    def get(self, name: str, shape: tuple[int, ...]) -> np.ndarray | None:
        """A (C-ordered, float64) array of ``shape`` for ``name``'s temporaries, or None
        (the caller makes its own) when it would take the kept ones above the budget."""
        held = self._held.get(name)
        if held is not None and held.shape == shape:
            return held
        self._held.pop(name, None)
        size = 8 * int(np.prod(shape))
        if size + sum(a.nbytes for a in self._held.values()) > SCRATCH_BYTES:
            return None
        self._held[name] = held = np.empty(shape)
        return held


class _SparePositions:
    """The (F, J, 3) positions array of a result gone, for a later result's: copying the
    previous result's array (to rewrite the joints that moved) cost as much as a one-joint
    move's maths on a long clip (1x the channels read and written); a spare one needs only
    the joints whose (3, F) positions differ from those it was filled from (a drag on one
    joint: the same few joints). Holds one array at most, and weak references only to the
    pieces; an array someone still holds (or a view of it) is never written."""

    def __init__(self):
        self._free: list[tuple[np.ndarray, tuple]] = []

    def positions(self, prev_ref, pg, moved, made: dict) -> np.ndarray:
        """(F, J, 3) positions of the per-joint (3, F) ``pg``: into a spare array, else the
        last result's (``prev_ref``, a weak reference, or None) copied with the ``moved``
        joints rewritten, else all of them. ``made`` records the array and what it holds
        (see :meth:`release`)."""
        out, stale = self._take(pg)
        prev = None if out is not None or prev_ref is None else prev_ref()
        if out is None and (prev is None or 4 * len(moved) > len(pg)):
            out = frames_first_pieces(pg)  # most joints moved: write them all
        elif out is None:
            out = frames_first_pieces(pg, np.array(prev), moved)
        else:
            frames_first_pieces(pg, out, None if 4 * len(stale) > len(pg) else stale)
        made["array"], made["refs"] = out, tuple(weakref.ref(p) for p in pg)
        return out

    def _take(self, pg):
        while self._free:
            out, refs = self._free.pop()
            # held here and by the call only: nobody else has it or a view of it
            if sys.getrefcount(out) <= 2 and len(refs) == len(pg):
                out.setflags(write=True)
                return out, [j for j, ref in enumerate(refs) if ref() is not pg[j]]
        return None, None

    def release(self, made: dict) -> None:
        """A result is gone: its positions array (if it made one) becomes the spare."""
        if "array" in made:
            self._free[:] = [(made.pop("array"), made.pop("refs"))]


def _partial_channels(eq: Equalizer, joints, Rj, patches) -> None:
    # Joints with one or two rotation channels: rare; through the general (slower) path.
    sk = eq.motion.skeleton
    R = np.broadcast_to(np.eye(3), (Rj.shape[-1], sk.n_joints, 3, 3)).copy()
    R[:, joints] = Rj.transpose(3, 2, 0, 1)
    full = euler_channels(sk, R, eq.motion.channels)
    for j in joints:
        for c in sk.rotation_columns[j]:
            patches[int(c)] = full[:, c]


def held_as_spectra(n_values: int, transform: str, levels: int) -> bool:
    """Whether the bands of signals of ``n_values`` values are held as their spectra
    (:data:`DENSE_BANDS_BYTES`; the stationary transform only)."""
    return transform == "swt" and n_values * (levels + 1) * 8 > DENSE_BANDS_BYTES


def _decomposed(x, wavelet: str, transform: str, levels: int, mode: str):
    """(n, B, F) read-only bands of the (n, F) signals ``x``, or for a long clip's stationary
    transform their :class:`SpectralBands` (see :data:`DENSE_BANDS_BYTES`)."""
    if held_as_spectra(x.size, transform, levels):
        return SpectralBands(x, wavelet, levels, mode)
    bands = decompose_frames_last(x, wavelet, transform, levels, mode)
    bands.setflags(write=False)
    return bands


def _few(names, limit: int = 8) -> str:
    names = list(names)
    text = ", ".join(names[:limit])
    return text + (f", … ({len(names)} in all)" if len(names) > limit else "")
