"""Forward kinematics and frames-last vector maths: the one FK kernel of eqapp.

Glossary: F frames, J joints. *Frames last* (the ``_fl`` suffix): vectors (3, ..., F) and
rotation matrices (3, 3, ..., F), components first, so every step of the maths is an
elementwise operation on long contiguous rows of F values instead of a batched product of
tiny 3×3 matrices. The public Motion methods return the documented (F, J, ...) layout.
"""

from __future__ import annotations

import numpy as np


def frames_first(array: np.ndarray, copy: bool = False) -> np.ndarray:
    """(3, J, F) → (F, J, 3) and (3, 3, J, F) → (F, J, 3, 3); a view unless ``copy``."""
    view = array.transpose(2, 1, 0) if array.ndim == 3 else array.transpose(3, 2, 0, 1)
    return np.ascontiguousarray(view) if copy else view


def frames_first_pieces(parts, out: np.ndarray | None = None, joints=None) -> np.ndarray:
    """(F, J, 3) from per-joint (3, F) vectors ``parts`` (all of them, or only ``joints``
    written into ``out``): each joint's components read contiguously (twice as fast as
    stacking to (3, J, F) and copying its transpose)."""
    if out is None:
        out = np.empty((parts[0].shape[-1], len(parts), 3))
    for j in range(len(parts)) if joints is None else joints:
        joint, part = out[:, j], parts[j]
        for axis in range(3):  # a component at a time: a quarter faster than one assignment
            joint[:, axis] = part[axis]
    return out


def frames_last(array: np.ndarray) -> np.ndarray:
    """(F, J, 3) → (3, J, F) and (F, J, 3, 3) → (3, 3, J, F), contiguous."""
    if array.ndim == 3:
        return np.ascontiguousarray(array.transpose(2, 1, 0))
    return np.ascontiguousarray(array.transpose(2, 3, 1, 0))


def as_index(joints: np.ndarray):
    """A slice when the joints are consecutive (a view, not a gather), else the array."""
    if joints.size and np.all(np.diff(joints) == 1):
        return slice(int(joints[0]), int(joints[-1]) + 1)
    return joints


def descendants(parents: np.ndarray, joints) -> np.ndarray:
    """The joints and all their descendants, in file (parents-first) order."""
    hit = np.zeros(len(parents), dtype=bool)
    hit[np.asarray(joints, dtype=np.intp)] = True
    for j, p in enumerate(parents):
        if p >= 0 and hit[p]:
            hit[j] = True
    return np.flatnonzero(hit)


def forward_kinematics_fl(parents, R, t, Rg=None, pg=None, joints=None, replaced=None, known=None):
    """Global rotations (3, 3, J, F) and positions (3, J, F) from local ``R`` and ``t``.

    ``t``: (3, J, F), or a sequence of per-joint (3, F) (a Motion's pieces, constant OFFSETs
    broadcast). In place for ``joints`` (all by default; parents-first order) of ``Rg``/``pg``
    (new arrays if None); the other joints' globals are taken as they are. ``replaced``: joint →
    (3, 3, F) local rotations to use instead of ``R``'s; ``known``: joint → (3, 3, F) global
    rotations the caller already has (not recomputed).

    Per joint :func:`child_world`: the 3×3 products as broadcast products of whole rows of
    frames, the offset turned by a BLAS product per row.
    """
    t_of = (lambda j: t[:, j]) if isinstance(t, np.ndarray) else t.__getitem__
    if Rg is None:
        Rg, pg = np.empty_like(R), np.empty((3, *R.shape[2:]))
    replaced, known = replaced or {}, known or {}
    for j in range(len(parents)) if joints is None else joints:
        local = replaced[j] if j in replaced else R[:, :, j]
        p = parents[j]
        if p < 0:
            Rg[:, :, j] = local
            pg[:, j] = t_of(j)
            continue
        if j in known:
            Rg[:, :, j] = known[j]
            local = None
        child_world(Rg[:, :, p], pg[:, p], local, t_of(j), Rg[:, :, j], pg[:, j])
    return Rg, pg


