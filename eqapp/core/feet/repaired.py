"""The repaired clip (rectify's result): the edit with its root moved and a few joints
turned, built from per-joint pieces that share the edit's arrays (a slider move never
copies the body); its channels and a long clip's positions made when read."""

from __future__ import annotations

import weakref
from collections.abc import Iterator, Mapping, Sequence

import numpy as np

from ..motion.kinematics import (
    LazyPiece,
    descendants,
    forward_pieces,
    offset_key,
    turned_offsets,
)
from ..motion.motion import (
    Motion,
    OverlayPieces,
    WorldChain,
    motion_from_local,
    raw_piece,
)
from ..motion.rotations import euler_nearest_fl


def _motion_with(
    edited: Motion,
    shift: np.ndarray,
    local: dict[int, np.ndarray],
    known: dict[int, np.ndarray] | None = None,
    later=None,
    rebuilt: dict | None = None,
) -> Motion:
    """``edited`` with the root moved by ``shift`` (F, 3) and the joints of ``local``
    (joint → (3, 3, F) local rotation, frames last) turned; everything else unchanged.

    The output is built from per-joint pieces (Motion.from_arrays): the joints' global
    rotations are shared with ``edited`` (forward kinematics redone only below the turned
    joints: the others just move with the root), so a slider move never copies the body.
    Its channels are computed on first use (only the turned joints' Euler channels anew,
    nearest the edited channels); its local rotations from those if asked for.
    ``known``: new global rotations (joint → (3, 3, F)) the caller already has; ``later``:
    None, or a function giving the local rotations of more turned joints, all in ``known``
    (only the channels need them). ``rebuilt``: None (the result keeps the new global
    rotations), or (a long clip) joint → what gives a ``known`` joint's when called: the
    result keeps those, the other ``known`` arrays, and for every other joint below the
    turned ones a :class:`~..motion.motion.WorldChain` from them (the same values).
    """
    sk = edited.skeleton
    turned = [*local, *(known or {})]
    if later is not None and any(len(sk.rotation_orders[j]) != 3 for j in turned):
        local, later = {**local, **later()}, None
    if any(len(sk.rotation_orders[j]) != 3 for j in local):
        return _motion_with_slow(edited, shift, local)
    move = np.ascontiguousarray(shift.T)  # (3, F)
    t = list(edited.joint_pieces("local_translations_fl"))
    t[0] = t[0] + move
    Rg = OverlayPieces(edited.joint_pieces("rotations_fl"), {})  # the edit's: not all read
    below = descendants(sk.parents, list(dict.fromkeys(turned)))
    edit_pg = edited.joint_pieces("positions_fl")
    redone = set(below.tolist())
    R = edited.joint_pieces("local_rotations_fl")
    positions: Sequence[np.ndarray]
    if rebuilt is None:  # the others move along with the root
        # moved now: the parents forward kinematics starts from; every other unturned
        # joint's when first read (a save reads none of them, and each was a whole-clip add
        # of a frames-first view: 5 % of a short clip's rectify)
        tops = {int(sk.parents[j]) for j in redone} - redone - {-1}
        pg: list = [p + move if j in tops else None for j, p in enumerate(edit_pg)]
        # a childless joint's world rotations made when first read (its End Sites' drawn
        # frames read them for those frames alone), as the equalizer's are
        parents_of = {int(p) for p in sk.parents}
        leaves = {int(j) for j in below if int(j) not in parents_of}
        forward_pieces(sk.parents, R, t, Rg, pg, below, replaced=local, known=known, later=leaves)
        shifted = {
            j: pg[j] if j in redone or j in tops else LazyPiece(_Shifted(edit_pg, j, move))
            for j in range(sk.n_joints)
        }
        positions = OverlayPieces(edit_pg, shifted)
    else:  # a long result: every joint's rotations and positions below made when read
        held = {**(known or {}), **rebuilt}  # what the result keeps of the new rotations
        release = _world_release(sk.parents, R, Rg, below, local, held)
        # what forward_pieces would leave in Rg, without its arrays: with ``release`` it
        # keeps none of them, and the positions it made were held by nobody (its
        # transient was 1.3x the channels at 100,000 frames, the solve's peak)
        for j in below:
            Rg[j] = release(int(j))
        fk = _BelowPositions(sk.parents, (R, t, Rg.base, edit_pg, move), below, local, held)
        fk.sites = _site_offsets(sk, redone)
        own = {
            j: fk.joint(j) if j in redone else _Shifted(edit_pg, j, move)
            for j in range(sk.n_joints)
        }
        positions = OverlayPieces(edit_pg, own)
    root_t, known_joints = t[0], set(known or {})  # the closures hold no known arrays

    def channels() -> np.ndarray:
        return _channels_with(edited, root_t, _all_local(local, later))

    return Motion.from_arrays(
        sk,
        edited.frame_time,
        None,
        n_frames=edited.n_frames,
        source=edited.source,
        deferred={"channels": channels},
        # fresh each call: the BVH writer reads them once without the result keeping them
        channels_copy=channels,
        # a block of frames at a time for the BVH writer: the whole matrix never made
        channel_blocks=lambda block: _channel_blocks_with(edited, root_t, local, later, block),
        channel_columns=lambda columns: _columns_with(
            edited, root_t, local, (later, known_joints), columns
        ),
        pieces={"local_translations_fl": t, "rotations_fl": Rg, "positions_fl": positions},
    )


