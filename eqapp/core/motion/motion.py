"""Motion: a skeleton, a frame time and the (F, C) channel matrix in file units.

The channel matrix is the lossless truth; everything else (local and global rotations,
translations, positions) is derived from it, vectorised over frames, and cached. Code that
already has some of those arrays (the equalizer's fast path, rectification) hands them to
:meth:`Motion.from_arrays`, so no module outside this one touches the cache.

Glossary: F frames, J joints, C channels; R rotation matrices (..., 3, 3); q quaternions
(..., 4) in scipy's scalar-last (x, y, z, w) order; p positions (..., 3). Internally the
arrays are kept frames last (``_fl``): rotations (3, 3, J, F), translations and positions
(3, J, F) (see :mod:`.kinematics`); the public methods without the suffix return the
documented (F, J, ...) layout.
"""

from __future__ import annotations

import functools
import operator
import os
import warnings
from collections.abc import Callable, Iterator, Mapping, MutableMapping, Sequence
from typing import TYPE_CHECKING, overload
from weakref import WeakValueDictionary

import numpy as np

from .kinematics import (
    LazyPiece,
    as_index,
    end_sites_fl,
    end_sites_pieces,
    forward_kinematics,
    forward_kinematics_fl,
    frames_first,
    frames_first_pieces,
)
from .rotations import (
    _euler_entries,
    align_angles,
    euler_fl,
    euler_to_quaternions,
    matrices_to_quats,
)
from .skeleton import Skeleton

if TYPE_CHECKING:  # scipy.spatial takes a second to import: only where it is used
    from scipy.spatial.transform import Rotation

__all__ = [
    "LazyPiece",
    "LazyPieces",
    "Motion",
    "OverlayPieces",
    "WorldChain",
    "euler_channels",
    "forward_kinematics",
    "motion_from_local",
    "raw_piece",
]

#: The cache keys of the frames-last arrays from_arrays takes, in its keyword order.
_ARRAYS = ("local_rotations_fl", "local_translations_fl", "rotations_fl", "positions_fl")
#: What from_arrays' ``deferred`` may compute: those, the channels, the (F, J, 3) positions
#: and the (F, E, 3) End Sites.
_DEFERRABLE = (*_ARRAYS, "channels", "global_p", "end_sites")
#: Frames per step where a whole-clip computation's temporaries would be many times the clip.
_FRAME_BLOCK = 8192
#: Above this many bytes of world rotations (9 · 8 · J · F) a clip read from its channels
#: does not hold them whole (2.9x the channels): its positions come from forward kinematics
#: a block of frames at a time, and each joint's rotations (:meth:`Motion.joint_pieces`) from
#: its chain's when first read (the feet code reads the legs'); below it the whole array,
#: one forward kinematics for both.
WORLD_WHOLE_BYTES = 128 * 2**20


def frame_blocks(n: int, block: int) -> list[slice]:
    """Slices of ``block`` frames (at least 2) covering ``n`` frames in order, a lone last
    frame joined to the block before it: numpy computes a one-frame array by other paths
    than a longer one (its transcendental functions and products differed in the last bit),
    so a block never has one frame unless the clip has."""
    block = max(block, 2)
    starts = list(range(0, n, block))
    if len(starts) > 1 and n - starts[-1] == 1:
        starts.pop()
    return [slice(a, b) for a, b in zip(starts, [*starts[1:], n], strict=False)]


class _JointSequence(Sequence[np.ndarray]):
    """A per-joint sequence of arrays: an int gives joint ``j``'s (negatives count from the
    end), a slice a tuple of them; subclasses say how one joint's is got (:meth:`_part`)."""

    def __len__(self) -> int:
        raise NotImplementedError

    def _part(self, j: int) -> np.ndarray:
        raise NotImplementedError

    @overload
    def __getitem__(self, j: int) -> np.ndarray: ...
    @overload
    def __getitem__(self, j: slice) -> Sequence[np.ndarray]: ...
    def __getitem__(self, j):
        n = len(self)
        if isinstance(j, slice):
            return tuple(self._part(i) for i in range(n)[j])
        j = operator.index(j)
        if not -n <= j < n:
            raise IndexError(f"joint {j} out of range ({n} joints)")
        return self._part(j % n)

    def __iter__(self) -> Iterator[np.ndarray]:
        return (self._part(j) for j in range(len(self)))


class LazyPieces(_JointSequence):
    """Per-joint arrays made on first use and kept, read-only: ``compute(j)`` gives joint
    ``j``'s. A clip's local rotations as :meth:`Motion.joint_pieces` hands them out: code
    that reads a few joints' (a slider move's descendants, rectify's legs) never makes the
    body's (2.9x the channels). ``weak``: kept only while someone else holds them (made
    again when read after that): a long clip's world rotations, which the feet code reads
    while it plans and keeps what it needs of (kept here, the knees', toes' and forearms'
    stayed for the session: 0.56x the channels at 31 joints)."""

    def __init__(self, n: int, compute: Callable[[int], np.ndarray], weak: bool = False):
        self._n, self._compute = n, compute
        self._done: MutableMapping[int, np.ndarray] = WeakValueDictionary() if weak else {}
        self._made: set[int] = set()
        self._whole: np.ndarray | None = None

    def __len__(self) -> int:
        return self._n

    def _part(self, j: int) -> np.ndarray:
        part = self._done.get(j)
        if part is None:  # two threads may both compute it: the same values
            part = self._compute(j)
            part.setflags(write=False)
            self._done[j] = part
            self._made.add(j)
        return part

    def held(self, j: int) -> np.ndarray | None:
        """Joint ``j``'s array if it is made and held, else None (never computes it)."""
        return self._done.get(j)

    def made(self) -> int:
        """How many joints' arrays have been made (or adopted), held now or not."""
        return len(self._made)

    def adopt(self, whole: np.ndarray) -> None:
        """Every joint's array from now on a view of ``whole`` (..., J, F), the copies made
        so far let go."""
        if whole is not self._whole:
            self._whole = whole
            self._done = {j: whole[..., j, :] for j in range(self._n)}
            self._made = set(range(self._n))