def forward_pieces(
    parents, R, t, Rg, pg, joints, replaced=None, known=None, release=None, later=()
) -> None:
    """:func:`forward_kinematics_fl` on per-joint arrays: for ``joints`` (parents first), new
    global rotations (3, 3, F) and positions (3, F) into the lists ``Rg``, ``pg`` from the
    sequences of local ``R`` and ``t`` (``replaced``, ``known`` as there); the same values to
    the bit. A clip that changes a few joints shares the other joints' arrays.

    ``release``: joint → what ``Rg`` holds for it instead of its array once its children
    are done (a long clip keeps what rebuilds them: its rotations are never all held).
    ``later``: joints without children (and not the root) whose world rotations are a
    :class:`LazyPiece` (made from ``R`` when first read: nothing below reads them, and only
    their End Sites and a few callers ever do); their positions are made now."""
    replaced, known = replaced or {}, known or {}
    joints = [int(j) for j in joints]
    mine = set(joints)
    # per parent its last child here: after that one its rotations are released
    last_child = {int(parents[j]): j for j in joints} if release is not None else {}
    tmp: list[np.ndarray] = []  # one temporary for every joint's product (it stays in cache)
    for j in joints:
        p = parents[j]
        if j in later and p >= 0 and j not in known and j not in replaced:
            Rg[j] = LazyPiece(_LaterWorld(Rg[p], _unread(R, j)))
            pg[j] = child_world(Rg[p], pg[p], None, t[j])[1]
            continue
        local = replaced[j] if j in replaced else R[j]  # R[j] may be made when read
        if p < 0:
            Rg[j], pg[j] = local, t[j]
        elif j in known:
            Rg[j], pg[j] = known[j], child_world(Rg[p], pg[p], None, t[j])[1]
        else:
            Rg[j], pg[j] = child_world(Rg[p], pg[p], local, t[j], tmp=tmp)
        if release is not None:
            if p in mine and last_child[p] == j:
                Rg[p] = release(int(p))
            if j not in last_child:  # no child among the joints: done with it
                Rg[j] = release(j)


class LazyPiece:
    """A joint's array made on first read and kept, read-only (``compute()`` gives it): what
    per-joint pieces (:class:`~.motion.OverlayPieces`) hold for an array most moves never
    read. :meth:`held` tells whether it is made without making it."""

    __slots__ = ("_compute", "_value")

    def __init__(self, compute):
        self._compute = compute
        self._value: np.ndarray | None = None

    def __call__(self) -> np.ndarray:
        value = self._value
        if value is None:  # two threads may both compute it: the same values
            value = self._compute()
            value.setflags(write=False)
            self._value, self._compute = value, None
        return value

    def held(self) -> np.ndarray | None:
        """The array if made, else None (never computes it)."""
        return self._value

    def frames(self, at: slice) -> np.ndarray:
        """The array's frames ``at`` (its last axis), without making the whole where what
        makes it can make those alone (its ``frames``: a drawn frame's End Sites read their
        parents' rotations there only); from the array when made."""
        compute, value = self._compute, self._value
        if value is None and compute is not None and hasattr(compute, "frames"):
            return compute.frames(at)
        return self()[..., at]


class _LaterWorld:
    """A joint's world rotations from its parent's ``parent_R`` (3, 3, F) and its ``local``
    ones (an array, or what gives it, called then): forward_pieces' product, the same
    values. Holds those two only (not the pieces they came from: a later clip that keeps
    this joint's would keep every joint's local rotations of this one)."""

    __slots__ = ("local", "parent_R")

    def __init__(self, parent_R: np.ndarray, local):
        self.parent_R, self.local = parent_R, local

    def __call__(self) -> np.ndarray:
        return _rotate_fl(self.parent_R, piece_whole(self.local), None)

    def frames(self, at: slice) -> np.ndarray:
        """The rotations of frames ``at`` alone (the same product on fewer frames)."""
        return _rotate_fl(self.parent_R[..., at], piece_frames(self.local, at), None)