class _BelowPositions:
    """The positions (3, F) of the joints below the turned ones, from what a long result
    keeps (the IK's arrays, what rebuilds the rest, the edit's pieces): forward kinematics
    over those joints (the same values as over the whole edit), all at once on
    a read. Held weakly once made: while a reader holds them (the window's points of a
    result), reads give the same arrays; nobody holding them, they are let go. The joints
    made on a read but not asked for are kept until they are (a reader of every joint's
    makes them once), then only weakly."""

    def __init__(self, parents, sources: tuple, below, local: dict, held: dict):
        self.parents, self.sources, self.below = parents, sources, [int(j) for j in below]
        self.local, self.held = local, held
        self._made: dict[int, weakref.ref] = {}
        self._pending: dict[int, np.ndarray] = {}
        # joint → its End Sites' offsets, turned by its world rotations while forward
        # kinematics has them (the window's points read them once: rebuilding the
        # rotations for that was a second forward kinematics, +0.64x the channels)
        self.sites: dict[int, list[np.ndarray]] = {}
        self._turned: dict[int, dict] = {}

    def seen(self, pg) -> None:
        """``pg``: positions just made for these joints (kept weakly)."""
        for j in self.below:
            pg[j].setflags(write=False)
            self._made[j] = weakref.ref(pg[j])

    def joint(self, j: int) -> _BelowJoint:
        """What gives joint ``j``'s (3, F) positions when called."""
        return _BelowJoint(self, j)

    def turned(self, j: int, offset) -> np.ndarray | None:
        """(3, F) an End Site's ``offset`` turned by joint ``j``'s world rotations, made by
        the last forward kinematics and not read since (then let go), else None."""
        return self._turned.get(j, {}).pop(offset_key(offset), None)

    def position(self, j: int) -> np.ndarray:
        ref = self._made.get(j)  # none before the first read
        made = None if ref is None else ref()
        if made is not None:
            self._pending.pop(j, None)
            return made
        pending = self._pending.pop(j, None)
        if pending is not None:
            return pending
        self._pending = self.positions()
        return self._pending.pop(j)

    def positions(self) -> dict[int, np.ndarray]:
        """Joint → (3, F) every one's positions, made anew (and kept weakly)."""
        R, t, world, edit_pg, move = self.sources
        Rg = OverlayPieces(world, {})
        pg = _above_moved(self.parents, self.below, edit_pg, move)
        # each joint's world rotations made when forward kinematics reaches it and let go
        # once its children have theirs (all of them were alive to the end, the held ones
        # made before it began: 1.4x the channels at 100,000 frames, the points' peak)
        known = _MadeWhenRead(self.held)
        self._turned = {}

        def release(j: int) -> None:
            if j in self.sites:  # its world rotations' last read
                self._turned[j] = turned_offsets(Rg[j], self.sites[j])

        forward_pieces(
            self.parents, R, t, Rg, pg, self.below, replaced=self.local, known=known,
            release=release,
        )  # fmt: skip
        self.seen(pg)
        return {j: pg[j] for j in self.below}