class OverlayPieces(_JointSequence):
    """Per joint ``own[j]`` where given, else ``base[j]``: a clip that replaces a few joints'
    arrays of another's pieces (a :class:`LazyPieces` among them), without reading the
    others'. An ``own`` value that is not an array is a function giving it, called on every
    read and nothing kept (a long clip's edited rotations, rebuilt from what is held of them
    in a third of the memory); a :class:`LazyPiece` is made on its first read and kept."""

    def __init__(
        self,
        base: Sequence[np.ndarray],
        own: Mapping[int, np.ndarray | Callable[[], np.ndarray]],
    ):
        self.base, self.own = base, dict(own)

    def __len__(self) -> int:
        return len(self.base)

    def __setitem__(self, j: int, value: np.ndarray) -> None:
        """Joint ``j``'s own array from now on (forward kinematics writes a few joints)."""
        self.own[operator.index(j)] = value

    def _part(self, j: int) -> np.ndarray:
        part = self.own.get(j)
        if part is None:
            return self.base[j]
        return part if isinstance(part, np.ndarray) else part()

    def unread(self, j: int):
        """Joint ``j``'s array, or what gives it when called, without making it: its own
        value (through the overlays), else the base's array where it is held, else a
        function reading it from the base (which it alone holds, not these pieces)."""
        parts: Sequence[np.ndarray] = self
        while isinstance(parts, OverlayPieces):
            value = parts.own.get(j)
            if value is not None:
                return value
            parts = parts.base
        if isinstance(parts, LazyPieces) and parts.held(j) is None:
            return functools.partial(parts.__getitem__, j)
        return parts[j]


class WorldChain:
    """A joint's world rotations (3, 3, F), rebuilt each time they are read (nothing kept: a
    long clip's result holds what rebuilds them, a third or less of the arrays): from a held
    ancestor's (``start``: an array, what gives it, or None above the root) and the local
    rotations of the joints below it down to this one (arrays or what gives them), each
    product by einsum: kinematics.child_world's values to the bit (checked on random inputs;
    einsum is the faster of the two on whole contiguous chains). Holds no Motion, so a later
    clip that shares it holds no earlier one."""

    def __init__(self, start, local: tuple):
        self.start, self.local = start, local

    def __call__(self) -> np.ndarray:
        start = self.start
        R = start if start is None or isinstance(start, np.ndarray) else start()
        for part in self.local:
            L = part if isinstance(part, np.ndarray) else part()
            R = np.array(L) if R is None else np.einsum("amf,mbf->abf", R, L)
        assert R is not None  # the chain holds the joint at least
        R.setflags(write=False)
        return R

    def from_parent(self, parent: np.ndarray, out: np.ndarray) -> None:
        """The rotations into ``out`` from the parent's world rotations ``parent`` (of a
        clip whose every world rotation is being built, parents first: Motion.world_fl)."""
        part = self.local[-1]
        L = part if isinstance(part, np.ndarray) else part()
        np.einsum("amf,mbf->abf", parent, L, out=out)


#: Pieces from_arrays keeps as they are: read-only already, their arrays made when read.
_LAZY = (LazyPieces, OverlayPieces)


def _rebuilt_on_read(parts) -> bool:
    """Whether per-joint pieces rebuild some joints' arrays on every read (functions kept
    instead of arrays, here or in the pieces they overlay: a long result's world rotations)."""
    while isinstance(parts, OverlayPieces):
        if any(not isinstance(v, (np.ndarray, LazyPiece)) for v in parts.own.values()):
            return True
        parts = parts.base
    return False


def raw_piece(parts, j: int, make: bool = True):
    """What per-joint pieces hold for joint ``j``, through the overlays: an array, or what
    gives it (a :class:`LazyPiece` among them). ``make=False``: None for a lazy piece of
    :class:`LazyPieces` not made (or let go), never computed."""
    while isinstance(parts, OverlayPieces):
        value = parts.own.get(j)
        if value is not None:
            return value
        parts = parts.base
    if not make and isinstance(parts, LazyPieces):
        return parts.held(j)
    return parts[j]