def piece_whole(piece) -> np.ndarray:
    """A joint's array, or what gives it (a :class:`LazyPiece`, any callable) called."""
    return piece if isinstance(piece, np.ndarray) else piece()


def piece_frames(piece, at: slice) -> np.ndarray:
    """Frames ``at`` (the last axis) of a joint's array, or of what gives it: a
    :class:`LazyPiece` makes those alone where it can, anything else called gives the whole."""
    if isinstance(piece, np.ndarray):
        return piece[..., at]
    if isinstance(piece, LazyPiece):
        return piece.frames(at)
    return piece()[..., at]


def _unread(parts, j: int):
    """Joint ``j``'s array of per-joint ``parts``, or what gives it where the parts can say
    without making it (:meth:`~.motion.OverlayPieces.unread`)."""
    unread = getattr(parts, "unread", None)
    return parts[j] if unread is None else unread(j)


def child_world(parent_R, parent_p, R, t, out_R=None, out_p=None, tmp=None):
    """A joint's world rotation (3, 3, F) and position (3, F) from its parent's and its own
    local ``R`` (None: keep ``out_R``, already known) and ``t``; into ``out_R``/``out_p``
    when given, else new arrays. The one step of forward kinematics, frames last.
    ``tmp``: a list holding the product's temporary (filled here when empty), for a caller
    that steps through many joints.
    """
    if R is not None:
        out_R = _rotate_fl(parent_R, R, out_R, tmp)
    if t.ndim == 2 and t.strides[-1] == 0 and parent_R.strides[-1] == parent_R.itemsize:
        # a constant OFFSET: its 3 values, per row of the parent's rotations one BLAS
        # product of (3,)·(3, F) (einsum's zeroed output and its sum-of-products loops
        # were a tenth of a change of every joint)
        out_p = np.matmul(t[:, 0], parent_R, out=out_p)
    else:
        out_p = np.einsum("amf,mf->af", parent_R, t, out=out_p)
    out_p += parent_p
    return out_R, out_p


def _rotate_fl(A: np.ndarray, B: np.ndarray, out: np.ndarray | None, held=None) -> np.ndarray:
    """A·B of (3, 3, F) stacks: Σ_m A[:, m]·B[m] as three broadcast products of (3, 3, F)
    added in order m = 0, 1, 2 (einsum's sum, the same bits, without zeroing ``out`` and
    its 27 row loops). ``held``: a list with the temporary to reuse, or empty (filled)."""
    shape = A.shape if A.shape == B.shape else np.broadcast_shapes(A.shape, B.shape)
    if out is None:
        out = np.empty(shape)
    # a caller's stacks of another length do not share the held one
    tmp = held[0] if held and held[0].shape == out.shape else np.empty(out.shape)
    if held is not None and not held:
        held.append(tmp)
    np.multiply(A[:, 0, None], B[None, 0], out=out)
    np.multiply(A[:, 1, None], B[None, 1], out=tmp)
    out += tmp
    np.multiply(A[:, 2, None], B[None, 2], out=tmp)
    out += tmp
    return out


def end_sites_fl(offsets: np.ndarray, parent_R: np.ndarray, parent_p: np.ndarray) -> np.ndarray:
    """(F, E, 3) End Site positions: each site's parent position (3, E, F) plus its offset
    (E, 3) turned by the parent's world rotation (3, 3, E, F)."""
    out = parent_p + np.einsum("abef,eb->aef", parent_R, offsets)
    return frames_first(out, copy=True)