class _BelowJoint:
    """Called, a joint's positions of :class:`_BelowPositions`; :meth:`turned`, one of its
    End Sites' offsets turned (kinematics.turned_offset reads it)."""

    __slots__ = ("fk", "j")

    def __init__(self, fk: _BelowPositions, j: int):
        self.fk, self.j = fk, j

    def __call__(self) -> np.ndarray:
        return self.fk.position(self.j)

    def turned(self, offset) -> np.ndarray | None:
        return self.fk.turned(self.j, offset)


def _site_offsets(sk, joints) -> dict[int, list]:
    """Joint of ``joints`` → the offsets of its End Sites."""
    out: dict[int, list] = {}
    for site in sk.end_sites:
        if site.parent in joints:
            out.setdefault(int(site.parent), []).append(site.offset)
    return out


class _MadeWhenRead(Mapping):
    """Joint → array of ``held`` (arrays, or what gives them), each made when read."""

    def __init__(self, held: dict):
        self.held = held

    def __getitem__(self, j: int) -> np.ndarray:
        value = self.held[j]
        return value if isinstance(value, np.ndarray) else value()

    def __iter__(self) -> Iterator[int]:
        return iter(self.held)

    def __len__(self) -> int:
        return len(self.held)


def _above_moved(parents, below, edit_pg, move) -> list:
    """Positions (3, F) per joint for forward_pieces over the joints ``below``: the parents
    of those joints that are not themselves below, as the edit has them moved by ``move``;
    None for every other joint (forward_pieces makes the ones below)."""
    pg: list = [None] * len(parents)
    inside = {int(j) for j in below}
    for j in {int(parents[j]) for j in inside} - inside - {-1}:
        pg[j] = edit_pg[j] + move
    return pg


class _Shifted:
    """Called, joint ``j``'s positions (3, F) of ``pieces`` moved by ``move`` (3, F): an
    unturned joint of a long result moves with the root, computed when read, not kept
    (0.03x the channels a joint); a short result's keeps it once read (a LazyPiece)."""

    def __init__(self, pieces: Sequence[np.ndarray], j: int, move: np.ndarray):
        self.pieces, self.j, self.move = pieces, j, move

    def __call__(self) -> np.ndarray:
        out = self.pieces[self.j] + self.move
        out.setflags(write=False)
        return out


def _world_release(parents, R, Rg: OverlayPieces, below, local: dict, held: dict):
    """What a long result's rotations hold for a joint below the turned ones: a joint of
    ``held`` → what it holds (a known array, or what rebuilds it); any other → a WorldChain from its
    nearest ancestor that is held or unmoved (the edit's, as the edit has it), through the
    turned joints' new local rotations (``local``) and the edit's for the others."""
    moved = {int(j) for j in below}

    def release(j: int):
        if j in held:
            return held[j]
        chain, k = [], j
        while k >= 0 and k in moved and k not in held:
            chain.append(k)
            k = int(parents[k])
        start = None if k < 0 else held[k] if k in held else raw_piece(Rg, k)
        parts = tuple(local[i] if i in local else raw_piece(R, i) for i in reversed(chain))
        return WorldChain(start, parts)

    return release


def _all_local(local: dict, later) -> dict:
    return local if later is None else {**local, **later()}