class Motion:
    """An immutable clip. Derived arrays are computed on first use and cached."""

    def __init__(
        self,
        skeleton: Skeleton,
        frame_time: float,
        channels: np.ndarray,
        warnings: Sequence[str] = (),
        source: str | os.PathLike | None = None,
    ):
        self._take(
            skeleton, frame_time, np.array(channels, dtype=np.float64, copy=True), warnings, source
        )

    @classmethod
    def from_arrays(
        cls,
        skeleton: Skeleton,
        frame_time: float,
        channels: np.ndarray | None,
        *,
        copy: bool = True,
        warnings: Sequence[str] = (),
        source: str | os.PathLike | None = None,
        local_rotations_fl: np.ndarray | None = None,
        local_translations_fl: np.ndarray | None = None,
        rotations_fl: np.ndarray | None = None,
        positions_fl: np.ndarray | None = None,
        n_frames: int | None = None,
        deferred: Mapping[str, Callable[[], np.ndarray]] | None = None,
        pieces: Mapping[str, Sequence[np.ndarray]] | None = None,
        channel_columns: Callable[[np.ndarray], np.ndarray] | None = None,
        channels_copy: Callable[[], np.ndarray] | None = None,
        channel_blocks: Callable[[int], Iterator[np.ndarray]] | None = None,
    ) -> Motion:
        """A clip with some derived arrays already known, frames last.

        ``copy=False`` takes ``channels`` (a float64 array nobody else writes) as it is. The
        arrays — local rotations (3, 3, J, F) and translations (3, J, F), global rotations
        (3, 3, J, F) and positions (3, J, F) — must be what the channels give; they are made
        read-only and kept (not copied). Global ones go in pairs.

        ``deferred``: key → a function computing that array on first use (the equalizer
        assembles its per-joint pieces only when asked). Keys: the four keywords above,
        "channels" (then ``channels`` is None and ``n_frames`` given), "global_p" (what
        :meth:`global_positions` returns) and "end_sites" (:meth:`end_site_positions`).
        The function must return a fresh float64 array of
        the documented shape; it is called at most once per array kept.

        ``pieces``: key (one of the four keywords above) → one array per joint, (3, 3, F) or
        (3, F), kept read-only as they are; the whole array is stacked from them on first
        use, and :meth:`joint_pieces` hands them out without stacking (code that touches a
        few joints, or builds a new clip sharing most of them, never assembles the body).

        ``channel_columns``: with deferred channels, a function (k,) columns → a fresh (F, k)
        array equal to ``channels[:, columns]``, for :meth:`joint_channels` while the whole
        matrix is not built (a plot of one joint never assembles the body's Euler channels).

        ``channels_copy``: with deferred channels, a function giving a fresh writable (F, C)
        array equal to them, for :meth:`channels_copy` while they are not built (nothing
        kept: a caller that rewrites a copy would otherwise hold them twice).

        ``channel_blocks``: with deferred channels, a function (a number of frames) → an
        iterator of fresh writable (n, C) arrays, ``channels`` on each of
        :func:`frame_blocks` ``(n_frames, block)`` in turn, each made from its frames alone,
        for :meth:`channel_blocks` (the BVH writer: a long result saved without its whole
        channel matrix made).
        """
        deferred = dict(deferred or {})
        if unknown := set(deferred) - set(_DEFERRABLE):
            raise ValueError(f"cannot defer {sorted(unknown)}; only {_DEFERRABLE}")
        # lazy pieces are kept as they are (their arrays made when read), others as a tuple
        kept: dict[str, Sequence[np.ndarray]] = {
            key: parts if isinstance(parts, _LAZY) else tuple(parts)
            for key, parts in (pieces or {}).items()
        }
        if unknown := set(kept) - set(_ARRAYS):
            raise ValueError(f"cannot take {sorted(unknown)} as pieces; only {_ARRAYS}")
        self = cls.__new__(cls)
        if channels is None:
            if "channels" not in deferred or n_frames is None:
                raise ValueError("channels, or deferred channels and n_frames, are needed")
            self._take(skeleton, frame_time, None, warnings, source, n_frames)
        else:
            channels = np.asarray(channels, dtype=np.float64)
            self._take(
                skeleton, frame_time, channels.copy() if copy else channels, warnings, source
            )
        if (
            (rotations_fl is None) != (positions_fl is None)
            or (("rotations_fl" in deferred) != ("positions_fl" in deferred))
            or (("rotations_fl" in kept) != ("positions_fl" in kept))
        ):
            raise ValueError("global rotations and positions go together")
        for parts in kept.values():
            if len(parts) != skeleton.n_joints:
                raise ValueError(f"pieces must be one per joint ({skeleton.n_joints})")
            if not isinstance(parts, _LAZY):
                for part in parts:
                    part.setflags(write=False)
        given = (local_rotations_fl, local_translations_fl, rotations_fl, positions_fl)
        for key, value in zip(_ARRAYS, given, strict=True):
            if value is not None:
                value.setflags(write=False)
                self._cache[key] = value
        self._deferred = deferred
        self._pieces = kept
        self._channel_columns = channel_columns if channels is None else None
        self._channels_copy = channels_copy if channels is None else None
        self._channel_blocks = channel_blocks if channels is None else None
        return self

    def _take(self, skeleton, frame_time, channels, warnings, source, n_frames=None) -> None:
        if channels is not None and (
            channels.ndim != 2 or channels.shape[1] != skeleton.n_channels
        ):
            raise ValueError(
                f"channels must be (frames, {skeleton.n_channels}); got {channels.shape}"
            )
        if not frame_time > 0:
            raise ValueError(f"frame_time must be positive, got {frame_time}")
        if channels is not None:
            channels.setflags(write=False)
        self.skeleton = skeleton
        self.frame_time = float(frame_time)
        self._channels = channels
        self._n_frames = int(channels.shape[0] if channels is not None else n_frames)
        self.warnings = tuple(warnings)
        self.source = None if source is None else str(source)
        self._cache: dict[str, np.ndarray] = {}
        self._deferred: dict[str, Callable[[], np.ndarray]] = {}
        self._pieces: dict[str, Sequence[np.ndarray]] = {}
        self._lazy_R: LazyPieces | None = None  # the local rotations' per-joint pieces
        self._lazy_Rg: LazyPieces | None = None  # a long clip's world rotations, per joint
        self._t_pieces: tuple[np.ndarray, ...] | None = None  # made once: readers ask per joint
        self._channel_columns: Callable[[np.ndarray], np.ndarray] | None = None
        self._channels_copy: Callable[[], np.ndarray] | None = None
        self._channel_blocks: Callable[[int], Iterator[np.ndarray]] | None = None

    @property
    def channels(self) -> np.ndarray:
        """(F, C) the channel matrix in file units (read-only)."""
        if self._channels is None:
            self._channels = self._cached("channels", lambda: None)
        return self._channels

    def channels_copy(self) -> np.ndarray:
        """A fresh writable (F, C) array equal to :attr:`channels`; made without building
        (and keeping) the channels where they are deferred and the clip can (``from_arrays``'
        ``channels_copy``): rectify's result rewrites a few columns of its edit's."""
        if self._channels is None and self._channels_copy is not None:
            return self._channels_copy()
        return np.array(self.channels)

    def channels_to_read(self) -> np.ndarray:
        """(F, C) equal to :attr:`channels`, for a reader that goes through them once (the
        BVH writer): the matrix itself where it is held, else a fresh one that the clip does
        not keep where it can (``from_arrays``' ``channels_copy``), so saving a result does not
        leave it holding its whole channel matrix (1x the channels) for the rest of its life."""
        if self._channels is None and self._channels_copy is not None:
            return self._channels_copy()
        return self.channels

    def channel_blocks(self, block: int) -> Iterator[np.ndarray]:
        """(n, C) ``channels`` on each of :func:`frame_blocks` ``(n_frames, block)``, in
        order, for a reader that goes through them once (the BVH writer): read-only views of
        the matrix where it is held;
        fresh arrays made a block at a time where the clip can (``from_arrays``'
        ``channel_blocks``: a long result's whole matrix is never made, 1x the channels at a
        save's peak); else views of :meth:`channels_to_read`, let go after the last block."""
        if self._channels is None and self._channel_blocks is not None:
            yield from self._channel_blocks(block)
            return
        channels = self.channels_to_read()
        for at in frame_blocks(self.n_frames, block):
            yield channels[at]

    def joint_channels(self, joints: Sequence[int]) -> np.ndarray:
        """(F, k) the channel columns of ``joints`` (indices), each joint's in file order:
        ``channels[:, columns]``, from those columns alone while the whole matrix is not built
        and the clip can give a few (``from_arrays``' ``channel_columns``)."""
        sk = self.skeleton
        columns = np.concatenate(
            [np.arange(len(sk.channels[j]), dtype=np.intp) + sk.channel_starts[j] for j in joints]
            or [np.zeros(0, dtype=np.intp)]
        )
        return self.channel_columns(columns)

    def channel_columns(self, columns: np.ndarray) -> np.ndarray:
        """(F, k) ``channels[:, columns]`` (indices), from those columns alone while the
        whole matrix is not built and the clip can give a few."""
        columns = np.asarray(columns, dtype=np.intp)
        if self._channels is None and self._channel_columns is not None:
            return self._channel_columns(columns)
        return self.channels[:, columns]

    def __getstate__(self) -> dict:
        # deferred arrays are computed by closures (not picklable): computed now, or dropped;
        # so are the per-joint pieces (the channels give them again)
        state: dict = dict(
            self.__dict__,
            _channels=self.channels,
            _deferred={},
            _pieces={},
            _channel_columns=None,
            _channels_copy=None,
            _channel_blocks=None,
            _lazy_R=None,
            _lazy_Rg=None,
            _t_pieces=None,
        )
        state["_cache"] = {k: v for k, v in self._cache.items() if k != "channels"}
        return state

    def __repr__(self) -> str:
        return (
            f"Motion({self.skeleton.n_joints} joints, {self.n_frames} frames at "
            f"{self.fps:.4g} fps, {self.skeleton.n_channels} channels)"
        )

    @property
    def n_frames(self) -> int:
        return self._n_frames

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time

    @property
    def duration(self) -> float:
        return self.n_frames * self.frame_time

    def with_channels(self, channels: np.ndarray, frame_time: float | None = None) -> Motion:
        """A new clip on the same skeleton."""
        return Motion(
            self.skeleton,
            self.frame_time if frame_time is None else frame_time,
            channels,
            source=self.source,
        )

    def computed(self, key: str) -> np.ndarray | None:
        """A derived array by its cache key if it has been computed (or handed over), else
        None; never computes it. For code that can reuse a previous clip's work."""
        value = self._cache.get(key)
        return value if isinstance(value, np.ndarray) else None

    def _cached(self, key: str, compute) -> np.ndarray:
        value = self._cache.get(key)
        if value is None:
            parts = self._pieces.get(key)
            if (
                key == "rotations_fl"
                and isinstance(parts, OverlayPieces)
                and _rebuilt_on_read(parts)
            ):
                value = self._stacked_world(parts)
            elif parts is not None:
                value = np.stack(parts, axis=-2)
            else:
                value = self._deferred.pop(key, compute)()
            value.setflags(write=False)
            self._cache[key] = value
        return value

    def _stacked_world(self, parts: OverlayPieces) -> np.ndarray:
        """(3, 3, J, F) world rotations from pieces some of which are rebuilt when read down
        their chains (a long result's, or a clip made from one): those from their parent's,
        just written (``from_parent``: the same einsum, the same values), in one pass where
        rebuilding each joint's chain was a forward kinematics per joint."""
        sk = self.skeleton
        out = np.empty((3, 3, sk.n_joints, self.n_frames))
        for j, p in enumerate(sk.parents):
            value = raw_piece(parts, j)
            if p >= 0 and hasattr(value, "from_parent"):
                value.from_parent(out[:, :, p], out[:, :, j])
            else:
                out[:, :, j] = parts[j]
        return out

    def joint_pieces(self, key: str) -> Sequence[np.ndarray]:
        """Per joint, one of the frames-last arrays (key: "local_rotations_fl" (3, 3, F),
        "local_translations_fl", "rotations_fl" (3, 3, F) or "positions_fl" (3, F)), read-only:
        the pieces the clip was built from, else views of the whole array (computed if need
        be); the local rotations, while not built whole, a :class:`LazyPieces` (each joint's
        made from its channels when read). For code that touches a few joints, or shares
        most of them with a new clip."""
        parts = self._pieces.get(key)
        lazy = key == "local_rotations_fl" and key not in self._cache and key not in self._deferred
        if parts is None and lazy:
            if self._lazy_R is None:
                # a long clip's held weakly, as its world rotations: what rectify reads of the
                # reference (its toes' and elbows', 0.375x the channels at 31 joints) stayed
                # for the clip's life; made again from the channels when read after that
                self._lazy_R = LazyPieces(
                    self.skeleton.n_joints, self._local_rotation, weak=self._world_by_joint()
                )
            return self._lazy_R
        if parts is None and key == "local_translations_fl" and key not in self._cache:
            if self._t_pieces is None:
                self._t_pieces = self._translation_pieces()
                for part in self._t_pieces:
                    part.setflags(write=False)
            parts = self._t_pieces
        if parts is None and key == "rotations_fl" and self._world_by_joint():
            if self._lazy_Rg is None:
                self._lazy_Rg = LazyPieces(self.skeleton.n_joints, self._world_rotation, weak=True)
            return self._lazy_Rg
        if parts is None and key == "positions_fl" and self._world_by_joint():
            whole = self.positions_fl()
            parts = tuple(whole[:, j] for j in range(self.skeleton.n_joints))
            self._pieces[key] = parts
        if parts is None:
            whole = self._whole(key)
            parts = tuple(whole[..., j, :] for j in range(self.skeleton.n_joints))
            self._pieces[key] = parts
        return parts

    def _whole(self, key: str) -> np.ndarray:
        if key in ("rotations_fl", "positions_fl"):
            return self.world_fl()[key == "positions_fl"]
        if key == "local_rotations_fl":
            return self.local_rotations_fl()
        if key == "local_translations_fl":
            return self.local_translations_fl()
        raise KeyError(f"no per-joint pieces of {key!r}; only {_ARRAYS}")

    # -- local ------------------------------------------------------------------------------

    def local_translations(self) -> np.ndarray:
        """(F, J, 3): each joint's OFFSET, with its position channels replacing it per axis."""
        return self._cached("local_t", lambda: frames_first(self.local_translations_fl()))

    def local_translations_fl(self) -> np.ndarray:
        """(3, J, F) :meth:`local_translations`, frames last."""
        return self._cached("local_translations_fl", self._compute_local_t_fl)

    def _translation_pieces(self) -> tuple[np.ndarray, ...]:
        """Per joint (3, F): a joint without position channels gets its OFFSET broadcast
        over the frames (a read-only view, no memory), one with them a (3, F) array."""
        sk, n = self.skeleton, self.n_frames
        out = []
        for j, columns in enumerate(sk.position_columns):
            offset = sk.offsets[j][:, None]
            if not columns:
                out.append(np.broadcast_to(offset, (3, n)))
                continue
            t = np.empty((3, n))
            t[...] = offset
            channels = self.joint_channels([j])
            for axis, column in columns.items():
                t[axis] = channels[:, column - sk.channel_starts[j]]
            out.append(t)
        return tuple(out)

    def _compute_local_t_fl(self) -> np.ndarray:
        sk = self.skeleton
        t = np.empty((3, sk.n_joints, self.n_frames))
        t[...] = sk.offsets.T[:, :, None]
        for j, columns in enumerate(sk.position_columns):
            for axis, column in columns.items():
                t[axis, j] = self.channels[:, column]
        return t

    def local_matrices(self) -> np.ndarray:
        """(F, J, 3, 3) local rotations from each joint's Euler channels in its own order."""
        return self._cached("local_R", lambda: frames_first(self.local_rotations_fl()))

    def local_rotations_fl(self) -> np.ndarray:
        """(3, 3, J, F) :meth:`local_matrices`, frames last."""
        whole = self._cached("local_rotations_fl", self._compute_local_R_fl)
        if self._lazy_R is not None:
            self._lazy_R.adopt(whole)  # the joints made one by one: now views of the whole
        return whole

    def _compute_local_R_fl(self, frames: slice | None = None) -> np.ndarray:
        """(3, 3, J, f) the local rotations of ``frames`` (all by default)."""
        sk = self.skeleton
        n = len(range(self.n_frames)[frames or slice(None)])
        out = np.zeros((3, 3, sk.n_joints, n))
        for a in range(3):
            out[a, a] = 1.0
        start0 = 0 if frames is None else frames.start or 0
        for order, joints in sk.joints_by_order.items():
            columns = np.stack([sk.rotation_columns[j] for j in joints], axis=1)  # (n, k)
            rows = as_index(joints)
            # a block of frames at a time: the nine entries' temporaries over a whole long
            # clip were 9x the channels; the values are per frame, unchanged
            for start in range(0, n, _FRAME_BLOCK):
                block = slice(start, min(start + _FRAME_BLOCK, n))
                span = slice(start0 + block.start, start0 + block.stop)
                angles = self.channels[span][:, columns].transpose(1, 2, 0)  # (n, k, f)
                entries = _euler_entries(order, angles)
                for a in range(3):
                    for b in range(3):
                        out[a, b, rows, block] = entries[a][b]
        return out

    def _local_rotation(self, j: int) -> np.ndarray:
        """(3, 3, F) joint ``j``'s local rotations from its channels alone (the same
        elementwise arithmetic as the whole array's: the same values); a joint without
        rotation channels, the identity broadcast (no memory)."""
        sk = self.skeleton
        order = sk.rotation_orders[j]
        if not order:
            return np.broadcast_to(np.eye(3)[:, :, None], (3, 3, self.n_frames))
        columns = sk.rotation_columns[j] - sk.channel_starts[j]
        entries = _euler_entries(order, self.joint_channels([j])[:, columns].T)  # (k, F)
        out = np.empty((3, 3, self.n_frames))
        for a in range(3):
            for b in range(3):
                out[a, b] = entries[a][b]
        return out

    def local_quaternions(self, keep: bool = True) -> np.ndarray:
        """(F, J, 4) local rotations as scalar-last quaternions with w ≥ 0. ``keep=False``:
        not cached when computed (for code that needs them once: 1.3x the channels)."""
        if not keep and "local_q" not in self._cache:
            return self._compute_local_q()
        return self._cached("local_q", self._compute_local_q)

    def _compute_local_q(self) -> np.ndarray:
        sk = self.skeleton
        out = np.zeros((self.n_frames, sk.n_joints, 4))
        out[..., 3] = 1.0
        for order, joints in sk.joints_by_order.items():
            columns = np.stack([sk.rotation_columns[j] for j in joints])  # (k, n)
            # a block of frames at a time: the product's temporaries (9x the channels at
            # once over a whole long clip) stay small; the values are per frame, unchanged
            for start in range(0, self.n_frames, _FRAME_BLOCK):
                rows = slice(start, start + _FRAME_BLOCK)
                out[rows, joints] = euler_to_quaternions(order, self.channels[rows][:, columns])
        out *= np.where(out[..., 3:] < 0, -1.0, 1.0)
        return out

    # -- global (forward kinematics) ---------------------------------------------------------

    def world_fl(self) -> tuple[np.ndarray, np.ndarray]:
        """Global rotations (3, 3, J, F) and positions (3, J, F), frames last."""
        cached = self._cache.get("rotations_fl")
        if cached is not None:
            return cached, self._cache["positions_fl"]
        if "rotations_fl" in self._deferred or "rotations_fl" in self._pieces:
            return self._cached("rotations_fl", None), self._cached("positions_fl", None)
        keep = "positions_fl" in self._cache
        R_global, p_global, positions = self._forward_kinematics()
        R_global.setflags(write=False)
        self._cache["rotations_fl"] = R_global
        if self._lazy_Rg is not None:
            self._lazy_Rg.adopt(R_global)
        if not keep:  # a long clip's positions made alone before: those kept
            self._keep_positions(p_global, positions)
        return R_global, self.positions_fl()

    def positions_fl(self) -> np.ndarray:
        """(3, J, F) global positions, frames last: :meth:`world_fl`'s, without the world
        rotations where the clip does not hold them whole (a long clip read from its
        channels, see :data:`WORLD_WHOLE_BYTES`)."""
        cached = self._cache.get("positions_fl")
        if cached is not None:
            return cached
        if "positions_fl" in self._pieces or "positions_fl" in self._deferred:
            return self._cached("positions_fl", None)
        if not self._world_by_joint():
            return self.world_fl()[1]
        _, p_global, positions = self._forward_kinematics(keep_rotations=False)
        self._keep_positions(p_global, positions)
        return p_global

    def _keep_positions(self, p_global: np.ndarray, positions: np.ndarray) -> None:
        p_global.setflags(write=False)
        self._cache["positions_fl"] = p_global
        positions.setflags(write=False)
        self._cache.setdefault("global_p", positions)

    def _world_by_joint(self) -> bool:
        """Whether the world rotations are made per joint (a long clip read from its channels
        that has not built them whole)."""
        key = "rotations_fl"
        if key in self._cache or key in self._pieces or key in self._deferred:
            return False
        return 72 * self.skeleton.n_joints * self.n_frames > WORLD_WHOLE_BYTES

    def _world_rotation(self, j: int) -> np.ndarray:
        """(3, 3, F) joint ``j``'s world rotations down its chain from the nearest ancestor
        whose are kept (else the root), with the whole array's einsum per frame: the same
        values. Only ``j``'s are kept, while held (the feet code reads a few joints along each
        leg, the elbows' limits the arms': their chains' every joint would be most of the
        body); the local rotations are the clip's pieces where made, else made for this and
        let go."""
        parents, pieces = self.skeleton.parents, self._lazy_Rg
        chain, R = [j], None
        while parents[chain[-1]] >= 0:
            R = pieces.held(int(parents[chain[-1]])) if pieces is not None else None
            if R is not None:
                break
            chain.append(int(parents[chain[-1]]))
        for k in reversed(chain):
            local = self._lazy_R.held(k) if self._lazy_R is not None else None
            if local is None:
                local = self._local_rotation(k)
            R = np.array(local) if R is None else np.einsum("amf,mbf->abf", R, local)
        assert R is not None  # the chain holds j at least
        return R

    def _forward_kinematics(self, keep_rotations: bool = True, sites=None) -> tuple:
        """Global rotations (3, 3, J, F), positions (3, J, F) and the same positions' (F, J, 3)
        array: they are computed into a frames-first array seen frames last, which is also
        what global_positions() returns (no second copy for that layout). A block of frames
        at a time from local rotations made per block, unless the clip has them whole: its
        (3, 3, J, F) local rotations are never built for it. ``keep_rotations=False``: the
        rotations a block at a time only, and None for them. ``sites``: (offsets (E, 3),
        parents): (None, the (F, E, 3) End Sites) instead, nothing else kept."""
        sk, n = self.skeleton, self.n_frames
        key = "local_rotations_fl"
        given = key in self._pieces or key in self._deferred  # the clip's own: as they are
        whole = self.local_rotations_fl() if given else self._cache.get(key)
        t = self.joint_pieces("local_translations_fl")  # no (3, J, F) of constant offsets
        R_global = np.empty((3, 3, sk.n_joints, n)) if keep_rotations else None
        positions = np.empty((_FRAME_BLOCK if sites else n, sk.n_joints, 3))
        p_global = positions.transpose(2, 1, 0)
        ends = None if sites is None else np.empty((n, len(sites[0]), 3))
        for start in range(0, n, _FRAME_BLOCK):
            f = slice(start, start + _FRAME_BLOCK)
            R = whole[..., f] if whole is not None else self._compute_local_R_fl(f)
            Rg = R_global[..., f] if R_global is not None else np.empty_like(R)
            pg = p_global[..., : R.shape[-1]] if sites else p_global[..., f]
            forward_kinematics_fl(sk.parents, R, [p[:, f] for p in t], Rg, pg)
            if ends is not None:
                offsets, parents = sites
                ends[f] = end_sites_fl(offsets, Rg[:, :, parents], pg[:, parents])
        if sites is not None:
            return None, ends
        return R_global, p_global, positions

    def global_positions(self) -> np.ndarray:
        """(F, J, 3) joint positions in file units."""
        return self._cached("global_p", self._frames_first_positions)

    def _frames_first_positions(self) -> np.ndarray:
        parts = self._pieces.get("positions_fl") if "positions_fl" not in self._cache else None
        if parts is None:
            return frames_first(self.positions_fl(), copy=True)
        return frames_first_pieces(parts)  # no (3, J, F) assembled on the way

    def global_matrices(self) -> np.ndarray:
        """(F, J, 3, 3) joint rotations in world space: a read-only view of the frames-last
        array (a copy would hold the clip's biggest array twice, 2.9x the channels)."""
        return frames_first(self.world_fl()[0])

    def joint_matrices(self, j: int) -> np.ndarray:
        """(F, 3, 3) joint ``j``'s rotations in world space, ``global_matrices()[:, j]``
        without the other joints' where the clip makes them per joint (a read-only view)."""
        return self.joint_pieces("rotations_fl")[j].transpose(2, 0, 1)

    def global_quaternions(self) -> np.ndarray:
        """(F, J, 4) joint rotations in world space, scalar-last."""
        return self._cached("global_q", lambda: matrices_to_quats(self.global_matrices()))

    def end_site_positions(self) -> np.ndarray:
        """(F, E, 3) positions of the End Sites in file order."""
        return self._cached("end_sites", self._end_site_positions)

    def _end_site_positions(self) -> np.ndarray:
        sites = self.skeleton.end_sites
        if not sites:
            return np.zeros((self.n_frames, 0, 3))
        parents = [s.parent for s in sites]
        offsets = np.array([s.offset for s in sites])  # (E, 3)
        if self._world_by_joint():  # forward kinematics again, a block at a time
            return self._forward_kinematics(keep_rotations=False, sites=(offsets, parents))[1]
        if "rotations_fl" in self._cache or "rotations_fl" not in self._pieces:
            R_global, p_global = self.world_fl()
            return end_sites_fl(offsets, R_global[:, :, parents], p_global[:, parents])
        # the parents' pieces only: drawing a clip never assembles its (3, 3, J, F) rotations
        R, p = self._pieces["rotations_fl"], self._pieces["positions_fl"]
        return end_sites_pieces(offsets, [R[j] for j in parents], [p[j] for j in parents])