class TurnedSites:
    """A joint's world rotations (3, 3, F) rebuilt each time they are read (``world``, a
    function giving them: a long clip's), with its End Sites' offsets turned by them, (3, F)
    each, made while the rotations were at hand: what a reader of the End Sites takes instead
    of rebuilding them (:func:`turned_offset`; a third of the rotations held). The same
    einsum as :func:`end_sites_pieces`: the same bits."""

    __slots__ = ("_turned", "world")

    def __init__(self, world, R: np.ndarray, offsets):
        self.world = world
        self._turned = turned_offsets(R, offsets)

    def __call__(self) -> np.ndarray:
        return self.world()

    def turned(self, offset) -> np.ndarray | None:
        """(3, F) ``offset`` turned by the rotations, if it is one of the sites'."""
        return self._turned.get(offset_key(offset))


def turned_offset(piece, offset) -> np.ndarray | None:
    """(3, F) ``offset`` turned by a joint's world rotations where what holds them (a
    :class:`TurnedSites`), or what gives its positions (a long rectified result's, made
    with them), has it made; else None (the caller turns it itself)."""
    turned = getattr(piece, "turned", None)
    return None if turned is None else turned(offset)


def turned_offsets(R: np.ndarray, offsets) -> dict[tuple[float, ...], np.ndarray]:
    """:func:`offset_key` → (3, F) each of ``offsets`` turned by the rotations ``R``
    (3, 3, F), read-only: the einsum of :func:`end_sites_pieces`, the same bits."""
    out = {}
    for o in offsets:
        turned = np.einsum("abf,b->af", R, _offset(o))
        turned.setflags(write=False)
        out[offset_key(o)] = turned
    return out


def _offset(offset) -> np.ndarray:
    return np.asarray(offset, dtype=np.float64).reshape(3)


def offset_key(offset) -> tuple[float, ...]:
    """An End Site's offset as a key of :func:`turned_offsets`."""
    return tuple(float(x) for x in _offset(offset))


def end_sites_pieces(offsets: np.ndarray, parent_R, parent_p) -> np.ndarray:
    """:func:`end_sites_fl` from per-site sequences of the parents' rotations (3, 3, F) and
    positions (3, F): no (3, 3, E, F) stack of the parents' rotations is built."""
    out = np.empty((parent_p[0].shape[-1] if len(parent_p) else 0, len(offsets), 3))
    view = out.transpose(2, 1, 0)
    for e, offset in enumerate(offsets):
        np.add(parent_p[e], np.einsum("abf,b->af", parent_R[e], offset), out=view[:, e])
    return out


def forward_kinematics(parents, local_R: np.ndarray, local_t: np.ndarray):
    """Global rotations (F, J, 3, 3) and positions (F, J, 3) from local ones.

    ``parents`` (J,) parents-first (a Skeleton's); ``local_R`` (F, J, 3, 3) rotations and
    ``local_t`` (F, J, 3) translations (the OFFSET, or the position channels where the joint
    has them). Loops over the joints, vectorised over frames.
    """
    parents = getattr(parents, "parents", parents)
    R = frames_last(np.asarray(local_R, dtype=np.float64))
    t = frames_last(np.asarray(local_t, dtype=np.float64))
    Rg, pg = forward_kinematics_fl(parents, R, t)
    return frames_first(Rg, copy=True), frames_first(pg, copy=True)


def dot_fl(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross_fl(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        np.subtract(a[j] * b[k], a[k] * b[j], out=out[i])
    return out


def unit_fl(v: np.ndarray) -> np.ndarray:
    n = np.sqrt(dot_fl(v, v))
    return v / np.where(n > 0, n, 1.0)


def matmul_fl(A: np.ndarray, B: np.ndarray, transpose_a: bool = False) -> np.ndarray:
    """A·B (or Aᵀ·B) of (3, 3, ...) matrix stacks."""
    return np.einsum("ba...,bc...->ac..." if transpose_a else "ab...,bc...->ac...", A, B)


def matvec_fl(A: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.einsum("ab...,b...->a...", A, v)