def _channels_with(edited: Motion, root_t: np.ndarray, local: dict[int, np.ndarray]):
    """(F, C) ``edited``'s channels with the root's position channels from ``root_t`` (3, F)
    and the Euler channels of the joints of ``local`` (three-axis orders) from those local
    rotations (3, 3, F), nearest the edited channels."""
    sk = edited.skeleton
    channels = edited.channels_copy()  # the edit's own are not built for it
    for axis, column in sk.position_columns[0].items():
        channels[:, column] = root_t[axis]
    _write_turned(sk, channels, local)  # the edit's columns, but for the root position ones
    return channels


def _channel_blocks_with(edited: Motion, root_t: np.ndarray, local: dict, later, block: int):
    """:func:`_channels_with`'s (F, C) channels ``block`` frames at a time, each made from
    its frames alone: the edit's (:meth:`Motion.channel_blocks`), the root's position columns
    and the turned joints' Euler channels on those frames (per frame the same arithmetic:
    the same values). ``later``: as in :func:`_motion_with` (its joints' rotations made a
    block at a time too, through its ``frames_by_joint``)."""
    sk = edited.skeleton
    more = None if later is None else later.frames_by_joint()
    start = 0
    for values in edited.channel_blocks(block):
        at = slice(start, start + len(values))
        start = at.stop
        channels = values if values.flags.writeable else np.array(values)
        for axis, column in sk.position_columns[0].items():
            channels[:, column] = root_t[axis, at]
        turned = {j: M[..., at] for j, M in local.items()}
        if more is not None:
            turned.update(more(at))
        _write_turned(sk, channels, turned)
        yield channels


def _write_turned(sk, channels: np.ndarray, local: dict[int, np.ndarray]) -> None:
    """The Euler channels of the joints of ``local`` (joint → (3, 3, n) local rotations,
    three-axis orders) written into ``channels`` (n, C), nearest the values there."""
    by_columns = channels.T  # (C, n) view
    # a joint at a time (per joint and frame, the same values as a stack of them): a long
    # clip's stack of the turned joints' rotations was 0.8x the channels
    for j in local:
        cols = sk.rotation_columns[j][None]  # (1, 3)
        angles = euler_nearest_fl(sk.rotation_orders[j], local[j][:, :, None], by_columns[cols.T])
        channels[:, cols.T] = angles.transpose(2, 0, 1)


def _columns_with(edited: Motion, root_t: np.ndarray, local: dict, more, columns) -> np.ndarray:
    """(F, k) ``_channels_with(...)[:, columns]``, made for those columns alone: the window's
    plots read one joint's channels of each repaired result, and building them all took
    6-8 ms of the UI thread per plot update. ``more``: (later, the joints it gives), ``later``
    as in :func:`_motion_with`, called only when one of its joints is asked for."""
    later, later_joints = more
    sk = edited.skeleton
    out = np.array(edited.channel_columns(columns), dtype=np.float64)
    at = {int(c): k for k, c in enumerate(columns)}
    for axis, column in sk.position_columns[0].items():
        if int(column) in at:
            out[:, at[int(column)]] = root_t[axis]
    wanted = {j for j in range(sk.n_joints) if any(int(c) in at for c in sk.rotation_columns[j])}
    turned = _all_local(local, later) if wanted & (later_joints - set(local)) else local
    for j in sorted(wanted & set(turned)):
        rc = np.asarray(sk.rotation_columns[j], dtype=np.intp)
        reference = edited.channel_columns(rc).T[:, None]  # (3, 1, F), the edit's own
        angles = euler_nearest_fl(sk.rotation_orders[j], turned[j][:, :, None], reference)
        for a, c in enumerate(rc):
            if int(c) in at:
                out[:, at[int(c)]] = angles[a, 0]
    return out


def _motion_with_slow(edited: Motion, shift: np.ndarray, local: dict[int, np.ndarray]) -> Motion:
    # A joint with one or two rotation channels: the general path through quaternions.
    L = np.array(edited.local_matrices())
    T = np.array(edited.local_translations())
    T[:, 0] += shift
    for j, M in local.items():
        L[:, j] = np.moveaxis(M, -1, 0)
    return motion_from_local(edited, L, T)