def euler_channels(
    skeleton: Skeleton, rotations: Rotation | np.ndarray, previous: np.ndarray | None = None
) -> np.ndarray:
    """Rotation channels for (F, J) local rotations, in each joint's own order, in degrees.

    ``rotations``: quaternions (F, J, 4) or matrices (F, J, 3, 3). Without ``previous`` the
    principal angles, unwrapped over frames; with ``previous`` (an (F, C) channel matrix),
    per frame the Euler solution nearest it (of the two a three-axis order has, and whole
    turns), then made continuous: an unchanged rotation gives its channels back exactly,
    wraps included, and an edit never differs from the input by a spurious 360°.

    Returns an (F, C) matrix with only the rotation columns filled (zeros elsewhere).
    """
    R = _local_matrices_fl(skeleton, rotations)
    out = np.zeros((R.shape[-1], skeleton.n_channels))
    for order, joints in skeleton.joints_by_order.items():
        columns = np.stack([skeleton.rotation_columns[j] for j in joints])  # (k, n)
        reference = None if previous is None else previous[:, columns].transpose(2, 1, 0)
        if len(order) == 3:
            angles = euler_fl(order, R[:, :, joints], reference)
        else:
            angles = _partial_euler(R[:, :, joints], order, reference)
        out[:, columns] = angles.transpose(2, 1, 0)
    return out


def _local_matrices_fl(skeleton: Skeleton, rotations) -> np.ndarray:
    """(3, 3, J, F) matrices from (F, J, 4) quaternions, (F, J, 3, 3) matrices or a Rotation."""
    from scipy.spatial.transform import Rotation

    if hasattr(rotations, "as_matrix"):  # a scipy Rotation
        arr = rotations.as_matrix().reshape(-1, skeleton.n_joints, 3, 3)
    else:
        arr = np.asarray(rotations, dtype=np.float64)
    if arr.ndim < 3 or arr.shape[1] != skeleton.n_joints or arr.shape[2:] not in ((4,), (3, 3)):
        raise ValueError(
            f"rotations must be (frames, {skeleton.n_joints}, 4) quaternions or "
            f"(frames, {skeleton.n_joints}, 3, 3) matrices; got {arr.shape}"
        )
    if arr.shape[2:] == (4,):
        arr = Rotation.from_quat(arr.reshape(-1, 4)).as_matrix().reshape(*arr.shape[:2], 3, 3)
    return arr.transpose(2, 3, 1, 0)


def _partial_euler(R: np.ndarray, order: str, reference: np.ndarray | None) -> np.ndarray:
    """(n, k, F) angles of a joint with one or two rotation channels, from (3, 3, k, F).

    The sequence is completed with the missing axes, then they are dropped (their angles
    are ~0 for the rotations such channels can express).
    """
    from scipy.spatial.transform import Rotation

    full = order + "".join(a for a in "XYZ" if a not in order)
    k, n_frames = R.shape[2:]
    with warnings.catch_warnings():
        # At gimbal lock scipy picks one of the equivalent angle sets, which is all a
        # channel matrix can hold; the warning would only alarm the user.
        warnings.filterwarnings("ignore", message=".*[Gg]imbal lock", category=UserWarning)
        rot = Rotation.from_matrix(R.transpose(3, 2, 0, 1).reshape(-1, 3, 3))
        angles = rot.as_euler(full, degrees=True)[:, : len(order)]
    angles = angles.reshape(n_frames, k, len(order))
    if reference is None:
        angles = np.unwrap(angles, period=360.0, axis=0) if n_frames > 1 else angles
    else:
        angles = align_angles(angles, reference.transpose(2, 1, 0))
    return angles.transpose(2, 1, 0)


def motion_from_local(
    template: Motion,
    rotations: np.ndarray,
    translations: np.ndarray | None = None,
    frame_time: float | None = None,
) -> Motion:
    """Build a clip on ``template``'s skeleton from local rotations and translations.

    ``rotations``: (F, J, 4) quaternions or (F, J, 3, 3) matrices. ``translations``: (F, J, 3);
    only the axes that have position channels are written. Angles stay nearest the template's
    channels when the frame counts match, so the output has no 360° jumps against the input.
    """
    sk = template.skeleton
    if hasattr(rotations, "as_matrix"):  # a scipy Rotation
        rotations = rotations.as_matrix().reshape(-1, sk.n_joints, 3, 3)
    n_frames = np.shape(rotations)[0]
    previous = template.channels if template.n_frames == n_frames else None
    channels = euler_channels(sk, rotations, previous)
    if translations is None:
        if previous is None:
            raise ValueError("translations are needed when the frame count changes")
        translations = template.local_translations()
    for j, columns in enumerate(sk.position_columns):
        for axis, column in columns.items():
            channels[:, column] = translations[:, j, axis]
    return Motion.from_arrays(
        sk,
        template.frame_time if frame_time is None else frame_time,
        channels,
        copy=False,
        source=template.source,
    )
